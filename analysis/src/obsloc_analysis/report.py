"""report.md and report.json: the paper's numbers beside ours, every one recomputed from
the logs, and a cell-by-cell check of the recomputation against summary.csv (or the
results/*.json) and campaign.json."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from .logs import Dataset, TrialLog
from .metrics import AXES, MetricsParams, aggregate, percentile

PAPER = {
    "source": "paper section 4.2 (figs. 2, 3, 6, 7)",
    "example_trial_convergence_s": {"nmpc": 5.0, "random": 9.0},
    "claims": [
        "in the example trial the NMPC converges in about 5 s, the random baseline in about 9 s",
        "over 30 trials the NMPC has a smaller mean convergence time on every axis",
        "over 30 trials the NMPC has a smaller maximum convergence time on every axis",
        "the NMPC has a lower post-convergence position error (last 5 s)",
    ],
}
TOL = 1e-9


def ranges(values: Sequence[int]) -> str:
    """[0, 1, 2, 5] -> '0-2, 5'."""
    v = sorted(set(int(x) for x in values))
    out, i = [], 0
    while i < len(v):
        j = i
        while j + 1 < len(v) and v[j + 1] == v[j] + 1:
            j += 1
        out.append(f"{v[i]}" if i == j else f"{v[i]}-{v[j]}")
        i = j + 1
    return ", ".join(out)


def _clean(x):
    """JSON-safe: NaN/inf -> None, numpy scalars -> Python."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _public(row: Dict[str, Any]) -> Dict[str, Any]:
    return {k: v for k, v in row.items() if not k.startswith("_")}


def controller_summary(rows: List[dict], trials: List[TrialLog]) -> Dict[str, Any]:
    agg = aggregate(rows)
    s: Dict[str, Any] = {"aggregates": agg}
    s["trials_in_input"] = len(trials)
    s["trials_without_truth"] = len(trials) - len(rows)
    s["not_converged_trials"] = [r["trial"] for r in rows if not r.get("converged")]
    s["never_converged_trials"] = {
        a: [r["trial"] for r in rows if r.get(f"t_conv_{a}") is None] for a in AXES}
    sq = [r["rmse_last5_x"] ** 2 + r["rmse_last5_y"] ** 2 for r in rows]
    s["rmse_last5_position_pooled"] = math.sqrt(sum(sq) / len(sq)) if sq else None
    solve = [v for t in trials if t.controller == "nmpc" and t.get("CONTROLLER_STATUS")
             for v in t.series["CONTROLLER_STATUS"].solve_ms.tolist()]
    if solve:
        s["solve_ms_all_steps"] = {
            "steps": len(solve), "p50": percentile(solve, 0.5), "p90": percentile(solve, 0.9),
            "p99": percentile(solve, 0.99), "max": max(solve),
            "above_cap": None}
        cap = trials[0].cfg("nmpc.max_solve_ms")
        if isinstance(cap, (int, float)) and cap > 0:  # 0 = no wall-time cap
            s["solve_ms_all_steps"]["cap"] = cap
            s["solve_ms_all_steps"]["above_cap"] = sum(1 for v in solve if v > cap)
    terms: Dict[str, int] = {}
    for t in trials:
        for k, n in t.terminations.items():
            terms[k] = terms.get(k, 0) + n
    if terms and any(k for k in terms):
        s["terminations"] = terms
        cap = trials[0].cfg("nmpc.max_iterations")
        if isinstance(cap, int):
            s["max_iterations"] = cap
    return s


def _example(rows: Dict[str, List[dict]], k: Optional[int]) -> Dict[str, Any]:
    ex: Dict[str, Any] = {"trial": k}
    for c, rs in rows.items():
        r = next((r for r in rs if k is None or r["trial"] == k), None)
        if r is None:
            continue
        tc = {a: r.get(f"t_conv_{a}") for a in AXES}
        allv = None if any(v is None for v in tc.values()) else max(tc.values())
        ex[c] = {"t_conv": tc, "t_conv_all_axes": allv, "seed": r.get("seed")}
    return ex


