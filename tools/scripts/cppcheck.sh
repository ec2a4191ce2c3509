#!/usr/bin/env bash
# Static analysis of obsloc's own library (core/) with cppcheck; fails on any finding.
# Checks: warning, performance, portability, style, except useStlAlgorithm ("consider
# std::any_of instead of a raw loop": an opinion, not a defect). A false positive is
# suppressed where it is, with the reason: // cppcheck-suppress <id> ; <why>
# System and third-party headers (Eigen, Ceres, LCM, ...) are not analysed.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"
build_dir="${OBSLOC_BUILD_DIR:-build}"   # for the generated version.hpp
cppcheck --std=c++17 --language=c++ --enable=warning,performance,portability,style \
  --inline-suppr --suppress=useStlAlgorithm --suppress=missingIncludeSystem \
  --error-exitcode=1 --quiet -j "$(nproc)" \
  $(for l in model estimation control sim io app; do echo "-I core/$l/include"; done) \
  -I core/control/src -I "$build_dir/core/app/include" \
  core/model core/estimation core/control core/sim core/io core/app
echo "cppcheck: core/ clean"
