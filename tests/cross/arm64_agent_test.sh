#!/usr/bin/env bash
# arm64_agent_test.sh: the cross-built arm64 sensor_agent (deploy/cross/
# build_arm64.sh) under qemu-aarch64 replays the fr1 window reliably over
# Fast DDS (UDP on 127.0.0.1: deploy/cross/one_host_udp.xml) to the native
# slam_server --dds, and the native agent does the same run against a second
# server as the reference. Checks: the arm64 agent sent 200 frames, the
# server received all 200 (0 rejected, 0 missing) and posed 200, and the
# ATE of the two runs (slam_eval against the ground truth) are within 1 mm.
# Prints frames, both ATEs, the arm64 agent's size and its CPU per frame
# under emulation (qemu-user translating aarch64 on this x86 host: not the
# speed of a real arm64 board). Under qemu-user 7.2 the agent gets a small
# preloaded shim for one socket option the emulator does not translate
# (qemu_sockopt_shim.c); the agent, Fast DDS and every library are the real
# arm64 builds.
#
#   tests/cross/arm64_agent_test.sh --native-bin DIR [--arm64-build DIR] [--sysroot DIR]
#                                   [--dataset DIR] [--work DIR]
#
# --native-bin: the native build's bin/ (slam_server, sensor_agent,
# slam_eval); --arm64-build: the cross build (default build-arm64 in the
# checkout); --sysroot: its sysroot (default: RGBD_ARM64_SYSROOT of the cross
# build's CMake cache). CTest `arm64_agent_replay`, label `arm64`; exit 77
# (skipped) when there is no cross build or no qemu-aarch64, 1 when a check
# fails, 2 on a bad argument.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
native_bin=""
arm64_build="$repo/build-arm64"
sysroot=""
dataset="$repo/../shared/data/rgbd_dataset_freiburg1_xyz"
work=""

while [[ $# -gt 0 ]]; do
  case $1 in
    --native-bin) native_bin=${2:?--native-bin needs a folder}; shift 2 ;;
    --arm64-build) arm64_build=${2:?--arm64-build needs a folder}; shift 2 ;;
    --sysroot) sysroot=${2:?--sysroot needs a folder}; shift 2 ;;
    --dataset) dataset=${2:?--dataset needs a folder}; shift 2 ;;
    --work) work=${2:?--work needs a folder}; shift 2 ;;
    -h | --help) sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "arm64_agent_test: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
[[ -n $native_bin ]] || { echo "arm64_agent_test: --native-bin is required (see --help)" >&2; exit 2; }
for exe in slam_server sensor_agent slam_eval; do
  [[ -x $native_bin/$exe ]] || { echo "arm64_agent_test: $native_bin/$exe is not built" >&2; exit 2; }
done
[[ -f $dataset/rgb.txt && -f $dataset/groundtruth.txt ]] ||
  { echo "arm64_agent_test: no TUM fr1 window at $dataset" >&2; exit 2; }

arm64_agent=$arm64_build/bin/sensor_agent
if [[ ! -x $arm64_agent ]]; then
  echo "arm64_agent_test: SKIPPED: no cross-built agent at $arm64_agent (run deploy/cross/build_arm64.sh)"
  exit 77
fi
qemu=$(command -v qemu-aarch64 || true)
if [[ -z $qemu ]]; then
  echo "arm64_agent_test: SKIPPED: qemu-aarch64 not installed (Debian package qemu-user)"
  exit 77
fi
machine=$(readelf -h "$arm64_agent" | sed -n 's/^ *Machine: *//p')
[[ $machine == AArch64 ]] || { echo "arm64_agent_test: $arm64_agent is '$machine', not AArch64" >&2; exit 1; }
if [[ -z $sysroot ]]; then
  sysroot=$(sed -n 's/^RGBD_ARM64_SYSROOT:PATH=//p' "$arm64_build/CMakeCache.txt" 2>/dev/null || true)
fi
[[ -f $sysroot/lib/ld-linux-aarch64.so.1 ]] ||
  { echo "arm64_agent_test: '$sysroot' is not the arm64 sysroot (no lib/ld-linux-aarch64.so.1)" >&2; exit 2; }

