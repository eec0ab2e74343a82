#!/usr/bin/env bash
# Regenerates the seed corpora in tests/fuzz/corpus/<target>/ (small, valid
# inputs; each file < 64 KB). The binary seeds come from the project's own
# encoders (fuzz_seed_writer: a 40x30 version of the first fr1 frame, or a
# synthetic one without ../shared/data); the text seeds are the shipped
# configs and the first lines of the fr1 lists.
#
#   tests/fuzz/make_seeds.sh [--build DIR]   (default: build-fuzz, as run_fuzzers.sh)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build_dir=$root/build-fuzz
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) build_dir=$2; shift ;;
    -h | --help) sed -n '2,8p' "$0"; exit 0 ;;
    *) echo "make_seeds: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done
corpus=$root/tests/fuzz/corpus
data=$root/../shared/data

if [[ ! -f $build_dir/CMakeCache.txt ]]; then
  echo "make_seeds: no build in $build_dir; run tests/fuzz/run_fuzzers.sh --build-only first" >&2
  exit 1
fi
nice -n 19 cmake --build "$build_dir" -j 2 --target fuzz_seed_writer >/dev/null
export ASAN_OPTIONS=detect_leaks=0
"$build_dir/fuzz/fuzz_seed_writer" "$corpus" "$data"

mkdir -p "$corpus/fuzz_config" "$corpus/fuzz_tum"
cp "$root"/deploy/config/*.yaml "$corpus/fuzz_config/"
cp "$root"/deploy/config/cameras/*.yaml "$corpus/fuzz_config/"
# The YAML the shipped files do not use: flow style, anchors and aliases, tags, block scalars.
cat >"$corpus/fuzz_config/flow_style.yaml" <<'YAML'
%YAML 1.2
---
tree: {resolution_m: 0.1, discretize: !!bool true}
sensor: &s {pixel_step: 4, max_range_m: 3.5}
limits: {max_points: 10, max_grid_cells: 100}
http: {port: 8080, bind_address: "127.0.0.1"}
name: |
  viewer
distortion: [0.1, -0.2, 0, 0, 0.05]
openni2: *s
...
YAML
fr1=$data/rgbd_dataset_freiburg1_xyz
if [[ -d $fr1 ]]; then
  head -8 "$fr1/rgb.txt" >"$corpus/fuzz_tum/rgb_list.txt"
  head -8 "$fr1/groundtruth.txt" >"$corpus/fuzz_tum/groundtruth.txt"
fi
estimate=$data/reference_trajectories/freiburg1_xyz-rgbdslam.txt
[[ -f $estimate ]] && head -6 "$estimate" >"$corpus/fuzz_tum/estimate.txt"

too_big=$(find "$corpus" -type f -size +63k)
if [[ -n $too_big ]]; then
  echo "make_seeds: seeds of 64 KB or more: $too_big" >&2
  exit 1
fi
echo "make_seeds: $(find "$corpus" -type f | wc -l) seeds, $(du -sk "$corpus" | cut -f1) KB in $corpus"
