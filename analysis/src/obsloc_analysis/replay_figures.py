"""The figures of one long recording replayed by ``obsloc replay`` (docs/replay.md), drawn
from its ``estimates.csv`` instead of a campaign's box plots:

- ``replay_errors``: the error of x, y and psi over time with the +-2 sigma of the
  estimate's covariance, the range outages shaded, lines broken where the recording has no
  rows (never bridged), the lock-on time marked;
- ``replay_nees``: the NEES over time (log scale) with its 95 % chi-square band (3 dof) and a
  running mean;
- ``replay_residuals``: the range residuals (innovations) with +-2 sqrt(S), gated ranges
  marked.

Every function returns a matplotlib Figure or raises figures.MissingData. Artists the tests
count carry a ``gid``: 'error', 'sigma2', 'outage', 'lock_on', 'nees', 'nees_mean',
'chi2_band', 'residual', 'gated', 'residual_band'.
"""

from __future__ import annotations

import math
from typing import List, Optional, Sequence, Tuple

import numpy as np
from matplotlib.figure import Figure

from .figures import AXIS_TEX, MissingData, _figure, _fig_legend, gaps, styled, unbridged

FIGURES = ("replay_errors", "replay_nees", "replay_residuals")


def outages(t: np.ndarray, utime: np.ndarray, has_range: np.ndarray,
            stale_s: float) -> List[Tuple[float, float]]:
    """(start, end) in the rows' time t of every stretch longer than `stale_s` without a
    range: from the last range (or the first row) to the next range (or the last row)."""
    out: List[Tuple[float, float]] = []
    if len(t) == 0:
        return out
    marks = np.flatnonzero(has_range)
    prev = 0
    for k in list(marks) + [len(t) - 1]:
        if (utime[k] - utime[prev]) * 1e-6 > stale_s:
            out.append((float(t[prev]), float(t[k])))
        prev = k
    return out


def _shade(ax, spans: Sequence[Tuple[float, float]], label: bool):
    for n, (a, b) in enumerate(spans):
        ax.axvspan(a, b, color="tab:red", alpha=0.12, lw=0, gid="outage",
                   label="no range (outage)" if (label and n == 0) else None)


@styled
def errors(run, params) -> Figure:
    """Error of x, y, psi with +-2 sigma over the whole recording."""
    if not run.has_truth:
        raise MissingData(f"{run.csv_path.name} has no truth columns (the recording has no "
                          "ground truth)")
    e = run.col
    fig, axes = _figure(3, 1, size=(8.0, 6.5), sharex=True)
    spans = run.outages()
    thr = params.thresholds()
    for i, (a, ax) in enumerate(zip(("x", "y", "psi"), axes)):
        err = e[f"err_{a}"]
        var = e[{"x": "P_xx", "y": "P_yy", "psi": "P_psipsi"}[a]]
        sig2 = 2.0 * np.sqrt(np.maximum(var, 0.0))
        at = gaps(e["t"])
        if a == "psi":  # and at each wrap of the yaw error, no vertical stroke
            at = np.union1d(at, np.flatnonzero(np.abs(np.diff(err)) > math.pi) + 1).astype(int)
        t, y, s = unbridged(e["t"], err, sig2, at=at)
        _shade(ax, spans, i == 0)
        ax.fill_between(t, -s, s, color="tab:blue", alpha=0.2, lw=0, gid="sigma2",
                        label="±2σ of P" if i == 0 else None)
        ax.plot(t, y, color="black", lw=0.6, gid="error", label="error" if i == 0 else None)
        ax.axhline(thr[i], color="tab:gray", ls=":", lw=0.8)
        ax.axhline(-thr[i], color="tab:gray", ls=":", lw=0.8,
                   label="threshold" if i == 0 else None)
        lim = max(3.0 * thr[i], 1.2 * float(np.nanpercentile(np.abs(err), 99)))
        ax.set_ylim(-lim, lim)
        ax.set_ylabel(f"{AXIS_TEX[a]} error [{'rad' if a == 'psi' else 'm'}]")
        if run.lock_on is not None:
            ax.axvline(run.lock_on, color="tab:green", lw=1.0, gid="lock_on",
                       label="lock-on" if i == 0 else None)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{run.title()}: error and ±2σ over time")
    _fig_legend(fig, axes, ncol=5)
    return fig


