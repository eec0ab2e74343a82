#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, RGBD_FUZZ=ON) and runs each for a
# while, then prints: target, executions, exec/s, coverage, crashes.
#
#   tests/fuzz/run_fuzzers.sh [--build DIR] [--seconds N] [--targets "fuzz_a fuzz_b"]
#                             [--findings DIR] [--jobs N] [--parallel N] [--build-only | --no-build]
#
#   --build DIR     build directory (default: build-fuzz in the checkout); configured
#                   with clang++ and RGBD_FUZZ=ON when it has no CMakeCache.txt yet
#   --seconds N     run time per target (default 60; the CI step, tests/run_sanitized.sh
#                   address --ci, uses 5; .ci/fuzz 10)
#   --targets LIST  only these targets (default: all)
#   --findings DIR  where crashing inputs go, one folder per target
#                   (default: DIR/findings); reproduce with: BINARY FILE
#   --jobs N        build jobs (default 2)
#   --parallel N    targets run at once, each on one core (default 1)
#   --build-only    configure and build, run nothing
#   --no-build      run what DIR already holds (the CI step builds the targets
#                   itself, in the same build as its unit tests)
#
# Each target starts from its seeds (tests/fuzz/corpus/<target>/, read only)
# and from what earlier runs found (DIR/corpus/<target>/, grows). A target
# stops at its first finding (crash, sanitizer report, leak, timeout of 25 s
# on one input, or more than 2.5 GB RSS). Exit status: 1 when any target
# found something or did not run, 0 otherwise. Runs under `nice -n 19`.
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
fuzz_src=$root/tests/fuzz

build_dir=$root/build-fuzz
seconds=60
targets=""
findings=""
jobs=2
parallel=1
build_only=0
no_build=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) build_dir=$2; shift ;;
    --seconds) seconds=$2; shift ;;
    --targets) targets=$2; shift ;;
    --findings) findings=$2; shift ;;
    --jobs) jobs=$2; shift ;;
    --parallel) parallel=$2; shift ;;
    --build-only) build_only=1 ;;
    --no-build) no_build=1 ;;
    -h | --help) sed -n '2,25p' "$0"; exit 0 ;;
    *) echo "run_fuzzers: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done
# libFuzzer takes -max_total_time=0 for "no limit".
[[ $seconds =~ ^[1-9][0-9]*$ ]] || { echo "run_fuzzers: --seconds wants a positive number" >&2; exit 2; }
[[ $parallel =~ ^[1-9][0-9]*$ ]] || { echo "run_fuzzers: --parallel wants a positive number" >&2; exit 2; }
findings=${findings:-$build_dir/findings}
all_targets="fuzz_depth_png16 fuzz_depth_zstd fuzz_depth_rvl fuzz_jpeg fuzz_frame_message
  fuzz_map_request fuzz_map_update fuzz_map_state fuzz_recording fuzz_config fuzz_tum"
targets=$(echo ${targets:-$all_targets})  # one line, single spaces

log() { echo "run_fuzzers: $*"; }

# --- build --------------------------------------------------------------------
mkdir -p "$build_dir"
if [[ $no_build == 1 ]]; then
  for target in $targets; do
    [[ -x $build_dir/fuzz/$target ]] || { log "--no-build: $build_dir/fuzz/$target is not built"; exit 1; }
  done
else
  start=$(date +%s)
  if [[ ! -f $build_dir/CMakeCache.txt ]]; then
    log "configure $build_dir (clang++, RGBD_FUZZ=ON)"
    launcher=()
    command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
    nice -n 19 cmake -S "$root" -B "$build_dir" -DCMAKE_CXX_COMPILER=clang++ \
      -DCMAKE_BUILD_TYPE=Release -DRGBD_FUZZ=ON -DRGBD_BUILD_TESTS=OFF -DRGBD_BUILD_BENCHMARKS=OFF \
      "${launcher[@]}" >"$build_dir/configure.log" 2>&1 ||
      { cat "$build_dir/configure.log"; exit 1; }
  fi
  log "build ($targets)"
  # shellcheck disable=SC2086
  nice -n 19 cmake --build "$build_dir" -j "$jobs" --target $targets >"$build_dir/build.log" 2>&1 ||
    { tail -60 "$build_dir/build.log"; exit 1; }
  log "built in $(($(date +%s) - start)) s"
