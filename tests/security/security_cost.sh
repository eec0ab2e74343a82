#!/usr/bin/env bash
# security_cost.sh: what DDS Security costs the pipeline. Runs the same
# replay (sensor_agent --source synthetic:desk --pace reliable -> slam_server
# --dds) unsecured and secured, a few times each, on one host, and prints the
# medians of: the agent's CPU per frame (agent_result cpu_ms_per_frame) and
# start-up CPU, the time from the agent's start to the subscriber match
# (authentication handshake), its frame rate, slam_server's throughput line
# and its whole-process CPU per frame. Secured runs are repeated per
# governance rtps_protection_kind (NONE, SIGN, ENCRYPT; the topic rules stay
# as make_security.sh writes them). With --latency it also runs
# pose_latency_benchmark (fr1 frames at 30 Hz, replay QoS) against each
# configuration: publish-to-pose latency of slam_server and of its echo
# baseline (DDS only). Run by hand, not by ctest; numbers are noisy on a
# loaded machine (the load average is printed).
#
#   tests/security/security_cost.sh [--bin DIR] [--benchmarks DIR] [--runs N]
#       [--frames N] [--domain N] [--protections "NONE SIGN ENCRYPT"]
#       [--latency] [--latency-frames N]
set -uo pipefail

prog=security_cost
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
bin="$repo/build/bin"
benchmarks=""
runs=3
frames=150
domain=227
protections="NONE SIGN ENCRYPT"
latency=0
latency_frames=200
while [[ $# -gt 0 ]]; do
  case "$1" in
    --bin) bin=${2:?}; shift 2 ;;
    --benchmarks) benchmarks=${2:?}; shift 2 ;;
    --runs) runs=${2:?}; shift 2 ;;
    --frames) frames=${2:?}; shift 2 ;;
    --domain) domain=${2:?}; shift 2 ;;
    --protections) protections=${2:?}; shift 2 ;;
    --latency) latency=1; shift ;;
    --latency-frames) latency_frames=${2:?}; shift 2 ;;
    -h|--help) sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "$prog: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
bin="$(cd "$bin" && pwd)" || exit 2
[[ -n "$benchmarks" ]] || benchmarks="$(dirname "$bin")/benchmarks"
for exe in sensor_agent slam_server; do
  [[ -x "$bin/$exe" ]] || { echo "$prog: $bin/$exe not built" >&2; exit 2; }
done
command -v openssl >/dev/null || { echo "$prog: openssl not found" >&2; exit 2; }
[[ -x /usr/bin/time ]] || { echo "$prog: needs GNU time (apt-get install time)" >&2; exit 2; }
latency_exe="$benchmarks/pose_latency_benchmark"
if ((latency)) && [[ ! -x "$latency_exe" ]]; then
  echo "$prog: $latency_exe not built: no latency" >&2
  latency=0
fi

work="$(mktemp -d "${TMPDIR:-/tmp}/rgbd_security_cost.XXXXXX")"
slam_pid=""
cleanup() {
  if [[ -n "$slam_pid" ]]; then  # /usr/bin/time and the slam_server it runs
    kill -TERM $(pgrep -P "$slam_pid") "$slam_pid" 2>/dev/null
    wait "$slam_pid" 2>/dev/null
  fi
  rm -rf "$work"
  fastdds shm clean >/dev/null 2>&1 || true
}
trap cleanup EXIT
trap 'exit 130' INT TERM

plain_xml="$repo/deploy/dds/one_host.xml"
for p in $protections; do
  bash "$repo/deploy/security/make_security.sh" "$work/sec_$p" --rtps-protection "$p" \
    --domain-range "$domain-$domain" --with-bench-identity --quiet ||
    { echo "$prog: make_security.sh failed" >&2; exit 1; }
done

