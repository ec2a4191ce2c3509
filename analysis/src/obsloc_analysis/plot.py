"""``obsloc-plot``: every figure the input supports, plus report.md/json.

What the input lacks is said in one line per figure (returned in ``PlotResult.skipped``
and printed on stderr by the CLI); nothing missing is fatal.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from . import figures as F
from . import report as R
from .logs import Dataset, LogContentWarning, TrialLog
from .metrics import (MetricsParams, params_of, trial_errors, trial_metrics, trial_nees,
                      window_errors)
from .replay_figures import FIGURES as REPLAY_FIGURES

PAPER_CONTROLLERS = ("random", "nmpc")


@dataclass
class PlotResult:
    out_dir: Path
    written: List[str] = field(default_factory=list)   # figure and report files
    skipped: List[str] = field(default_factory=list)   # one line per figure not made
    failed: List[str] = field(default_factory=list)    # figures that raised (a bug or odd data)
    report: Dict = field(default_factory=dict)


def default_out_dir(ds: Dataset) -> Path:
    if ds.kind == "log":
        return ds.path.parent / f"{ds.path.stem}-figures"
    return ds.path / "figures"


def dataset_params(ds: Dataset) -> MetricsParams:
    found = [(t, *params_of(t)) for t in ds.all_trials()]
    from_cfg = [(t, p) for t, p, ok in found if ok]
    if not from_cfg:
        p = MetricsParams()
        warnings.warn(LogContentWarning(
            f"{ds.path}: no configuration in the log(s) (no TRIAL_META): default metric "
            f"parameters used ({p.position_threshold} m, {p.yaw_threshold} rad, "
            f"{p.last_window} s window)"))
        return p
    p = from_cfg[0][1]
    odd = [t.name for t, q in from_cfg if q != p]
    if odd:
        warnings.warn(LogContentWarning(
            f"{ds.path}: metric parameters differ between logs ({', '.join(odd[:3])}...); "
            f"those of {from_cfg[0][0].name} are used"))
    return p


def pick_trial(trials: Sequence[TrialLog], k: Optional[int]) -> Optional[TrialLog]:
    if not trials:
        return None
    if k is None:
        return trials[0]
    for t in trials:
        if t.trial == k:
            return t
    return None


def default_trial_index(ds: Dataset) -> Optional[int]:
    """The first trial index present for every controller (paired example trial)."""
    sets = [set(t.trial for t in ts if t.trial is not None) for ts in ds.trials.values()]
    common = set.intersection(*sets) if sets else set()
    if common:
        return min(common)
    firsts = [ts[0].trial for ts in ds.trials.values() if ts and ts[0].trial is not None]
    return min(firsts) if firsts else None


class TrialKError(ValueError):
    pass


FIGURES = ("states_random", "states_nmpc", "errors_random", "errors_nmpc", "convergence_time",
           "post_convergence_error", "inputs_nmpc", "formation_states", "formation_world",
           "nees", "observability", "solve_time") + REPLAY_FIGURES


def plot(ds: Dataset, out_dir: Optional[Path] = None, trial_k: Optional[int] = None,
         formats: Sequence[str] = ("png", "pdf"),
         only: Optional[Sequence[str]] = None) -> PlotResult:
    """Writes every figure the input supports (or those named in `only`, e.g.
    'states_nmpc', 'states' for all states_*), then report.md/json."""
    from . import replay_plot  # an `obsloc replay` directory: one long recording's figures
    if ds.kind != "log" and replay_plot.is_replay_dir(ds.path):
        return replay_plot.plot(ds.path, out_dir, formats, only)
    out = Path(out_dir) if out_dir is not None else default_out_dir(ds)
    res = PlotResult(out_dir=out)
    wanted = None if not only else {w.strip().removesuffix(".png") for w in only if w.strip()}

    def selected(name: str) -> bool:
        return wanted is None or name in wanted or name.split("_")[0] in wanted

    if trial_k is not None and ds.kind != "log":
        present = sorted({t.trial for t in ds.all_trials() if t.trial is not None})
        if trial_k not in present:
            raise TrialKError(f"{ds.path}: no trial {trial_k} (trials present: "
                              f"{R.ranges(present) or 'none'})")
    if trial_k is not None and ds.kind == "log":
        single = ds.all_trials()[0]
        if single.trial not in (trial_k, -1, None):
            warnings.warn(LogContentWarning(
                f"{ds.path}: --trial {trial_k} ignored, the log holds trial {single.trial}"))
        trial_k = None
    k = trial_k if trial_k is not None else (None if ds.kind == "log" else default_trial_index(ds))
    out.mkdir(parents=True, exist_ok=True)
    params = dataset_params(ds)

    # Per-trial numbers, once.
    rows: Dict[str, List[dict]] = {}
    wins: Dict[str, list] = {}
    nees_s: Dict[str, list] = {}
    fo: Dict[str, list] = {}
    t_end = 0.0
    for c, ts in ds.trials.items():
        rows[c], wins[c], nees_s[c], fo[c] = [], [], [], []
        for tr in ts:
            te = trial_errors(tr)
            m = trial_metrics(tr, params)
            m["_log"] = str(tr.path)
            m["_truncated"] = tr.truncated
            if te is not None:
                rows[c].append(m)
                wins[c].append(window_errors(tr, params, te))
                nees_s[c].append(trial_nees(tr, te))
                t_end = max(t_end, float(te.t[-1]))
            st = tr.get("CONTROLLER_STATUS")
            if st is not None:
                fo[c].append((tr.times(st.utime), st.f_O))

    everything = ds.all_trials()
    lacking = [ch for ch in ("RELATIVE_ESTIMATE", "GROUND_TRUTH")
               if not any(t.has(ch) for t in everything)]
    no_truth = (f"no {' and no '.join(lacking)} messages in the input"
                + (" (a live recording has no truth)" if lacking == ["GROUND_TRUTH"] else "")
                if lacking else None)
    needs_truth = ("errors_", "convergence_time", "post_convergence_error", "nees")

    def skip(names: Sequence[str], why: str):
        names = [n for n in names if selected(n)]
        if names:
            res.skipped.append(f"{', '.join(n + '.png' for n in names)} skipped: {why}")

    def emit(name: str, build):
        if not selected(name):
            return
        if no_truth and name.startswith(needs_truth):
            res.skipped.append(f"{name}.png skipped: {no_truth}")
            return
        try:
            fig = build()
        except F.MissingData as e:
            res.skipped.append(f"{name}.png skipped: {e}")
            return
        except Exception as e:  # noqa: BLE001 - odd data must not stop the other figures
            res.failed.append(f"{name}.png failed: {type(e).__name__}: {e}")
            return
        res.written += F.save(fig, out / name, formats)

    def missing_ctrl(c: str) -> str:
        have = ", ".join(ds.trials) or "none"
        return f"no {c} trial in the input (controllers present: {have})"

    # Fig. 2/3 (and any other controller present) and fig. 4/5.
    state_ctrls = list(PAPER_CONTROLLERS) + [c for c in ds.trials if c not in PAPER_CONTROLLERS]
    for c in state_ctrls:
        ts = ds.trials.get(c, [])
        if not ts:
            skip([f"states_{c}", f"errors_{c}"], missing_ctrl(c))
            continue
        tr = pick_trial(ts, k)
        if tr is None:
            skip([f"states_{c}"], f"no {c} trial {k}")
        else:
            emit(f"states_{c}", lambda tr=tr: F.states(tr, params))
        emit(f"errors_{c}", lambda ts=ts, c=c: F.errors(ts, params, c))

    emit("convergence_time", lambda: F.convergence_time(rows, t_end, params))
    conv = {c: [[r.get(f"t_conv_{a}") is not None for a in ("x", "y", "psi")] for r in rows[c]]
            for c in rows}
    emit("post_convergence_error", lambda: F.post_convergence_error(wins, params, conv))

    # Fig. 8
    nm = ds.trials.get("nmpc", [])
    if not nm:
        skip(["inputs_nmpc"], missing_ctrl("nmpc"))
    else:
        tr = pick_trial(nm, k)
        if tr is None:
            skip(["inputs_nmpc"], f"no nmpc trial {k}")
        else:
            emit("inputs_nmpc", lambda: F.inputs(tr, tr.cfg("nmpc.v_max")))

    # Fig. 9/10: the formation scenario.
    form = None
    for c in ["nmpc"] + [c for c in ds.trials if c != "nmpc"]:
        cand = [t for t in ds.trials.get(c, []) if t.has("FORMATION_REFERENCE")]
        if cand:
            form = pick_trial(cand, k) or cand[0]
            break
    if form is None:
        scen = sorted({t.scenario or "unknown" for t in ds.all_trials()})
        skip(["formation_states", "formation_world"],
             f"no FORMATION_REFERENCE channel (scenario {', '.join(scen)})")
    else:
        cs = form.cfg("task.circle_start", 15.0)
        emit("formation_states", lambda: F.formation_states(form, cs))
        emit("formation_world", lambda: F.formation_world(form, (10.0, 20.0), cs))

    # Beyond the paper.
    emit("nees", lambda: F.nees(nees_s))
    emit("observability", lambda: F.observability(fo))
    if not nm:
        skip(["solve_time"], missing_ctrl("nmpc"))
    else:
        emit("solve_time", lambda: F.solve_time(nm, nm[0].cfg("nmpc.max_solve_ms")))

    rep = R.build(ds, rows, params, k, res.written, res.skipped + res.failed, out)
    res.report = rep
    res.written += R.write(rep, out)
    return res
