#!/usr/bin/env bash
# All the tests on a fresh machine: set up, build, then every GoogleTest and pytest suite
# through ctest.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
tools/setup.sh
ctest --test-dir build --output-on-failure --timeout 900 -j "$(nproc)"
