#!/usr/bin/env bash
# agent_cpu_benchmark.sh: how light the sensor agent is. Streams the TUM fr1
# window at the recorded rate (30 Hz) to a subscriber (agent_frame_sink) on a
# private DDS domain with the one-host profile, once per depth codec, and
# prints the agent's CPU per frame and its share of one core. A last run
# replays a recording of the same frames (no decode, no encode): what the
# DDS side alone costs. Run by hand, not by ctest.
#
#   tests/benchmarks/agent_cpu_benchmark.sh [--build DIR] [--dataset DIR] [--codecs "png16 zstd rvl"]
#
# The agent's CPU is its whole process (every thread: reading the PNGs,
# sharpness, JPEG and depth encoding, DDS) over the streaming span, divided by
# the frames sent. Reading the TUM PNGs is part of it here; a live OpenNI2
# device hands over raw images instead.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "${here}/../.." && pwd)"
build="${repo}/build"
dataset="${repo}/../shared/data/rgbd_dataset_freiburg1_xyz"
codecs="png16 zstd rvl"

while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) build="$2"; shift 2 ;;
    --dataset) dataset="$2"; shift 2 ;;
    --codecs) codecs="$2"; shift 2 ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) echo "agent_cpu_benchmark: unknown argument '$1'" >&2; exit 2 ;;
  esac
done

agent="${build}/bin/sensor_agent"
sink="${build}/benchmarks/agent_frame_sink"
for exe in "${agent}" "${sink}"; do
  if [[ ! -x "${exe}" ]]; then
    echo "agent_cpu_benchmark: ${exe} not built (cmake --build ${build} --target sensor_agent agent_frame_sink)" >&2
    exit 2
  fi
done
if [[ ! -f "${dataset}/rgb.txt" ]]; then
  echo "agent_cpu_benchmark: no TUM folder at ${dataset}" >&2
  exit 2
fi

# A domain of its own, above the 1..200 the tests draw from.
domain=$((201 + $$ % 30))
work="$(mktemp -d)"
sink_pid=""
cleanup() {
  if [[ -n "${sink_pid}" ]]; then kill "${sink_pid}" 2>/dev/null || true; fi
  rm -rf "${work}"
  fastdds shm clean >/dev/null 2>&1 || true
}
trap cleanup EXIT

# Runs the agent once against a fresh sink; prints the agent's result line.
run_once() {
  local label="$1"
  shift
  "${sink}" --domain "${domain}" --timeout 60 > "${work}/sink.log" 2>&1 &
  sink_pid=$!
  if ! "${agent}" --domain "${domain}" --pace recorded --log-level warn "$@" \
      > "${work}/agent.log" 2>&1; then
    echo "agent_cpu_benchmark: the agent failed (${label}):" >&2
    cat "${work}/agent.log" >&2
    kill "${sink_pid}" 2>/dev/null || true
    exit 1
  fi
  if ! wait "${sink_pid}"; then
    sink_pid=""
    echo "agent_cpu_benchmark: the sink did not get every frame (${label}):" >&2
    cat "${work}/sink.log" >&2
    exit 1
  fi
  sink_pid=""
  local result encode read
  result="$(grep '^agent_result ' "${work}/agent.log")"
  encode="$(awk '$1 == "encode" {print $3}' "${work}/agent.log")"
  read="$(awk '$1 == "read" {print $3}' "${work}/agent.log")"
  echo "${label} ${result#agent_result } encode_ms=${encode:-0} read_ms=${read:-0}"
}

# key=value fields of a result line -> one table row.
row() {
  local label="$1" line="$2"
  local -A f=()
  for kv in ${line#* }; do f["${kv%%=*}"]="${kv#*=}"; done
  printf '%-22s %7s %8.1f %9.2f %10.1f %10.1f %9.2f %9.2f\n' "${label}" "${f[frames_sent]}" \
    "${f[fps]}" "${f[cpu_ms_per_frame]}" "${f[cpu_percent]}" \
    "$(awk "BEGIN {print ${f[depth_bytes_per_frame]} / 1000}")" "${f[encode_ms]}" "${f[read_ms]}"
}

echo "sensor_agent CPU at the recorded rate: ${dataset##*/}, domain ${domain}, $(nproc) cores"
header() {
  printf '%-22s %7s %8s %9s %10s %10s %9s %9s\n' "source / depth codec" frames fps \
    "CPU ms/f" "% of core" "depth kB" "encode ms" "read ms"
}
header
for codec in ${codecs}; do
  line="$(run_once "${codec}" --source "tum:${dataset}" --depth-codec "${codec}")"
  row "tum, ${codec}" "${line}"
done

# The Kinect recording through OpenNI2's file device, looped to 300 frames:
# raw images as a camera delivers them, so this row is the agent's own cost
# (sharpness, JPEG, zstd, DDS) without the TUM PNG decoding.
oni="${dataset}/../openni2/test.oni"
if [[ -f "${oni}" ]]; then
  line="$(run_once oni --source "oni:${oni}" --loop --max-frames 300)"
  row "oni (camera), zstd" "${line}"
fi

# The same frames from a recording: passed through, so only DDS and the file remain.
"${agent}" --domain "${domain}" --source "tum:${dataset}" --pace max --match-timeout 0 \
  --record "${work}/fr1.rgbdrec" --log-level error > /dev/null 2>&1
line="$(run_once recording --source "recording:${work}/fr1.rgbdrec")"
row "recording (zstd)" "${line}"
echo "(CPU: whole agent process over the stream / frames sent; % of core = CPU s / wall s;"
echo " encode and read: mean wall ms per frame of those stages)"
