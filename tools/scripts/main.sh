#!/usr/bin/env bash
# The main job on a fresh machine: set up, then the paper's 30-trial campaign (NMPC vs
# random) on the embedded default config, then its figures and report.
#   tools/scripts/main.sh [OUT]     (default OUT: runs/paper)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"
tools/scripts/setup.sh
out="${1:-runs/paper}"
campaign() { build/bin/obsloc campaign --out "$out" --trials 30 --jobs "$(nproc)"; }
# A campaign left by an older obsloc (other defaults) is kept aside, not overwritten.
errors="$(mktemp)"
trap 'rm -f "$errors"' EXIT
# stderr through tee (the pipeline waits for it; pipefail keeps the campaign's status)
if ! { campaign 2>&1 1>&3 | tee "$errors" >&2; } 3>&1; then
  grep -q "holds a campaign of another set-up" "$errors" || exit 1
  prev="$out.prev-$(date +%Y%m%d-%H%M%S)"
  mv "$out" "$prev"
  echo "main: $out held a campaign of another set-up; kept it as $prev, running afresh" >&2
  campaign
fi
.venv/bin/obsloc-plot "$out"
echo "main: results in $out (summary.csv, campaign.json), figures and report in $out/figures"
