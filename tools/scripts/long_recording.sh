#!/usr/bin/env bash
# A long recording from another logger, end to end (docs/long-recording.md): a simulated
# flight with speed and yaw-rate scale faults, 4 Hz ranges in dropout bursts and a 120-s range
# outage; exported as a flight CSV, rewritten to another logger's layout (tools/scripts/
# relayout.py: tab-separated, other names, mm, mm/s, ms, deg, deg/s) and replayed through its
# column map. Fails (exit 1) unless both replays give the same estimates.csv (apart from the
# comment naming the input) and metrics.json (apart from wall_s). Then the figures
# (obsloc-plot) and two remedies for the scale faults, each replayed from the original CSV:
# the calibrating EKF (ekf.calibration_states) and the known calibration (calibration:).
#   tools/scripts/long_recording.sh --out DIR [--duration S] [--no-plot] [--no-remedies]
# Default duration 900 s (the outage [400, 520) s is then inside it; a shorter run moves it to
# [0.44, 0.58) of the duration). OBSLOC: the obsloc binary (default build/bin/obsloc).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
obsloc="${OBSLOC:-$root/build/bin/obsloc}"
python="${PYTHON:-$root/.venv/bin/python}"
[ -x "$python" ] || python=python3

out=""
duration=900
plot=1
remedies=1
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    --duration) duration="$2"; shift 2 ;;
    --no-plot) plot=0; shift ;;
    --no-remedies) remedies=0; shift ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "long_recording: unknown argument $1 (usage: --out DIR [--duration S])" >&2; exit 2 ;;
  esac
done
[ -n "$out" ] || { echo "long_recording: --out DIR is required" >&2; exit 2; }
mkdir -p "$out"

# The outage: [400, 520) s of 900, scaled to another duration.
read -r outage_start outage_end < <("$python" -c "d=float('$duration'); print(400*d/900, 520*d/900)")
cat > "$out/config.yaml" <<EOF
# tools/scripts/long_recording.sh: a long recording with real-looking faults
trial:
  duration: $duration
sim:
  range_period_steps: 25      # 4 Hz at dt 0.01 s
faults:
  speed_scale_i: 0.9          # flow sensors reading 10 % low and 10 % high
  speed_scale_j: 1.1
  yaw_rate_scale_i: 0.7       # gyro scale errors
  yaw_rate_scale_j: 1.3
  dropout_burst_rate: 0.05    # 1/s: a burst every 20 s on average ...
  dropout_burst_duration: 3.0 # ... of 3 s without ranges
  range_outage: [$outage_start, $outage_end]
EOF

echo "long_recording: simulating ${duration} s (random controller, seed 1)"
"$obsloc" sim --controller random --seed 1 --config "$out/config.yaml" --log "$out/flight.lcm" \
  --json > "$out/sim.json"
"$obsloc" export-csv "$out/flight.lcm" --out "$out/flight.csv"
"$python" "$root/tools/scripts/relayout.py" "$out/flight.csv" --out "$out/other-logger.tsv" \
  --map "$out/other-logger-map.yaml"

"$obsloc" replay "$out/flight.csv" --config "$out/config.yaml" --out "$out/replay-csv" > /dev/null
"$obsloc" replay "$out/other-logger.tsv" --columns "$out/other-logger-map.yaml" \
  --config "$out/config.yaml" --out "$out/replay" > /dev/null

# The check: the same estimates and metrics from both inputs.
if ! cmp -s <(tail -n +2 "$out/replay-csv/estimates.csv") <(tail -n +2 "$out/replay/estimates.csv"); then
  echo "long_recording: FAILED: $out/replay/estimates.csv differs from $out/replay-csv/estimates.csv" >&2
  exit 1
fi
"$python" - "$out/replay-csv/metrics.json" "$out/replay/metrics.json" <<'EOF'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:])
for m in (a, b):
    m.pop("wall_s", None)
if a != b:
    sys.exit(f"long_recording: FAILED: {sys.argv[2]} differs from {sys.argv[1]}")
EOF
rows=$(($(wc -l < "$out/replay/estimates.csv") - 2))
echo "long_recording: same estimates from the CSV and the other logger's file ($rows rows)"

if [ "$plot" = 1 ]; then
  "$root/.venv/bin/obsloc-plot" "$out/replay" > /dev/null
  echo "long_recording: figures in $out/replay/figures"
fi

if [ "$remedies" = 1 ]; then
  { cat "$out/config.yaml"; printf 'ekf:\n  calibration_states: true\n'; } > "$out/config-calibrating.yaml"
  { cat "$out/config.yaml"; "$python" -c "
print('calibration:  # the inverse of the simulated scales')
for k, v in (('speed_gain_i', 0.9), ('speed_gain_j', 1.1), ('yaw_rate_gain_i', 0.7), ('yaw_rate_gain_j', 1.3)):
    print(f'  {k}: {1 / v!r}')"; } > "$out/config-known.yaml"
  "$obsloc" replay "$out/flight.csv" --config "$out/config-calibrating.yaml" --out "$out/replay-calibrating" > /dev/null
  "$obsloc" replay "$out/flight.csv" --config "$out/config-known.yaml" --out "$out/replay-known" > /dev/null
fi

# The long-recording metrics of each replay (metrics.json "recording").
"$python" - "$out" <<'EOF'
import json, pathlib, sys
out = pathlib.Path(sys.argv[1])
def f(v, fmt="{:.3f}"):
    return "never" if v is None else fmt.format(v)
print("| replay | lock-on (s) | inside after lock-on | position RMSE whole / after lock-on (m) | "
      "yaw RMSE after lock-on (rad) | NEES mean / inside 95 % (after lock-on) | NIS inside 95 % | longest range gap (s) |")
print("|---|---|---|---|---|---|---|---|")
for name, what in (("replay", "as recorded (other logger's file)"), ("replay-calibrating", "calibrating EKF"),
                   ("replay-known", "known calibration")):
    p = out / name / "metrics.json"
    if not p.exists():
        continue
    r = json.loads(p.read_text())["recording"]
    after = r["rmse"]["after_lock_on"] or {}  # null: never locked on
    nees = r["nees"]["after_lock_on"] or {}
    print(f"| {what} | {f(r['lock_on_s'], '{:.2f}')} | {f(r['inside_after_lock_on'], '{:.1%}')} | "
          f"{r['rmse']['all']['position']:.3f} / {f(after.get('position'))} | {f(after.get('psi'))} | "
          f"{f(nees.get('mean'), '{:.2f}')} / {f(nees.get('inside_95'), '{:.1%}')} | "
          f"{r['nis']['inside_95']:.1%} | {r['longest_range_gap_s']:.2f} |")
EOF
