"""``obsloc-plot`` on a replay directory (``obsloc replay FILE --out DIR``): the figures
that suit one long recording (replay_figures.py) and a report.md/json of its long-recording
metrics, instead of a campaign's box plots (docs/replay.md).

A replay directory holds ``replay.json`` and ``estimates.csv`` (and ``metrics.json`` when the
recording has ground truth). The long-recording metrics are recomputed here from
estimates.csv, independently of the C++ code, and checked against metrics.json "recording".
"""

from __future__ import annotations

import io
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import figures as F
from . import replay_figures as RF
from .metrics import MetricsParams, percentile, wrap_angle
from .plot import PlotResult
from .stats import chi2_ppf

LOCK_ON_WINDOW_S = 10.0
TOL = 1e-9


def is_replay_dir(path) -> bool:
    p = Path(path)
    return p.is_dir() and (p / "replay.json").is_file() and (p / "estimates.csv").is_file()


def read_estimates_csv(path: Path) -> Dict[str, np.ndarray]:
    """estimates.csv as one float array per column (empty cells NaN)."""
    with open(path, encoding="utf-8") as f:
        lines = [ln for ln in f if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ValueError(f"{path}: no header line")
    header = [c.strip() for c in lines[0].split(",")]
    if len(lines) == 1:
        return {c: np.zeros(0) for c in header}
    body = re.sub(r"(?<=,)(?=,|$)", "nan", "".join(lines[1:]), flags=re.M)  # empty: NaN
    data = np.loadtxt(io.StringIO(body), delimiter=",", dtype=float, ndmin=2)
    if data.shape[1] != len(header):
        raise ValueError(f"{path}: {data.shape[1]} columns, the header has {len(header)}")
    return {c: data[:, k] for k, c in enumerate(header)}


@dataclass
class ReplayRun:
    path: Path
    csv_path: Path
    col: Dict[str, np.ndarray]
    replay: Dict[str, Any]
    metrics: Optional[Dict[str, Any]]
    follower: Optional[int] = None
    lock_on: Optional[float] = None
    nees_band: Tuple[float, float] = (0.0, 0.0)
    stale_s: float = 0.5

    @property
    def has_truth(self) -> bool:
        return "err_x" in self.col and bool(np.isfinite(self.col["err_x"]).any())

    def title(self) -> str:
        src = Path(str(self.replay.get("source", self.path))).name
        f = f", follower {self.follower}" if self.follower is not None else ""
        return f"replay of {src}{f}"

    def outages(self) -> List[Tuple[float, float]]:
        c = self.col
        return RF.outages(c["t"], c["utime"], np.isfinite(c["range"]), self.stale_s)


def load(path, follower: Optional[int] = None) -> ReplayRun:
    p = Path(path)
    replay = json.loads((p / "replay.json").read_text())
    metrics = None
    if (p / "metrics.json").is_file():
        metrics = json.loads((p / "metrics.json").read_text())
    col = read_estimates_csv(p / "estimates.csv")
    if "follower" in col:  # a swarm: one follower's rows
        ks = sorted({int(k) for k in col["follower"] if np.isfinite(k)})
        follower = follower if follower is not None else (ks[0] if ks else 1)
        keep = col["follower"] == follower
        col = {k: v[keep] for k, v in col.items()}
    run = ReplayRun(path=p, csv_path=p / "estimates.csv", col=col, replay=replay,
                    metrics=metrics, follower=follower)
    run.nees_band = (chi2_ppf(0.025, 3), chi2_ppf(0.975, 3))
    est = replay.get("estimator")
    if isinstance(est, dict) and isinstance(est.get("range_stale_s"), (int, float)):
        run.stale_s = float(est["range_stale_s"])
    return run


def params_of(run: ReplayRun) -> MetricsParams:
    """The metrics thresholds of the replay's configuration (replay.json "metrics_params");
    the defaults if it has none."""
    d = MetricsParams()
    m = run.replay.get("metrics_params")
    if not isinstance(m, dict):
        return d
    return MetricsParams(float(m.get("position_threshold", d.position_threshold)),
                         float(m.get("yaw_threshold", d.yaw_threshold)),
                         float(m.get("last_window", d.last_window)))


def _summary(v: np.ndarray, band: Tuple[float, float]) -> Dict[str, Any]:
    v = np.asarray(v, dtype=float)
    if len(v) == 0:
        return {"mean": None, "median": None, "inside_95": None, "samples": 0}
    return {"mean": float(np.mean(v)), "median": percentile(list(v), 0.5),
            "inside_95": float(np.mean((v >= band[0]) & (v <= band[1]))), "samples": int(len(v))}


def _rmse(err: np.ndarray) -> Dict[str, Any]:
    n = len(err)
    if n == 0:
        return {"x": 0.0, "y": 0.0, "psi": 0.0, "position": 0.0, "samples": 0}
    sq = np.sum(err ** 2, axis=0)
    return {"x": math.sqrt(sq[0] / n), "y": math.sqrt(sq[1] / n), "psi": math.sqrt(sq[2] / n),
            "position": math.sqrt((sq[0] + sq[1]) / n), "samples": int(n)}


def recompute(run: ReplayRun, params: MetricsParams) -> Dict[str, Any]:
    """metrics.json "recording", recomputed from estimates.csv (docs/replay.md): the error
    from estimate and truth, the NEES from the covariance columns."""
    c = run.col
    t, ut = c["t"], c["utime"].astype(np.int64)
    out: Dict[str, Any] = {"duration_s": float(t[-1] - t[0]) if len(t) else 0.0,
                           "samples": int(len(t))}
    has = np.isfinite(c["range"])
    out["ranges"] = int(has.sum())
    marks = np.concatenate([[ut[0]], ut[has], [ut[-1]]]) if len(t) else np.zeros(0)
    out["longest_range_gap_s"] = float(np.max(np.diff(marks))) * 1e-6 if len(marks) > 1 else 0.0
    nis_band = (chi2_ppf(0.025, 1), chi2_ppf(0.975, 1))
    fused = (c["range_used"] > 0.5) | (c["range_gated"] > 0.5)
    out["nis"] = _summary(c["nis"][has & fused], nis_band)
    out["nis"]["band_95"] = {"dof": 1, "lower": nis_band[0], "upper": nis_band[1]}
    if not run.has_truth:
        return out
    ok = np.isfinite(c["x_true"])
    est = np.stack([c["x"], c["y"], c["psi"]], axis=1)[ok]
    tru = np.stack([c["x_true"], c["y_true"], c["psi_true"]], axis=1)[ok]
    err = est - tru
    err[:, 2] = wrap_angle(err[:, 2])
    tt = t[ok]
    P = np.zeros((len(tt), 3, 3))
    names = {(0, 0): "P_xx", (0, 1): "P_xy", (0, 2): "P_xpsi", (1, 1): "P_yy",
             (1, 2): "P_ypsi", (2, 2): "P_psipsi"}
    for (a, b), n in names.items():
        P[:, a, b] = P[:, b, a] = c[n][ok]
    nees = np.einsum("ni,ni->n", err, np.linalg.solve(P, err[:, :, None])[:, :, 0])
    thr = np.array(params.thresholds())
    inside = np.all(np.abs(err) <= thr, axis=1)
    lock = None
    start = None
    for k in range(len(tt)):
        if not inside[k]:
            start = None
            continue
        if start is None:
            start = tt[k]
        if tt[k] - start >= LOCK_ON_WINDOW_S - 1e-9:
            lock = float(start)
            break
    band = run.nees_band
    out.update({"truth_samples": int(len(tt)), "lock_on_window_s": LOCK_ON_WINDOW_S,
                "lock_on_s": lock, "inside_after_lock_on": None,
                "rmse": {"all": _rmse(err), "after_lock_on": None},
                "nees": {"band_95": {"dof": 3, "lower": band[0], "upper": band[1]},
                         "all": _summary(nees, band), "after_lock_on": None}})
    if lock is not None:
        after = tt >= lock
        w = np.diff(tt, prepend=np.nan)
        weigh = (tt > lock) & np.isfinite(w)
        weigh[0] = False
        total = float(np.sum(w[weigh]))
        out["inside_after_lock_on"] = (float(np.sum(w[weigh & inside])) / total
                                       if total > 0 else 1.0)
        out["rmse"]["after_lock_on"] = _rmse(err[after])
        out["nees"]["after_lock_on"] = _summary(nees[after], band)
    return out


def _compare(ours, theirs, key="") -> List[Dict[str, Any]]:
    """Mismatches between two JSON-like trees (numbers within TOL relative), as
    {"trial": "replay", "key", "ours", "reference"} (the shape obsloc-plot prints)."""
    def bad(o, t):
        return [{"trial": "replay", "key": key[:-1], "ours": o, "reference": t}]
    if isinstance(ours, dict) and isinstance(theirs, dict):
        out: List[Dict[str, Any]] = []
        for k in ours:
            out += (_compare(ours[k], theirs[k], f"{key}{k}.") if k in theirs
                    else [{"trial": "replay", "key": f"{key}{k}", "ours": ours[k],
                           "reference": "missing"}])
        return out
    if ours is None or theirs is None:
        return [] if ours is None and theirs is None else bad(ours, theirs)
    if isinstance(ours, (int, float)) and isinstance(theirs, (int, float)):
        o, t = float(ours), float(theirs)
        return [] if abs(o - t) <= TOL * max(1.0, abs(t)) else bad(ours, theirs)
    return [] if ours == theirs else bad(ours, theirs)


def check(run: ReplayRun, ours: Dict[str, Any]) -> Dict[str, Any]:
    rec = None
    if run.metrics is not None:
        rec = run.metrics.get("recording")
        if isinstance(rec, list):  # a swarm: per follower
            rec = next((r for r in rec if r.get("follower") == run.follower), None)
    if rec is None:
        rec = run.replay.get("recording")
        if isinstance(rec, list):
            rec = next((r for r in rec if r.get("follower") == run.follower), None)
        against = "replay.json"
    else:
        against = "metrics.json"
    if not isinstance(rec, dict):
        return {"against": None, "ok": None, "note": "no \"recording\" in metrics.json or replay.json"}
    mism = _compare(ours, rec)
    return {"against": against, "ok": not mism, "mismatches": mism}


def _pct(v) -> str:
    return "none" if v is None else f"{100.0 * v:.1f} %"


def _num(v, unit="", digits=3) -> str:
    return "none" if v is None else f"{v:.{digits}g}{unit}"


def markdown(rep: Dict[str, Any]) -> str:
    R = rep["recording"]
    L = ["# obsloc replay report\n",
         f"- input: `{rep['source']}`, replayed into `{rep['dir']}` (config: {rep.get('config')})"]
    if rep.get("follower") is not None:
        L.append(f"- follower {rep['follower']} of a swarm (robots {rep.get('robots')})")
    P = rep["metrics_params"]
    L.append(f"- recording: {R['duration_s']:.1f} s, {R['samples']} samples, {R['ranges']} ranges; "
             f"longest range gap {R['longest_range_gap_s']:.2f} s; "
             f"{rep['outages']} range outages (> {rep['stale_s']:g} s without a range)")
    L.append(f"- thresholds: position {P['position_threshold']:g} m, yaw {P['yaw_threshold']:g} rad; "
             f"lock-on: the start of the first {LOCK_ON_WINDOW_S:g} s inside them")
    L.append("")
    if "lock_on_s" in R:
        L.append("## Long-recording metrics\n")
        L.append("| | whole run | after lock-on |")
        L.append("|---|---|---|")
        L.append(f"| lock-on | {_num(R['lock_on_s'], ' s', 4) if R['lock_on_s'] is not None else 'never'} | |")
        L.append(f"| time inside the thresholds | | {_pct(R['inside_after_lock_on'])} |")
        ra, rl = R["rmse"]["all"], R["rmse"]["after_lock_on"]
        for a, u in (("x", " m"), ("y", " m"), ("psi", " rad"), ("position", " m")):
            L.append(f"| RMSE {a} | {_num(ra[a], u)} | {_num(rl[a], u) if rl else 'none'} |")
        na, nl = R["nees"]["all"], R["nees"]["after_lock_on"]
        b = R["nees"]["band_95"]
        L.append(f"| NEES mean / median | {_num(na['mean'])} / {_num(na['median'])} | "
                 + (f"{_num(nl['mean'])} / {_num(nl['median'])}" if nl else "none") + " |")
        L.append(f"| NEES inside its 95 % band [{b['lower']:.4f}, {b['upper']:.4f}] (3 dof; "
                 f"0.95 if consistent) | {_pct(na['inside_95'])} | "
                 f"{_pct(nl['inside_95']) if nl else 'none'} |")
    else:
        L.append("No ground truth in the recording: no errors, lock-on or NEES.\n")
    nis = R["nis"]
    nb = nis["band_95"]
    L.append(f"| NIS mean / median (1 dof, E = 1) | {_num(nis['mean'])} / {_num(nis['median'])} | |")
    L.append(f"| NIS inside [{nb['lower']:.5f}, {nb['upper']:.3f}] | {_pct(nis['inside_95'])} | |")
    L.append("")
    m = rep.get("trial_metrics")
    if m:
        tc = m.get("t_conv", {})
        L.append("## The 40-s trial's metrics (metrics.json, as `obsloc sim --json`)\n")
        L.append("\"Converged\" there means: inside at the end and ever since; RMSE over the last "
                 f"{P['last_window']:g} s only.\n")
        L.append(f"- converged on every axis at the end: {'yes' if m.get('converged') else 'no'}; "
                 "convergence time (after the last sample outside) x / y / psi: "
                 + " / ".join("never" if tc.get(a) is None else f"{tc[a]:.2f} s"
                              for a in ("x", "y", "psi")))
        r5 = m.get("rmse_last5", {})
        L.append("- RMSE over the last window x / y / psi: "
                 + " / ".join(_num(r5.get(a)) for a in ("x", "y", "psi")))
        L.append(f"- seed: {m.get('seed')} ({rep.get('seed_from', 'TRIAL_META')})\n")
    L.append("## Plausibility warnings\n")
    pw = rep.get("plausibility") or []
    L += [f"- {w}" for w in pw] if pw else ["none"]
    L.append("")
    C = rep["check"]
    L.append("## Check\n")
    if C.get("against") is None:
        L.append(C.get("note", "") + "\n")
    else:
        L.append(f"- the metrics above recomputed from estimates.csv against {C['against']} "
                 f"\"recording\": {'all equal' if C['ok'] else 'MISMATCH'}")
        L += [f"  - {x['key']}: recomputed {x['ours']}, {C['against']} {x['reference']}"
              for x in C["mismatches"][:20]]
        L.append("")
    L.append("## Figures\n")
    L += [f"- [{f}]({f})" for f in rep["figures"]]
    L += [f"- {s}" for s in rep["skipped"]]
    L.append("")
    return "\n".join(L)


def plot(path, out_dir=None, formats: Sequence[str] = ("png", "pdf"),
         only: Optional[Sequence[str]] = None, follower: Optional[int] = None) -> PlotResult:
    """Writes the replay figures (those named in `only`, if given) and report.md/json."""
    run = load(path, follower)
    out = Path(out_dir) if out_dir is not None else run.path / "figures"
    out.mkdir(parents=True, exist_ok=True)
    res = PlotResult(out_dir=out)
    params = params_of(run)
    ours = recompute(run, params)
    run.lock_on = ours.get("lock_on_s")
    wanted = None if not only else {w.strip().removesuffix(".png") for w in only if w.strip()}
    builders = {"replay_errors": lambda: RF.errors(run, params),
                "replay_nees": lambda: RF.nees(run),
                "replay_residuals": lambda: RF.residuals(run)}
    for name, build in builders.items():
        if wanted is not None and name not in wanted and name.split("_")[0] not in wanted \
                and name.removeprefix("replay_") not in wanted:
            continue
        try:
            fig = build()
        except F.MissingData as e:
            res.skipped.append(f"{name}.png skipped: {e}")
            continue
        except Exception as e:  # noqa: BLE001 - odd data must not stop the other figures
            res.failed.append(f"{name}.png failed: {type(e).__name__}: {e}")
            continue
        res.written += F.save(fig, out / name, formats)
    pl = run.replay.get("plausibility", {})
    seed = run.replay.get("seed", {})
    rep = {"kind": "replay", "source": run.replay.get("source"), "dir": str(run.path),
           "config": run.replay.get("config"), "follower": run.follower,
           "robots": run.replay.get("robots"),
           "metrics_params": {"position_threshold": params.position_threshold,
                              "yaw_threshold": params.yaw_threshold,
                              "last_window": params.last_window},
           "stale_s": run.stale_s, "outages": len(run.outages()), "recording": ours,
           "trial_metrics": {k: v for k, v in (run.metrics or {}).items() if k != "recording"},
           "seed_from": seed.get("from") if isinstance(seed, dict) else None,
           "plausibility": [w.get("message") for w in pl.get("list", [])] if isinstance(pl, dict) else [],
           "check": check(run, ours),
           "figures": [Path(p).name for p in res.written if p.endswith(".png")],
           "skipped": res.skipped + res.failed}
    res.report = rep
    pj, pm = out / "report.json", out / "report.md"
    pj.write_text(json.dumps(rep, indent=2) + "\n")
    pm.write_text(markdown(rep))
    res.written += [str(pj), str(pm)]
    return res
