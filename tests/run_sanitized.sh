#!/usr/bin/env bash
# Builds the project with sanitizers (cmake/Sanitizers.cmake) and runs the tests.
#
#   tests/run_sanitized.sh [address|thread] [--ci] [--build DIR] [--jobs N] [--no-build]
#                          [--fuzz-seconds N] [-- CTEST_ARGS...]
#
# address (default): GCC, RGBD_SANITIZE=address,undefined into build-asan/,
#   then the whole ctest suite. Leak checking is on (LSan); UBSan aborts on
#   the first report, so undefined behaviour fails the test.
# address --ci: the CI step (deploy/run_tests.sh), sized to the CI's time
#   budget: ONE clang build at -O1 with RGBD_FUZZ=ON (ASan + UBSan and
#   libFuzzer's coverage instrumentation on every target) into build-ci-san/,
#   holding the unit tests of the code that takes bytes from outside
#   (CI_TARGETS below) and the libFuzzer targets (tests/fuzz), which share
#   most of their libraries; runs those unit tests, then each fuzz target
#   for --fuzz-seconds (default 5) with tests/fuzz/run_fuzzers.sh --no-build
#   (--jobs targets at once). The full suite and longer fuzzing stay manual
#   runs.
# thread: GCC, RGBD_SANITIZE=thread into build-tsan/, then the tests whose
#   code runs on several threads (see THREAD_SUITES below). Fast DDS, OpenCV,
#   Ceres and OctoMap come from Debian uninstrumented; tests/tsan.supp
#   silences reports whose frames are only in those libraries, never ours.
#
# Builds run under `nice -n 19` with 2 jobs unless --jobs says otherwise.
# Extra arguments after `--` go to ctest (e.g. -R map_service to run fewer).
# Exit status: non-zero when a test failed, a sanitizer reported or (--ci) a
# fuzz target found something.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

mode=address
build_dir=""
jobs=2
do_build=1
ci=0
fuzz_seconds=5
ctest_extra=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    address | asan) mode=address ;;
    thread | tsan) mode=thread ;;
    --build) build_dir=$2; shift ;;
    --jobs) jobs=$2; shift ;;
    --no-build) do_build=0 ;;
    --ci) ci=1 ;;
    --) shift; ctest_extra=("$@"); break ;;
    --fuzz-seconds) fuzz_seconds=$2; shift ;;
    -h | --help) sed -n '2,27p' "$0"; exit 0 ;;
    *) echo "run_sanitized: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done

# libFuzzer takes -max_total_time=0 for "no limit".
[[ $fuzz_seconds =~ ^[1-9][0-9]*$ ]] || { echo "run_sanitized: --fuzz-seconds wants a positive number" >&2; exit 2; }
if [[ $mode == thread && $ci == 1 ]]; then
  echo "run_sanitized: --ci is the address step only" >&2
  exit 2
elif [[ $mode == address && $ci == 1 ]]; then
  sanitize="address,undefined"
  # Its own folder: a clang fuzzing build, whose cache must not meet the
  # GCC one of build-asan/.
  build_dir=${build_dir:-$root/build-ci-san}
elif [[ $mode == address ]]; then
  sanitize="address,undefined"
  build_dir=${build_dir:-$root/build-asan}
else
  sanitize="thread"
  build_dir=${build_dir:-$root/build-tsan}
fi

# Runtime options, also for the test discovery that runs each test
# executable at build time. Child processes (sensor_agent, slam_server, ...)
# inherit them.
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:report_error_type=1"
if [[ $mode == address ]]; then
  # detect_leaks: LSan at exit. tests/lsan.supp lists third-party leaks only.
  # new_delete_type_mismatch=0: Fast DDS 2.9.1 (Debian) deletes the
  # statistics part of every RTPSWriter and RTPSReader (StatisticsWriterImpl,
  # StatisticsReaderImpl) through a base without a virtual destructor, so
  # every process that closes a DDS endpoint aborts on it inside
  # libfastrtps; ASan cannot limit this check to one library, so it is off.
  # Every other heap check (overflow, use after free, double free,
  # malloc/delete mismatch) stays on.
  export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:check_initialization_order=1:strict_init_order=1:detect_stack_use_after_return=1:new_delete_type_mismatch=0"
  export LSAN_OPTIONS="suppressions=$root/tests/lsan.supp:print_suppressions=0"