# qemu-user 7.2 does not translate setsockopt(IP_MULTICAST_IF), without which
# Fast DDS opens no UDP output channel: the shim (see its header) is
# preloaded into the emulated agent only.
shim_source="$here/qemu_sockopt_shim.c"

xml="$repo/deploy/cross/one_host_udp.xml"
profile=rgbd_one_host_udp
# Private DDS domains. Fast DDS's UDP ports allow 0..232 and the tests draw
# from all of 1..232, so, like tests/unit/common/dds, two from 1..200 by the
# process id (a crossing with another run would show in the frame counts).
native_domain=$((1 + $$ % 200))
arm64_domain=$((1 + ($$ + 100) % 200))
own_work=0
if [[ -z $work ]]; then
  work=$(mktemp -d)
  own_work=1
fi
mkdir -p "$work"
pids=()
# On exit: no process of this test left behind; the logs kept when it failed.
on_exit() {
  local rc=$? pid
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  if [[ $own_work -eq 1 && $rc -eq 0 ]]; then
    rm -rf "$work"
  elif [[ $rc -ne 0 ]]; then
    echo "arm64_agent_test: logs in $work" >&2
  fi
}
trap on_exit EXIT

# run_pair NAME DOMAIN AGENT_COMMAND...: slam_server --dds, then the agent
# replaying fr1 reliably; waits for both (agent 900 s: emulated, on a busy
# shared machine; server 300 s after the agent's end of stream).
run_pair() {
  local name=$1 domain=$2
  shift 2
  timeout -s TERM 1500 "$native_bin/slam_server" --dds --domain "$domain" --dds-xml "$xml" \
    --dds-profile "$profile" --trajectory "$work/$name.txt" >"$work/$name.server.log" 2>&1 &
  local server=$!
  pids=("$server")
  local started agent_rc=0 server_rc=0
  started=$(date +%s.%N)
  timeout -s TERM 900 "$@" --source "tum:$dataset" --pace reliable --domain "$domain" \
    --dds-xml "$xml" --dds-profile "$profile" >"$work/$name.agent.log" 2>&1 || agent_rc=$?
  local agent_done
  agent_done=$(date +%s.%N)
  if [[ $agent_rc -ne 0 ]]; then
    kill "$server" 2>/dev/null || true
    wait "$server" 2>/dev/null || true
    echo "arm64_agent_test: the $name agent exited $agent_rc (124: still running after 900 s):" >&2
    tail -30 "$work/$name.agent.log" >&2
    exit 1
  fi
  # The server ends on the agent's end of stream; 300 s for the rest.
  local deadline=$(($(date +%s) + 300))
  while kill -0 "$server" 2>/dev/null && [[ $(date +%s) -lt $deadline ]]; do sleep 0.5; done
  if kill -0 "$server" 2>/dev/null; then
    kill "$server" 2>/dev/null || true
    wait "$server" 2>/dev/null || true
    echo "arm64_agent_test: the $name run's slam_server did not end within 300 s of the agent's" \
      "end of stream:" >&2
    tail -30 "$work/$name.server.log" >&2
    exit 1
  fi
  wait "$server" || server_rc=$?
  pids=()
  if [[ $server_rc -ne 0 ]]; then
    echo "arm64_agent_test: the $name run's slam_server exited $server_rc:" >&2
    tail -30 "$work/$name.server.log" >&2
    exit 1
  fi
  awk -v a="$started" -v b="$agent_done" 'BEGIN {printf "%.1f\n", b - a}' >"$work/$name.wall"
}

# field KEY FILE: the value of KEY=VALUE in the agent's result line.
field() { grep '^agent_result ' "$2" | tr ' ' '\n' | sed -n "s/^$1=//p"; }

failures=0
# check DESCRIPTION RESULT: RESULT "yes" passes, anything else fails.
check() {
  if [[ $2 == yes ]]; then
    echo "  ok: $1"
  else
    echo "  FAILED: $1" >&2
    failures=$((failures + 1))
  fi
}

