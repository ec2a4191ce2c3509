"""Paired comparison of two set-ups from their campaigns' summary.csv files.

Trial k of campaign seed S has the same initial truth and noise under any configuration, so
two set-ups run on the same campaign seeds are compared trial by trial: each trial is a pair
(same trial seed). A set-up is one controller's trials in some campaign directories, so the
two controllers of one campaign (NMPC against the random baseline) pair the same way. The closed loop is chaotic (a change that leaves the
plans equal up to rounding still moves individual convergence times by seconds), so a
difference is only reported with its paired-bootstrap 95 % interval; convergence counts get
McNemar's exact test on the discordant pairs.

Per trial: ``converged``; ``t_slow``, the slowest axis' convergence time (an axis that never
converged counts as the trial's duration); ``rmse``, the position RMSE of the last 5 s,
``hypot(rmse_last5_x, rmse_last5_y)``; ``solve_ms_median``; ``min_distance``, how close the
robots came in truth (with the campaign's ``nmpc.d_safe``: trials closer than it).

A swarm campaign (``obsloc campaign --robots M``, M > 2; its summary.csv has
``t_conv_slowest`` and ``rmse_pooled_*``) pairs the same way: ``converged`` means every
follower converged, ``t_slow`` is the slowest follower's slowest axis (``t_conv_slowest``;
the trial's duration when a follower never converged), ``rmse`` the trial's last-5-s
position RMSE pooled over its followers, ``hypot(rmse_pooled_x, rmse_pooled_y)``, and
``min_distance`` the closest any two robots came.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Sequence, Tuple

import numpy as np
import yaml


class CompareError(RuntimeError):
    """An input that cannot be compared; the message names the file (and line, column)."""


@dataclass
class Trials:
    """One set-up's trials (one controller's), keyed by trial seed."""
    label: str
    keys: List[str]
    converged: np.ndarray   # bool
    t_slow: np.ndarray      # s
    rmse: np.ndarray        # m
    solve_ms: np.ndarray    # ms (nan where the controller has no solver)
    min_distance: np.ndarray  # m (nan where the summary has no min_distance)
    d_safe: np.ndarray      # m, the trial's campaign's nmpc.d_safe (nan if not in its config)


def _number(path: Path, line: int, column: str, text: str, allow_empty: bool) -> float:
    if text.strip() == "" or text.strip().lower() == "nan":
        if allow_empty:
            return math.nan
        raise CompareError(f"{path}:{line}: column '{column}' is empty or nan")
    try:
        value = float(text)
    except ValueError:
        raise CompareError(f"{path}:{line}: column '{column}': '{text}' is not a number") from None
    if not math.isfinite(value):
        raise CompareError(f"{path}:{line}: column '{column}': '{text}' is not finite")
    if value < 0.0:
        raise CompareError(f"{path}:{line}: column '{column}': '{text}' is negative")
    return value


def _duration_and_d_safe(directory: Path) -> Tuple[float, float]:
    path = directory / "campaign.json"
    try:
        meta = json.loads(path.read_text())
        cfg = yaml.safe_load(meta["config_yaml"])
        duration = float(cfg["trial"]["duration"])
    except FileNotFoundError:
        raise CompareError(f"{path}: no such file (not a campaign directory?)") from None
    except (ValueError, KeyError, TypeError, yaml.YAMLError) as e:
        raise CompareError(f"{path}: no trial.duration in its config_yaml ({e})") from None
    if not math.isfinite(duration) or duration <= 0.0:
        raise CompareError(f"{path}: trial.duration {duration} is not a positive number")
    try:
        d_safe = float(cfg["nmpc"]["d_safe"])
    except (ValueError, KeyError, TypeError):
        d_safe = math.nan
    if not (d_safe >= 0.0 and math.isfinite(d_safe)):
        d_safe = math.nan
    return duration, d_safe


_AXES = ("t_conv_x", "t_conv_y", "t_conv_psi")
_NEEDED = ("controller", "seed", "converged", "rmse_last5_x", "rmse_last5_y") + _AXES
# A swarm campaign's summary.csv (sim.robots > 2).
_NEEDED_SWARM = ("controller", "seed", "converged", "t_conv_slowest", "rmse_pooled_x",
                 "rmse_pooled_y")


def read_trials(label: str, directories: Sequence[Path], controller: str) -> Trials:
    """The controller's trials in the campaign directories (several campaign seeds make one
    set-up)."""
    keys: List[str] = []
    conv, slow, rmse, solve, closest, safe = [], [], [], [], [], []
    where: Dict[str, str] = {}
    for d in directories:
        d = Path(d)
        duration, d_safe = _duration_and_d_safe(d)
        path = d / "summary.csv"
        try:
            f = open(path, newline="")
        except FileNotFoundError:
            raise CompareError(f"{path}: no such file") from None
        with f:
            reader = csv.reader(f)
            header = next(reader, None)
            if not header:
                raise CompareError(f"{path}: empty file (no header)")
            swarm = all(c in header for c in _NEEDED_SWARM)
            missing = [c for c in (_NEEDED_SWARM if swarm else _NEEDED) if c not in header]
            if missing:
                raise CompareError(f"{path}:1: no column {', '.join(missing)} (nor the swarm "
                                   f"columns {', '.join(_NEEDED_SWARM)})")
            col = {name: i for i, name in enumerate(header)}
            for cells in reader:
                line = reader.line_num
                if not cells:
                    continue
                if len(cells) != len(header):
                    raise CompareError(f"{path}:{line}: {len(cells)} cells, the header has "
                                       f"{len(header)} (truncated or damaged line)")
                if cells[col["controller"]] != controller:
                    continue
                key = cells[col["seed"]].strip()
                if key in where:
                    raise CompareError(f"{path}:{line}: trial seed {key} ({controller}) is also in "
                                       f"{where[key]}: the same campaign seed twice?")
                where[key] = f"{path}:{line}"
                flag = cells[col["converged"]].strip()
                if flag not in ("0", "1"):
                    raise CompareError(f"{path}:{line}: column 'converged': '{flag}' is not 0 or 1")
                times = [_number(path, line, a, cells[col[a]], allow_empty=True)
                         for a in (("t_conv_slowest",) if swarm else _AXES)]
                rx, ry = ("rmse_pooled_x", "rmse_pooled_y") if swarm else ("rmse_last5_x", "rmse_last5_y")
                keys.append(key)
                conv.append(flag == "1")
                slow.append(max(duration if math.isnan(t) else t for t in times))
                rmse.append(math.hypot(_number(path, line, rx, cells[col[rx]], False),
                                       _number(path, line, ry, cells[col[ry]], False)))
                closest.append(_number(path, line, "min_distance", cells[col["min_distance"]], True)
                               if "min_distance" in col else math.nan)
                safe.append(d_safe)
                solve.append(_number(path, line, "solve_ms_median", cells[col["solve_ms_median"]], True)
                             if "solve_ms_median" in col else math.nan)
    if not keys:
        raise CompareError(f"{label}: no trials of controller '{controller}' in "
                           f"{', '.join(map(str, directories))}")
    return Trials(label, keys, np.array(conv), np.array(slow), np.array(rmse), np.array(solve),
                  np.array(closest), np.array(safe))


def pair(a: Trials, b: Trials) -> Tuple[Trials, Trials]:
    """Both sets restricted to, and ordered by, the same trials; an unpaired trial is an error."""
    index_b = {k: i for i, k in enumerate(b.keys)}
    only_a = [k for k in a.keys if k not in index_b]
    only_b = [k for k in b.keys if k not in set(a.keys)]
    if only_a or only_b:
        def show(ks):
            return "trial seeds " + ", ".join(ks[:3]) + (" ..." if len(ks) > 3 else "")
        parts = []
        if only_a:
            parts.append(f"{len(only_a)} trial(s) only in {a.label} ({show(only_a)})")
        if only_b:
            parts.append(f"{len(only_b)} trial(s) only in {b.label} ({show(only_b)})")
        raise CompareError("the set-ups did not run the same trials: " + "; ".join(parts) +
                           " (run both on the same campaign seeds and trial counts)")
    order = np.array([index_b[k] for k in a.keys])
    b = Trials(b.label, list(a.keys), b.converged[order], b.t_slow[order], b.rmse[order],
               b.solve_ms[order], b.min_distance[order], b.d_safe[order])
    return a, b


def mcnemar_p(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar test: P(as unbalanced discordant pairs | no difference)."""
    n = only_a + only_b
    if n == 0:
        return 1.0
    k = min(only_a, only_b)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0 ** n
    return min(1.0, 2.0 * tail)


