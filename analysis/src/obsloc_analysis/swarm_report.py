"""report.md and report.json of a swarm input: the swarm tables of docs/swarm.md
(every follower converged, slowest-follower convergence time, pooled RMSE per axis, mean
NEES) per set-up, the same per follower, every trial, and a value-by-value check of the
recomputation against the C++ results (results/*.json, else summary.csv) and
campaign.json's aggregates."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Dict, List, Optional

from .metrics import AXES, MetricsParams
from .report import _clean, _flatten, _fmt, _num, _public, _same, ranges
from .swarm_logs import SwarmDataset
from .swarm_metrics import aggregate, follower_aggregates, has_metrics

NOT_IN_LOGS = {"wall_s": "wall time", "reseeds": "the joint estimator's reseed count is not "
               "logged (SWARM_ESTIMATE's joined flags also drop on a pair restart)"}


def setup_summary(label: str, setup, rows: List[dict]) -> Dict[str, Any]:
    controller, estimator, pairs, robots = setup
    with_m = [r for r in rows if has_metrics(r)]
    return {
        "controller": controller, "estimator": estimator, "range_pairs": pairs,
        "robots": robots, "trials_in_input": len(rows),
        "trials_without_truth": len(rows) - len(with_m),
        "aggregates": aggregate(with_m),
        "followers": follower_aggregates(with_m),
        "not_converged_trials": [r["trial"] for r in with_m if not r["converged"]],
        "ranges_total": sum(r.get("ranges", 0) for r in rows),
    }


def _reference(ds: SwarmDataset):
    """{(controller, trial): flat reference row} and its source."""
    if ds.results:
        return {(c, k): _flatten(r) for (c, k), r in ds.results.items()}, "results/*.json"
    if ds.summary:
        ref = {}
        for r in ds.summary:
            try:
                key = (r["controller"], int(r["trial"]))
            except (KeyError, ValueError):
                continue
            ref[key] = {k: (_num(v) if k not in ("controller", "estimator", "range_pairs")
                            else v) for k, v in r.items()}
        return ref, "summary.csv"
    return {}, None


def check(ds: SwarmDataset, rows_by_setup: Dict[str, List[dict]],
          setups: Dict[str, tuple]) -> Dict[str, Any]:
    ref, source = _reference(ds)
    out: Dict[str, Any] = {"against": source, "compared_trials": 0, "compared_values": 0,
                           "max_abs_diff": 0.0, "max_rel_diff": 0.0, "mismatches": [],
                           "missing_in_reference": [], "missing_logs": [],
                           "trials_without_truth": []}
    if source is None:
        out["note"] = ("no results/*.json or summary.csv (a single log or a directory of "
                       "logs): nothing to check against")
        out["ok"] = None
        return out
    seen = set()
    for s, rs in rows_by_setup.items():
        for r in rs:
            key = (r["controller"], r["trial"])
            seen.add(key)
            name = f"{key[0]}/{key[1]}"
            if not has_metrics(r):
                out["trials_without_truth"].append(name)
            theirs = ref.get(key)
            if theirs is None:
                out["missing_in_reference"].append(name)
                continue
            out["compared_trials"] += 1
            for k, v in _public(r).items():
                if k in ("controller", "trial") or k not in theirs:
                    continue
                out["compared_values"] += 1
                d = _same(v, theirs[k])
                if d is None:
                    if isinstance(v, (int, float)) and not isinstance(v, bool) and \
                            isinstance(theirs[k], (int, float)):
                        diff = abs(float(v) - float(theirs[k]))
                        out["max_abs_diff"] = max(out["max_abs_diff"], diff)
                        if theirs[k] != 0:
                            out["max_rel_diff"] = max(out["max_rel_diff"],
                                                      diff / abs(float(theirs[k])))
                    continue
                out["mismatches"].append({"trial": name, "key": k, "ours": v,
                                          "reference": theirs[k]})
    ours_keys = {k for rs in rows_by_setup.values() for r in rs for k in r}
    out["reference_keys_not_recomputed"] = sorted({k for r in ref.values() for k in r}
                                                  - ours_keys)
    out["why_not_recomputed"] = {k: v for k, v in NOT_IN_LOGS.items()
                                 if k in out["reference_keys_not_recomputed"]}
    out["missing_logs"] = [f"{c}/{k}" for (c, k) in sorted(ref) if (c, k) not in seen]
    aggs = (ds.campaign or {}).get("aggregates")
    if aggs and not out["missing_logs"]:
        out["aggregates_against"] = "campaign.json"
        out["aggregate_mismatches"] = []
        by_ctrl: Dict[str, List[str]] = {}
        for s, setup in setups.items():
            by_ctrl.setdefault(setup[0], []).append(s)
        for c, theirs in aggs.items():
            if len(by_ctrl.get(c, [])) != 1:
                out["aggregate_mismatches"].append({
                    "controller": c, "key": "*", "ours": f"{len(by_ctrl.get(c, []))} set-ups",
                    "reference": "one set-up"})
                continue
            ours = _flatten(aggregate(rows_by_setup[by_ctrl[c][0]]))
            for k, v in _flatten(theirs).items():
                out["compared_values"] += 1
                d = _same(ours.get(k), v)
                if d is not None:
                    out["aggregate_mismatches"].append({"controller": c, "key": k,
                                                        "ours": ours.get(k), "reference": v})
    out["ok"] = not out["mismatches"] and not out.get("aggregate_mismatches")
    return out


def build(ds: SwarmDataset, rows_by_setup: Dict[str, List[dict]], setups: Dict[str, tuple],
          params: MetricsParams, k: Optional[int], written: List[str],
          skipped: List[str]) -> Dict[str, Any]:
    version = next((t.meta["obsloc_version"] for t in ds.trials if t.meta), None)
    rep = {
        "source": str(ds.path),
        "kind": ds.kind,
        "swarm": True,
        "obsloc_version": version,
        "metrics_params": {"position_threshold": params.position_threshold,
                           "yaw_threshold": params.yaw_threshold,
                           "last_window": params.last_window},
        "example_trial": k,
        "setups": {s: setup_summary(s, setups[s], rows) for s, rows in rows_by_setup.items()},
        "check": check(ds, rows_by_setup, setups),
        "trials": [dict(_public(r), setup=s) for s, rs in rows_by_setup.items() for r in rs],
        "unreadable_logs": list(ds.unreadable),
        "figures": sorted(Path(p).name for p in written if p.endswith(".png")),
        "skipped": list(skipped),
    }
    return _clean(rep)


def _t(v) -> str:
    return "never" if v is None else _fmt(v, " s")


def _rmse3(d: Dict[str, Any]) -> str:
    return " / ".join(_fmt(d.get(a), "", 3 if a != "psi" else 4) for a in AXES)


def markdown(rep: Dict[str, Any]) -> str:
    L: List[str] = []
    P = rep["metrics_params"]
    L.append("# obsloc swarm analysis report\n")
    L.append(f"- input: `{rep['source']}` ({rep['kind']})")
    if rep.get("obsloc_version"):
        L.append(f"- obsloc version: {rep['obsloc_version']}")
    L.append(f"- convergence per axis: position {P['position_threshold']:g} m, yaw "
             f"{P['yaw_threshold']:g} rad; a follower's time is its slowest axis', a trial's "
             "the slowest follower's")
    L.append(f"- RMSE and NEES (eᵀP⁻¹e, 3 dof, consistent: 3) over the last "
             f"{P['last_window']:g} s; RMSE pooled over followers and trials, NEES the mean "
             "over followers and trials")
    ex = rep["example_trial"]
    L.append("- example trial (per-follower and world figures): "
             + ("the log's" if ex is None else f"{ex}"))
    L.append("- every number below is recomputed from the LCM logs\n")

    L.append("## The swarm per set-up\n")
    L.append("| set-up | M | trials | all followers converged | slowest t_conv mean | median "
             "| max | pooled RMSE x / y (m) / ψ (rad) | mean NEES | ranges |")
    L.append("|---|---|---|---|---|---|---|---|---|---|")
    for s, S in rep["setups"].items():
        A = S["aggregates"]
        L.append(f"| {s} | {S['robots']} | {A['trials']} | {A['converged_all_followers']}/"
                 f"{A['trials']} | {_fmt(A['t_conv_slowest_mean'], ' s')} | "
                 f"{_fmt(A['t_conv_slowest_median'], ' s')} | "
                 f"{_fmt(A['t_conv_slowest_max'], ' s')} | {_rmse3(A['rmse_last5_pooled'])} | "
                 f"{_fmt(A['nees_mean'])} | {S['ranges_total']} |")
    L.append("")
    for s, S in rep["setups"].items():
        nc = S["not_converged_trials"]
        if nc:
            L.append(f"- {s}: trials with a follower not converged: {ranges(nc)}")
        if S["trials_without_truth"]:
            L.append(f"- {s}: {S['trials_without_truth']} trial(s) without ground truth "
                     "(no metrics)")
    L.append("")

    L.append("## Per follower\n")
    L.append("| set-up | follower | converged | t_conv mean | median | max | pooled RMSE x / "
             "y (m) / ψ (rad) | mean NEES | never converged |")
    L.append("|---|---|---|---|---|---|---|---|---|")
    for s, S in rep["setups"].items():
        for k, d in S["followers"].items():
            nv = d["never_converged_trials"]
            L.append(f"| {s} | {k} | {d['converged']}/{d['trials']} | "
                     f"{_fmt(d['t_conv_mean'], ' s')} | {_fmt(d['t_conv_median'], ' s')} | "
                     f"{_fmt(d['t_conv_max'], ' s')} | {_rmse3(d['rmse_last5_pooled'])} | "
                     f"{_fmt(d['nees_mean'])} | {ranges(nv) if nv else 'none'} |")
    L.append("")

    L.append("## Trials\n")
    ids = sorted({int(key.split("_")[1]) for r in rep["trials"] for key in r
                  if key.startswith("followers_") and key.endswith("_t_conv")})
    head = " | ".join(f"t_conv {k}" for k in ids)
    L.append(f"| set-up | trial | seed | all converged | slowest t_conv | {head} | RMSE x / y / ψ "
             "(pooled) | NEES | min distance | ranges |")
    L.append("|---|---|---|---|---|" + "---|" * len(ids) + "---|---|---|---|")
    for r in rep["trials"]:
        per = " | ".join(_t(r.get(f"followers_{k}_t_conv")) if f"followers_{k}_t_conv" in r
                         else "—" for k in ids)
        rm = {a: r.get(f"rmse_pooled_{a}") for a in AXES}
        L.append(f"| {r['setup']} | {r['trial']} | {r.get('seed')} | "
                 f"{_fmt(r.get('converged'))} | "
                 f"{_t(r.get('t_conv_slowest')) if 'converged' in r else '—'} | {per} | "
                 f"{_rmse3(rm)} | {_fmt(r.get('nees_mean'))} | "
                 f"{_fmt(r.get('min_distance'), ' m')} | {r.get('ranges')} |")
    L.append("")

    C = rep["check"]
    L.append("## Check against the C++ results\n")
    if C.get("against") is None:
        L.append(C.get("note", "") + "\n")
    else:
        L.append(f"- against {C['against']}: {C['compared_values']} values of "
                 f"{C['compared_trials']} trials compared, largest difference "
                 f"{C['max_abs_diff']:.3g} (relative {C['max_rel_diff']:.3g}); mismatches: "
                 f"{len(C['mismatches'])}"
                 + (f"; {C['aggregates_against']} aggregates mismatches: "
                    f"{len(C['aggregate_mismatches'])}" if "aggregate_mismatches" in C else ""))
        for m in (C["mismatches"] + C.get("aggregate_mismatches", []))[:20]:
            L.append(f"  - {m}")
        for key, what in (("missing_logs", "results without a readable log"),
                          ("missing_in_reference", "logs without a result"),
                          ("trials_without_truth", "logs without truth (no metrics)"),
                          ("reference_keys_not_recomputed", "values not recomputed")):
            if C.get(key):
                L.append(f"- {what}: {', '.join(C[key])}")
        for k, why in C.get("why_not_recomputed", {}).items():
            L.append(f"  - {k}: {why}")
        L.append(f"- verdict: {'all equal' if C['ok'] else 'MISMATCH'}\n")
    if rep["unreadable_logs"]:
        L.append("## Unreadable logs (not plotted)\n")
        for p in rep["unreadable_logs"]:
            L.append(f"- {p}")
        L.append("")
    L.append("## Figures\n")
    for f in rep["figures"]:
        L.append(f"- [{f}]({f}) (and the other formats)")
    for s in rep["skipped"]:
        L.append(f"- {s}")
    L.append("")
    return "\n".join(L)


def write(rep: Dict[str, Any], out: Path) -> List[str]:
    out = Path(out)
    pj, pm = out / "report.json", out / "report.md"
    pj.write_text(json.dumps(rep, indent=2) + "\n")
    pm.write_text(markdown(rep))
    return [str(pj), str(pm)]
