#!/usr/bin/env bash
# The fault table of docs/faults.md: one campaign per fault config, then a Markdown table of
# each campaign's convergence and post-convergence accuracy for every controller.
#   tools/scripts/fault_table.sh [--trials N] [--jobs J] [--out DIR] [--table-only] [--nees] [CONFIG...]
# Default configs: configs/faults/*.yaml, in the table's order. Campaigns go to
# DIR/<config name> (default DIR: runs/faults); a rerun skips finished trials. The baseline
# row (no fault) is DIR/none. --table-only prints the table from existing campaigns. --nees adds
# the estimator's consistency from the logs (obsloc_analysis, the project venv): the mean NEES
# over the last 5 s pooled over the trials, and the fraction of all samples inside the 95 %
# chi-square band of 3 dof.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"

trials=30
jobs="$(nproc)"
out=runs/faults
table_only=0
nees=0
configs=()
while [ $# -gt 0 ]; do
  case "$1" in
    --trials) trials="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --table-only) table_only=1; shift ;;
    --nees) nees=1; shift ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    -*) echo "fault_table: unknown option $1" >&2; exit 2 ;;
    *) configs+=("$1"); shift ;;
  esac
done
if [ ${#configs[@]} -eq 0 ]; then
  configs=(none)
  for f in none-norestart none-bias-states dropout-20 dropout-50 nlos-short-nogate nlos-short nlos-short-norestart nlos-long-nogate nlos-long nlos-long-norestart rate-50hz rate-10hz range-delay-50ms \
           range-delay-200ms range-delay-50ms-fused range-delay-200ms-fused odometry-delay-50ms \
           odometry-delay-200ms odometry-delay-50ms-fused \
           odometry-delay-50ms-fused-norestart odometry-delay-200ms-fused velocity-bias-0.05 \
           velocity-bias-0.05-states velocity-bias-0.2 velocity-bias-0.2-states none-calibrating \
           speed-scale-0.8 speed-scale-0.8-calibrating speed-scale-0.8-known speed-scale-1.2 \
           speed-scale-1.2-calibrating speed-scale-1.2-known speed-scale-drift \
           speed-scale-drift-calibrating yaw-rate-scale-0.6 yaw-rate-scale-0.6-calibrating \
           yaw-rate-scale-1.6 yaw-rate-scale-1.6-calibrating range-offset-0.65 \
           range-offset-0.65-calibrating range-offset-0.65-known; do
    configs+=("configs/faults/$f.yaml")
  done
fi
obsloc="${OBSLOC_BUILD_DIR:-build}/bin/obsloc"

dirs=()
for c in "${configs[@]}"; do
  name="$(basename "$c" .yaml)"
  dir="$out/$name"
  dirs+=("$dir")
  [ "$table_only" -eq 1 ] && continue
  config_args=()
  [ "$c" != none ] && config_args=(--config "$c")
  echo "fault_table: $name" >&2
  "$obsloc" campaign --out "$dir" --trials "$trials" --jobs "$jobs" "${config_args[@]}" >&2
done

python="python3"
[ "$nees" -eq 1 ] && python=.venv/bin/python
OBSLOC_NEES="$nees" "$python" - "${dirs[@]}" <<'PY'
import json, math, os, sys

NEES = os.environ.get("OBSLOC_NEES") == "1"
if NEES:
    import warnings
    import numpy as np
    from obsloc_analysis.logs import read_log
    from obsloc_analysis.metrics import trial_nees
    from obsloc_analysis.stats import chi2_ppf
    LOW, HIGH = chi2_ppf(0.025, 3), chi2_ppf(0.975, 3)

def nees_cells(log_dir, n):
    last, inside, total = [], 0, 0
    for k in range(n):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t, v = trial_nees(read_log(os.path.join(log_dir, f"trial-{k:03d}.lcmlog"),
                                       decode=("TRIAL_META", "GROUND_TRUTH", "RELATIVE_ESTIMATE")))
        last.append(v[t > t[-1] - 5.0])
        inside += int(np.sum((v >= LOW) & (v <= HIGH)))
        total += len(v)
    return f" | {np.mean(np.concatenate(last)):.1f} | {100.0 * inside / total:.0f} %"

def row(dir_name, controller, results):
    n = len(results)
    conv = [r for r in results if r["converged"]]
    slowest = [max(r["t_conv"][a] for a in ("x", "y", "psi")) for r in conv]
    # Pooled over the trials (each has the same samples in the window); position: the RMS
    # of the error norm, sqrt(RMSE_x^2 + RMSE_y^2).
    pos = math.sqrt(sum(r["rmse_last5"]["x"] ** 2 + r["rmse_last5"]["y"] ** 2 for r in results) / n)
    yaw = math.sqrt(sum(r["rmse_last5"]["psi"] ** 2 for r in results) / n)
    per_trial = sorted(math.hypot(r["rmse_last5"]["x"], r["rmse_last5"]["y"]) for r in results)
    median = (per_trial[(n - 1) // 2] + per_trial[n // 2]) / 2
    t = f"{sum(slowest) / len(slowest):.2f} / {max(slowest):.1f}" if slowest else "-"
    cells = f"{len(conv)}/{n} | {t} | {pos:.3f} ({median:.3f}) | {yaw:.3f}"
    if NEES:
        cells += nees_cells(os.path.join(dir_name, "logs", controller), n)
    return cells

FAULTS = [("none", "none"), ("dropout", "range dropouts"), ("nlos", "NLOS bursts"), ("rate", "range rate"),
          ("range-delay", "range delay"), ("odometry-delay", "odometry delay"),
          ("velocity-bias", "velocity bias"), ("speed-scale", "speed scale"),
          ("yaw-rate-scale", "yaw-rate scale"), ("range-offset", "range scale 1.048, offset")]

header = ("| fault | strength (config) | controller | converged (all axes) | slowest-axis t_conv mean / max (s) "
          "| position RMSE last 5 s, pooled (median trial) (m) | yaw RMSE last 5 s (rad) |")
if NEES:
    header += " NEES mean, last 5 s | NEES inside 95 % band |"
print(header)
print("|---" * (header.count("|") - 1) + "|")
for d in sys.argv[1:]:
    name = os.path.basename(d.rstrip("/"))
    campaign = json.load(open(os.path.join(d, "campaign.json")))
    for controller in campaign["controllers"]:
        res_dir = os.path.join(d, "results", controller)
        results = [json.load(open(os.path.join(res_dir, f)))
                   for f in sorted(os.listdir(res_dir)) if f.endswith(".json")]
        fault, strength = name, "-"
        for prefix, label in FAULTS:
            if name.startswith(prefix + "-"):
                fault, strength = label, name[len(prefix) + 1:]
        print(f"| {fault} | {strength} | {controller} | {row(d, controller, results)} |")
PY
