"""The swarm metrics (docs/swarm.md), recomputed from swarm logs exactly as
core/app/src/swarm_trial.cpp and core/app/src/campaign.cpp compute them.

- per follower k: error = estimate - truth per sample (yaw wrapped), convergence time per
  axis and last-window RMSE as the pair's (metrics.compute_metrics); the follower's t_conv
  is its slowest axis' (None unless all three converged); NEES e^T P^-1 e, mean over the
  samples with t > t_end - last_window;
- per trial: converged = every follower converged; t_conv_slowest = the slowest
  follower's (None unless all converged); rmse_pooled per axis = sqrt(mean over followers
  of rmse^2); nees_mean = mean over followers; min_distance = the closest any two robots
  came (horizontal); ranges = RANGE messages;
- the formation task (task.scenario formation): each follower's true distance to its slot (the
  reference of task.formation, then of the circle from task.circle_start on, turned by
  2 pi (k - 1) / (M - 1) about robot 0): per follower its RMSE over the last window, per trial
  the RMSE from t_conv_slowest on (None unless all converged) and the RMSE and largest over the
  last window (``tracking_*``; None without the task);
- per set-up: campaign.json's swarm aggregates (aggregate_swarm) and, beyond them, the
  same per follower.

Rows use the keys of the flattened ``obsloc sim --robots M --json`` object (summary.csv's
columns): ``t_conv_slowest``, ``rmse_pooled_x``, ``followers_1_t_conv_axis_psi``, ...
"""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from .metrics import AXES, MetricsParams, compute_metrics, percentile
from .swarm_logs import FollowerSeries, SwarmLog


def params_of(log: SwarmLog):
    """The log's metric parameters (its config's metrics section) and whether they came
    from it."""
    d = MetricsParams()
    m = log.cfg("metrics")
    if not isinstance(m, dict):
        return d, False
    return MetricsParams(float(m.get("position_threshold", d.position_threshold)),
                         float(m.get("yaw_threshold", d.yaw_threshold)),
                         float(m.get("last_window", d.last_window))), True


def nees(f: FollowerSeries) -> np.ndarray:
    """e^T P^-1 e per sample (NaN where P is singular)."""
    if f.err is None:
        raise ValueError("no truth")
    e = f.err
    out = np.full(len(e), np.nan)
    with np.errstate(all="ignore"):
        try:
            sol = np.linalg.solve(f.cov, e[:, :, None])[:, :, 0]
            out = np.einsum("ni,ni->n", e, sol)
        except np.linalg.LinAlgError:  # one singular P: sample by sample
            for i in range(len(e)):
                try:
                    out[i] = float(e[i] @ np.linalg.solve(f.cov[i], e[i]))
                except np.linalg.LinAlgError:
                    pass
    return out


def follower_metrics(log: SwarmLog, k: int, params: MetricsParams) -> Optional[Dict[str, Any]]:
    """{'t_conv_axis': [x, y, psi], 't_conv', 'rmse_last5': [x, y, psi], 'nees_mean'} of
    follower k, None without truth. Computed once per follower and parameters."""
    key = ("follower_metrics", k, params)
    if key not in log.cache:
        log.cache[key] = _follower_metrics(log, k, params)
    return log.cache[key]


def _follower_metrics(log: SwarmLog, k: int, params: MetricsParams):
    f = log.follower(k)
    if f.err is None or len(f.t) == 0:
        return None
    m = compute_metrics(f.t, f.err, params)
    tc = m["t_conv"]
    t_conv = max(tc) if all(v is not None for v in tc) else None
    n = nees(f)
    window = f.t > f.t[-1] - params.last_window
    nees_mean = float(np.sum(n[window])) / int(window.sum()) if window.any() else 0.0
    return {"t_conv_axis": tc, "t_conv": t_conv, "rmse_last5": m["rmse_last"],
            "nees_mean": nees_mean}


