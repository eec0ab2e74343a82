#!/usr/bin/env bash
# walking_benchmark.sh: the walking robot's three sequences measured the way
# the PUT RGB-D SLAM paper's Table 1 does, with the blur gate and the loop
# closure each off and on. The sequences are SYNTHETIC analogues of the
# paper's messor2_1..3 (synth_rgbd --scene messor_tripod95 | messor_tripod45 |
# messor_crawl: three laps each), not the paper's real data.
#
# Per sequence and configuration it runs slam_server offline (the
# deploy/config/slam_server.yaml settings, one configuration for every
# sequence, with blur_gating.enabled and loop_closure.enabled switched) and
# slam_eval, and prints: ATE RMSE and std, translational RPE RMSE (between
# neighbouring frames, the paper's E_i) and rotational RPE RMSE, the frames
# with zero map matches, the blurred frames, keyframes, loops closed and the
# front-end's frame rate. Run by hand, not by ctest (about 30 min on 2 cores).
#
#   tests/benchmarks/walking_benchmark.sh [--build DIR] [--work DIR] \
#       [--scenes "messor_tripod95 messor_tripod45 messor_crawl"] \
#       [--configs "off_off off_on on_off on_on"] [--seed N] [--noise SIGMA] \
#       [--without-guided-matching]
#
# Configurations are GATE_LOOP (on_off: blur gate on, loop closure off).
# --without-guided-matching also turns off guided matching, keyframe reuse
# on revisits and relocalization (matching.max_hamming 0, ...): a stand-in
# for a drift beyond guided matching's window, where only the loop closure
# can tie a lap's end to its start; those rows say "noguide". The
# rendered sequences stay in --work (default build/walking_benchmark; 1 GB
# per 1 000 frames) and are reused when present; runs go to --work/runs/.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "${here}/../.." && pwd)"
build="${repo}/build"
work=""
scenes="messor_tripod95 messor_tripod45 messor_crawl"
configs="off_off off_on on_off on_on"
seed=7
noise=0.002
guided=1

while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) build="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    --scenes) scenes="$2"; shift 2 ;;
    --configs) configs="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --noise) noise="$2"; shift 2 ;;
    --without-guided-matching) guided=0; shift ;;
    -h | --help) sed -n '2,28p' "$0"; exit 0 ;;
    *) echo "walking_benchmark: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
work=${work:-$build/walking_benchmark}
for tool in synth_rgbd slam_server slam_eval; do
  [[ -x $build/bin/$tool ]] || { echo "walking_benchmark: $build/bin/$tool missing (build first)" >&2; exit 2; }
done
command -v python3 >/dev/null || { echo "walking_benchmark: needs python3 (reads slam_eval's JSON)" >&2; exit 2; }
mkdir -p "$work/runs"

# The deployed configuration with one key of one section set.
set_key() {  # set_key FILE SECTION KEY VALUE
  awk -v section="$2:" -v key="  $3:" -v value="$4" '
    /^[a-z_]+:/ { current = $1 }
    current == section && index($0, key) == 1 { sub(/:[ ]*[^ #]+/, ": " value) }
    { print }' "$1"
}

printf '%-16s %-4s %-5s %9s %9s %10s %10s %6s %7s %5s %5s %6s\n' \
  sequence gate loop "ATE rmse" "ATE std" "RPE t rmse" "RPE r rmse" "0-map" blurred kf loops fps
printf '%-16s %-4s %-5s %9s %9s %10s %10s %6s %7s %5s %5s %6s\n' \
  "(synthetic)" "" "" "m" "m" "m" "deg" frames frames "" "" ""
((guided)) || echo "(loop marked *: guided matching, keyframe reuse and relocalization off)"
for scene in $scenes; do
  data="$work/$scene"
  if [[ ! -f $data/groundtruth.txt ]]; then
    echo "walking_benchmark: rendering $scene (seed $seed, depth noise $noise m at 1 m) into $data" >&2
    "$build/bin/synth_rgbd" --scene "$scene" --seed "$seed" --noise "$noise" --out "$data" --quiet
  fi
  for config in $configs; do
    gate=${config%_*}
    loop=${config#*_}
    [[ $gate =~ ^(on|off)$ && $loop =~ ^(on|off)$ ]] ||
      { echo "walking_benchmark: configuration '$config' is not GATE_LOOP (on|off)_(on|off)" >&2; exit 2; }
    label=$config
    ((guided)) || label=$config.noguide
    run="$work/runs/$scene.$label"
    [[ $gate == on ]] && gate_value=true || gate_value=false
    [[ $loop == on ]] && loop_value=true || loop_value=false
    set_key "$repo/deploy/config/slam_server.yaml" blur_gating enabled "$gate_value" |
      set_key /dev/stdin loop_closure enabled "$loop_value" >"$run.yaml"
    if ((!guided)); then
      set_key "$run.yaml" matching max_hamming 0 | set_key /dev/stdin keyframes reuse_on_revisit false |
        set_key /dev/stdin relocalization enabled false >"$run.noguide.yaml"
      mv "$run.noguide.yaml" "$run.yaml"
    fi
    "$build/bin/slam_server" --dataset "$data" --camera synthetic --config "$run.yaml" \
      --trajectory "$run.txt" --frame-stats "$run.csv" >"$run.log" 2>&1 ||
      { echo "walking_benchmark: slam_server failed on $scene ($config), see $run.log" >&2; exit 1; }
    "$build/bin/slam_eval" -g "$data/groundtruth.txt" -e "$run.txt" --json "$run.json" >"$run.eval" ||
      { echo "walking_benchmark: slam_eval failed on $scene ($config), see $run.eval" >&2; exit 1; }
    ((guided)) || loop="$loop*"
    python3 - "$run" "$scene" "$gate" "$loop" <<'EOF'
import csv, json, re, sys
run, scene, gate, loop = sys.argv[1:]
e = json.load(open(run + ".json"))
rows = list(csv.DictReader(open(run + ".csv")))
zero = sum(1 for r in rows if r["map_matches"] == "0" and r["status"] != "initialized")
blurred = sum(1 for r in rows if r["blurred"] == "1")
log = open(run + ".log").read()
keyframes = re.search(r"keyframes (\d+) \(refused", log)
loops = re.search(r"loops closed (\d+)", log)
fps = re.search(r"throughput: ([0-9.]+) frames/s", log)
print("%-16s %-4s %-5s %9.5f %9.5f %10.5f %10.3f %6d %7d %5s %5s %6s" % (
    scene, gate, loop, e["ate"]["rmse_m"], e["ate"]["std_m"],
    e["rpe_per_frame"]["paper_trans_rmse_m"], e["rpe_per_frame"]["rot_rmse_deg"], zero, blurred,
    keyframes.group(1) if keyframes else "?", loops.group(1) if loops else "?",
    fps.group(1) if fps else "?"))
EOF
  done
done
