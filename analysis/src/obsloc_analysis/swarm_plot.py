"""``obsloc-plot`` for a swarm input: every swarm figure the input supports, plus
report.md/json (swarm_report.py).

Figures (file stems; with several set-ups in one input, the set-up's tag follows
'swarm_states' etc., e.g. swarm_states_star_f1):
- swarm_states_f<k>: follower k's estimate vs truth (x, y, psi, ±3σ) in the example trial;
- swarm_errors_f<k>: follower k's error with its ±3σ envelope and the thresholds;
- swarm_world: all robots' true paths and the followers' estimates in the world frame at
  1 s, 5 s and the end;
- swarm_convergence_time: box plots per follower and of the slowest follower, per set-up.

``--only`` takes names or their prefixes, with or without 'swarm_': 'states', 'world',
'swarm_errors_f2', 'swarm' (all).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

from . import figures as F
from . import swarm_figures as SF
from . import swarm_report as SR
from .logs import LogContentWarning
from .metrics import MetricsParams
from .plot import PlotResult, TrialKError
from .report import ranges
from .swarm_logs import SwarmDataset, SwarmLog
from .swarm_metrics import params_of, trial_row


def _norm(w: str) -> str:
    w = w.strip().removesuffix(".png")
    return w if w.startswith("swarm") else f"swarm_{w}"


def figure_names(ds: SwarmDataset) -> List[str]:
    """Every figure the input can give (before --only)."""
    groups = ds.setups()
    tags = setup_tags(list(groups))
    names = []
    for s, ts in groups.items():
        tag = f"_{tags[s]}" if tags[s] else ""
        followers = sorted({k for t in ts for k in t.followers})
        names += [f"swarm_states{tag}_f{k}" for k in followers]
        names += [f"swarm_errors{tag}_f{k}" for k in followers]
        names.append(f"swarm_world{tag}")
    return names + ["swarm_convergence_time"]


def unknown(ds: SwarmDataset, only: Sequence[str]) -> List[str]:
    """The names of `only` that select none of the input's figures."""
    names = figure_names(ds)
    return [w for w in only if w.strip() and not any(selected(n, [w]) for n in names)]


def selected(name: str, only: Optional[Sequence[str]]) -> bool:
    if not only:
        return True
    for w in only:
        if not w.strip():
            continue
        n = _norm(w)
        if n == "swarm" or name == n or name.startswith(n + "_"):
            return True
    return False


def default_out_dir(ds: SwarmDataset) -> Path:
    if ds.kind == "log":
        return ds.path.parent / f"{ds.path.stem}-figures"
    return ds.path / "figures"


def setup_label(setup: Tuple[str, str, str, int]) -> str:
    c, e, p, m = setup
    return f"{e} estimator, {p} pairs, M = {m}, {c}"


def setup_tags(setups: Sequence[Tuple[str, str, str, int]]) -> Dict[tuple, str]:
    """File-name tags telling the set-ups apart by what differs between them ('' for a
    single set-up): the estimator, then the ranging pairs, M and the controller."""
    if len(setups) <= 1:
        return {s: "" for s in setups}
    fields = [i for i in range(4) if len({s[i] for s in setups}) > 1]
    order = [1, 2, 3, 0]
    fields = [i for i in order if i in fields]

    def part(s, i):
        return f"m{s[i]}" if i == 3 else (f"{s[i]}pairs" if i == 2 else str(s[i]))
    return {s: "_".join(part(s, i) for i in fields) for s in setups}


def dataset_params(ds: SwarmDataset) -> MetricsParams:
    found = [(t, *params_of(t)) for t in ds.trials]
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


def _example_index(groups: Dict[tuple, List[SwarmLog]]) -> Optional[int]:
    sets = [set(t.trial for t in ts if t.trial is not None) for ts in groups.values()]
    common = set.intersection(*sets) if sets else set()
    if common:
        return min(common)
    firsts = [ts[0].trial for ts in groups.values() if ts and ts[0].trial is not None]
    return min(firsts) if firsts else None


def plot(ds: SwarmDataset, out_dir: Optional[Path] = None, trial_k: Optional[int] = None,
         formats: Sequence[str] = ("png", "pdf"),
         only: Optional[Sequence[str]] = None) -> PlotResult:
    out = Path(out_dir) if out_dir is not None else default_out_dir(ds)
    res = PlotResult(out_dir=out)
    if trial_k is not None and ds.kind != "log":
        present = sorted({t.trial for t in ds.trials if t.trial is not None})
        if trial_k not in present:
            raise TrialKError(f"{ds.path}: no trial {trial_k} (trials present: "
                              f"{ranges(present) or 'none'})")
    if trial_k is not None and ds.kind == "log":
        single = ds.trials[0]
        if single.trial not in (trial_k, -1, None):
            warnings.warn(LogContentWarning(
                f"{ds.path}: --trial {trial_k} ignored, the log holds trial {single.trial}"))
        trial_k = None
    groups = ds.setups()
    k = trial_k if trial_k is not None else (None if ds.kind == "log" else _example_index(groups))
    out.mkdir(parents=True, exist_ok=True)
    params = dataset_params(ds)
    tags = setup_tags(list(groups))
    labels = {s: setup_label(s) for s in groups}

    rows: Dict[str, List[dict]] = {}
    t_end = 0.0
    for s, ts in groups.items():
        rows[labels[s]] = []
        for tr in ts:
            r = trial_row(tr, params)
            r["_log"] = str(tr.path)
            rows[labels[s]].append(r)
            if tr.has_truth:
                t_end = max(t_end, float(tr.world_times()[-1]))

    def emit(name: str, build):
        if not selected(name, only):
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

    for s, ts in groups.items():
        tag = f"_{tags[s]}" if tags[s] else ""
        tr = ts[0] if k is None else next((t for t in ts if t.trial == k), None)
        if tr is None:
            names = [f"swarm_states{tag}", f"swarm_errors{tag}", f"swarm_world{tag}"]
            names = [n for n in names if selected(n, only)]
            if names:
                res.skipped.append(f"{', '.join(n + '_*.png' for n in names)} skipped: no "
                                   f"trial {k} of {labels[s]}")
            continue
        for f in tr.followers:
            emit(f"swarm_states{tag}_f{f}", lambda tr=tr, f=f: SF.follower_states(tr, f, params))
        for f in tr.followers:
            emit(f"swarm_errors{tag}_f{f}", lambda tr=tr, f=f: SF.follower_errors(tr, f, params))
        emit(f"swarm_world{tag}", lambda tr=tr: SF.world(tr))

    emit("swarm_convergence_time", lambda: SF.convergence_time(rows, t_end, params))

    rep = SR.build(ds, rows, {labels[s]: s for s in groups}, params, k, res.written,
                   res.skipped + res.failed)
    res.report = rep
    res.written += SR.write(rep, out)
    return res