def headline(summary: Dict[str, Dict[str, Any]], example: Dict[str, Any]) -> Dict[str, Any]:
    out: Dict[str, Any] = {"paper": PAPER, "ours": {}, "holds": {}}
    out["ours"]["example_trial"] = example
    if "nmpc" not in summary or "random" not in summary:
        out["note"] = "needs both controllers; comparison not made"
        return out
    n, r = summary["nmpc"]["aggregates"], summary["random"]["aggregates"]
    per_axis = {}
    for kind in ("mean", "max"):
        per_axis[kind] = {}
        for a in AXES:
            vn, vr = n[a][f"t_conv_{kind}"], r[a][f"t_conv_{kind}"]
            nn, nr = n[a]["never_converged"], r[a]["never_converged"]
            if kind == "max":
                # a never-converged trial's convergence time exceeds the trial: infinite max
                vn_eff = math.inf if nn else vn
                vr_eff = math.inf if nr else vr
                holds = (vn_eff is not None and vr_eff is not None and vn_eff < vr_eff)
            else:
                holds = (vn is not None and vr is not None and vn < vr and nn <= nr)
            per_axis[kind][a] = {"nmpc": vn, "random": vr, "nmpc_never": nn,
                                 "random_never": nr, "holds": bool(holds)}
    out["ours"]["t_conv"] = per_axis
    pn, pr = summary["nmpc"]["rmse_last5_position_pooled"], summary["random"]["rmse_last5_position_pooled"]
    out["ours"]["rmse_last5_position_pooled"] = {"nmpc": pn, "random": pr}
    en, er = example.get("nmpc", {}).get("t_conv_all_axes"), example.get("random", {}).get("t_conv_all_axes")
    out["holds"] = {
        "example_trial_nmpc_faster": (en is not None and (er is None or en < er)),
        "mean_t_conv_lower_every_axis": all(per_axis["mean"][a]["holds"] for a in AXES),
        "max_t_conv_lower_every_axis": all(per_axis["max"][a]["holds"] for a in AXES),
        "post_convergence_position_error_lower": (pn is not None and pr is not None and pn < pr),
    }
    out["rules"] = ("mean: over the converged trials (as campaign.json), and the NMPC may not "
                    "have more never-converged trials; max: a never-converged trial counts as "
                    "infinite; example trial: the largest per-axis convergence time, "
                    "never = infinite; position error: sqrt(mean over trials of "
                    "rmse_x^2 + rmse_y^2), last window")
    return out


def _num(cell: str):
    if cell == "":
        return None
    try:
        return int(cell)
    except ValueError:
        pass
    try:
        return float(cell)
    except ValueError:
        return cell


def _same(ours, theirs) -> Optional[float]:
    """None if equal (within TOL), else the difference (inf for a null mismatch)."""
    if isinstance(ours, bool):
        ours = 1.0 if ours else 0.0
    if isinstance(theirs, bool):
        theirs = 1.0 if theirs else 0.0
    if ours is None or theirs is None:
        return None if ours is None and theirs is None else math.inf
    if isinstance(ours, str) or isinstance(theirs, str):
        return None if str(ours) == str(theirs) else math.inf
    if isinstance(ours, int) and isinstance(theirs, int):
        return None if ours == theirs else float(abs(ours - theirs))
    o, t = float(ours), float(theirs)
    if math.isnan(o) and math.isnan(t):
        return None
    d = abs(o - t)
    return None if d <= TOL * max(1.0, abs(t)) else d


def _flatten(j: Dict[str, Any], prefix: str = "") -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    for k, v in j.items():
        key = f"{prefix}_{k}" if prefix else k
        if isinstance(v, dict):
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


