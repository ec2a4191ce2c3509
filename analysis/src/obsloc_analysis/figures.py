"""The paper's figures (2-10) and three more (NEES, observability, solve time).

Every function builds and returns a matplotlib Figure (no pyplot, no global state, Agg
when saved) or raises MissingData naming what the input lacks. Artists the tests count
carry a ``gid``: 'estimate', 'truth', 'band', 'reference', 'trial', 'threshold', 'input',
'median', 'mean_nees', 'chi2_band', 'never', 'robot_i', 'robot_j', ...
"""

from __future__ import annotations

import math
import os
import tempfile
import warnings
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from .logs import TrialLog  # noqa: E402
from .metrics import (AXES, MetricsParams, compute_metrics, percentile,  # noqa: E402
                      trial_errors)
from .stats import nees_band  # noqa: E402

STYLE = {
    "font.size": 10,
    "axes.titlesize": 10,
    "axes.labelsize": 10,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "legend.fontsize": 9,
    "figure.titlesize": 11,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.2,
    "savefig.dpi": 150,
}
COLORS = {"nmpc": "tab:blue", "random": "tab:green"}
_EXTRA_COLORS = ["tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:gray"]
AXIS_LABEL = {"x": "x [m]", "y": "y [m]", "psi": "ψ [rad]"}
ERROR_LABEL = {"x": "x error [m]", "y": "y error [m]", "psi": "ψ error [rad]"}
AXIS_TEX = {"x": "x", "y": "y", "psi": "ψ"}


class MissingData(Exception):
    """The input lacks what a figure needs (the message says what)."""


def color(controller: str) -> str:
    if controller in COLORS:
        return COLORS[controller]
    return _EXTRA_COLORS[sum(map(ord, controller)) % len(_EXTRA_COLORS)]


def _figure(nrows=1, ncols=1, size=(7.0, 5.0), sharex=False, squeeze=True):
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=size, layout="constrained")
        axes = fig.subplots(nrows, ncols, sharex=sharex, squeeze=squeeze)
    return fig, axes


def styled(fn):
    """Runs a figure builder under the package style (font sizes, grid)."""
    def wrapper(*args, **kwargs):
        with matplotlib.rc_context(STYLE):
            return fn(*args, **kwargs)
    wrapper.__name__ = fn.__name__
    wrapper.__doc__ = fn.__doc__
    return wrapper


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_atomically(path, write: Callable[[Any], None], binary: bool = True) -> None:
    """Writes a file whole or not at all: ``write(f)`` fills a temporary file in the same
    directory, renamed to ``path`` once closed. On any failure (a full disk) the temporary
    file is removed and the OSError names ``path`` (a failed write names no file itself)."""
    path = os.fspath(path)
    d, name = os.path.split(path)
    fd, tmp = tempfile.mkstemp(dir=d or ".", prefix=f".{name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb" if binary else "w", **({} if binary else {"encoding": "utf-8"})) as f:
            write(f)
        os.chmod(tmp, 0o666 & ~_umask())  # as open() would have made it
        os.replace(tmp, path)
    except BaseException as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(e, OSError) and e.filename is None:
            raise OSError(e.errno, e.strerror or str(e), path) from e
        raise


def save(fig: Figure, stem_path, formats: Sequence[str] = ("png", "pdf")) -> List[str]:
    """Writes the figure in each format; each file whole or not at all (write_atomically)."""
    out = []
    with matplotlib.rc_context(STYLE):
        for fmt in formats:
            p = f"{stem_path}.{fmt}"
            write_atomically(p, lambda f, fmt=fmt: fig.savefig(f, format=fmt))
            out.append(p)
    return out


def gaps(t: np.ndarray, factor: float = 5.0) -> np.ndarray:
    """Indices i where a series has no samples between t[i-1] and t[i] (an interval more
    than `factor` times the median interval, and more than 0.1 s): an estimator or recording
    outage, drawn as a break, not bridged by a line or a band."""
    if len(t) < 3:
        return np.array([], dtype=int)
    d = np.diff(t)
    med = float(np.median(d))
    return np.flatnonzero(d > max(factor * med, 0.1)) + 1