def running_mean(t: np.ndarray, v: np.ndarray, window: float) -> np.ndarray:
    """Mean of v over the rows with t in (t_k - window, t_k]."""
    c = np.concatenate([[0.0], np.cumsum(v)])
    lo = np.searchsorted(t, t - window, side="right")
    n = np.arange(1, len(t) + 1) - lo
    return (c[1:] - c[lo]) / np.maximum(n, 1)


@styled
def nees(run, window: float = 30.0) -> Figure:
    """NEES over time with the 95 % band of one 3-dof NEES, and its running mean."""
    if not run.has_truth:
        raise MissingData(f"{run.csv_path.name} has no truth columns (no NEES)")
    e = run.col
    ok = np.isfinite(e["nees"])
    if not ok.any():
        raise MissingData(f"{run.csv_path.name}: no NEES value (no positive definite covariance)")
    t, v = e["t"][ok], e["nees"][ok]
    lo, hi = run.nees_band
    fig, ax = _figure(1, 1, size=(8.0, 3.6))
    _shade(ax, run.outages(), True)
    tt, vv = unbridged(t, v)
    ax.plot(tt, vv, color="tab:blue", lw=0.4, alpha=0.5, gid="nees", label="NEES")
    tm, m = unbridged(t, running_mean(t, v, window))
    ax.plot(tm, m, color="black", lw=1.2, gid="nees_mean", label=f"running mean ({window:g} s)")
    ax.axhspan(lo, hi, color="tab:green", alpha=0.12, gid="chi2_band",
               label=f"95 % band, 3 dof [{lo:.3f}, {hi:.2f}]")
    ax.axhline(3.0, color="tab:green", lw=0.8, ls="--", label="E[NEES] = 3")
    if run.lock_on is not None:
        ax.axvline(run.lock_on, color="tab:green", lw=1.0, gid="lock_on", label="lock-on")
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("NEES")
    inside = np.mean((v >= lo) & (v <= hi))
    ax.set_title(f"{run.title()}: NEES, mean {np.mean(v):.3g}, {100 * inside:.1f} % inside the band")
    _fig_legend(fig, [ax], ncol=3)
    return fig


@styled
def residuals(run) -> Figure:
    """Range innovations with +-2 sqrt(S); gated ranges marked."""
    e = run.col
    fused = np.isfinite(e["innovation"])
    if not fused.any():
        raise MissingData(f"{run.csv_path.name}: no fused range (no innovation)")
    t, r, s = e["t"][fused], e["innovation"][fused], e["innovation_var"][fused]
    gated = e["range_gated"][fused] > 0.5
    fig, ax = _figure(1, 1, size=(8.0, 3.6))
    _shade(ax, run.outages(), True)
    b = 2.0 * np.sqrt(np.maximum(s, 0.0))
    tb, bb = unbridged(t, b, at=gaps_of(t, run.col["t"]))
    ax.plot(tb, bb, color="tab:gray", lw=0.7, gid="residual_band", label="±2√S")
    ax.plot(tb, -bb, color="tab:gray", lw=0.7)
    ax.plot(t[~gated], r[~gated], ".", ms=1.5, color="tab:blue", gid="residual",
            label="innovation (fused)")
    if gated.any():
        ax.plot(t[gated], r[gated], "x", ms=3, color="tab:red", gid="gated",
                label=f"gated ({int(gated.sum())})")
    lim = max(float(np.nanpercentile(np.abs(r), 99.5)), float(np.nanmax(b))) * 1.2
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("range residual [m]")
    ax.set_title(f"{run.title()}: range residuals ({len(r)} ranges)")
    _fig_legend(fig, [ax], ncol=4)
    return fig


def gaps_of(t_sub: np.ndarray, t_all: np.ndarray) -> np.ndarray:
    """Where the subsequence t_sub of t_all skips a gap of t_all (rows missing) or a range
    silence: indices into t_sub at which to break a line."""
    if len(t_sub) < 2:
        return np.array([], dtype=int)
    d = np.diff(t_sub)
    med = float(np.median(d))
    return np.flatnonzero(d > max(5.0 * med, 0.5)) + 1
