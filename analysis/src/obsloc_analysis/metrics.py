"""The paper's metrics (section 4.2), recomputed from logs exactly as core/src/metrics.cpp,
core/src/trial.cpp and core/src/campaign.cpp compute them.

- error = estimate - truth per sample (estimate and truth paired by utime), yaw error
  wrapped to [-pi, pi) as obsloc::wrap_angle; the samples include t = 0;
- convergence time per axis: the time of the first sample after the last one whose
  |error| is above the threshold (NaN counts as above); the first sample's time if none is;
  None (never converged) if the final sample is above it;
- post-convergence RMSE per axis over the samples with t > t_end - last_window;
- per-trial extras of ``obsloc sim --json`` (min distance, inputs, solve times, ...);
- per-controller aggregates of campaign.json (means over the converged trials, pooled RMSE).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .logs import LogContentWarning, TrialLog

AXES = ("x", "y", "psi")
K_PI = 3.14159265358979323846


@dataclass(frozen=True)
class MetricsParams:
    position_threshold: float = 0.5
    yaw_threshold: float = 0.25
    last_window: float = 5.0

    def thresholds(self) -> Tuple[float, float, float]:
        return (self.position_threshold, self.position_threshold, self.yaw_threshold)


def params_of(trial: TrialLog) -> Tuple[MetricsParams, bool]:
    """The trial's metric parameters (from its config_yaml) and whether they came from it."""
    d = MetricsParams()
    m = trial.cfg("metrics")
    if not isinstance(m, dict):
        return d, False
    return MetricsParams(float(m.get("position_threshold", d.position_threshold)),
                         float(m.get("yaw_threshold", d.yaw_threshold)),
                         float(m.get("last_window", d.last_window))), True


def wrap_angle(a) -> np.ndarray:
    """obsloc::wrap_angle, elementwise: to [-pi, pi)."""
    a = np.asarray(a, dtype=float)
    inside = (a >= -K_PI) & (a < K_PI)
    w = np.fmod(a + K_PI, 2.0 * K_PI)
    w = np.where(w < 0.0, w + 2.0 * K_PI, w)
    return np.where(inside, a, w - K_PI)


def percentile(values: Sequence[float], q: float) -> float:
    """Linear interpolation between order statistics at q (n - 1), as the C++ code."""
    v = sorted(values)
    if not v:
        return 0.0
    pos = q * (len(v) - 1)
    lo = int(math.floor(pos))
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (pos - lo) * (v[hi] - v[lo])