def unbridged(t: np.ndarray, *ys: np.ndarray, at: Optional[np.ndarray] = None):
    """t and ys with NaN inserted at the gaps, so that no line crosses a stretch without rows."""
    idx = gaps(t) if at is None else at
    if len(idx) == 0:
        return (t, *ys)
    return (np.insert(t.astype(float), idx, np.nan),
            *(np.insert(y.astype(float), idx, np.nan) for y in ys))


def _break_wraps(t: np.ndarray, y: np.ndarray, jump: float = math.pi):
    """Inserts NaN where a wrapped angle jumps by more than `jump`, so lines do not
    draw a vertical stroke across the plot at each wrap."""
    if len(y) < 2:
        return t, y
    idx = np.flatnonzero(np.abs(np.diff(y)) > jump) + 1
    if len(idx) == 0:
        return t, y
    return np.insert(t.astype(float), idx, np.nan), np.insert(y.astype(float), idx, np.nan)


def _yaw_axis(ax):
    ax.set_ylim(-math.pi * 1.08, math.pi * 1.08)
    ax.set_yticks([-math.pi, -math.pi / 2, 0, math.pi / 2, math.pi])
    ax.set_yticklabels(["-π", "-π/2", "0", "π/2", "π"])


def _fig_legend(fig, axes, ncol=4):
    """One legend above all subplots with the distinct labels of all of them."""
    seen = {}
    for ax in np.ravel(axes):
        for h, l in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(l, h)
    if seen:
        fig.legend(list(seen.values()), list(seen), loc="outside lower center", ncol=ncol,
                   frameon=False)


def _trial_title(trial: TrialLog) -> str:
    parts = [trial.controller]
    if trial.trial is not None and trial.trial >= 0:
        parts.append(f"trial {trial.trial}")
    if trial.seed is not None:
        parts.append(f"seed {trial.seed}")
    return ", ".join(parts)


def _need(trial: TrialLog, channel: str, what: str):
    s = trial.get(channel)
    if s is None:
        raise MissingData(f"{trial.path.name} has no {channel} messages ({what})")
    return s


# ---------------------------------------------------------------------------------------
# Fig. 2/3: estimate vs truth with +-2 sigma

@styled
def states(trial: TrialLog, params: MetricsParams) -> Figure:
    """Estimate vs truth of x, y, psi over time, with the +-2 sigma band of P."""
    est = _need(trial, "RELATIVE_ESTIMATE", "the estimate")
    gt = trial.get("GROUND_TRUTH")
    t = trial.times(est.utime)
    sig = np.sqrt(np.clip(np.stack([est.P00, est.P11, est.P22], axis=1), 0.0, None))
    conv = None
    if gt is not None:
        te = trial_errors(trial)
        if te is not None:
            conv = compute_metrics(te.t, te.err, params)["t_conv"]
    fig, axes = _figure(3, 1, (7.0, 6.0), sharex=True)
    c = color(trial.controller)
    for a, name in enumerate(AXES):
        ax = axes[a]
        y = getattr(est, name)
        lo, hi = y - 2 * sig[:, a], y + 2 * sig[:, a]
        where = np.ones(len(t), dtype=bool)
        if name == "psi":
            jumps = np.flatnonzero(np.abs(np.diff(y)) > math.pi)
            where[jumps] = False
            where[jumps + 1] = False
        # An estimator outage (no estimates for a while): a break in the line and the band.
        tb, lob, hib, wb = t, lo, hi, where
        outage = gaps(t)
        if len(outage):
            tb, lob, hib = unbridged(t, lo, hi, at=outage)
            wb = np.insert(where, outage, False)
        ax.fill_between(tb, lob, hib, where=wb, color=c, alpha=0.22, linewidth=0,
                        label="estimate ±2σ", gid="band")
        tt, yy = unbridged(t, y, at=outage)
        if name == "psi":
            tt, yy = _break_wraps(tt, yy)
        ax.plot(tt, yy, color=c, label="EKF estimate", gid="estimate")
        if gt is not None:
            tg = trial.times(gt.utime)
            yg = getattr(gt, name)
            tg, yg = _break_wraps(tg, yg) if name == "psi" else (tg, yg)
            ax.plot(tg, yg, color="k", linestyle="--", linewidth=1.0, label="ground truth",
                    gid="truth")
        if conv is not None and conv[a] is not None:
            ax.axvline(conv[a], color="tab:red", linestyle=":", linewidth=1.0,
                       label="convergence time", gid="t_conv")
        ax.set_ylabel(AXIS_LABEL[name])
        if name == "psi":
            _yaw_axis(ax)
        else:
            span = np.nanmax(np.abs(y)) if len(y) else 1.0
            if gt is not None:
                span = max(span, float(np.nanmax(np.abs(getattr(gt, name)))))
            lim = max(1.0, 1.25 * span)
            ax.set_ylim(-lim, lim)
    axes[-1].set_xlabel("time [s]")
    _fig_legend(fig, axes, ncol=4)
    title = f"EKF estimate vs ground truth: {_trial_title(trial)}"
    if gt is None:
        title = (f"EKF estimate: {_trial_title(trial)}\n"
                 "no GROUND_TRUTH in the log: estimate and ±2σ only")
    elif conv is not None:
        txt = ", ".join(f"{AXIS_TEX[n]} {'never' if v is None else f'{v:.2f} s'}"
                        for n, v in zip(AXES, conv))
        title += f"\nconvergence time: {txt}"
    fig.suptitle(title)
    return fig