else
  # history_size: longer stacks of the earlier access in race reports.
  export TSAN_OPTIONS="suppressions=$root/tests/tsan.supp:halt_on_error=0:history_size=4:second_deadlock_stack=1:report_signal_unsafe=0"
  # OpenCV's parallel_for_ hands work to its own thread pool, whose
  # synchronisation lives in the uninstrumented libopencv_core: TSan then
  # takes the loop body's writes and the caller's later reads for races. One
  # OpenCV thread runs the bodies in the calling thread; our own threads are
  # untouched. Debian's OpenCV runs that pool on oneTBB, which ignores
  # OPENCV_FOR_THREADS_NUM: tests/tsan_opencv_threads.cpp, preloaded below,
  # applies it with cv::setNumThreads before main.
  export OPENCV_FOR_THREADS_NUM=1
fi

log() { echo "run_sanitized[$mode]: $*"; }

# Threaded code. ctest names are GoogleTest's Suite.Test, so the selection
# is by label and by suite:
#   label map            OccupancyMap's integration worker and double-buffered
#                        tree, queries while integrating (MapConcurrency)
#   label dds            Fast DDS listener callbacks -> queues -> consumers
#   label node           the SLAM node's intake and a real slam_server on DDS
#   label wire           conversions used from the DDS callbacks (cheap)
#   Backend, GraphOptimizer  the Ceres back-end worker thread
#   TrackingLoss         the whole pipeline with its back-end thread
#   AgentRunner          the agent's pacing and ack window
#   WebServerTest, ViewerModel  the viewer's HTTP/WebSocket threads and shared state
#   MapUpdates           agent -> slam_server -> map_server, every process sanitized
THREAD_SUITES='Backend|GraphOptimizer|TrackingLoss|AgentRunner|WebServerTest|ViewerModel|MapUpdates'
# The executables of those tests and the processes they start.
THREAD_TARGETS="map_core_test map_concurrency_test map_service_test voxel_delta_test voxel_mirror_test
  dds_test dds_echo agent_stream_test frame_intake_test slam_node_process_test wire_messages_test
  backend_tests slam_core_test agent_runner_test web_server_test viewer_model_test map_updates_test
  sensor_agent slam_server map_server"
# The CI step's subset (address --ci): the unit tests of what takes bytes
# from outside (decoders, DDS messages, recording files, TUM and config
# parsing, map updates), built at -O1, which fits the CI's time (the map
# core's tests doubled it: 637 s of build). The map core itself is built
# for the fuzz targets of map requests and resume states.
CI_TARGETS="codecs_test common_test wire_messages_test recording_test voxel_mirror_test
  test_tum_folder"

if [[ $do_build == 1 ]]; then
  mkdir -p "$build_dir"
  start=$(date +%s)
  log "configure $build_dir"
  extra=()
  # --ci: clang for libFuzzer (RGBD_FUZZ needs it). Its coverage
  # instrumentation reaches the tests' code too, harmlessly: outside a fuzz
  # target the hooks are the ASan runtime's weak no-ops. -O1 (as the GCC step
  # had): a shorter sanitized build than -O3; it also drops -DNDEBUG, so
  # assertions are checked.
  [[ $ci == 1 ]] && extra=(-DCMAKE_CXX_COMPILER=clang++ -DRGBD_FUZZ=ON -DCMAKE_CXX_FLAGS_RELEASE=-O1)
  nice -n 19 cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release -DRGBD_SANITIZE="$sanitize" "${extra[@]}" \
    -DRGBD_BUILD_BENCHMARKS=OFF -DCMAKE_CXX_COMPILER_LAUNCHER=ccache >"$build_dir/configure.log" 2>&1 ||
    { cat "$build_dir/configure.log"; exit 1; }
  targets=()
  # thread: only what the threaded tests run (THREAD_TARGETS), not the whole project.
  # shellcheck disable=SC2206
  [[ $mode == thread ]] && targets=(--target $THREAD_TARGETS)
  # --ci: the fuzz targets first, as one goal (make builds one goal after the
  # other, each in parallel), which builds nearly every library the unit
  # tests need too; then the tests.
  # shellcheck disable=SC2206
  [[ $ci == 1 ]] && targets=(--target fuzz_targets $CI_TARGETS)
  log "build (-j$jobs${targets:+, $( ((ci)) && echo "CI subset and fuzz targets" || echo "threaded tests only")})"
  nice -n 19 cmake --build "$build_dir" -j "$jobs" "${targets[@]}" >"$build_dir/build.log" 2>&1 ||
    { tail -80 "$build_dir/build.log"; exit 1; }
  log "built in $(($(date +%s) - start)) s"
