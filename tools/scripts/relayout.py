#!/usr/bin/env python3
"""Rewrites a pair's flight CSV (docs/flight-csv.md) into another logger's layout, and writes
the column map that reads it back (docs/flight-csv.md, "Another logger's columns"):
tab-separated, other column names in another order, an extra column the format does not know
(battery), times in ms, velocities in mm/s, yaw rates in deg/s, heights, ranges and positions
in mm, yaws in degrees.

    tools/scripts/relayout.py FLIGHT.csv --out OTHER.tsv --map OTHER-map.yaml

`obsloc replay OTHER.tsv --columns OTHER-map.yaml` then reads the very doubles of FLIGHT.csv:
powers of ten are applied to each cell's decimal text (exact, as the reader undoes them), and
degrees are written with 25 significant digits of the exact double's value, so that the
reader's pi/180 (in extended precision) rounds back to that double. Standard library only.
"""

from __future__ import annotations

import argparse
import decimal
import sys
from decimal import Decimal

# flight-CSV field -> (the other logger's name, its unit, the power of ten or "deg")
LAYOUT = {
    "range": ("uwb_dist_mm", "mm", 3),
    "t": ("time_ms", "ms", 3),
    "vix": ("vel_x_a", "mm/s", 3),
    "viy": ("vel_y_a", "mm/s", 3),
    "ri": ("gyro_z_a", "deg/s", "deg"),
    "hi": ("alt_a", "mm", 3),
    "vjx": ("vel_x_b", "mm/s", 3),
    "vjy": ("vel_y_b", "mm/s", 3),
    "rj": ("gyro_z_b", "deg/s", "deg"),
    "hj": ("alt_b", "mm", 3),
    "xi": ("mocap_x_a", "mm", 3),
    "yi": ("mocap_y_a", "mm", 3),
    "yawi": ("yaw_a", "deg", "deg"),
    "xj": ("mocap_x_b", "mm", 3),
    "yj": ("mocap_y_b", "mm", 3),
    "yawj": ("yaw_b", "deg", "deg"),
}
EXTRA = ("battery_v", "11.1")  # a column of the other logger that obsloc ignores

PI = Decimal("3.14159265358979323846264338327950288419716939937510582097494459")
CTX = decimal.Context(prec=40)


def fail(msg: str) -> None:
    print(f"relayout: error: {msg}", file=sys.stderr)
    sys.exit(1)


def shifted(cell: str, k: int) -> str:
    """The decimal text `cell` times 10^k, exactly."""
    d = Decimal(cell).scaleb(k)
    return format(d, "f") if -20 < d.adjusted() < 20 else str(d)


def degrees(cell: str) -> str:
    """The radian text `cell` in degrees: 25 digits of the exact double's value."""
    exact = Decimal(float(cell))  # the double the reader gets from `cell`, exactly
    return format(CTX.divide(CTX.multiply(exact, 180), PI), ".25g")


def convert(cell: str, how) -> str:
    if cell == "" or cell.lower() in ("nan", "+nan", "-nan"):
        return cell
    return degrees(cell) if how == "deg" else shifted(cell, how)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("csv", help="a pair's flight CSV (obsloc export-csv)")
    ap.add_argument("--out", required=True, help="the rewritten, tab-separated file")
    ap.add_argument("--map", required=True, help="the column map (YAML) to write")
    a = ap.parse_args()
    try:
        lines = open(a.csv, encoding="utf-8").read().splitlines()
    except OSError as e:
        fail(f"{a.csv}: {e.strerror}")
    header = None
    rows_out = []
    for n, line in enumerate(lines, 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        cells = [c.strip() for c in line.split(",")]
        if header is None:
            header = cells
            unknown = [c for c in header if c not in LAYOUT]
            if unknown or "vix" not in header:
                fail(f"{a.csv}:{n}: not a pair's flight CSV (columns {unknown or header})")
            order = [f for f in LAYOUT if f in header]
            rows_out.append("\t".join([LAYOUT[f][0] for f in order] + [EXTRA[0]]))
            continue
        if len(cells) != len(header):
            fail(f"{a.csv}:{n}: {len(cells)} fields, the header has {len(header)}")
        row = dict(zip(header, cells))
        try:
            out = [convert(row[f], LAYOUT[f][2]) for f in order]
        except (decimal.InvalidOperation, ValueError):
            fail(f"{a.csv}:{n}: a cell is not a number")
        rows_out.append("\t".join(out + [EXTRA[1]]))
    if header is None:
        fail(f"{a.csv}: no header")
    with open(a.out, "w", encoding="utf-8") as f:
        f.write(f"# {a.csv} in another logger's layout (tools/scripts/relayout.py)\n")
        f.write("\n".join(rows_out) + "\n")
    with open(a.map, "w", encoding="utf-8") as f:
        f.write(f"# column map of {a.out} (docs/flight-csv.md)\ndelimiter: tab\ncolumns:\n")
        for field in order:
            name, unit, _ = LAYOUT[field]
            f.write(f"  {field + ':':6} {{name: {name}, unit: {unit}}}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