# ---------------------------------------------------------------------------------------
# Fig. 4/5: errors of all trials

@styled
def errors(trials: Sequence[TrialLog], params: MetricsParams, controller: str) -> Figure:
    """Estimation errors of every trial over time (yaw wrapped), thresholds dashed."""
    data = [(tr, trial_errors(tr)) for tr in trials]
    data = [(tr, te) for tr, te in data if te is not None]
    if not data:
        raise MissingData(f"no {controller} trial has both RELATIVE_ESTIMATE and GROUND_TRUTH")
    fig, axes = _figure(3, 1, (7.0, 6.0), sharex=True)
    cmap = matplotlib.colormaps["viridis"]
    never = [0, 0, 0]
    for i, (tr, te) in enumerate(data):
        col = cmap(0.85 * i / max(1, len(data) - 1)) if len(data) > 1 else color(controller)
        m = compute_metrics(te.t, te.err, params)["t_conv"]
        for a, name in enumerate(AXES):
            never[a] += m[a] is None
            t, y = unbridged(te.t, te.err[:, a])  # an estimator outage: a break
            if name == "psi":
                t, y = _break_wraps(t, y)
            axes[a].plot(t, y, color=col, linewidth=0.8, alpha=0.8, gid="trial")
    for a, name in enumerate(AXES):
        thr = params.thresholds()[a]
        for s in (1, -1):
            axes[a].axhline(s * thr, color="tab:red", linestyle="--", linewidth=1.0,
                            label="threshold" if s == 1 else None, gid="threshold")
        axes[a].set_ylabel(ERROR_LABEL[name])
        if name == "psi":
            _yaw_axis(axes[a])
        axes[a].set_title(f"never converged: {never[a]} of {len(data)}", loc="right",
                          fontsize=9, pad=2)
    axes[-1].set_xlabel("time [s]")
    fig.legend(handles=[Line2D([], [], color="gray", linewidth=0.8,
                               label=f"one line per trial ({len(data)})"),
                        Line2D([], [], color="tab:red", linestyle="--",
                               label="convergence threshold")],
               loc="outside lower center", ncol=2, frameon=False)
    fig.suptitle(f"Estimation errors (estimate − truth, yaw wrapped), {controller} controller, "
                 f"{len(data)} trial{'s' * (len(data) > 1)}")
    return fig


# ---------------------------------------------------------------------------------------
# Fig. 6: convergence time box plots

