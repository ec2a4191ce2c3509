#!/usr/bin/env bash
# The GoogleTest suite under AddressSanitizer + UndefinedBehaviorSanitizer (gcc), in
# build-asan/ (-DOBSLOC_SANITIZE=ON, -O1 -g1 with assertions on: Eigen's index checks too).
# Only obsloc_tests and the obsloc CLI it runs are built: the benchmarks add nothing here, and
# ASan builds of Ceres-heavy code are slow (-O1 -g1 compiles faster than -O2 -g).
# Any ASan or UBSan report fails the test it happens in (UBSan: -fno-sanitize-recover).
#   OBSLOC_SANITIZE_BUILD_DIR=dir     default build-asan
#   extra arguments go to ctest, e.g. tools/scripts/test-sanitize.sh -R LiveNodes
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"
build_dir="${OBSLOC_SANITIZE_BUILD_DIR:-build-asan}"
if [ ! -f "$build_dir/CMakeCache.txt" ]; then
  cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Sanitize -DCMAKE_CXX_FLAGS_SANITIZE="-O1 -g1" \
    -DOBSLOC_SANITIZE=ON ${OBSLOC_CMAKE_ARGS:-}
fi
cmake --build "$build_dir" --parallel "$(nproc)" --target obsloc_tests obsloc
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:check_initialization_order=1:strict_init_order=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1}"
# The pytest suite runs the Release CLI (tools/scripts/test.sh); here the GoogleTest cases only.
ctest --test-dir "$build_dir" --output-on-failure --timeout 1800 -j "$(nproc)" -E '^pytest$' "$@"