median() { sort -g | awk '{ v[NR] = $1 } END { if (NR == 0) print "-"; else if (NR % 2) print v[(NR + 1) / 2]; else printf "%.3f\n", (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
field() { sed -n "s/.*$1=\([0-9.]*\).*/\1/p" "$2" | tail -1; }
seconds_of() {  # a log line "[HH:MM:SS.mmm] ..." -> seconds of the day
  sed -n '1s/^\[\([0-9]*\):\([0-9]*\):\([0-9.]*\)\].*/\1 \2 \3/p' | awk '{ printf "%.3f\n", $1 * 3600 + $2 * 60 + $3 }'
}

# one_run CONFIG XML AGENT_PROFILE SLAM_PROFILE: appends one line to $work/CONFIG.runs
one_run() {
  local config=$1 xml=$2 agent_profile=$3 slam_profile=$4 log="$work/$1"
  /usr/bin/time -f "slam_cpu_s=%U+%S" -o "$log.slam_time" \
    "$bin/slam_server" --dds --domain "$domain" --dds-xml "$xml" --dds-profile "$slam_profile" \
    --trajectory "$log.trajectory.txt" > "$log.slam.log" 2>&1 &
  slam_pid=$!
  if ! "$bin/sensor_agent" --source synthetic:desk --pace reliable --max-frames "$frames" \
      --domain "$domain" --dds-xml "$xml" --dds-profile "$agent_profile" --match-timeout 30 \
      > "$log.agent.log" 2>&1; then
    echo "$prog: the agent failed ($config):" >&2
    tail -5 "$log.agent.log" >&2
    return 1
  fi
  wait "$slam_pid"
  slam_pid=""
  local received throughput cpu start matched
  received="$(sed -n 's/^DDS: \([0-9]*\) frames received.*/\1/p' "$log.slam.log")"
  [[ "$received" == "$frames" ]] || { echo "$prog: slam_server got ${received:-?} frames ($config)" >&2; return 1; }
  throughput="$(sed -n 's/^throughput: \([0-9.]*\) frames\/s.*/\1/p' "$log.slam.log")"
  cpu="$(sed -n 's/^slam_cpu_s=\(.*\)/\1/p' "$log.slam_time" | awk -F+ '{ print $1 + $2 }')"
  start="$(grep -m1 'waiting up to' "$log.agent.log" | seconds_of)"
  matched="$(grep -m1 'subscriber(s) matched' "$log.agent.log" | seconds_of)"
  echo "$(field cpu_ms_per_frame "$log.agent.log") \
$(sed -n 's/.*start-up \([0-9.]*\) s).*/\1/p' "$log.agent.log" | awk '{ print $1 * 1000 }') \
$(awk -v a="$start" -v b="$matched" 'BEGIN { printf "%.0f", (b - a) * 1000 }') \
$(field fps "$log.agent.log") ${throughput:-0} \
$(awk -v c="$cpu" -v n="$frames" 'BEGIN { printf "%.2f", c * 1000 / n }')" >> "$work/$config.runs"
  fastdds shm clean >/dev/null 2>&1 || true
}

configs=(plain)
for p in $protections; do configs+=("secure_$p"); done
echo "$prog: $runs runs of $frames frames per configuration, domain $domain, load $(cut -d' ' -f1-3 /proc/loadavg)"
for ((r = 1; r <= runs; ++r)); do   # interleaved, so that load changes hit every configuration
  for config in "${configs[@]}"; do
    if [[ "$config" == plain ]]; then
      one_run plain "$plain_xml" rgbd_one_host rgbd_one_host || exit 1
    else
      p=${config#secure_}
      one_run "$config" "$work/sec_$p/secure_one_host.xml" rgbd_secure_agent rgbd_secure_slam_server || exit 1
    fi
    echo "$prog: run $r $config: $(tail -1 "$work/$config.runs")"
  done
done

echo
echo "medians of $runs runs, $frames frames (synthetic:desk, 250 kB per frame), pace reliable, one host:"
printf '%-20s %14s %12s %10s %9s %14s %14s\n' config "agent cpu ms/f" "agent start" "match ms" "agent fps" "slam frames/s" "slam cpu ms/f"
for config in "${configs[@]}"; do
  label=$config
  [[ "$config" == plain ]] || label="secure rtps=${config#secure_}"
  printf '%-20s %14s %9s ms %10s %9s %14s %14s\n' "$label" \
    "$(awk '{ print $1 }' "$work/$config.runs" | median)" \
    "$(awk '{ print $2 }' "$work/$config.runs" | median)" \
    "$(awk '{ print $3 }' "$work/$config.runs" | median)" \
    "$(awk '{ print $4 }' "$work/$config.runs" | median)" \
    "$(awk '{ print $5 }' "$work/$config.runs" | median)" \
    "$(awk '{ print $6 }' "$work/$config.runs" | median)"
done
echo "agent cpu ms/f: agent_result cpu_ms_per_frame (render + encode + DDS, start-up excluded);"
echo "agent start: its start-up CPU (participant, certificates); match: agent start to subscriber"
echo "matched (discovery + authentication); slam cpu ms/f: slam_server's whole-process CPU / frames."

if ((latency)); then
  echo
  echo "pose latency (pose_latency_benchmark, fr1 frames at 30 Hz, replay QoS, $latency_frames frames x $runs"
  echo "repetitions pooled), ms; srv/cli cpu: CPU ms per frame of the server and of the benchmark's publisher:"
  printf '%-20s %-6s %8s %8s %8s %10s %10s\n' config server p50 p95 mean "srv cpu/f" "cli cpu/f"
  for config in "${configs[@]}"; do
    if [[ "$config" == plain ]]; then
      xml="$plain_xml"; label=plain
    else
      # Its participant and the slam_server it starts use the profile
      # rgbd_one_host: secure_bench_one_host.xml gives that name one
      # certificate allowed every topic.
      xml="$work/sec_${config#secure_}/secure_bench_one_host.xml"; label="secure rtps=${config#secure_}"
    fi
    out="$work/$config.latency"
    if ! "$latency_exe" --frames "$latency_frames" --repetitions "$runs" --qos replay --mode rate \
        --baseline echo --domain "$domain" --dds-xml "$xml" --server "$bin/slam_server" > "$out" 2>&1; then
      echo "$prog: pose_latency_benchmark failed ($config):" >&2
      tail -5 "$out" >&2
      continue
    fi
    for server in slam echo; do
      # server mode qos rep poses/sent p50 p95 p99 max mean seq0 svc srvcpu clicpu pose/s
      # (the first table; with several repetitions its "all" row pools them)
      awk -v s="$server" -v r="$( ((runs > 1)) && echo all || echo 1)" \
        '$1 == s && $2 == "rate" && $4 == r && $5 ~ /\// && NF >= 15 { print; exit }' "$out" > "$out.$server"
      printf '%-20s %-6s %8s %8s %8s %10s %10s\n' "$label" "$server" \
        "$(awk '{ print $6 }' "$out.$server")" "$(awk '{ print $7 }' "$out.$server")" \
        "$(awk '{ print $10 }' "$out.$server")" "$(awk '{ print $13 }' "$out.$server")" \
        "$(awk '{ print $14 }' "$out.$server")"
    done
    fastdds shm clean >/dev/null 2>&1 || true
  done
  echo "slam: frame publish to its pose; echo: the same through a server that answers at once (DDS only)."
fi
echo "load at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
