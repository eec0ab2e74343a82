#!/usr/bin/env bash
# lossy_link_benchmark.sh: what packet loss costs. sensor_agent ("the robot")
# and slam_server ("the laptop") run in two network namespaces joined by a
# veth pair, on the LAN profile (UDP only), both with --dds-test-loss P (FOR
# TESTS ONLY: Fast DDS's test UDP transport drops P % of the datagrams of user
# data, acks and heartbeats; discovery and liveliness pass). Per loss rate:
#
#   live      the agent at the camera's 30 Hz (--pace recorded) on best-effort
#             frames (--qos live), the server on --frames-qos live with an
#             idle timeout (a live agent does not wait for its end of stream
#             to be delivered);
#   reliable  the agent paced by the server's acks (--pace reliable), replay
#             QoS: nothing may be lost.
#
# Prints, per mode and loss: frames sent, frames that got a pose, the drop
# count of the last slam/status record, the datagrams the agent dropped (all
# and DATA_FRAG, i.e. frame fragments), the wall time and the ATE against the
# ground truth (slam_eval). Needs root (ip netns); run by hand, not by ctest.
#
#   tests/benchmarks/lossy_link_benchmark.sh [--build DIR] [--dataset DIR] \
#       [--losses "0 10 30"] [--modes "live reliable"] [--frames N] [--logs DIR]
#
# --logs keeps each run's logs and trajectory in DIR/MODE_LOSS/.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "${here}/../.." && pwd)"
build="${repo}/build"
dataset="${repo}/../shared/data/rgbd_dataset_freiburg1_xyz"
losses="0 10 30"
modes="live reliable"
frames=0
logs=""

while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) build="$2"; shift 2 ;;
    --dataset) dataset="$2"; shift 2 ;;
    --losses) losses="$2"; shift 2 ;;
    --modes) modes="$2"; shift 2 ;;
    --frames) frames="$2"; shift 2 ;;
    --logs) logs="$2"; shift 2 ;;
    -h|--help) sed -n '2,23p' "$0"; exit 0 ;;
    *) echo "lossy_link_benchmark: unknown argument '$1'" >&2; exit 2 ;;
  esac
done

server="${build}/bin/slam_server"
agent="${build}/bin/sensor_agent"
eval_exe="${build}/bin/slam_eval"
for exe in "${server}" "${agent}" "${eval_exe}"; do
  if [[ ! -x "${exe}" ]]; then
    echo "lossy_link_benchmark: ${exe} not built (cmake --build ${build} --target slam_server sensor_agent slam_eval)" >&2
    exit 2
  fi
done
[[ -f "${dataset}/groundtruth.txt" ]] || { echo "lossy_link_benchmark: no dataset at ${dataset}" >&2; exit 2; }
[[ "$(id -u)" == 0 ]] || { echo "lossy_link_benchmark: needs root (ip netns)" >&2; exit 2; }

xml="${repo}/deploy/dds/lan.xml"
a="rgbd_lossbench_a_$$"
b="rgbd_lossbench_b_$$"
subnet="10.78.$(( $$ % 250 + 1 ))"
if [[ -n "${logs}" ]]; then
  mkdir -p "${logs}"
  work="$(cd "${logs}" && pwd)"
else
  work="$(mktemp -d /tmp/lossy_link_benchmark.XXXXXX)"
fi
cleanup() {
  ip netns del "${a}" 2>/dev/null || true
  ip netns del "${b}" 2>/dev/null || true
  [[ -n "${logs}" ]] || rm -rf "${work}"
}
trap cleanup EXIT

ip netns add "${a}"
ip netns add "${b}"
ip link add "lba$$" netns "${a}" type veth peer name "lbb$$" netns "${b}"
for side in a b; do
  ns="${a}"; dev="lba$$"; addr="${subnet}.1"
  [[ "${side}" == b ]] && { ns="${b}"; dev="lbb$$"; addr="${subnet}.2"; }
  ip -n "${ns}" addr add "${addr}/24" dev "${dev}"
  ip -n "${ns}" link set lo up
  ip -n "${ns}" link set "${dev}" up
  # Discovery multicasts to 239.255.0.1: without a route it is unreachable.
  ip -n "${ns}" route add 224.0.0.0/4 dev "${dev}"
done

max_args=()
[[ "${frames}" -gt 0 ]] && max_args=(--max-frames "${frames}")

