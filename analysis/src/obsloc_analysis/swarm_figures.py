"""Figures of swarm trials (sim.robots M > 2).

As in figures.py every function returns a matplotlib Figure or raises MissingData; the
artists the tests look at carry a ``gid``: 'estimate', 'truth', 'band' (±3σ), 't_conv',
'error', 'threshold', 'joined', 'path_0', 'path_k', 'truth_at', 'estimate_at', 'ellipse',
'heading_0', 'robot0_at', 'slot_at', 'box_<set-up>', 'points', 'never'.
"""

from __future__ import annotations

import math
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Ellipse, Patch

from .figures import (AXIS_LABEL, AXIS_TEX, ERROR_LABEL, MissingData, _break_wraps,
                      _fig_legend, _figure, _yaw_axis, styled)
from .metrics import AXES, MetricsParams
from .swarm_logs import SwarmLog
from .swarm_metrics import follower_metrics, slot_reference

SIGMAS = 3.0
SETUP_COLORS = ["tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink",
                "tab:olive", "tab:cyan"]


def robot_color(r: int) -> str:
    """Robot 0 black; follower k the k-th colour of tab10 (skipping black's role)."""
    if r == 0:
        return "k"
    return f"C{(r - 1) % 10}"


def title_of(log: SwarmLog) -> str:
    parts = [f"{log.estimator} estimator", f"{log.range_pairs} pairs", f"M = {log.robots}",
             log.controller]
    if log.trial is not None and log.trial >= 0:
        parts.append(f"trial {log.trial}")
    if log.seed is not None:
        parts.append(f"seed {log.seed}")
    return ", ".join(parts)


def _joined_spans(t: np.ndarray, joined: np.ndarray) -> List[Tuple[float, float]]:
    """[start, end) time spans where `joined` holds."""
    spans = []
    j = np.asarray(joined, dtype=bool)
    if not j.any():
        return spans
    edges = np.flatnonzero(np.diff(np.concatenate([[False], j, [False]]).astype(int)))
    for a, b in zip(edges[::2], edges[1::2]):
        spans.append((float(t[a]), float(t[min(b, len(t) - 1)])))
    return spans


def _shade_joined(ax, spans, label: bool):
    for i, (a, b) in enumerate(spans):
        ax.axvspan(a, b, color="0.85", alpha=0.5, linewidth=0, zorder=0,
                   label="in the joint EKF" if (label and i == 0) else None, gid="joined")


def _conv_text(tc) -> str:
    return ", ".join(f"{AXIS_TEX[n]} {'never' if v is None else f'{v:.2f} s'}"
                     for n, v in zip(AXES, tc))


# ---------------------------------------------------------------------------------------
# One follower: estimate vs truth, and its error

@styled
def follower_states(log: SwarmLog, k: int, params: MetricsParams) -> Figure:
    """Follower k's estimate vs truth of x, y, psi (robot 0's frame) with ±3σ of P_k."""
    f = log.follower(k)
    if len(f.t) == 0:
        raise MissingData(f"{log.name}: follower {k} has no estimate at a truth time")
    sig = f.sigma()
    m = follower_metrics(log, k, params)
    spans = _joined_spans(f.t, f.joined)
    fig, axes = _figure(3, 1, (7.0, 6.0), sharex=True)
    c = robot_color(k)
    for a, name in enumerate(AXES):
        ax = axes[a]
        y = f.est[:, a]
        _shade_joined(ax, spans, a == 0)
        where = np.ones(len(f.t), dtype=bool)
        if name == "psi":
            jumps = np.flatnonzero(np.abs(np.diff(y)) > math.pi)
            where[jumps] = False
            where[jumps + 1] = False
        ax.fill_between(f.t, y - SIGMAS * sig[:, a], y + SIGMAS * sig[:, a], where=where,
                        color=c, alpha=0.22, linewidth=0, label="estimate ±3σ", gid="band")
        tt, yy = _break_wraps(f.t, y) if name == "psi" else (f.t, y)
        ax.plot(tt, yy, color=c, label="estimate", gid="estimate")
        if f.truth is not None:
            tg, yg = f.t, f.truth[:, a]
            tg, yg = _break_wraps(tg, yg) if name == "psi" else (tg, yg)
            ax.plot(tg, yg, color="k", linestyle="--", linewidth=1.0, label="ground truth",
                    gid="truth")
        if m is not None and m["t_conv_axis"][a] is not None:
            ax.axvline(m["t_conv_axis"][a], color="tab:red", linestyle=":", linewidth=1.0,
                       label="convergence time", gid="t_conv")
        ax.set_ylabel(AXIS_LABEL[name])
        if name == "psi":
            _yaw_axis(ax)
        else:
            span = float(np.nanmax(np.abs(y))) if len(y) else 1.0
            if f.truth is not None:
                span = max(span, float(np.nanmax(np.abs(f.truth[:, a]))))
            lim = max(1.0, 1.25 * span)
            ax.set_ylim(-lim, lim)
    axes[-1].set_xlabel("time [s]")
    _fig_legend(fig, axes, ncol=3)
    title = f"Follower {k} in robot 0's frame, estimate vs ground truth\n{title_of(log)}"
    if m is not None:
        title += f"\nconvergence time: {_conv_text(m['t_conv_axis'])}"
    elif f.truth is None:
        title += "\nno SWARM_GROUND_TRUTH in the log: estimate and ±3σ only"
    fig.suptitle(title)
    return fig