@styled
def convergence_time(rows_by_ctrl: Dict[str, List[dict]], t_end: float,
                     params: MetricsParams) -> Figure:
    """Box plots of convergence time per axis and controller; never-converged trials are
    drawn as an 'x' above the trial end with their count."""
    ctrls = [c for c, rows in rows_by_ctrl.items() if rows]
    if not ctrls:
        raise MissingData("no trial with both RELATIVE_ESTIMATE and GROUND_TRUTH")
    fig, ax = _figure(1, 1, (7.0, 5.0))
    width = 0.7 / len(ctrls)
    rng = np.random.default_rng(0)
    top = t_end * 1.06
    handles = []
    for j, c in enumerate(ctrls):
        col = color(c)
        for a, name in enumerate(AXES):
            pos = a + (j - (len(ctrls) - 1) / 2) * width
            vals = [r[f"t_conv_{name}"] for r in rows_by_ctrl[c]
                    if r.get(f"t_conv_{name}") is not None]
            n_never = sum(1 for r in rows_by_ctrl[c] if r.get(f"t_conv_{name}") is None)
            if vals:
                bp = ax.boxplot([vals], positions=[pos], widths=width * 0.8, patch_artist=True,
                                showmeans=True, manage_ticks=False,
                                meanprops=dict(marker="^", markerfacecolor="white",
                                               markeredgecolor="k", markersize=5),
                                medianprops=dict(color="k"), flierprops=dict(marker=""))
                for b in bp["boxes"]:
                    b.set_facecolor(col)
                    b.set_alpha(0.55)
                    b.set_gid(f"box_{c}")
                jit = rng.uniform(-width * 0.25, width * 0.25, len(vals))
                ax.scatter(pos + jit, vals, s=10, color=col, edgecolor="k", linewidth=0.3,
                           zorder=3, gid="points")
            if n_never:
                ax.scatter([pos], [top], marker="x", s=60, color="tab:red", linewidth=2,
                           zorder=4, gid="never")
                ax.annotate(f"{n_never}", (pos, top), xytext=(0, 6), textcoords="offset points",
                            ha="center", va="bottom", color="tab:red", fontsize=9)
        n = len(rows_by_ctrl[c])
        handles.append(Patch(facecolor=col, alpha=0.55, edgecolor="k",
                             label=f"{c} ({n} trial{'s' * (n > 1)})"))
    ax.axhline(t_end, color="gray", linestyle=":", linewidth=1.0)
    ax.text(2.45, t_end, "trial end", ha="right", va="bottom", fontsize=8, color="gray")
    handles.append(Line2D([], [], marker="x", color="tab:red", linestyle="", markersize=7,
                          markeredgewidth=2, label="never converged (count)"))
    handles.append(Line2D([], [], marker="^", color="k", markerfacecolor="white",
                          linestyle="", label="mean"))
    ax.set_xticks(range(3))
    ax.set_xticklabels(["x", "y", "ψ"])
    ax.set_xlim(-0.55, 2.55)
    ax.set_ylim(-0.02 * t_end, t_end * 1.16)
    ax.set_xlabel("axis")
    ax.set_ylabel("convergence time [s]")
    fig.legend(handles=handles, loc="outside lower center", ncol=2, frameon=False)
    ax.set_title(f"Convergence time per axis (thresholds {params.position_threshold:g} m, "
                 f"{params.yaw_threshold:g} rad; boxes over the converged trials)")
    return fig


# ---------------------------------------------------------------------------------------
# Fig. 7: post-convergence error distributions

@styled
def post_convergence_error(win_by_ctrl: Dict[str, List[np.ndarray]], params: MetricsParams,
                           converged_by_ctrl: Optional[Dict[str, List[Sequence[bool]]]] = None
                           ) -> Figure:
    """Histograms of the x and y errors in the last `last_window` seconds of every trial.

    The x range is set by the trials converged on that axis (converged_by_ctrl, parallel
    to win_by_ctrl); samples beyond it (diverged trials) are counted in the legend."""
    pooled = {c: np.concatenate(ws, axis=0) for c, ws in win_by_ctrl.items() if ws}
    if not pooled:
        raise MissingData("no trial with both RELATIVE_ESTIMATE and GROUND_TRUTH")
    fig, axes = _figure(1, 2, (7.0, 4.4))
    for a, name in enumerate(("x", "y")):
        ax = axes[a]
        conv = []
        for c, ws in win_by_ctrl.items():
            flags = (converged_by_ctrl or {}).get(c)
            for i, w in enumerate(ws):
                if flags is None or flags[i][a]:
                    conv.append(w[:, a])
        ref = np.concatenate(conv) if conv else np.concatenate([p[:, a] for p in pooled.values()])
        ref = ref[np.isfinite(ref)]
        lim = max(0.3, 1.1 * float(np.percentile(np.abs(ref), 99.5))) if len(ref) else 1.0
        bins = np.linspace(-lim, lim, 61)
        for c, p in pooled.items():
            v = p[:, a]
            inside = np.abs(v) <= lim
            n_out = int(np.sum(~inside))
            rmse = math.sqrt(float(np.mean(v * v))) if len(v) else float("nan")
            label = f"{c}: n={len(v)}, RMSE {rmse:.3g} m"
            if n_out:
                label += f"\n  {n_out} beyond ±{lim:.2f} m, not drawn"
            ax.hist(v[inside], bins=bins, histtype="stepfilled", alpha=0.45,
                    color=color(c), edgecolor=color(c), label=label, gid=f"hist_{c}")
        ax.set_xlabel(f"{name} error [m]")
        ax.set_ylabel("samples")
        ax.set_xlim(-lim, lim)
        ax.legend(loc="upper left", fontsize=8, framealpha=0.9)
    fig.suptitle(f"Position errors in the last {params.last_window:g} s of every trial "
                 "(all trials; RMSE over all samples)")
    return fig