def _pooled(r: np.ndarray, axis=-1) -> np.ndarray:
    return np.sqrt(np.mean(r * r, axis=axis))


# name, statistic of one set's per-trial values (vectorized over bootstrap rows), unit, digits
_STATS = [
    ("slowest-axis t_conv, mean", "t_slow", lambda v: v.mean(axis=-1), "s", 2),
    ("slowest-axis t_conv, median", "t_slow", lambda v: np.median(v, axis=-1), "s", 2),
    ("trials with t_conv > 5 s", "t_slow", lambda v: (v > 5.0).sum(axis=-1), "", 0),
    ("trials with t_conv > 10 s", "t_slow", lambda v: (v > 10.0).sum(axis=-1), "", 0),
    ("position RMSE last 5 s, pooled", "rmse", _pooled, "m", 3),
    ("position RMSE last 5 s, median trial", "rmse", lambda v: np.median(v, axis=-1), "m", 3),
]


def compare(a: Trials, b: Trials, resamples: int = 10000, seed: int = 1) -> Dict:
    """Paired statistics of b against a, with percentile bootstrap 95 % intervals of b - a.

    The resampling draws trial indices with replacement (the same draw for both set-ups, so
    the pairing is kept); `seed` fixes the draws, so the output is reproducible."""
    a, b = pair(a, b)
    n = len(a.keys)
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, n, size=(resamples, n))
    rows = []
    for name, field, stat, unit, digits in _STATS:
        va, vb = getattr(a, field), getattr(b, field)
        sa, sb = float(stat(va)), float(stat(vb))
        boot = stat(vb[draws]) - stat(va[draws])
        lo, hi = np.percentile(boot, [2.5, 97.5])
        rows.append(dict(name=name, unit=unit, digits=digits, a=sa, b=sb, diff=sb - sa,
                         ci=[float(lo), float(hi)]))
    both = a.converged & b.converged
    if both.any():
        ra, rb = a.rmse[both], b.rmse[both]
        m = int(both.sum())
        d = rng.integers(0, m, size=(resamples, m))
        boot = _pooled(rb[d]) - _pooled(ra[d])
        lo, hi = np.percentile(boot, [2.5, 97.5])
        rows.append(dict(name=f"pooled RMSE, the {m} trials both converged", unit="m", digits=3,
                         a=float(_pooled(ra)), b=float(_pooled(rb)),
                         diff=float(_pooled(rb) - _pooled(ra)), ci=[float(lo), float(hi)]))
    if np.isfinite(a.min_distance).all() and np.isfinite(b.min_distance).all():
        # How close the robots came in truth: the closest trial, and (with the campaigns'
        # d_safe) the trials closer than d_safe.
        closer = [("min distance, closest trial", "m", 3, lambda v, s: v.min(axis=-1))]
        if np.isfinite(a.d_safe).all() and np.isfinite(b.d_safe).all():
            closer.append(("trials closer than d_safe", "", 0, lambda v, s: (v < s).sum(axis=-1)))
        for name, unit, digits, stat in closer:
            sa = float(stat(a.min_distance, a.d_safe))
            sb = float(stat(b.min_distance, b.d_safe))
            boot = stat(b.min_distance[draws], b.d_safe[draws]) - stat(a.min_distance[draws], a.d_safe[draws])
            lo, hi = np.percentile(boot, [2.5, 97.5])
            rows.append(dict(name=name, unit=unit, digits=digits, a=sa, b=sb, diff=sb - sa,
                             ci=[float(lo), float(hi)]))
    only_a = int((a.converged & ~b.converged).sum())
    only_b = int((b.converged & ~a.converged).sum())
    solve = None
    if np.isfinite(a.solve_ms).any() and np.isfinite(b.solve_ms).any():
        sa, sb = float(np.nanmedian(a.solve_ms)), float(np.nanmedian(b.solve_ms))
        solve = dict(a=sa, b=sb, ratio=sb / sa if sa > 0 else math.nan)
    return dict(a=a.label, b=b.label, trials=n, resamples=resamples, seed=seed,
                converged=dict(a=int(a.converged.sum()), b=int(b.converged.sum()),
                               only_a=only_a, only_b=only_b,
                               mcnemar_p=mcnemar_p(only_a, only_b)),
                stats=rows, solve_ms_median=solve)


