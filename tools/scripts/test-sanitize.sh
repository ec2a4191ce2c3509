#!/usr/bin/env bash
# The GoogleTest suite under AddressSanitizer + UndefinedBehaviorSanitizer (gcc), in
# build-asan/ (-DOBSLOC_SANITIZE=ON, -Og -g1 with assertions on: Eigen's index checks too).
# Only obsloc_tests is built: the CLI is run by the pytest suite, which runs in the Release
# build, and the benchmarks add nothing here; ASan builds are slow to compile (the CLI was a
# fifth of this one), and -Og takes 31 % less compiler time than -O1 on it.
# (Under ASan, Eigen allocates by hand-aligned malloc while libceres frees with std::free:
# the top-level CMakeLists.txt keeps Eigen on malloc in this build, or every NMPC solve
# reports a bad free.)
# Any ASan or UBSan report fails the test it happens in (UBSan: -fno-sanitize-recover).
# Tests labelled statistical (tests/CMakeLists.txt: claims over many or long closed-loop
# trials) are left out: they check numbers, which the Release ctest does, and the other tests
# run the same code here.
#   OBSLOC_SANITIZE_BUILD_DIR=dir     default build-asan
#   OBSLOC_SANITIZE_ALL=1             the statistical tests too
#   extra arguments go to ctest, e.g. tools/scripts/test-sanitize.sh -R LiveNodes
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"
build_dir="${OBSLOC_SANITIZE_BUILD_DIR:-build-asan}"
if [ ! -f "$build_dir/CMakeCache.txt" ]; then
  cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Sanitize -DCMAKE_CXX_FLAGS_SANITIZE="-Og -g1" \
    -DOBSLOC_SANITIZE=ON ${OBSLOC_CMAKE_ARGS:-}
fi
cmake --build "$build_dir" --parallel "$(nproc)" --target obsloc_tests
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:check_initialization_order=1:strict_init_order=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1}"
# The pytest suite runs the Release CLI (tools/scripts/test.sh); here the GoogleTest cases only.
labels=(-LE statistical)
if [ "${OBSLOC_SANITIZE_ALL:-0}" = 1 ]; then
  labels=()
else
  echo "test-sanitize: leaving out the $(ctest --test-dir "$build_dir" -N -L statistical | \
    sed -n 's/^Total Tests: //p') tests labelled statistical (OBSLOC_SANITIZE_ALL=1 runs them)"
fi
ctest --test-dir "$build_dir" --output-on-failure --timeout 1800 -j "$(nproc)" -E '^pytest[.]' \
  "${labels[@]}" "$@"