shim="$work/qemu_sockopt_shim.so"
if ! aarch64-linux-gnu-gcc --sysroot="$sysroot" -O2 -Wall -Wextra -Wpedantic -Werror -fPIC -shared \
  -o "$shim" "$shim_source" -ldl; then
  echo "arm64_agent_test: could not build $shim_source for arm64" >&2
  exit 1
fi

echo "arm64_agent_test: native agent -> native slam_server (domain $native_domain, UDP on 127.0.0.1)"
run_pair native "$native_domain" "$native_bin/sensor_agent"
echo "arm64_agent_test: arm64 agent under $qemu -> native slam_server (domain $arm64_domain)"
run_pair arm64 "$arm64_domain" "$qemu" -L "$sysroot" -E "LD_PRELOAD=$shim" "$arm64_agent"

for name in native arm64; do
  if ! "$native_bin/slam_eval" --groundtruth "$dataset/groundtruth.txt" --estimate "$work/$name.txt" \
    --json "$work/$name.ate.json" >"$work/$name.eval.log" 2>&1; then
    echo "arm64_agent_test: slam_eval failed on the $name run's trajectory:" >&2
    cat "$work/$name.eval.log" >&2
    exit 1
  fi
done
ate() { python3 -c 'import json, sys; print("%.3f" % (json.load(open(sys.argv[1]))["ate"]["rmse_m"] * 1e3))' "$1"; }
native_ate=$(ate "$work/native.ate.json")
arm64_ate=$(ate "$work/arm64.ate.json")
difference=$(awk -v a="$arm64_ate" -v n="$native_ate" 'BEGIN {d = a - n; if (d < 0) d = -d; printf "%.3f", d}')
frames_sent=$(field frames_sent "$work/arm64.agent.log")
poses=$(grep -c '^[0-9]' "$work/arm64.txt" || true)
native_poses=$(grep -c '^[0-9]' "$work/native.txt" || true)
summary() { grep -o 'DDS: [0-9]* frames received, [0-9]* rejected, [0-9]* missing' "$1" || true; }
received=$(summary "$work/arm64.server.log")
native_received=$(summary "$work/native.server.log")

echo "arm64_agent_test: results"
printf '  %-8s %8s %7s %10s %14s %10s\n' run "frames" poses "ATE mm" "CPU ms/frame" "wall s"
for name in native arm64; do
  printf '  %-8s %8s %7s %10s %14s %10s\n' "$name" "$(field frames_sent "$work/$name.agent.log")" \
    "$(grep -c '^[0-9]' "$work/$name.txt")" "$(ate "$work/$name.ate.json")" \
    "$(field cpu_ms_per_frame "$work/$name.agent.log")" "$(cat "$work/$name.wall")"
done
echo "  server, native run: ${native_received:-no DDS summary line}"
echo "  server, arm64 run:  ${received:-no DDS summary line}"
echo "  arm64 sensor_agent: $(stat -c %s "$arm64_agent") bytes ($(readelf -h "$arm64_agent" | sed -n 's/^ *Class: *//p') $machine)"
echo "  (CPU ms/frame: the agent's own accounting; arm64 = under qemu-user on this host," \
  "not the speed of a real arm64 board)"
all200="DDS: 200 frames received, 0 rejected, 0 missing"
check "the arm64 agent sent 200 frames (sent $frames_sent)" "$([[ $frames_sent == 200 ]] && echo yes)"
check "the server received 200 of 200, none rejected or missing ($received)" \
  "$([[ $received == "$all200" ]] && echo yes)"
check "the native reference run got 200 of 200 as well ($native_received)" \
  "$([[ $native_received == "$all200" ]] && echo yes)"
check "200 poses in the arm64 run's trajectory ($poses; native run: $native_poses)" \
  "$([[ $poses == 200 && $native_poses == 200 ]] && echo yes)"
check "ATE within 1 mm of the native agent's run ($arm64_ate vs $native_ate mm, difference $difference)" \
  "$(awk -v d="$difference" 'BEGIN {if (d <= 1.0) print "yes"}')"
if [[ $failures -ne 0 ]]; then
  echo "arm64_agent_test: $failures check(s) failed" >&2
  exit 1
fi
echo "arm64_agent_test: passed"
