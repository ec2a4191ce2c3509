#!/usr/bin/env bash
# All the tests on a fresh machine: set up, build, then
#   1. every GoogleTest and pytest suite through ctest (Release build, build/);
#   2. the GoogleTest suite under ASan + UBSan but its statistical tests, whose code the others
#      run too (tools/scripts/test-sanitize.sh, build-asan/);
#   3. the libFuzzer targets from their seed corpus, 60 s in all, side by side (30 s on 2 cores;
#      tools/scripts/fuzz.sh, build-fuzz/);
#   4. cppcheck on core/ (tools/scripts/cppcheck.sh).
# OBSLOC_TEST_QUICK=1: step 1 only. OBSLOC_FUZZ_SECONDS=n: the fuzzing budget (default 60).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"
step() {  # step NAME COMMAND...: runs and times one step
  local name="$1" t0=$SECONDS
  shift
  echo "=== test.sh: $name"
  "$@"
  echo "=== test.sh: $name done in $((SECONDS - t0)) s"
}
step "set-up and build" tools/scripts/setup.sh
step "ctest (Release)" ctest --test-dir build --output-on-failure --timeout 900 -j "$(nproc)"
if [ "${OBSLOC_TEST_QUICK:-0}" != 1 ]; then
  step "sanitizers (ASan + UBSan)" tools/scripts/test-sanitize.sh
  step "fuzzing" tools/scripts/fuzz.sh "${OBSLOC_FUZZ_SECONDS:-60}"
  step "cppcheck" tools/scripts/cppcheck.sh
fi
echo "=== test.sh: all passed in $SECONDS s"