def check(ds: Dataset, rows: Dict[str, List[dict]]) -> Dict[str, Any]:
    """Our per-trial numbers against summary.csv (or results/*.json) and our aggregates
    against campaign.json."""
    ref: Dict[tuple, Dict[str, Any]] = {}
    source = None
    if ds.summary:
        source = "summary.csv"
        for r in ds.summary:
            try:
                key = (r["controller"], int(r["trial"]))
            except (KeyError, ValueError):
                continue
            ref[key] = {k: (_num(v) if k != "controller" else v) for k, v in r.items()}
    elif ds.results:
        source = "results/*.json"
        for (c, k), r in ds.results.items():
            ref[(c, k)] = _flatten(r)
    out: Dict[str, Any] = {"against": source, "compared_trials": 0, "compared_values": 0,
                           "max_abs_diff": 0.0, "mismatches": [], "missing_in_reference": [],
                           "missing_logs": [], "truncated_not_compared": []}
    if source is None:
        out["note"] = "no summary.csv or results/*.json: nothing to check against"
        out["ok"] = None
        return out
    seen = set()
    for c, rs in rows.items():
        for r in rs:
            key = (c, r["trial"])
            seen.add(key)
            if r.get("_truncated"):
                out["truncated_not_compared"].append(f"{c}/{r['trial']}")
                continue
            theirs = ref.get(key)
            if theirs is None:
                out["missing_in_reference"].append(f"{c}/{r['trial']}")
                continue
            out["compared_trials"] += 1
            for name, v in _public(r).items():
                if name in ("controller", "trial") or name not in theirs:
                    continue
                d = _same(v, theirs[name])
                out["compared_values"] += 1
                if d is None:
                    if v is not None and theirs[name] is not None and not isinstance(v, str):
                        out["max_abs_diff"] = max(out["max_abs_diff"],
                                                  abs(float(v) - float(theirs[name])))
                    continue
                out["mismatches"].append({"trial": f"{c}/{r['trial']}", "key": name,
                                          "ours": v, "reference": theirs[name]})
    ours_keys = {k for rs in rows.values() for r in rs for k in r}
    out["reference_keys_not_recomputed"] = sorted(
        {k for r in ref.values() for k in r} - ours_keys - {"wall_s"})
    all_logs = {(c, t.trial) for c, ts in ds.trials.items() for t in ts}
    out["missing_logs"] = [f"{c}/{k}" for (c, k) in sorted(ref) if (c, k) not in all_logs]
    out["trials_without_truth"] = [f"{c}/{k}" for (c, k) in sorted(all_logs - seen)]
    # campaign.json aggregates
    aggs = (ds.campaign or {}).get("aggregates")
    if aggs and not out["missing_logs"] and not out["truncated_not_compared"]:
        out["aggregates_against"] = "campaign.json"
        out["aggregate_mismatches"] = []
        for c, theirs in aggs.items():
            ours = _flatten(aggregate(rows.get(c, [])))
            for name, v in _flatten(theirs).items():
                d = _same(ours.get(name), v)
                out["compared_values"] += 1
                if d is not None:
                    out["aggregate_mismatches"].append({"controller": c, "key": name,
                                                        "ours": ours.get(name), "reference": v})
    out["ok"] = not out["mismatches"] and not out.get("aggregate_mismatches")
    return out


def build(ds: Dataset, rows: Dict[str, List[dict]], params: MetricsParams, k: Optional[int],
          written: List[str], skipped: List[str], out: Path) -> Dict[str, Any]:
    version = next((t.meta["obsloc_version"] for t in ds.all_trials() if t.meta), None)
    summary = {c: controller_summary(rows.get(c, []), ts) for c, ts in ds.trials.items()}
    example = _example(rows, k)
    rep = {
        "source": str(ds.path),
        "kind": ds.kind,
        "obsloc_version": version,
        "metrics_params": {"position_threshold": params.position_threshold,
                           "yaw_threshold": params.yaw_threshold,
                           "last_window": params.last_window},
        "example_trial": k,
        "controllers": summary,
        "paper_headline": headline(summary, example),
        "check": check(ds, rows),
        "trials": [_public(r) for c in rows for r in rows[c]],
        "truncated_logs": [str(t.path) for t in ds.all_trials() if t.truncated],
        "unreadable_logs": list(ds.unreadable),
        "figures": sorted(Path(p).name for p in written if p.endswith(".png")),
        "skipped": list(skipped),
    }
    return _clean(rep)


def _fmt(v, unit: str = "", digits: int = 2) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int,)) and not isinstance(v, bool):
        return f"{v}{unit}"
    return f"{v:.{digits}f}{unit}"