@styled
def follower_errors(log: SwarmLog, k: int, params: MetricsParams) -> Figure:
    """Follower k's error (estimate - truth, yaw wrapped) with its ±3σ envelope and the
    convergence thresholds."""
    f = log.follower(k)
    if f.err is None or len(f.t) == 0:
        raise MissingData(f"{log.name} has no SWARM_GROUND_TRUTH messages (the errors)")
    sig = f.sigma()
    m = follower_metrics(log, k, params)
    fig, axes = _figure(3, 1, (7.0, 6.0), sharex=True)
    c = robot_color(k)
    for a, name in enumerate(AXES):
        ax = axes[a]
        ax.fill_between(f.t, -SIGMAS * sig[:, a], SIGMAS * sig[:, a], color=c, alpha=0.2,
                        linewidth=0, label="±3σ of P", gid="band")
        t, y = (_break_wraps(f.t, f.err[:, a]) if name == "psi" else (f.t, f.err[:, a]))
        ax.plot(t, y, color=c, linewidth=1.0, label="error", gid="error")
        thr = params.thresholds()[a]
        for s in (1, -1):
            ax.axhline(s * thr, color="tab:red", linestyle="--", linewidth=1.0,
                       label="threshold" if s == 1 else None, gid="threshold")
        if m["t_conv_axis"][a] is not None:
            ax.axvline(m["t_conv_axis"][a], color="tab:red", linestyle=":", linewidth=1.0,
                       label="convergence time", gid="t_conv")
        ax.set_ylabel(ERROR_LABEL[name])
        if name == "psi":
            _yaw_axis(ax)
        else:
            e = np.abs(f.err[:, a])
            e = e[np.isfinite(e)]
            lim = max(2.0 * thr, 1.1 * float(e.max())) if len(e) else 1.0
            ax.set_ylim(-lim, lim)  # the whole error; the early ±3σ band may go beyond
        ax.set_title(f"RMSE last {params.last_window:g} s: {m['rmse_last5'][a]:.3g}"
                     f"{' rad' if name == 'psi' else ' m'}", loc="right", fontsize=9, pad=2)
    axes[-1].set_xlabel("time [s]")
    _fig_legend(fig, axes, ncol=4)
    tc = "never" if m["t_conv"] is None else f"{m['t_conv']:.2f} s"
    fig.suptitle(f"Follower {k}: estimation error (estimate − truth, yaw wrapped)\n"
                 f"{title_of(log)}\n"
                 f"convergence (slowest axis) {tc}; mean NEES last {params.last_window:g} s "
                 f"{m['nees_mean']:.3g} (3 if consistent)")
    return fig


# ---------------------------------------------------------------------------------------
# The swarm in the world frame

def instants(t_end: float, wanted: Sequence[float] = (1.0, 5.0)) -> List[float]:
    """The snapshot times: `wanted` within the trial, and its end."""
    out = [w for w in wanted if w < t_end - 1e-9]
    out.append(t_end)
    return out


_MARKERS = ["o", "s", "^", "D", "v", "P"]


def _ellipse(ax, center, P2, color):
    vals, vecs = np.linalg.eigh(0.5 * (P2 + P2.T))
    vals = np.clip(vals, 0.0, None)
    ang = math.degrees(math.atan2(vecs[1, 1], vecs[0, 1]))
    ax.add_patch(Ellipse(center, 2 * SIGMAS * math.sqrt(vals[1]), 2 * SIGMAS * math.sqrt(vals[0]),
                         angle=ang, fill=False, edgecolor=color, linewidth=0.8, alpha=0.8,
                         linestyle="-", gid="ellipse"))