def min_distance(log: SwarmLog) -> Optional[float]:
    """The closest any two robots came (horizontal distance), from SWARM_GROUND_TRUTH."""
    if not log.has_truth:
        return None
    p = log.pose[:, :, :2]
    best = math.inf
    M = p.shape[1]
    for a in range(M):
        for b in range(a + 1, M):
            d = np.hypot(p[:, b, 0] - p[:, a, 0], p[:, b, 1] - p[:, a, 1])
            best = min(best, float(np.min(d)))
    return best


def slot_reference(task: Dict[str, Any], k: int, robots: int, t: np.ndarray) -> np.ndarray:
    """Follower k's slot at times t (n x 2), as control/src/task.cpp: the formation point,
    from circle_start on the circle [r cos t, r sin t], turned by 2 pi (k - 1) / (M - 1)."""
    fx, fy = (float(v) for v in task.get("formation", [1.0, 1.0]))
    r = float(task.get("circle_radius", 2.0))
    circle = t >= float(task.get("circle_start", 15.0))
    p = np.where(circle[:, None], np.column_stack([r * np.cos(t), r * np.sin(t)]),
                 np.array([fx, fy])[None, :])
    a = 2.0 * math.pi * (k - 1) / (robots - 1)
    if a == 0.0:
        return p
    c, s = math.cos(a), math.sin(a)
    return np.column_stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]])


def tracking(log: SwarmLog, params: MetricsParams,
             t_conv_slowest: Optional[float]) -> Optional[Dict[str, Any]]:
    """The formation figures of a log with truth: {'followers': {k: rmse over the last
    window}, 'rmse_after_convergence', 'rmse_last5', 'max_last5'}; None when the log's task
    is not the formation."""
    task = log.cfg("task")
    if not isinstance(task, dict) or task.get("scenario") != "formation" or not log.has_truth:
        return None
    per, after, last = {}, [], []
    for i, k in enumerate(log.followers):
        f = log.follower(k)
        d2 = np.sum((log.truth_rel[:, i, :2] - slot_reference(task, k, log.robots, f.t)) ** 2, axis=1)
        window = f.t > f.t[-1] - params.last_window
        per[k] = math.sqrt(float(np.mean(d2[window]))) if window.any() else None
        last.append(d2[window])
        if t_conv_slowest is not None:
            after.append(d2[f.t >= t_conv_slowest])
    last_all = np.concatenate(last) if last else np.zeros(0)
    after_all = np.concatenate(after) if after else np.zeros(0)
    return {"followers": per,
            "rmse_after_convergence": math.sqrt(float(np.mean(after_all))) if after_all.size else None,
            "rmse_last5": math.sqrt(float(np.mean(last_all))) if last_all.size else None,
            "max_last5": math.sqrt(float(np.max(last_all))) if last_all.size else None}


def trial_row(log: SwarmLog, params: MetricsParams) -> Dict[str, Any]:
    """The flattened ``sim --robots M --json`` numbers this log supports (the keys of
    summary.csv). Without truth only the set-up and the range count are there."""
    row: Dict[str, Any] = {"controller": log.controller, "trial": log.trial, "seed": log.seed,
                           "robots": log.robots, "estimator": log.estimator,
                           "range_pairs": log.range_pairs}
    fms = {k: follower_metrics(log, k, params) for k in log.followers}
    if all(m is not None for m in fms.values()):
        converged = all(m["t_conv"] is not None for m in fms.values())
        row["converged"] = converged
        row["t_conv_slowest"] = (max(m["t_conv"] for m in fms.values()) if converged
                                 else None)
        F = len(fms)
        for a, name in enumerate(AXES):
            sq = 0.0
            for m in fms.values():
                sq += m["rmse_last5"][a] * m["rmse_last5"][a]
            row[f"rmse_pooled_{name}"] = math.sqrt(sq / F)
        nm = 0.0
        for m in fms.values():  # the C++ order of operations
            nm += m["nees_mean"] / F
        row["nees_mean"] = nm
    md = min_distance(log)
    if md is not None:
        row["min_distance"] = md
    row["ranges"] = int(log.counts.get("RANGE", 0))
    tr = tracking(log, params, row.get("t_conv_slowest")) if "converged" in row else None
    if "converged" in row:
        for key in ("rmse_after_convergence", "rmse_last5", "max_last5"):
            row[f"tracking_{key}"] = tr[key] if tr else None
    for k, m in fms.items():
        if m is None:
            continue
        row[f"followers_{k}_t_conv"] = m["t_conv"]
        for a, name in enumerate(AXES):
            row[f"followers_{k}_t_conv_axis_{name}"] = m["t_conv_axis"][a]
        for a, name in enumerate(AXES):
            row[f"followers_{k}_rmse_last5_{name}"] = m["rmse_last5"][a]
        row[f"followers_{k}_nees_mean"] = m["nees_mean"]
        row[f"followers_{k}_tracking_rmse_last5"] = tr["followers"][k] if tr else None
    return row