def markdown(rep: Dict[str, Any]) -> str:
    L: List[str] = []
    P = rep["metrics_params"]
    L.append("# obsloc analysis report\n")
    L.append(f"- input: `{rep['source']}` ({rep['kind']})")
    if rep.get("obsloc_version"):
        L.append(f"- obsloc version: {rep['obsloc_version']}")
    L.append(f"- thresholds: position {P['position_threshold']:g} m, yaw "
             f"{P['yaw_threshold']:g} rad; post-convergence window: last "
             f"{P['last_window']:g} s")
    if rep["kind"] == "log":  # one run: no example to pick, no trial index (-1) to name
        L.append("- one run (figs. 2, 3, 8 show it)")
    else:
        L.append(f"- example trial (figs. 2, 3, 8): {rep['example_trial']}")
    L.append("- every number below is recomputed from the LCM logs\n")

    H = rep["paper_headline"]
    L.append("## The paper's headline beside ours\n")
    ex = H["ours"]["example_trial"]
    if "holds" in H and H["holds"]:
        hd = H["holds"]
        L.append("| claim | paper | ours | holds |")
        L.append("|---|---|---|---|")
        en = ex.get("nmpc", {}).get("t_conv_all_axes")
        er = ex.get("random", {}).get("t_conv_all_axes")
        L.append(f"| example trial convergence (all axes), NMPC vs random | about 5 s vs "
                 f"about 9 s | {_fmt(en, ' s') if en is not None else 'never'} vs "
                 f"{_fmt(er, ' s') if er is not None else 'never'} | "
                 f"{_fmt(hd['example_trial_nmpc_faster'])} |")
        tc = H["ours"]["t_conv"]
        for kind in ("mean", "max"):
            cells = []
            for a in AXES:
                d = tc[kind][a]
                nv = (lambda v, n: ("never" if (kind == "max" and n) else _fmt(v, " s"))
                      + (f" (+{n} never)" if n and kind == "mean" else ""))
                cells.append(f"{a}: {nv(d['nmpc'], d['nmpc_never'])} vs "
                             f"{nv(d['random'], d['random_never'])}")
            L.append(f"| {kind} convergence time lower on every axis | yes | "
                     f"{'; '.join(cells)} | {_fmt(hd[f'{kind}_t_conv_lower_every_axis'])} |")
        pr = H["ours"]["rmse_last5_position_pooled"]
        L.append(f"| lower post-convergence position error | yes | RMSE "
                 f"{_fmt(pr['nmpc'], ' m', 3)} vs {_fmt(pr['random'], ' m', 3)} | "
                 f"{_fmt(hd['post_convergence_position_error_lower'])} |")
        L.append(f"\nRules: {H['rules']}.\n")
    else:
        L.append(H.get("note", "") + "\n")

    L.append("## Per controller\n")
    for c, s in rep["controllers"].items():
        A = s["aggregates"]
        L.append(f"### {c}\n")
        L.append(f"- trials: {A['trials']} with ground truth ({s['trials_in_input']} in the input); "
                 f"converged on all axes: {A['converged_all_axes']}")
        nc = s["not_converged_trials"]
        if rep["kind"] == "log":
            L.append(f"- converged (every axis below its threshold at the end): "
                     f"{'no' if nc else 'yes'}")
        else:
            L.append(f"- trials not converged (some axis never below its threshold at the end): "
                     f"{ranges(nc) if nc else 'none'}")
        L.append("")
        L.append("| axis | mean t_conv | median | max | never converged | RMSE last window (pooled) |")
        L.append("|---|---|---|---|---|---|")
        for a in AXES:
            d = A[a]
            unit = " rad" if a == "psi" else " m"
            L.append(f"| {a} | {_fmt(d['t_conv_mean'], ' s')} | {_fmt(d['t_conv_median'], ' s')} | "
                     f"{_fmt(d['t_conv_max'], ' s')} | {d['never_converged']} | "
                     f"{_fmt(d['rmse_last5_pooled'], unit, 3)} |")
        L.append(f"\nPooled position RMSE (x and y): {_fmt(s['rmse_last5_position_pooled'], ' m', 3)}.\n")
        sm = A["solve_ms"]
        if sm.get("median_of_trial_medians") is not None:
            L.append(f"Solve time per step: median of trial medians "
                     f"{_fmt(sm['median_of_trial_medians'], ' ms', 3)}, max of trial p99 "
                     f"{_fmt(sm['max_of_trial_p99'], ' ms', 3)}, max {_fmt(sm['max'], ' ms', 3)}; "
                     f"solver failures {A['solver_failures']}.")
        al = s.get("solve_ms_all_steps")
        if al:
            cap = (f"; {al['above_cap']} steps above the {al['cap']:g} ms cap"
                   if al.get("cap") is not None else "")
            L.append(f"Over all {al['steps']} steps: p50 {_fmt(al['p50'], ' ms', 3)}, "
                     f"p90 {_fmt(al['p90'], ' ms', 3)}, p99 {_fmt(al['p99'], ' ms', 3)}, "
                     f"max {_fmt(al['max'], ' ms', 3)}{cap}.")
        if s.get("terminations"):
            L.append("Solver terminations: " + ", ".join(
                f"{k or '(empty)'} {n}" for k, n in sorted(s["terminations"].items())) + ".")
            if "NO_CONVERGENCE" in s["terminations"]:
                it = s.get("max_iterations")
                L.append("(NO_CONVERGENCE is Ceres' name for a solve that stopped at its "
                         f"iteration cap, nmpc.max_iterations = {it if it is not None else '?'}, "
                         "before its tolerances: with the default real-time iteration (1) it is "
                         "the expected end of a step's solve, not a failure; failed solves are "
                         "the solver failures above.)")
        L.append("")

    L.append("## Trials\n")
    L.append("| controller | trial | seed | t_conv x | t_conv y | t_conv ψ | RMSE x | RMSE y | RMSE ψ | converged |")
    L.append("|---|---|---|---|---|---|---|---|---|---|")
    for r in rep["trials"]:
        L.append(f"| {r['controller']} | {r['trial']} | {r.get('seed')} | "
                 + " | ".join(("never" if r.get(f"t_conv_{a}") is None else _fmt(r[f't_conv_{a}'], ' s'))
                              for a in AXES) + " | "
                 + " | ".join(_fmt(r.get(f"rmse_last5_{a}"), "", 3) for a in AXES)
                 + f" | {_fmt(r.get('converged'))} |")
    L.append("")

    C = rep["check"]
    L.append("## Check against the C++ results\n")
    if C.get("against") is None:
        L.append(C.get("note", "") + "\n")
    else:
        L.append(f"- against {C['against']}: {C['compared_values']} values of "
                 f"{C['compared_trials']} trials compared, largest difference "
                 f"{C['max_abs_diff']:.3g}; mismatches: {len(C['mismatches'])}"
                 + (f"; campaign.json aggregates mismatches: {len(C['aggregate_mismatches'])}"
                    if "aggregate_mismatches" in C else ""))
        for m in (C["mismatches"] + C.get("aggregate_mismatches", []))[:20]:
            L.append(f"  - {m}")
        for key, what in (("truncated_not_compared", "truncated logs, not compared"),
                          ("missing_logs", "results without a readable log"),
                          ("missing_in_reference", "logs without a result row"),
                          ("trials_without_truth", "logs without truth (no metrics)"),
                          ("reference_keys_not_recomputed", "columns not recomputed")):
            if C.get(key):
                L.append(f"- {what}: {', '.join(C[key])}")
        L.append(f"- verdict: {'all equal' if C['ok'] else 'MISMATCH'}\n")
    if rep["truncated_logs"] or rep["unreadable_logs"]:
        L.append("## Damaged input\n")
        for p in rep["truncated_logs"]:
            L.append(f"- truncated (read up to the break): `{p}`")
        for p in rep["unreadable_logs"]:
            L.append(f"- unreadable: {p}")
        L.append("")
    L.append("## Figures\n")
    for f in rep["figures"]:
        L.append(f"- [{f}]({f}) (and .pdf)")
    for s in rep["skipped"]:
        L.append(f"- {s}")
    L.append("")
    return "\n".join(L)


def write(rep: Dict[str, Any], out: Path) -> List[str]:
    out = Path(out)
    pj, pm = out / "report.json", out / "report.md"
    from .figures import write_atomically  # whole or not at all (a full disk)
    write_atomically(pj, lambda f: f.write(json.dumps(rep, indent=2) + "\n"), binary=False)
    write_atomically(pm, lambda f: f.write(markdown(rep)), binary=False)
    return [str(pj), str(pm)]
