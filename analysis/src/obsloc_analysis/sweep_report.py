"""``obsloc-sweep-report DIR``: every cell of an ``obsloc sweep`` against its baseline cell.

Reads DIR/sweep.json (the definition ``obsloc sweep`` wrote: sets, seeds, controllers,
baseline, cells) and pairs each cell's trials with the baseline's, trial by trial over all
seeds (the same campaign seed flies the same trial seeds in every cell), with obsloc-compare's
statistics (compare.py: McNemar's exact test on the convergence counts, paired-bootstrap 95 %
intervals of cell - baseline). Writes DIR/comparison.md, DIR/comparison.json and, per
statistic and swept key, DIR/figures/sweep_<statistic>_<key>.png/.pdf: the difference to the
baseline with its interval against the key's values (one line per combination of the other
keys' values).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Dict, List

from . import compare

PROG = "obsloc-sweep-report"


class SweepError(RuntimeError):
    """A sweep directory that cannot be reported; the message names the file."""


def load_definition(directory: Path) -> Dict:
    path = Path(directory) / "sweep.json"
    try:
        d = json.loads(path.read_text())
    except FileNotFoundError:
        raise SweepError(f"{path}: no such file (not a sweep directory?)") from None
    except (OSError, ValueError) as e:
        raise SweepError(f"{path}: not readable JSON ({e})") from None
    for key in ("sets", "seeds", "controllers", "baseline", "cells"):
        if key not in d:
            raise SweepError(f"{path}: no '{key}' (not written by obsloc sweep?)")
    if d["baseline"] not in d["cells"]:
        raise SweepError(f"{path}: baseline '{d['baseline']}' is none of its cells")
    return d


def campaign_dirs(directory: Path, cell: str, seeds: List[int]) -> List[Path]:
    return [Path(directory) / "cells" / cell / f"seed-{s}" for s in seeds]


def cell_values(definition: Dict) -> Dict[str, List[str]]:
    """Each cell's values, one per set, in the sets' order (the product, first set slowest)."""
    sets = definition["sets"]
    out: Dict[str, List[str]] = {}
    combos = [[]]
    for s in sets:
        combos = [c + [v] for c in combos for v in s["values"]]
    if len(combos) != len(definition["cells"]):
        raise SweepError(f"sweep.json: {len(definition['cells'])} cells, the sets make {len(combos)}")
    for name, values in zip(definition["cells"], combos):
        out[name] = values
    return out


def report(directory: Path, controller: str = None, resamples: int = 10000, seed: int = 1) -> Dict:
    d = load_definition(directory)
    controller = controller or ("nmpc" if "nmpc" in d["controllers"] else d["controllers"][0])
    if controller not in d["controllers"]:
        raise SweepError(f"--controller {controller}: the sweep ran {', '.join(d['controllers'])}")
    base = d["baseline"]
    a = compare.read_trials(base, campaign_dirs(directory, base, d["seeds"]), controller)
    rows = []
    values = cell_values(d)
    for cell in d["cells"]:
        b = compare.read_trials(cell, campaign_dirs(directory, cell, d["seeds"]), controller)
        result = compare.compare(a, b, resamples, seed)
        result["values"] = dict(zip([s["key"] for s in d["sets"]], values[cell]))
        rows.append(result)
    return dict(baseline=base, controller=controller, seeds=d["seeds"], sets=d["sets"],
                comparisons=rows)


def markdown(rep: Dict) -> str:
    out = [f"# Sweep: every cell against the baseline {rep['baseline']}", "",
           f"Controller {rep['controller']}; campaign seeds {', '.join(map(str, rep['seeds']))}; "
           "A = the baseline, B = the cell, paired trial by trial.", ""]
    for r in rep["comparisons"]:
        if r["b"] != rep["baseline"]:  # the baseline against itself: zero by construction
            out += [f"## {r['b']}", "", compare.markdown(r)]
    return "\n".join(out)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("_")


def figures(rep: Dict, out_dir: Path, formats=("png", "pdf")) -> List[str]:
    """Per statistic with an interval and per swept key: cell - baseline against the key."""
    from matplotlib.figure import Figure

    from .figures import save

    out_dir.mkdir(parents=True, exist_ok=True)
    keys = [s["key"] for s in rep["sets"]]
    written = []
    names = [s["name"] for s in rep["comparisons"][0]["stats"] if not s["name"].startswith("pooled RMSE, the")]
    for stat in names:
        for key in keys:
            fig = Figure(figsize=(5.0, 3.4))
            ax = fig.add_subplot(1, 1, 1)
            others = [k for k in keys if k != key]
            lines: Dict[tuple, list] = {}
            for r in rep["comparisons"]:
                s = next(x for x in r["stats"] if x["name"] == stat)
                group = tuple(r["values"][k] for k in others)
                lines.setdefault(group, []).append((r["values"][key], s))
            for group, pts in lines.items():
                xs = list(range(len(pts)))
                y = [p[1]["diff"] for p in pts]
                lo = [p[1]["diff"] - p[1]["ci"][0] for p in pts]
                hi = [p[1]["ci"][1] - p[1]["diff"] for p in pts]
                label = ", ".join(f"{k}={v}" for k, v in zip(others, group)) or None
                ax.errorbar(xs, y, yerr=[lo, hi], marker="o", capsize=3, label=label, gid="cell")
                ax.set_xticks(xs, [p[0] for p in pts])
            ax.axhline(0.0, color="0.5", lw=0.8, gid="baseline")
            unit = next(x for x in rep["comparisons"][0]["stats"] if x["name"] == stat)["unit"]
            ax.set_xlabel(key)
            ax.set_ylabel(f"cell - baseline{f' ({unit})' if unit else ''}")
            ax.set_title(f"{stat}\n95 % paired-bootstrap intervals, baseline {rep['baseline']}",
                         fontsize=8)
            if any(g for g in lines):
                ax.legend(fontsize=7)
            fig.tight_layout()
            written += save(fig, out_dir / f"sweep_{_slug(stat)}_{_slug(key)}", formats)
    return written


def main(argv=None) -> int:
    import argparse

    from .figures import write_atomically

    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("dir", type=Path, metavar="DIR", help="a directory written by obsloc sweep")
    p.add_argument("--controller", default=None, help="whose trials (default: nmpc if it ran)")
    p.add_argument("--resamples", type=int, default=10000, help="bootstrap resamples (default 10000)")
    p.add_argument("--seed", type=int, default=1, help="bootstrap seed (default: 1)")
    p.add_argument("--format", default="png,pdf", help="figure formats (default: png,pdf)")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    if args.resamples < 100:
        print(f"{PROG}: error: --resamples {args.resamples}: at least 100", file=sys.stderr)
        return 2
    try:
        rep = report(args.dir, args.controller, args.resamples, args.seed)
    except (SweepError, compare.CompareError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    try:
        write_atomically(args.dir / "comparison.json",
                         lambda f: f.write(json.dumps(rep, indent=1) + "\n"), binary=False)
        write_atomically(args.dir / "comparison.md", lambda f: f.write(markdown(rep)), binary=False)
        figs = figures(rep, args.dir / "figures",
                       [f.strip() for f in args.format.split(",") if f.strip()])
    except OSError as e:
        print(f"{PROG}: error: {e.filename or args.dir}: {e.strerror or e}", file=sys.stderr)
        return 1
    n = sum(1 for f in figs if f.endswith(".png"))
    print(f"{PROG}: comparison.md, comparison.json and {n} figures in {args.dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
