#!/usr/bin/env bash
# The main job on a fresh machine: set up, then the paper's 30-trial campaign (NMPC vs
# random) on the embedded default config, then its figures and report.
#   tools/main.sh [OUT]     (default OUT: runs/paper)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
tools/setup.sh
out="${1:-runs/paper}"
build/bin/obsloc campaign --out "$out" --trials 30 --jobs "$(nproc)"
tools/obsloc-plot "$out"
echo "main: results in $out (summary.csv, campaign.json), figures and report in $out/figures"