# ---------------------------------------------------------------------------------------
# Fig. 8: NMPC velocity inputs

@styled
def inputs(trial: TrialLog, v_max: Optional[float] = None) -> Figure:
    """The four horizontal velocity inputs of one trial (held over each step)."""
    cmd = _need(trial, "VELOCITY_COMMAND", "the velocity inputs")
    t = trial.times(cmd.utime)
    fig, axes = _figure(4, 1, (7.0, 6.5), sharex=True)
    chans = [("vix", "$v_i^x$ [m/s]"), ("viy", "$v_i^y$ [m/s]"),
             ("vjx", "$v_j^x$ [m/s]"), ("vjy", "$v_j^y$ [m/s]")]
    for ax, (key, label) in zip(axes, chans):
        ax.step(t, getattr(cmd, key), where="post", color=color(trial.controller),
                linewidth=1.0, label=label.split(" ")[0], gid="input")
        if v_max:
            for s in (1, -1):
                ax.axhline(s * v_max, color="gray", linestyle="--", linewidth=0.9,
                           label="bound" if s == 1 else None, gid="limit")
            ax.set_ylim(-1.15 * v_max, 1.15 * v_max)
        ax.set_ylabel(label)
    axes[0].legend(handles=[Line2D([], [], color=color(trial.controller), label="command"),
                            Line2D([], [], color="gray", linestyle="--",
                                   label=f"±{v_max:g} m/s bound" if v_max else "bound")],
                   loc="upper right", ncol=2, fontsize=8)
    axes[-1].set_xlabel("time [s]")
    r = max(float(np.max(np.abs(cmd.ri))), float(np.max(np.abs(cmd.rj))))
    note = f"; yaw rates (not shown) max |r| = {r:.3g} rad/s" if r > 0 else "; yaw rates zero"
    fig.suptitle(f"Velocity inputs ({_trial_title(trial)}){note}")
    return fig


# ---------------------------------------------------------------------------------------
# Fig. 9/10: formation scenario

@styled
def formation_states(trial: TrialLog, circle_start: Optional[float] = None) -> Figure:
    """Estimate vs truth vs task reference of x, y (and psi: estimate vs truth)."""
    ref = _need(trial, "FORMATION_REFERENCE", "the formation reference")
    est = _need(trial, "RELATIVE_ESTIMATE", "the estimate")
    gt = trial.get("GROUND_TRUTH")
    fig, axes = _figure(3, 1, (7.0, 6.0), sharex=True)
    c = color(trial.controller)
    te, tr = trial.times(est.utime), trial.times(ref.utime)
    for a, name in enumerate(AXES):
        ax = axes[a]
        y = getattr(est, name)
        tt, yy = _break_wraps(te, y) if name == "psi" else (te, y)
        ax.plot(tt, yy, color=c, label="EKF estimate", gid="estimate")
        if gt is not None:
            tg, yg = trial.times(gt.utime), getattr(gt, name)
            tg, yg = _break_wraps(tg, yg) if name == "psi" else (tg, yg)
            ax.plot(tg, yg, color="k", linestyle="--", linewidth=1.0, label="ground truth",
                    gid="truth")
        if name != "psi":
            ax.plot(tr, getattr(ref, name), color="tab:orange", linewidth=1.4, alpha=0.9,
                    label="reference", gid="reference")
            lo, hi = ax.get_ylim()
            ax.set_ylim(min(lo, -4.5), max(hi, 4.5))
        else:
            _yaw_axis(ax)
        if circle_start is not None and tr[-1] >= circle_start:
            ax.axvline(circle_start, color="gray", linestyle=":", linewidth=1.0)
        ax.set_ylabel(AXIS_LABEL[name])
    if circle_start is not None and tr[-1] >= circle_start:
        axes[0].text(circle_start, 1.0, " circle starts", va="top", fontsize=8, color="gray",
                     transform=axes[0].get_xaxis_transform())
    _fig_legend(fig, axes, ncol=3)
    axes[-1].set_xlabel("time [s]")
    title = f"Formation then circle tracking ({_trial_title(trial)})"
    if gt is None:
        title += "\nno GROUND_TRUTH in the log"
    fig.suptitle(title)
    return fig