def has_metrics(row: Dict[str, Any]) -> bool:
    return "converged" in row


def aggregate(rows: Sequence[Dict[str, Any]]) -> Dict[str, Any]:
    """campaign.json's swarm aggregates (aggregate_swarm in core/app/src/campaign.cpp)
    over the rows with metrics."""
    rows = [r for r in rows if has_metrics(r)]
    n = len(rows)
    t = [r["t_conv_slowest"] for r in rows if r["converged"]]
    agg: Dict[str, Any] = {"trials": n, "converged_all_followers": len(t)}
    agg["t_conv_slowest_mean"] = (sum(t) / len(t)) if t else None
    agg["t_conv_slowest_median"] = percentile(t, 0.5) if t else None
    agg["t_conv_slowest_max"] = max(t) if t else None
    agg["rmse_last5_pooled"] = {}
    for a in AXES:
        sq = 0.0
        for r in rows:
            sq += r[f"rmse_pooled_{a}"] ** 2
        agg["rmse_last5_pooled"][a] = math.sqrt(sq / n) if n else None
    s = 0.0
    for r in rows:
        s += r["nees_mean"]
    agg["nees_mean"] = s / n if n else None
    tracked = [r for r in rows if r.get("tracking_rmse_last5") is not None]
    sq = 0.0
    for r in tracked:
        sq += r["tracking_rmse_last5"] ** 2
    agg["tracking_rmse_last5_pooled"] = math.sqrt(sq / len(tracked)) if tracked else None
    agg["tracking_max_last5"] = max(r["tracking_max_last5"] for r in tracked) if tracked else None
    return agg


def follower_ids(rows: Sequence[Dict[str, Any]]) -> List[int]:
    ids = set()
    for r in rows:
        for key in r:
            if key.startswith("followers_") and key.endswith("_t_conv"):
                ids.add(int(key.split("_")[1]))
    return sorted(ids)


def follower_aggregates(rows: Sequence[Dict[str, Any]]) -> Dict[str, Dict[str, Any]]:
    """Per follower, over the trials: converged count, t_conv mean/median/max over the
    converged ones, pooled last-window RMSE per axis, mean NEES (not in campaign.json)."""
    rows = [r for r in rows if has_metrics(r)]
    out: Dict[str, Dict[str, Any]] = {}
    for k in follower_ids(rows):
        rs = [r for r in rows if f"followers_{k}_t_conv" in r]
        t = [r[f"followers_{k}_t_conv"] for r in rs if r[f"followers_{k}_t_conv"] is not None]
        d: Dict[str, Any] = {"trials": len(rs), "converged": len(t),
                             "t_conv_mean": (sum(t) / len(t)) if t else None,
                             "t_conv_median": percentile(t, 0.5) if t else None,
                             "t_conv_max": max(t) if t else None,
                             "never_converged_trials": [r["trial"] for r in rs
                                                        if r[f"followers_{k}_t_conv"] is None]}
        d["rmse_last5_pooled"] = {
            a: math.sqrt(sum(r[f"followers_{k}_rmse_last5_{a}"] ** 2 for r in rs) / len(rs))
            for a in AXES}
        d["nees_mean"] = sum(r[f"followers_{k}_nees_mean"] for r in rs) / len(rs)
        out[str(k)] = d
    return out