def world_estimates(log: SwarmLog, k: int, idx_truth: int):
    """(world x, y of follower k's estimate, 2x2 world covariance) at truth sample
    idx_truth, through robot 0's true pose: p_0 + R(yaw_0) [x_0k, y_0k]; None if there is
    no estimate at that utime."""
    u = log.truth_utime[idx_truth]
    j = np.searchsorted(log.est_utime, u)
    if j >= len(log.est_utime) or log.est_utime[j] != u:
        return None
    i = log.followers.index(k)
    x0, y0, yaw0 = log.pose[idx_truth, 0, :3]
    c, s = math.cos(yaw0), math.sin(yaw0)
    R = np.array([[c, -s], [s, c]])
    p = np.array([x0, y0]) + R @ log.est[j, i, :2]
    return p, R @ log.cov[j, i, :2, :2] @ R.T


@styled
def world(log: SwarmLog, at: Optional[Sequence[float]] = None) -> Figure:
    """Every robot's true path in the world frame (robot 0 black), and at a few instants
    the followers' true positions (filled) and estimated positions (hollow, with their 3σ
    ellipse) put in the world with robot 0's true pose; with the formation task also each
    follower's slot then (a cross: robot 0's pose and the slot's reference)."""
    if not log.has_truth:
        raise MissingData(f"{log.name} has no SWARM_GROUND_TRUTH messages (the world poses)")
    t = log.world_times()
    snaps = instants(float(t[-1])) if at is None else [a for a in at if a <= t[-1] + 1e-9]
    fig, ax = _figure(1, 1, (7.0, 7.2))
    M = log.pose.shape[1]
    task = log.cfg("task")
    formation = isinstance(task, dict) and task.get("scenario") == "formation"
    for r in range(M):
        x, y, yaw = log.pose[:, r, 0], log.pose[:, r, 1], log.pose[:, r, 2]
        col = robot_color(r)
        ax.plot(x, y, color=col, linewidth=2.0 if r == 0 else 1.1,
                label="robot 0 (estimating)" if r == 0 else f"robot {r}", gid=f"path_{r}",
                zorder=2)
        ax.plot(x[0], y[0], marker="*" if r == 0 else ".", color=col,
                markersize=12 if r == 0 else 8, linestyle="", zorder=3)
        if r == 0:
            ax.quiver(x[0], y[0], math.cos(yaw[0]), math.sin(yaw[0]), color="k", width=0.005,
                      scale=18, zorder=4, gid="heading_0")
    handles, _ = ax.get_legend_handles_labels()
    for n, ts in enumerate(snaps):
        i = int(np.argmin(np.abs(t - ts)))
        mk = _MARKERS[n % len(_MARKERS)]
        x0, y0, yaw0 = log.pose[i, 0, :3]
        ax.plot([x0], [y0], marker=mk, color="k", markersize=8, linestyle="", zorder=5,
                gid="robot0_at")
        ax.quiver(x0, y0, math.cos(yaw0), math.sin(yaw0), color="k", width=0.004, scale=22,
                  alpha=0.7, zorder=4)
        for k in log.followers:
            col = robot_color(k)
            xt, yt = log.pose[i, k, :2]
            ax.plot([xt], [yt], marker=mk, color=col, markersize=8, linestyle="", zorder=5,
                    gid="truth_at")
            if formation:
                c0, s0 = math.cos(yaw0), math.sin(yaw0)
                sx, sy = slot_reference(task, k, M, np.array([t[i]]))[0]
                ax.plot([x0 + c0 * sx - s0 * sy], [y0 + s0 * sx + c0 * sy], marker="x", color=col,
                        markersize=9, markeredgewidth=2.0, linestyle="", zorder=6, gid="slot_at")
            we = world_estimates(log, k, i)
            if we is None:
                continue
            p, P2 = we
            ax.plot([p[0]], [p[1]], marker=mk, markerfacecolor="white", markeredgecolor=col,
                    markeredgewidth=1.5, markersize=8, linestyle="", zorder=6,
                    gid="estimate_at")
            ax.plot([xt, p[0]], [yt, p[1]], color=col, linewidth=0.7, linestyle=":", zorder=4)
            if np.all(np.isfinite(P2)) and SIGMAS * math.sqrt(max(P2[0, 0], P2[1, 1])) < 20:
                _ellipse(ax, p, P2, col)
        handles.append(Line2D([], [], marker=mk, color="gray", linestyle="",
                              label=f"t = {t[i]:.2f} s"))
    handles += [Line2D([], [], marker="o", color="gray", linestyle="", label="true (filled)"),
                Line2D([], [], marker="o", color="gray", markerfacecolor="white",
                       linestyle="", label="estimated, with 3σ ellipse (hollow)"),
                Line2D([], [], marker="*", color="k", linestyle="", markersize=10,
                       label="robot 0's start")]
    if formation:
        handles.append(Line2D([], [], marker="x", color="gray", linestyle="", markeredgewidth=2.0,
                              label="its formation slot then"))
    fig.legend(handles=handles, loc="outside lower center", ncol=4, fontsize=8, frameon=False)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("world x [m]")
    ax.set_ylabel("world y [m]")
    fig.suptitle(f"The swarm in the world frame\n{title_of(log)}\nfollowers' estimates placed "
                 "with robot 0's true pose: p₀ + R(yaw₀)·[x₀ₖ, y₀ₖ]")
    return fig