fi
[[ $build_only == 1 ]] && exit 0

# --- run ----------------------------------------------------------------------
# Sanitizers stop at the first report; leaks count as findings too.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:report_error_type=1"

report=$build_dir/fuzz_report.txt
rows_dir=$build_dir/fuzz_rows
rm -rf "$rows_dir"
mkdir -p "$rows_dir"

# Runs one target and writes its table row to $rows_dir/<target>.row, and
# for a finding the reproducer to <target>.repro.
run_target() {
  local target=$1
  local bin=$build_dir/fuzz/$target
  local work=$build_dir/corpus/$target
  local out=$findings/$target
  mkdir -p "$work" "$out"
  local args=(-max_total_time="$seconds" -timeout=25 -rss_limit_mb=2560 -print_final_stats=1
    -artifact_prefix="$out/")
  [[ -f $fuzz_src/dict/$target.dict ]] && args+=(-dict="$fuzz_src/dict/$target.dict")
  local seeds=()
  [[ -d $fuzz_src/corpus/$target ]] && seeds=("$fuzz_src/corpus/$target")
  local before after found rc execs rate cov note="" artifact
  before=$(find "$out" -type f | wc -l)
  local run_log=$build_dir/$target.log
  nice -n 19 "$bin" "${args[@]}" "$work" "${seeds[@]}" >"$run_log" 2>&1
  rc=$?
  after=$(find "$out" -type f | wc -l)
  found=$((after - before))
  # -a: a log may hold raw input bytes (OctoMap's "Unknown keyword in OcTree
  # header" warnings in fuzz_map_state echo them, NULs included); grep would
  # then print "binary file matches" instead of the lines.
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$run_log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$run_log" | tail -1)
  cov=$(grep -a -o 'cov: [0-9]*' "$run_log" | tail -1 | cut -d' ' -f2)
  if [[ $rc -ne 0 || $found -gt 0 ]]; then
    note=$(grep -a -m1 -E 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:|PROPERTY VIOLATED' "$run_log" |
      cut -c1-100)
    [[ -z $note ]] && note="exit status $rc, see $run_log"
    artifact=$(sed -n 's/.*Test unit written to //p' "$run_log" | tail -1)
    echo "  $target: reproduce with $bin ${artifact:-(no input written, see $run_log)}" >"$rows_dir/$target.repro"
  fi
  printf '%-20s %12s %8s %6s %8s  %s\n' "$target" "${execs:-?}" "${rate:-?}" "${cov:-?}" "$found" "$note" \
    >"$rows_dir/$target.row"
}

# libFuzzer runs one thread: --parallel N runs N targets at once, one per
# core, for the same executions per target in 1/N of the time.
for target in $targets; do
  while [[ $(jobs -rp | wc -l) -ge $parallel ]]; do wait -n; done
  log "$target for $seconds s"
  run_target "$target" &
done
wait

status=0
{
  printf '%-20s %12s %8s %6s %8s  %s\n' target executions exec/s cov crashes note
  for target in $targets; do
    if [[ -f $rows_dir/$target.row ]]; then
      cat "$rows_dir/$target.row"
    else
      printf '%-20s did not run\n' "$target"
    fi
  done
  cat "$rows_dir"/*.repro 2>/dev/null
  echo "($seconds s per target; findings in $findings; logs in $build_dir/<target>.log)"
} | tee "$report"
for target in $targets; do
  [[ -f $rows_dir/$target.row && ! -f $rows_dir/$target.repro ]] || status=1
done
exit "$status"