def _fmt(x: float, digits: int) -> str:
    return f"{x:.{digits}f}" if digits else f"{x:.0f}"


def markdown(result: Dict) -> str:
    a, b = result["a"], result["b"]
    c = result["converged"]
    out = [f"Paired comparison of {result['trials']} trials: A = {a}, B = {b} "
           f"(95 % intervals: paired bootstrap, {result['resamples']} resamples, seed "
           f"{result['seed']})", "",
           "| | A | B | B - A | 95 % interval of B - A |", "|---|---:|---:|---:|---|",
           f"| trials converged | {c['a']} | {c['b']} | {c['b'] - c['a']:+d} | "
           f"converged in A only {c['only_a']}, in B only {c['only_b']}: McNemar p = "
           f"{c['mcnemar_p']:.2f} |"]
    for r in result["stats"]:
        d = r["digits"]
        diff = float(_fmt(r["diff"], d))  # the sign of what is printed
        unit = f" ({r['unit']})" if r["unit"] else ""
        out.append(f"| {r['name']}{unit} | {_fmt(r['a'], d)} | {_fmt(r['b'], d)} | "
                   f"{'-' if diff < 0 else '+'}{_fmt(abs(r['diff']), d)} | "
                   f"[{_fmt(r['ci'][0], d)}, {_fmt(r['ci'][1], d)}] |")
    s = result["solve_ms_median"]
    if s:
        out.append(f"| solve median over trials (ms; machine-dependent) | {s['a']:.3f} | "
                   f"{s['b']:.3f} | x{s['ratio']:.2f} | |")
    return "\n".join(out) + "\n"