# ---------------------------------------------------------------------------------------
# Campaign: convergence time per follower and of the slowest

@styled
def convergence_time(rows_by_setup: Dict[str, List[dict]], t_end: float,
                     params: MetricsParams) -> Figure:
    """Box plots of each follower's convergence time (its slowest axis) and of the
    slowest follower's, per set-up; never-converged trials as a red 'x' above the trial
    end with their count."""
    from .swarm_metrics import follower_ids, has_metrics
    setups = {s: [r for r in rs if has_metrics(r)] for s, rs in rows_by_setup.items()}
    setups = {s: rs for s, rs in setups.items() if rs}
    if not setups:
        raise MissingData("no swarm trial with both SWARM_ESTIMATE and SWARM_GROUND_TRUTH")
    ids = sorted({k for rs in setups.values() for k in follower_ids(rs)})
    cats = [(f"follower {k}", f"followers_{k}_t_conv") for k in ids] + \
        [("slowest follower", "t_conv_slowest")]
    fig, ax = _figure(1, 1, (max(7.0, 1.1 * len(cats) * max(1, len(setups)) + 2.0), 5.0))
    n_s = len(setups)
    width = 0.7 / n_s
    rng = np.random.default_rng(0)
    top = t_end * 1.06
    handles = []
    for j, (s, rs) in enumerate(setups.items()):
        col = SETUP_COLORS[j % len(SETUP_COLORS)]
        for c, (_, key) in enumerate(cats):
            pos = c + (j - (n_s - 1) / 2) * width
            have = [r for r in rs if key in r or key == "t_conv_slowest"]
            vals = [r[key] for r in have if r.get(key) is not None]
            n_never = sum(1 for r in have if r.get(key) is None)
            if vals:
                bp = ax.boxplot([vals], positions=[pos], widths=width * 0.8, patch_artist=True,
                                showmeans=True, manage_ticks=False,
                                meanprops=dict(marker="^", markerfacecolor="white",
                                               markeredgecolor="k", markersize=5),
                                medianprops=dict(color="k"), flierprops=dict(marker=""))
                for b in bp["boxes"]:
                    b.set_facecolor(col)
                    b.set_alpha(0.55)
                    b.set_gid(f"box_{s}")
                jit = rng.uniform(-width * 0.25, width * 0.25, len(vals))
                ax.scatter(pos + jit, vals, s=10, color=col, edgecolor="k", linewidth=0.3,
                           zorder=3, gid="points")
            if n_never:
                ax.scatter([pos], [top], marker="x", s=60, color="tab:red", linewidth=2,
                           zorder=4, gid="never")
                ax.annotate(f"{n_never}", (pos, top), xytext=(0, 6), textcoords="offset points",
                            ha="center", va="bottom", color="tab:red", fontsize=9)
        n = len(rs)
        handles.append(Patch(facecolor=col, alpha=0.55, edgecolor="k",
                             label=f"{s} ({n} trial{'s' * (n > 1)})"))
    ax.axvline(len(cats) - 1.5, color="gray", linewidth=0.8)
    ax.axhline(t_end, color="gray", linestyle=":", linewidth=1.0)
    ax.text(len(cats) - 0.55, t_end, "trial end", ha="right", va="bottom", fontsize=8,
            color="gray")
    handles.append(Line2D([], [], marker="x", color="tab:red", linestyle="", markersize=7,
                          markeredgewidth=2, label="never converged (count)"))
    handles.append(Line2D([], [], marker="^", color="k", markerfacecolor="white",
                          linestyle="", label="mean"))
    ax.set_xticks(range(len(cats)))
    ax.set_xticklabels([c for c, _ in cats])
    ax.set_xlim(-0.55, len(cats) - 0.45)
    ax.set_ylim(-0.02 * t_end, t_end * 1.16)
    ax.set_ylabel("convergence time [s]")
    fig.legend(handles=handles, loc="outside lower center", ncol=2, frameon=False)
    ax.set_title(f"Convergence time per follower (its slowest axis; thresholds "
                 f"{params.position_threshold:g} m, {params.yaw_threshold:g} rad) and of the "
                 "slowest follower\nboxes over the converged trials", fontsize=9)
    return fig