@styled
def formation_world(trial: TrialLog, t_range: Tuple[float, float] = (10.0, 20.0),
                    circle_start: Optional[float] = None) -> Figure:
    """World-frame trajectories of both robots over t_range (the paper: 10-20 s)."""
    gt = _need(trial, "GROUND_TRUTH", "the world poses")
    t = trial.times(gt.utime)
    sel = (t >= t_range[0]) & (t <= t_range[1])
    span = f"{t_range[0]:g}–{t_range[1]:g} s"
    if sel.sum() < 2:
        sel = np.ones(len(t), dtype=bool)
        span = f"whole trial, 0–{t[-1]:g} s (shorter than {t_range[0]:g} s)"
    elif t[-1] < t_range[1]:
        span = f"{t_range[0]:g}–{t[-1]:g} s (trial ends before {t_range[1]:g} s)"
    fig, ax = _figure(1, 1, (7.0, 5.5))
    ts = t[sel]
    robots = [("i", gt.xi[sel], gt.yi[sel], gt.yawi[sel], "tab:blue"),
              ("j", gt.xj[sel], gt.yj[sel], gt.yawj[sel], "tab:red")]
    for name, x, y, yaw, col in robots:
        ax.plot(x, y, color=col, label=f"robot {name}", gid=f"robot_{name}")
        ax.plot(x[0], y[0], "o", color=col, markersize=6)
        ax.plot(x[-1], y[-1], "s", color=col, markersize=6)
        every = max(1, int(round(1.0 / max(1e-9, np.median(np.diff(ts))))) if len(ts) > 1 else 1)
        ax.quiver(x[::every], y[::every], np.cos(yaw[::every]), np.sin(yaw[::every]),
                  color=col, alpha=0.6, width=0.004, scale=25, gid="heading")
        if circle_start is not None and ts[0] < circle_start <= ts[-1]:
            k = int(np.searchsorted(ts, circle_start))
            ax.plot(x[k], y[k], "D", color=col, markerfacecolor="white", markersize=6)
    ref = trial.get("FORMATION_REFERENCE")
    if ref is not None:
        # robot j's reference in the world: p_i + R(yaw_i) p_ref, at the common utimes
        _, ir, ig = np.intersect1d(ref.utime, gt.utime[sel], return_indices=True)
        if len(ir):
            xi, yi, yi_w = gt.xi[sel][ig], gt.yi[sel][ig], gt.yawi[sel][ig]
            rx, ry = ref.x[ir], ref.y[ir]
            wx = xi + np.cos(yi_w) * rx - np.sin(yi_w) * ry
            wy = yi + np.sin(yi_w) * rx + np.cos(yi_w) * ry
            ax.plot(wx, wy, color="tab:orange", linestyle="--", linewidth=1.0,
                    label="j's reference", gid="reference")
    handles, labels = ax.get_legend_handles_labels()
    handles += [Line2D([], [], marker="o", color="gray", linestyle="", label="start"),
                Line2D([], [], marker="s", color="gray", linestyle="", label="end")]
    if circle_start is not None and ts[0] < circle_start <= ts[-1]:
        handles.append(Line2D([], [], marker="D", color="gray", markerfacecolor="white",
                              linestyle="", label=f"t = {circle_start:g} s (circle starts)"))
    handles.append(Line2D([], [], marker=r"$\rightarrow$", color="gray", linestyle="",
                          markersize=10, label="heading, every 1 s"))
    ax.legend(handles=handles, loc="best", fontsize=8, framealpha=0.9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("world x [m]")
    ax.set_ylabel("world y [m]")
    ax.set_title(f"World-frame trajectories, {span} ({_trial_title(trial)})")
    return fig


# ---------------------------------------------------------------------------------------
# Beyond the paper

def _align(series: List[Tuple[np.ndarray, np.ndarray]]):
    """Stacks (t, value) series on the union of their times (NaN where absent)."""
    grid = np.unique(np.concatenate([np.round(t, 9) for t, _ in series]))
    mat = np.full((len(series), len(grid)), np.nan)
    for i, (t, v) in enumerate(series):
        mat[i, np.searchsorted(grid, np.round(t, 9))] = v
    return grid, mat


@styled
def nees(nees_by_ctrl: Dict[str, List[Tuple[np.ndarray, np.ndarray]]]) -> Figure:
    """Mean NEES over trials vs time with the two-sided 95 % chi-square band of 3 dof."""
    ctrls = [c for c, s in nees_by_ctrl.items() if s]
    if not ctrls:
        raise MissingData("no trial with both RELATIVE_ESTIMATE and GROUND_TRUTH")
    fig, axes = _figure(len(ctrls), 1, (7.0, 2.2 + 2.2 * len(ctrls)), sharex=True,
                        squeeze=False)
    for ax, c in zip(axes[:, 0], ctrls):
        grid, mat = _align(nees_by_ctrl[c])
        count = np.sum(np.isfinite(mat), axis=0)
        with np.errstate(all="ignore"):
            mean = np.nansum(mat, axis=0) / np.maximum(count, 1)
        bands = {n: nees_band(n) for n in np.unique(count) if n > 0}
        lo = np.array([bands[n][0] if n > 0 else np.nan for n in count])
        hi = np.array([bands[n][1] if n > 0 else np.nan for n in count])
        n_trials = len(nees_by_ctrl[c])
        ax.fill_between(grid, lo, hi, color="gray", alpha=0.3, linewidth=0,
                        label=f"95 % χ² band (3 dof, N = {n_trials})", gid="chi2_band")
        ax.axhline(3.0, color="k", linestyle=":", linewidth=1.0, label="expected (3)")
        ax.plot(grid, mean, color=color(c), label=f"mean NEES, {c}", gid="mean_nees")
        if n_trials > 2:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                med = np.nanmedian(mat, axis=0)
            ax.plot(grid, med, color=color(c), linestyle="--", linewidth=0.9,
                    label="median NEES", gid="median_nees")
        inside = np.mean((mean >= lo) & (mean <= hi)) * 100 if len(mean) else 0
        ax.set_yscale("log")
        ax.set_ylabel("NEES [-]")
        ax.set_title(f"{c}: mean over {n_trials} trial{'s' * (n_trials > 1)}, "
                     f"{inside:.0f} % of the time inside the band")
        ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle("Filter consistency: NEES = eᵀP⁻¹e (yaw error wrapped)")
    return fig


@styled
def observability(fo_by_ctrl: Dict[str, List[Tuple[np.ndarray, np.ndarray]]]) -> Figure:
    """|f_O| (eq. 6) along the trials, per controller: every trial thin, median bold."""
    ctrls = [c for c, s in fo_by_ctrl.items() if s]
    if not ctrls:
        raise MissingData("no CONTROLLER_STATUS messages")
    fig, ax = _figure(1, 1, (7.0, 5.0))
    positive = []
    for c in ctrls:
        col = color(c)
        for t, v in fo_by_ctrl[c]:
            a = np.abs(v)
            a = np.where(a > 0, a, np.nan)
            positive.append(a[np.isfinite(a)])
            ax.plot(t, a, color=col, alpha=0.18, linewidth=0.6, gid="trial")
        grid, mat = _align([(t, np.abs(v)) for t, v in fo_by_ctrl[c]])
        with np.errstate(all="ignore"):
            mat = np.where(mat > 0, mat, np.nan)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                med = np.nanmedian(mat, axis=0)
        n = len(fo_by_ctrl[c])
        ax.plot(grid, med, color=col, linewidth=1.8,
                label=f"{c}: median over {n} trial{'s' * (n > 1)}", gid="median")
    ax.set_yscale("log")
    vals = np.concatenate(positive) if positive else np.array([])
    if len(vals):
        ax.set_ylim(max(np.percentile(vals, 0.5), vals.max() * 1e-8) * 0.5, vals.max() * 2)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|f_O| (eq. 6) [m⁴/s³]")
    ax.legend(handles=ax.get_legend_handles_labels()[0][-len(ctrls):] + [
        Line2D([], [], color="gray", alpha=0.4, linewidth=0.6, label="single trials")],
        loc="lower right", framealpha=0.9)
    ax.set_title("Observability determinant at the estimate and the applied input "
                 "(zeros not drawn)")
    return fig


@styled
def solve_time(trials: Sequence[TrialLog], cap_ms: Optional[float] = None) -> Figure:
    """Distribution of the NMPC solve time per control step, and its course over time."""
    ss = [(tr, tr.get("CONTROLLER_STATUS")) for tr in trials]
    ss = [(tr, s) for tr, s in ss if s is not None]
    if not ss:
        raise MissingData("no nmpc CONTROLLER_STATUS messages")
    allv = np.concatenate([s.solve_ms for _, s in ss])
    fig, axes = _figure(2, 1, (7.0, 6.0))
    ax = axes[0]
    pos = allv[allv > 0]
    if len(pos):
        bins = np.logspace(np.log10(pos.min() * 0.9), np.log10(pos.max() * 1.1), 60)
        ax.hist(pos, bins=bins, color=color("nmpc"), alpha=0.7, gid="hist")
        ax.set_xscale("log")
    stats = [("median", percentile(allv.tolist(), 0.5), "k"),
             ("p90", percentile(allv.tolist(), 0.9), "tab:purple"),
             ("p99", percentile(allv.tolist(), 0.99), "tab:orange"),
             ("max", float(allv.max()), "tab:red")]
    for name, v, col in stats:
        ax.axvline(max(v, 1e-6), color=col, linestyle="--", linewidth=1.0,
                   label=f"{name} {v:.2f} ms", gid="stat")
    if cap_ms:
        ax.axvline(cap_ms, color="gray", linestyle=":", linewidth=1.5,
                   label=f"cap max_solve_ms {cap_ms:g} ms", gid="cap")
    ax.set_xlabel("solve time per control step [ms]")
    ax.set_ylabel("control steps")
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    capped = f", {int(np.sum(allv > cap_ms))} above the cap" if cap_ms else ""
    ax.set_title(f"NMPC solve time: {len(allv)} steps over {len(ss)} "
                 f"trial{'s' * (len(ss) > 1)}{capped}")
    ax2 = axes[1]
    # Per window of 1 s (every trial's steps in it together): the median and p99 as lines, the
    # window's max as a dot; a line of the max of every step drew an unreadable block.
    t_all = np.concatenate([tr.times(s.utime) for tr, s in ss])
    window = 1.0
    bins = np.floor(t_all / window).astype(int)
    keys = np.unique(bins)
    centers, med, p99, mx = [], [], [], []
    for b in keys:
        v = allv[bins == b]
        centers.append((b + 0.5) * window)
        med.append(float(np.median(v)))
        p99.append(float(np.quantile(v, 0.99)))
        mx.append(float(v.max()))
    ax2.plot(centers, mx, linestyle="none", marker=".", markersize=3, color="tab:red",
             label="max per 1-s window", gid="solve_max")
    ax2.plot(centers, p99, color="tab:orange", linewidth=1.0, label="p99 per 1-s window",
             gid="solve_p99")
    ax2.plot(centers, med, color=color("nmpc"), linewidth=1.2, label="median per 1-s window",
             gid="solve_median")
    if cap_ms:
        ax2.axhline(cap_ms, color="gray", linestyle=":", linewidth=1.5, label="cap")
    ax2.set_yscale("log")
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("solve time [ms]")
    ax2.legend(loc="upper right", fontsize=8, ncol=3, framealpha=0.9)
    return fig