fi

if [[ $mode == thread ]]; then
  # Without sanitizers: it is preloaded into uninstrumented programs too.
  opencv_threads=$build_dir/libtsan_opencv_threads.so
  # shellcheck disable=SC2046
  c++ -O1 -shared -fPIC $(pkg-config --cflags opencv4) "$root/tests/tsan_opencv_threads.cpp" \
    -lopencv_core -o "$opencv_threads"
  export LD_PRELOAD=$opencv_threads${LD_PRELOAD:+:$LD_PRELOAD}
fi

cd "$build_dir"
start=$(date +%s)
status=0
if [[ $mode == address && $ci == 1 ]]; then
  # Tests of executables outside the subset are not built: ctest lists them
  # as <target>_NOT_BUILT.
  log "ctest (CI subset: $(echo $CI_TARGETS))"
  # Script tests (systemd units, security) need the whole build: the labels
  # keep to the unit tests.
  # The whole-window tests (every fr1 frame through a codec or the TUM
  # reader) repeat the paths the small ones cover; under ASan they cost a
  # minute of the CI, and they run unsanitized in the main test step.
  nice -n 19 ctest --output-on-failure -j 2 --timeout 1800 -L '^(unit|wire|agent|map)$' \
    -E '_NOT_BUILT$|Fr1FramesAreExact|OnFr1|ReadsTheFr1XyzWindow' "${ctest_extra[@]}" || status=$?
  log "ctest took $(($(date +%s) - start)) s, status $status"
  # Every fuzz target for a few seconds: a smoke test of the targets and of
  # the parsers behind them (longer runs: tests/fuzz/run_fuzzers.sh), as
  # many at once as there are build jobs (libFuzzer uses one core). It sets
  # its own ASan/UBSan options; LSAN_OPTIONS is dropped so that it runs as
  # it does by hand (lsan.supp is for the tests' OpenNI2 processes).
  start=$(date +%s)
  fuzz_status=0
  env -u LSAN_OPTIONS bash "$root/tests/fuzz/run_fuzzers.sh" --build "$build_dir" --no-build \
    --seconds "$fuzz_seconds" --parallel "$jobs" || fuzz_status=$?
  log "fuzzing took $(($(date +%s) - start)) s, status $fuzz_status"
  [[ $status == 0 ]] && status=$fuzz_status
  exit "$status"
elif [[ $mode == address ]]; then
  log "ctest (all tests)"
  nice -n 19 ctest --output-on-failure -j 2 --timeout 1800 "${ctest_extra[@]}" || status=$?
else
  log "ctest (threaded tests: labels map, dds, node, wire; suites $THREAD_SUITES)"
  if [[ ${#ctest_extra[@]} -gt 0 ]]; then
    nice -n 19 ctest --output-on-failure -j 2 --timeout 1800 "${ctest_extra[@]}" || status=$?
  else
    # Two passes: ctest ORs neither -L with -R nor two -R, so one pass per selector.
    nice -n 19 ctest --output-on-failure -j 2 --timeout 1800 -L '^(map|dds|node|wire)$' || status=$?
    nice -n 19 ctest --output-on-failure -j 2 --timeout 1800 -R "^($THREAD_SUITES)\\." || status=$?
  fi
fi
log "ctest took $(($(date +%s) - start)) s, status $status"
exit "$status"