# The number after "key=" or the first group of a regex in a log.
pick() { grep -oE "$2" "$1" | head -1 | grep -oE '[0-9.]+' | sed -n "${3:-1}p"; }

printf '%-9s %5s %6s %5s %6s %6s %8s %8s %16s %16s %7s %8s\n' \
  mode loss% sent fps head posed status missing "agent dropped" "DATA_FRAG drop" wall_s ATE_mm
domain=$(( $$ % 200 + 1 ))
for mode in ${modes}; do
  for loss in ${losses}; do
    run="${work}/${mode}_${loss}"
    mkdir -p "${run}"
    if [[ "${mode}" == live ]]; then
      server_args=(--frames-qos live --idle-timeout 5)
      agent_args=(--pace recorded --qos live)
    else
      server_args=(--frames-qos replay)
      agent_args=(--pace reliable --match-timeout 20)
    fi
    start=$(date +%s.%N)
    ip netns exec "${a}" timeout 300 "${server}" --dds --domain "${domain}" --dds-xml "${xml}" \
      --dds-profile rgbd_lan --dds-test-loss "${loss}" --trajectory "${run}/trajectory.txt" \
      "${server_args[@]}" > "${run}/server.log" 2>&1 &
    server_pid=$!
    # A live agent does not wait for a subscriber: start it once the server's
    # reader exists, so that only discovery costs frames at the start.
    for _ in $(seq 300); do
      grep -q "waiting for frames" "${run}/server.log" 2>/dev/null && break
      sleep 0.1
    done
    agent_code=0
    ip netns exec "${b}" timeout 300 "${agent}" --source "tum:${dataset}" --domain "${domain}" \
      --dds-xml "${xml}" --dds-profile rgbd_lan --dds-test-loss "${loss}" "${agent_args[@]}" \
      "${max_args[@]}" > "${run}/agent.log" 2>&1 || agent_code=$?
    [[ "${agent_code}" != 0 ]] && kill -TERM "${server_pid}" 2>/dev/null
    server_code=0
    wait "${server_pid}" || server_code=$?
    wall=$(awk -v a="${start}" -v b="$(date +%s.%N)" 'BEGIN {print b - a}')
    if [[ "${agent_code}" != 0 || "${server_code}" != 0 ]]; then
      echo "lossy_link_benchmark: ${mode} ${loss}%: agent exit ${agent_code}, server exit ${server_code}" >&2
      tail -5 "${run}/agent.log" "${run}/server.log" >&2
      continue
    fi
    sent=$(pick "${run}/agent.log" 'frames_sent=[0-9]+')
    fps=$(pick "${run}/agent.log" ' fps=[0-9.]+')
    head=$(pick "${run}/server.log" 'stream starts at frame [0-9]+')
    posed=$(pick "${run}/server.log" 'published [0-9]+ poses')
    status_dropped=$(pick "${run}/server.log" 'slam/status: .*dropped=[0-9]+' 3)
    missing=$(pick "${run}/server.log" '[0-9]+ missing \(sequence gaps\)')
    loss_line=$(grep -oE 'test loss: dropped [0-9]+ of [0-9]+ user datagrams sent \([0-9]+ of [0-9]+' \
      "${run}/agent.log" | head -1 | grep -oE '[0-9]+' | tr '\n' ' ')
    read -r dg_drop dg_all fr_drop fr_all <<< "${loss_line}"
    ate=$("${eval_exe}" --groundtruth "${dataset}/groundtruth.txt" --estimate "${run}/trajectory.txt" \
      | awk '/^ATE/ {ate=1} ate && $1 == "rmse" {print $3; exit}')
    printf '%-9s %5s %6s %5.1f %6s %6s %8s %8s %16s %16s %7.1f %8s\n' "${mode}" "${loss}" \
      "${sent}" "${fps}" "${head}" "${posed}" "${status_dropped}" "${missing}" "${dg_drop}/${dg_all}" "${fr_drop}/${fr_all}" \
      "${wall}" "${ate}"
  done
done
echo "sent: frames the agent published, at fps; head: frames sent before the first one"
echo "arrived (discovery: a live agent does not wait for the match); posed: frames that"
echo "reached SLAM (a pose each); status: 'dropped' of the last slam/status; missing:"
echo "sequence gaps seen by the server; agent dropped: user datagrams the agent's lossy"
echo "transport dropped of those it sent, DATA_FRAG drop: of them, frame fragments."
