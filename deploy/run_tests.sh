#!/usr/bin/env bash
# Sets up the machine (missing packages only), checks formatting, builds with
# warnings as errors, builds the agent-only configuration, runs every test,
# then, in one clang build under ASan + UBSan, the unit tests of the parsers
# of outside bytes and a few seconds of each libFuzzer target.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"

started=$(date +%s)
step_started=$started
# Seconds of each step and of the whole run, for the CI log.
step_done() {
  local now
  now=$(date +%s)
  echo "run_tests: $1 took $((now - step_started)) s (total $((now - started)) s)"
  step_started=$now
}

bash deploy/install_deps.sh
step_done "setup"

# The agent-only and the full build compile the same common, idl and agent
# sources with the same flags: with paths relative to the checkout, ccache
# serves the second build what the first compiled.
export CCACHE_BASEDIR="$root"

echo "run_tests: clang-format check"
mapfile -t sources < <(git ls-files '*.cpp' '*.hpp' '*.h' '*.cc' 2>/dev/null || find . -name '*.[ch]pp' -not -path './build*')
if [[ ${#sources[@]} -gt 0 ]]; then
  clang-format --dry-run -Werror "${sources[@]}"
fi

echo "run_tests: agent-only build (no Ceres, no OctoMap)"
RGBD_BUILD_DIR="$root/build-agent" bash deploy/build.sh -DRGBD_AGENT_ONLY=ON >/dev/null
step_done "format check and agent-only build"

echo "run_tests: full build"
bash deploy/build.sh >"$root/build.log" 2>&1 || { tail -60 "$root/build.log"; exit 1; }
step_done "full build"

echo "run_tests: tests"
# -LE arm64: the cross-built arm64 agent's test is opt-in (deploy/cross/README.md).
ctest --test-dir "$root/build" --output-on-failure -j "$(nproc)" --timeout 600 -LE arm64
step_done "tests"

# The whole suite under the sanitizers is tests/run_sanitized.sh (address,
# thread), long fuzzing tests/fuzz/run_fuzzers.sh; here only the unit tests
# of what takes bytes from outside and 5 s of each fuzz target, from one
# build (clang, RGBD_FUZZ=ON), which fits the CI's time.
echo "run_tests: ASan + UBSan (clang): unit tests of the parsers of outside bytes, then each fuzz target"
bash tests/run_sanitized.sh address --ci --build "$root/build-ci-san" --jobs "$(nproc)"
step_done "sanitizer build, tests and fuzzing"