def _pair(a: np.ndarray, b: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Indices into a and b of their common utimes (first occurrence of each)."""
    _, ia, ib = np.intersect1d(a, b, assume_unique=False, return_indices=True)
    return ia, ib


@dataclass
class TrialErrors:
    t: np.ndarray          # s
    utime: np.ndarray
    err: np.ndarray        # (n, 3): estimate - truth, yaw wrapped
    est_index: np.ndarray  # rows of RELATIVE_ESTIMATE
    truth_index: np.ndarray


def trial_errors(trial: TrialLog) -> Optional[TrialErrors]:
    """Errors at the utimes where both an estimate and the truth were logged (computed
    once per trial)."""
    if "errors" not in trial.cache:
        trial.cache["errors"] = _trial_errors(trial)
    return trial.cache["errors"]


def _trial_errors(trial: TrialLog) -> Optional[TrialErrors]:
    est, gt = trial.get("RELATIVE_ESTIMATE"), trial.get("GROUND_TRUTH")
    if est is None or gt is None:
        return None
    if len(np.unique(est.utime)) != len(est.utime) or len(np.unique(gt.utime)) != len(gt.utime):
        warnings.warn(LogContentWarning(
            f"{trial.path}: repeated utimes in RELATIVE_ESTIMATE or GROUND_TRUTH; "
            "the first of each is used"))
    ie, ig = _pair(est.utime, gt.utime)
    if len(ie) == 0:
        return None
    n_unpaired = len(est.utime) + len(gt.utime) - 2 * len(ie)
    if n_unpaired > 2:  # a truncated log may leave the last message of one channel alone
        warnings.warn(LogContentWarning(
            f"{trial.path}: {n_unpaired} RELATIVE_ESTIMATE/GROUND_TRUTH messages have no "
            "partner at the same utime"))
    e = np.stack([est.x[ie] - gt.x[ig], est.y[ie] - gt.y[ig],
                  wrap_angle(est.psi[ie] - gt.psi[ig])], axis=1)
    u = est.utime[ie]
    return TrialErrors(t=trial.times(u), utime=u, err=e, est_index=ie, truth_index=ig)


def compute_metrics(times: np.ndarray, errors: np.ndarray,
                    params: MetricsParams) -> Dict[str, List[Optional[float]]]:
    """{'t_conv': [x, y, psi] (None = never converged), 'rmse_last': [x, y, psi]}."""
    times = np.asarray(times, dtype=float)
    errors = np.asarray(errors, dtype=float).reshape(-1, 3)
    if len(times) == 0:
        return {"t_conv": [None] * 3, "rmse_last": [float("nan")] * 3}
    t_end = times[-1]
    window = times > t_end - params.last_window
    t_conv: List[Optional[float]] = []
    rmse: List[float] = []
    for a, thr in enumerate(params.thresholds()):
        above = np.flatnonzero(~(np.abs(errors[:, a]) <= thr))  # NaN counts as above
        if len(above) == 0:
            t_conv.append(float(times[0]))
        elif above[-1] + 1 < len(times):
            t_conv.append(float(times[above[-1] + 1]))
        else:
            t_conv.append(None)
        w = errors[window, a]
        rmse.append(math.sqrt(float(np.sum(w * w)) / len(w)) if len(w) else float("nan"))
    return {"t_conv": t_conv, "rmse_last": rmse}


def trial_nees(trial: TrialLog, te: Optional[TrialErrors] = None) -> Optional[Tuple[np.ndarray, np.ndarray]]:
    """(t, NEES) with NEES = e^T P^-1 e, P the logged covariance."""
    te = te if te is not None else trial_errors(trial)
    if te is None:
        return None
    P = trial.series["RELATIVE_ESTIMATE"].cov()[te.est_index]
    e = te.err
    with np.errstate(all="ignore"):
        try:
            sol = np.linalg.solve(P, e[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            sol = np.einsum("nij,nj->ni", np.linalg.pinv(P), e)
    return te.t, np.einsum("ni,ni->n", e, sol)


def trial_metrics(trial: TrialLog, params: Optional[MetricsParams] = None) -> Dict[str, Any]:
    """The flattened ``sim --json`` numbers this log supports (keys as in summary.csv).

    A key is absent when the log lacks the channel it needs.
    """
    if params is None:
        params = params_of(trial)[0]
    out: Dict[str, Any] = {"controller": trial.controller, "trial": trial.trial,
                           "seed": trial.seed}
    te = trial_errors(trial)
    if te is not None:
        m = compute_metrics(te.t, te.err, params)
        for a, name in enumerate(AXES):
            out[f"t_conv_{name}"] = m["t_conv"][a]
        for a, name in enumerate(AXES):
            out[f"rmse_last5_{name}"] = m["rmse_last"][a]
        out["converged"] = all(v is not None for v in m["t_conv"])
    gt = trial.get("GROUND_TRUTH")
    if gt is not None:
        out["min_distance"] = float(np.min(np.sqrt(gt.x * gt.x + gt.y * gt.y)))
    cmd = trial.get("VELOCITY_COMMAND")
    if cmd is not None:
        out["max_abs_input"] = float(max(0.0, np.max(np.abs(
            np.stack([cmd.vix, cmd.viy, cmd.vjx, cmd.vjy])))))
    st = trial.get("CONTROLLER_STATUS")
    if st is not None:
        if trial.controller == "nmpc":
            s = st.solve_ms.tolist()
            out["solve_ms_median"] = percentile(s, 0.5)
            out["solve_ms_p99"] = percentile(s, 0.99)
            out["solve_ms_max"] = max(s)
        else:
            out["solve_ms_median"] = out["solve_ms_p99"] = out["solve_ms_max"] = None
        out["solver_failures"] = int(st.solver_failures[-1])
        out["iterations_mean"] = float(np.sum(st.iterations)) / len(st)
        for k in ("dynamics", "d_safe", "position"):
            out[f"max_violation_{k}"] = float(max(0.0, np.max(getattr(st, f"max_violation_{k}"))))
    ref = trial.get("FORMATION_REFERENCE")
    if ref is not None and gt is not None:
        ir, ig = _pair(ref.utime, gt.utime)
        t = trial.times(ref.utime[ir])
        e2 = (gt.x[ig] - ref.x[ir]) ** 2 + (gt.y[ig] - ref.y[ir]) ** 2
        start = trial.cfg("task.circle_start", 15.0)
        before = t < start
        out["tracking_rmse_before"] = (math.sqrt(float(np.sum(e2[before])) / before.sum())
                                       if before.any() else None)
        out["tracking_rmse_after"] = (math.sqrt(float(np.sum(e2[~before])) / (~before).sum())
                                      if (~before).any() else None)
    elif trial.cfg("task.scenario") is not None:
        out["tracking_rmse_before"] = out["tracking_rmse_after"] = None
    return out


def window_errors(trial: TrialLog, params: MetricsParams,
                  te: Optional[TrialErrors] = None) -> Optional[np.ndarray]:
    """(n, 3) errors of the post-convergence window (t > t_end - last_window)."""
    te = te if te is not None else trial_errors(trial)
    if te is None or len(te.t) == 0:
        return None
    return te.err[te.t > te.t[-1] - params.last_window]


def aggregate(rows: List[Dict[str, Any]]) -> Dict[str, Any]:
    """Per-controller aggregates, as campaign.json's (core/src/campaign.cpp)."""
    agg: Dict[str, Any] = {"trials": len(rows),
                           "converged_all_axes": sum(1 for r in rows if r.get("converged"))}
    for a in AXES:
        t = [r[f"t_conv_{a}"] for r in rows if r.get(f"t_conv_{a}") is not None]
        never = sum(1 for r in rows if r.get(f"t_conv_{a}") is None)
        sq = sum(r[f"rmse_last5_{a}"] ** 2 for r in rows if f"rmse_last5_{a}" in r)
        agg[a] = {
            "t_conv_mean": (sum(t) / len(t)) if t else None,
            "t_conv_median": percentile(t, 0.5) if t else None,
            "t_conv_max": max(t) if t else None,
            "never_converged": never,
            "rmse_last5_pooled": math.sqrt(sq / len(rows)) if rows else None,
        }
    med = [r["solve_ms_median"] for r in rows if r.get("solve_ms_median") is not None]
    p99 = [r["solve_ms_p99"] for r in rows if r.get("solve_ms_p99") is not None]
    mx = [r["solve_ms_max"] for r in rows if r.get("solve_ms_max") is not None]
    agg["solve_ms"] = {"median_of_trial_medians": percentile(med, 0.5) if med else None,
                       "max_of_trial_p99": max(p99) if p99 else None,
                       "max": max(mx) if mx else None}
    agg["solver_failures"] = sum(int(r.get("solver_failures") or 0) for r in rows)
    return agg
