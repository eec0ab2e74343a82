#!/usr/bin/env bash
# The one-command local run: sets up the machine (missing packages only),
# builds, then runs the pipeline on this host over Fast DDS: map_server and
# slam_server --dds, then sensor_agent replaying the dataset reliably; waits
# for the end of the stream, stops everything cleanly, writes the trajectory
# and the map (OUT.bt / OUT.ot beside it) and evaluates the trajectory.
# slam_viewer serves the live view meanwhile on http://127.0.0.1:PORT/.
#   deploy/run_local.sh [--dataset DIR] [--trajectory OUT.txt] [--config FILE]
#                       [--domain N] [--viewer-port PORT|0] [--pace reliable|recorded]
#                       [--offline]
# Without --dataset it renders the synthetic 'desk' scene (with ground truth).
# ATE/RPE are printed when the folder has groundtruth.txt. --offline runs the
# SLAM server on the folder directly, without DDS. --viewer-port 0: no viewer.
# --pace recorded replays at the camera's rate (to watch); reliable (the
# default) as fast as the server takes frames. Logs go to out/.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
dataset=""
trajectory=""
config="$root/deploy/config/slam_server.yaml"
domain=${RGBD_DOMAIN:-0}
viewer_port=8080
pace=reliable
offline=0

usage() { awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "$0"; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    --dataset) dataset=${2:?--dataset needs a folder}; shift 2 ;;
    --trajectory) trajectory=${2:?--trajectory needs a file}; shift 2 ;;
    --config) config=${2:?--config needs a file}; shift 2 ;;
    --domain) domain=${2:?--domain needs a number}; shift 2 ;;
    --viewer-port) viewer_port=${2:?--viewer-port needs a port}; shift 2 ;;
    --pace) pace=${2:?--pace needs reliable or recorded}; shift 2 ;;
    --offline) offline=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "run_local: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
  esac
done
[[ -z "$dataset" || -d "$dataset" ]] || { echo "run_local: no folder '$dataset'" >&2; exit 2; }
[[ "$pace" == reliable || "$pace" == recorded ]] || { echo "run_local: --pace reliable|recorded" >&2; exit 2; }

bash "$root/deploy/install_deps.sh"
echo "run_local: building (log: build.log)"
bash "$root/deploy/build.sh" >"$root/build.log" 2>&1 || { tail -40 "$root/build.log"; exit 1; }
bin="$root/build/bin"
out="$root/out"
mkdir -p "$out"

if [[ -z "$dataset" ]]; then
  dataset="$out/synthetic_desk"
  if [[ ! -f "$dataset/groundtruth.txt" ]]; then
    "$bin/synth_rgbd" --scene desk --frames 300 --seed 1 --noise 0.001 --out "$dataset"
  fi
fi
dataset=$(cd "$dataset" && pwd)
[[ -n "$trajectory" ]] || trajectory="$out/$(basename "$dataset")_trajectory.txt"

if [[ $offline == 1 ]]; then
  "$bin/slam_server" --dataset "$dataset" --trajectory "$trajectory" --config "$config"
else
  pids=()
  cleanup() {
    for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
    wait 2>/dev/null || true
  }
  trap cleanup EXIT
  trap 'echo "run_local: interrupted, stopping the processes"; exit 130' INT TERM
  dds_xml="$root/deploy/dds/one_host.xml"
  map_file="${trajectory%.txt}_map.bt"
  echo "run_local: map_server on DDS domain $domain (log: out/map_server.log)"
  "$bin/map_server" --domain "$domain" --dds-xml "$dds_xml" \
    --config "$root/deploy/config/map_server.yaml" --map-out "$map_file" \
    >"$out/map_server.log" 2>&1 &
  mapper=$!
  pids+=("$mapper")
  echo "run_local: slam_server on DDS domain $domain (log: out/slam_server.log)"
  "$bin/slam_server" --dds --domain "$domain" --dds-xml "$dds_xml" --config "$config" \
    --trajectory "$trajectory" >"$out/slam_server.log" 2>&1 &
  server=$!
  pids+=("$server")
  viewer=""
  if [[ "$viewer_port" != 0 ]]; then
    "$bin/slam_viewer" --port "$viewer_port" --domain "$domain" --dds-xml "$dds_xml" \
      --config "$root/deploy/config/slam_viewer.yaml" >"$out/slam_viewer.log" 2>&1 &
    viewer=$!
    pids+=("$viewer")
    sleep 1
    if kill -0 "$viewer" 2>/dev/null; then
      echo "run_local: slam_viewer: open http://127.0.0.1:$viewer_port/ (log: out/slam_viewer.log)"
    else
      echo "run_local: slam_viewer did not start (see out/slam_viewer.log); going on without it" >&2
      viewer=""
    fi
  fi
  echo "run_local: sensor_agent replaying $dataset (log: out/sensor_agent.log)"
  if ! "$bin/sensor_agent" --source "tum:$dataset" --pace "$pace" --qos replay --domain "$domain" \
    --dds-xml "$dds_xml" >"$out/sensor_agent.log" 2>&1; then
    tail -20 "$out/sensor_agent.log"
    echo "run_local: sensor_agent failed" >&2
    exit 1
  fi
  grep -E "^agent_result" "$out/sensor_agent.log" || true
  # The server ends by itself after the agent's end of stream.
  if ! wait "$server"; then
    tail -20 "$out/slam_server.log"
    echo "run_local: slam_server failed" >&2
    exit 1
  fi
  grep -E "^DDS:|^throughput|trajectory:" "$out/slam_server.log" || true
  # slam_server left only after the map server acknowledged every keyframe
  # and the final graph; SIGTERM makes it finish integrating and save.
  "$bin/map_query" --domain "$domain" --dds-xml "$dds_xml" stats || true
  kill -TERM "$mapper"
  if ! wait "$mapper"; then
    tail -20 "$out/map_server.log"
    echo "run_local: map_server failed" >&2
    exit 1
  fi
  if [[ -n "$viewer" ]]; then
    kill -TERM "$viewer"
    wait "$viewer" || echo "run_local: slam_viewer failed (see out/slam_viewer.log)" >&2
    grep -E "^viewer:|^browsers:" "$out/slam_viewer.log" || true
  fi
  pids=()
  grep -E "^map:|map written" "$out/map_server.log" || true
fi

if [[ -f "$dataset/groundtruth.txt" ]]; then
  "$bin/slam_eval" --groundtruth "$dataset/groundtruth.txt" --estimate "$trajectory"
else
  echo "run_local: $dataset has no groundtruth.txt; trajectory in $trajectory"
fi
