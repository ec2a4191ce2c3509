"""Tests of the analysis package (issue 5) on real logs made by the obsloc CLI.

A session fixture runs a small campaign (2 trials x nmpc, random, 8 s), a random-only sim
log and a formation sim log in a temporary directory; the tests then check the metrics
against the C++ results, the figures (written files and the Figure objects' artists and
data), the report, and the handling of damaged or partial inputs.
Skipped (with the reason) only when the obsloc binary is not built.
"""

from __future__ import annotations

import io
import json
import math
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from obsloc_analysis import figures as F
from obsloc_analysis import cli, logs, metrics, plot, report, stats

REPO = Path(__file__).resolve().parents[2]

BUILD = Path(os.environ.get("OBSLOC_BUILD_DIR") or REPO / "build")
OBSLOC = BUILD / "bin" / "obsloc"
WRAPPER = Path(sys.executable).with_name("obsloc-plot")  # the venv's console script
DURATION = 8.0
TRIALS = 2
ALL_FIGURES = ["states_random", "states_nmpc", "errors_random", "errors_nmpc",
               "convergence_time", "post_convergence_error", "inputs_nmpc", "nees",
               "observability", "solve_time"]
NMPC_ONLY = ["states_nmpc", "errors_nmpc", "inputs_nmpc", "solve_time"]


def _run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=120,
                          **kw)


def _cli(capsys, *args):
    """The CLI in this process (no interpreter start-up): (exit status, stdout, stderr)."""
    capsys.readouterr()
    rc = cli.main(["plot", *[str(a) for a in args]])
    out, err = capsys.readouterr()
    return rc, out, err


def _env():
    env = dict(os.environ)
    env.setdefault("OBSLOC_BUILD_DIR", str(BUILD))
    env.setdefault("OBSLOC_LCMTYPES_PYTHON", str(logs.lcmtypes_dir()))
    env["MPLBACKEND"] = "Agg"
    return env


@pytest.fixture(scope="session")
def data(tmp_path_factory):
    """Makes the inputs once with the real CLI: a campaign, a random-only log, a
    formation log."""
    if not OBSLOC.is_file() or not os.access(OBSLOC, os.X_OK):
        pytest.skip(f"obsloc binary not built ({OBSLOC})")
    root = tmp_path_factory.mktemp("analysis")
    cfg = root / "short.yaml"
    cfg.write_text(f"trial:\n  duration: {DURATION}\n")
    camp = root / "campaign"
    r = _run([OBSLOC, "campaign", "--out", camp, "--trials", TRIALS, "--jobs", 2,
              "--controllers", "nmpc,random", "--config", cfg])
    assert r.returncode == 0, r.stderr
    rand = root / "random.lcmlog"
    r = _run([OBSLOC, "sim", "--controller", "random", "--seed", 11, "--duration", DURATION,
              "--log", rand])
    assert r.returncode == 0, r.stderr
    form = root / "formation.lcmlog"
    r = _run([OBSLOC, "sim", "--controller", "nmpc", "--scenario", "formation", "--seed", 3,
              "--duration", 12, "--log", form])
    assert r.returncode == 0, r.stderr
    return {"root": root, "campaign": camp, "random": rand, "formation": form}


@pytest.fixture(scope="session")
def campaign(data):
    return logs.load(data["campaign"])


@pytest.fixture(scope="session")
def cli_campaign(data):
    """The campaign plotted through the obsloc-plot console script with the default --out."""
    r = _run([WRAPPER, data["campaign"]], env=_env(), cwd=data["root"])
    return r


def _summary(camp_dir: Path):
    rows = logs.read_summary_csv(camp_dir / "summary.csv")
    return {(r["controller"], int(r["trial"])): r for r in rows}


def _close(ours, cell: str, key: str):
    if cell == "":
        assert ours is None, f"{key}: ours {ours}, summary.csv null"
        return
    assert ours is not None, f"{key}: ours null, summary.csv {cell}"
    if isinstance(ours, bool):
        assert int(cell) == int(ours), key
    elif key == "seed":
        assert int(cell) == ours, key
    else:
        assert abs(float(cell) - float(ours)) <= 1e-9 * max(1.0, abs(float(cell))), \
            f"{key}: ours {ours!r}, summary.csv {cell}"


# ---------------------------------------------------------------------------------------
# Metrics, against the C++ ones

def test_wrap_angle_matches_cpp_convention():
    a = np.array([0.0, math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 2 * math.pi, 1.0,
                  -1.0, 7.0, -7.0, math.pi - 1e-12])
    w = metrics.wrap_angle(a)
    assert np.all(w >= -math.pi) and np.all(w < math.pi)
    assert w[1] == pytest.approx(-math.pi) and w[2] == -math.pi
    assert w[6] == 1.0 and w[7] == -1.0 and w[10] == math.pi - 1e-12
    assert w[8] == pytest.approx(7.0 - 2 * math.pi)
    assert w[9] == pytest.approx(-7.0 + 2 * math.pi)


def test_compute_metrics_definitions():
    p = metrics.MetricsParams(0.5, 0.25, 1.0)
    t = np.arange(0, 5.01, 0.5)  # 0 .. 5 s, 11 samples
    e = np.zeros((len(t), 3))
    e[:, 0] = [2, 1, 0.6, 0.1, 0.7, 0.2, 0.1, 0.0, 0.0, 0.0, 0.0]  # last above at 2.0 s
    e[:, 1] = 0.5                                                 # == threshold: not above
    e[:, 2] = 0.0
    e[-1, 2] = 0.3                                                # final sample above
    m = metrics.compute_metrics(t, e, p)
    assert m["t_conv"] == [2.5, 0.0, None]
    # window: t > 5 - 1 = 4, i.e. 4.5 and 5.0 (4.0 itself excluded)
    assert m["rmse_last"][0] == 0.0
    assert m["rmse_last"][1] == pytest.approx(0.5)
    assert m["rmse_last"][2] == pytest.approx(math.sqrt(0.3 ** 2 / 2))
    e2 = e.copy()
    e2[3, 1] = np.nan  # NaN counts as above the threshold
    assert metrics.compute_metrics(t, e2, p)["t_conv"][1] == 2.0


def _synthetic(est_psi, gt_psi, est_x=None, var=1.0):
    n = len(est_psi)
    u = np.arange(n, dtype=np.int64) * 10000
    z = np.zeros(n)
    cov = {f"P{r}{c}": np.full(n, var if r == c else 0.0) for r in range(3) for c in range(3)}
    est = logs.Series(u, {"x": z if est_x is None else np.asarray(est_x, float), "y": z,
                          "psi": np.asarray(est_psi, float), **cov})
    gt = logs.Series(u.copy(), {"x": z, "y": z, "psi": np.asarray(gt_psi, float)})
    return logs.TrialLog(path=Path("synthetic.lcmlog"), dt=0.01,
                         series={"RELATIVE_ESTIMATE": est, "GROUND_TRUTH": gt})


def test_yaw_error_is_wrapped_and_nees_uses_the_covariance():
    t = _synthetic([3.0, -3.0, 0.1, 3.1], [-3.0, 3.0, -0.1, 3.1], est_x=[1.0, 0, 0, 2.0],
                   var=4.0)
    te = metrics.trial_errors(t)
    np.testing.assert_allclose(te.err[:, 2], [6.0 - 2 * math.pi, -6.0 + 2 * math.pi, 0.2, 0.0])
    np.testing.assert_array_equal(te.t, [0.0, 0.01, 0.02, 0.03])
    _, nees = metrics.trial_nees(t)
    np.testing.assert_allclose(nees, (te.err ** 2).sum(axis=1) / 4.0)


def test_percentile_is_linear_between_order_statistics():
    assert metrics.percentile([3, 1, 2, 4], 0.5) == 2.5
    assert metrics.percentile([1, 2, 3, 4, 5], 0.99) == pytest.approx(4.96)
    assert metrics.percentile([7], 0.99) == 7


def test_trial_metrics_equal_summary_csv(data, campaign):
    summary = _summary(data["campaign"])
    assert len(summary) == 2 * TRIALS
    checked = 0
    for c, trials in campaign.trials.items():
        assert len(trials) == TRIALS
        for t in trials:
            assert not t.truncated
            ours = metrics.trial_metrics(t)
            row = summary[(c, t.trial)]
            for key in ("t_conv_x", "t_conv_y", "t_conv_psi", "rmse_last5_x", "rmse_last5_y",
                        "rmse_last5_psi", "converged", "min_distance", "max_abs_input",
                        "solve_ms_median", "solve_ms_p99", "solve_ms_max", "solver_failures",
                        "iterations_mean", "seed"):
                _close(ours[key], row[key], f"{c}/{t.trial} {key}")
                checked += 1
    assert checked == 2 * TRIALS * 15


def test_aggregates_equal_campaign_json(data, campaign):
    cj = json.loads((data["campaign"] / "campaign.json").read_text())
    for c, trials in campaign.trials.items():
        ours = metrics.aggregate([metrics.trial_metrics(t) for t in trials])
        theirs = cj["aggregates"][c]
        for a in metrics.AXES:
            for k, v in theirs[a].items():
                if v is None:
                    assert ours[a][k] is None, (c, a, k)
                else:
                    assert ours[a][k] == pytest.approx(v, rel=1e-12, abs=1e-12), (c, a, k)
        assert ours["converged_all_axes"] == theirs["converged_all_axes"]
        for k, v in theirs["solve_ms"].items():
            assert (ours["solve_ms"][k] is None) == (v is None)
            if v is not None:
                assert ours["solve_ms"][k] == pytest.approx(v, rel=1e-12)


def test_errors_pair_estimate_and_truth_by_utime(campaign):
    t = campaign.trials["random"][0]
    te = metrics.trial_errors(t)
    n = int(round(DURATION / 0.01)) + 1  # samples include t = 0
    assert len(te.t) == n and te.t[0] == 0.0 and te.t[-1] == pytest.approx(DURATION)
    est, gt = t.series["RELATIVE_ESTIMATE"], t.series["GROUND_TRUTH"]
    assert np.array_equal(est.utime, gt.utime)
    np.testing.assert_array_equal(te.err[:, 0], est.x - gt.x)
    assert np.all(np.abs(te.err[:, 2]) <= math.pi)


# ---------------------------------------------------------------------------------------
# The CLI on the campaign: every figure, the report

def test_cli_writes_every_figure(data, cli_campaign):
    assert cli_campaign.returncode == 0, cli_campaign.stderr
    out = data["campaign"] / "figures"
    blank = io.BytesIO()
    F.Figure(figsize=(7, 5)).savefig(blank, format="png", dpi=150)
    for name in ALL_FIGURES:
        png, pdf = out / f"{name}.png", out / f"{name}.pdf"
        assert png.is_file() and pdf.is_file(), name
        assert png.stat().st_size > 4 * len(blank.getvalue()), f"{name}.png looks blank"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert pdf.read_bytes()[:5] == b"%PDF-"
    # a localize campaign has no formation data: said on stderr, in one line
    lines = [ln for ln in cli_campaign.stderr.splitlines() if "formation_states.png" in ln]
    assert len(lines) == 1 and "FORMATION_REFERENCE" in lines[0]
    assert not (out / "formation_states.png").exists()


def test_report_numbers_equal_summary_csv(data, cli_campaign):
    assert cli_campaign.returncode == 0, cli_campaign.stderr
    out = data["campaign"] / "figures"
    rep = json.loads((out / "report.json").read_text())
    assert (out / "report.md").read_text().startswith("# obsloc analysis report")
    summary = _summary(data["campaign"])
    assert len(rep["trials"]) == len(summary)
    for r in rep["trials"]:
        row = summary[(r["controller"], r["trial"])]
        for key, v in r.items():
            if key in ("controller", "trial") or key not in row:
                continue
            _close(v, row[key], f"report {r['controller']}/{r['trial']} {key}")
    assert rep["check"]["ok"] is True
    assert rep["check"]["compared_values"] > 2 * TRIALS * 15
    assert rep["check"]["mismatches"] == [] and rep["check"]["aggregate_mismatches"] == []
    cj = json.loads((data["campaign"] / "campaign.json").read_text())
    for c in ("nmpc", "random"):
        ours = rep["controllers"][c]["aggregates"]
        for a in metrics.AXES:
            for k, v in cj["aggregates"][c][a].items():
                assert ours[a][k] == (pytest.approx(v) if v is not None else None), (c, a, k)
        # pooled RMSE = sqrt(mean of per-trial squared RMSE)
        rows = [summary[(c, k)] for k in range(TRIALS)]
        for a in metrics.AXES:
            pooled = math.sqrt(sum(float(r[f"rmse_last5_{a}"]) ** 2 for r in rows) / TRIALS)
            assert ours[a]["rmse_last5_pooled"] == pytest.approx(pooled, rel=1e-12)
    # the paper's headline is there beside ours
    h = rep["paper_headline"]
    assert h["paper"]["example_trial_convergence_s"] == {"nmpc": 5.0, "random": 9.0}
    assert set(h["holds"]) == {"example_trial_nmpc_faster", "mean_t_conv_lower_every_axis",
                               "max_t_conv_lower_every_axis",
                               "post_convergence_position_error_lower"}
    nm = rep["controllers"]["nmpc"]["solve_ms_all_steps"]
    assert nm["steps"] == TRIALS * int(round(DURATION / 0.01))
    assert nm["p50"] <= nm["p90"] <= nm["p99"] <= nm["max"]


def test_report_detects_a_wrong_summary(data, campaign, tmp_path):
    """The check is real: a changed cell in summary.csv is reported as a mismatch."""
    d = tmp_path / "camp"
    shutil.copytree(data["campaign"], d, ignore=shutil.ignore_patterns("figures"))
    text = (d / "summary.csv").read_text().splitlines()
    head = text[0].split(",")
    col = head.index("rmse_last5_x")
    cells = text[1].split(",")
    cells[col] = repr(float(cells[col]) + 1e-6)
    text[1] = ",".join(cells)
    (d / "summary.csv").write_text("\n".join(text) + "\n")
    ds = logs.load(d)
    rows = {c: [metrics.trial_metrics(t) for t in ts] for c, ts in ds.trials.items()}
    chk = report.check(ds, rows)
    assert chk["ok"] is False
    assert [m["key"] for m in chk["mismatches"]] == ["rmse_last5_x"]


# ---------------------------------------------------------------------------------------
# The Figure objects: artists and data

def _gid(ax, gid):
    return [a for a in ax.get_children() if a.get_gid() == gid]


def test_states_figure(campaign):
    p = metrics.MetricsParams()
    t = campaign.trials["nmpc"][0]
    fig = F.states(t, p)
    axes = fig.axes
    assert len(axes) == 3
    est, gt = t.series["RELATIVE_ESTIMATE"], t.series["GROUND_TRUTH"]
    for ax, name in zip(axes, ("x", "y", "psi")):
        e, g, b = _gid(ax, "estimate"), _gid(ax, "truth"), _gid(ax, "band")
        assert len(e) == 1 and len(g) == 1 and len(b) == 1, name
        y = e[0].get_ydata()
        np.testing.assert_array_equal(y[np.isfinite(y)], getattr(est, name))
        yg = g[0].get_ydata()
        np.testing.assert_array_equal(yg[np.isfinite(yg)], getattr(gt, name))
        assert ax.get_ylabel().endswith("[m]" if name != "psi" else "[rad]")
    assert axes[-1].get_xlabel() == "time [s]"
    # the band is +-2 sigma of the logged covariance
    verts = _gid(axes[0], "band")[0].get_paths()[0].vertices
    assert verts[:, 1].max() == pytest.approx(np.max(est.x + 2 * np.sqrt(est.P00)), rel=1e-9)


def test_errors_figure_has_a_line_per_trial(campaign):
    p = metrics.MetricsParams()
    trials = campaign.trials["random"]
    fig = F.errors(trials, p, "random")
    for a, ax in enumerate(fig.axes[:3]):
        lines = _gid(ax, "trial")
        assert len(lines) == len(trials)
        assert len(_gid(ax, "threshold")) == 2
        te = metrics.trial_errors(trials[0])
        y = lines[0].get_ydata()
        np.testing.assert_allclose(y[np.isfinite(y)], te.err[:, a])
    assert max(abs(v) for v in fig.axes[2].get_ylim()) < 3.5  # wrapped yaw


def test_convergence_and_distribution_figures(campaign):
    p = metrics.MetricsParams()
    rows = {c: [metrics.trial_metrics(t) for t in ts] for c, ts in campaign.trials.items()}
    fig = F.convergence_time(rows, DURATION, p)
    ax = fig.axes[0]
    for c in rows:
        n_boxes = sum(1 for a in metrics.AXES
                      if any(r[f"t_conv_{a}"] is not None for r in rows[c]))
        assert len([a for a in ax.patches if a.get_gid() == f"box_{c}"]) == n_boxes, c
    n_never = sum(1 for c in rows for a in metrics.AXES
                  if any(r[f"t_conv_{a}"] is None for r in rows[c]))
    assert len(_gid(ax, "never")) == n_never
    # never-converged markers sit above the trial end, not dropped
    for m in _gid(ax, "never"):
        assert m.get_offsets()[0][1] > DURATION
    wins = {c: [metrics.window_errors(t, p) for t in ts] for c, ts in campaign.trials.items()}
    assert all(len(w) == int(round(5.0 / 0.01)) for ws in wins.values() for w in ws)
    fig = F.post_convergence_error(wins, p)
    for ax in fig.axes[:2]:
        for c in wins:
            assert [a for a in ax.patches if a.get_gid() == f"hist_{c}"], c
        assert ax.get_xlabel().endswith("error [m]")


def test_inputs_nees_observability_solve_time_figures(campaign):
    nm = campaign.trials["nmpc"][0]
    fig = F.inputs(nm, 2.0)
    cmd = nm.series["VELOCITY_COMMAND"]
    assert len(fig.axes) == 4
    for ax, key in zip(fig.axes, ("vix", "viy", "vjx", "vjy")):
        (line,) = _gid(ax, "input")
        np.testing.assert_array_equal(line.get_ydata(), getattr(cmd, key))
        assert len(_gid(ax, "limit")) == 2
    nees = {c: [metrics.trial_nees(t) for t in ts] for c, ts in campaign.trials.items()}
    fig = F.nees(nees)
    assert len(fig.axes) == 2
    lo, hi = stats.nees_band(TRIALS)
    for ax, c in zip(fig.axes, nees):
        (line,) = _gid(ax, "mean_nees")
        mean = np.mean([n for _, n in nees[c]], axis=0)
        np.testing.assert_allclose(line.get_ydata(), mean, rtol=1e-12)
        band = _gid(ax, "chi2_band")[0].get_paths()[0].vertices[:, 1]
        assert band.min() == pytest.approx(lo) and band.max() == pytest.approx(hi)
        assert ax.get_yscale() == "log"
    fo = {c: [(t.times(t.series["CONTROLLER_STATUS"].utime),
               t.series["CONTROLLER_STATUS"].f_O) for t in ts]
          for c, ts in campaign.trials.items()}
    fig = F.observability(fo)
    ax = fig.axes[0]
    assert len(_gid(ax, "median")) == 2 and len(_gid(ax, "trial")) == 2 * TRIALS
    assert ax.get_yscale() == "log"
    fig = F.solve_time(campaign.trials["nmpc"], 5.0)
    assert len(_gid(fig.axes[0], "stat")) == 4 and _gid(fig.axes[0], "cap")


def test_chi2_quantiles():
    assert stats.chi2_ppf(0.025, 3) == pytest.approx(0.2157953, abs=1e-6)
    assert stats.chi2_ppf(0.975, 3) == pytest.approx(9.3484036, abs=1e-6)
    assert stats.chi2_ppf(0.975, 90) == pytest.approx(118.1358926, abs=1e-5)
    lo, hi = stats.nees_band(30)
    assert lo < 3 < hi and hi - lo < 2.0


def test_config_yaml_is_read(campaign):
    t = campaign.trials["nmpc"][0]
    assert t.cfg("trial.dt") == 0.01 and t.cfg("trial.duration") == DURATION
    assert t.cfg("metrics.position_threshold") == 0.5
    assert t.cfg("nmpc.x_lower") == [-4.0, -4.0, -15.0]
    assert t.cfg("ekf.gating") is False
    assert t.cfg("no.such.key", 7) == 7


# ---------------------------------------------------------------------------------------
# Single logs, partial and damaged inputs

def test_trial_selection_and_missing_trial(data, campaign, tmp_path, capsys):
    res = plot.plot(campaign, tmp_path / "k1", trial_k=1, formats=("png",),
                    only=["states_nmpc"])
    assert res.report["example_trial"] == 1
    assert res.report["figures"] == ["states_nmpc.png"]
    assert res.report["paper_headline"]["ours"]["example_trial"]["nmpc"]["seed"] == \
        campaign.trials["nmpc"][1].seed
    rc, _, err = _cli(capsys, data["campaign"], "--trial", 7, "--out", tmp_path / "k7")
    assert rc == 2 and "no trial 7" in err and str(data["campaign"]) in err


def test_truncated_log_is_read_up_to_the_break(data, tmp_path, capsys):
    full = data["campaign"] / "logs" / "nmpc" / "trial-000.lcmlog"
    cut = tmp_path / "cut.lcmlog"
    raw = full.read_bytes()
    # Cut inside the header of the middle event (a cut at a boundary would be a whole log).
    offsets = [e.offset for e in logs.read_events(full, [])]
    cut.write_bytes(raw[: offsets[len(offsets) // 2] + 10])
    whole = logs.read_log(full)
    with pytest.warns(logs.LogTruncatedWarning) as rec:
        t = logs.read_log(cut)
    msg = str(rec[0].message)
    assert str(cut) in msg and f"read {t.n_events} events" in msg
    assert t.truncated and 0.3 * whole.n_events < t.n_events < 0.7 * whole.n_events
    n = len(t.series["RELATIVE_ESTIMATE"])
    np.testing.assert_array_equal(t.series["RELATIVE_ESTIMATE"].utime,
                                  whole.series["RELATIVE_ESTIMATE"].utime[:n])
    # and the CLI plots it, saying so on stderr, exit 0
    rc, _, err = _cli(capsys, cut, "--format", "png", "--only", "states")
    assert rc == 0, err
    assert any("truncated" in ln and "cut.lcmlog" in ln for ln in err.splitlines())
    assert (tmp_path / "cut-figures" / "states_nmpc.png").is_file()


def test_random_only_log_skips_nmpc_figures(data, capsys):
    made = ["states_random", "errors_random", "observability"]
    rc, _, err = _cli(capsys, data["random"], "--format", "png",
                      "--only", ",".join(NMPC_ONLY + made))
    assert rc == 0, err
    out = data["random"].parent / "random-figures"  # default: beside the log
    for name in NMPC_ONLY:
        assert not (out / f"{name}.png").exists(), name
        assert any(f"{name}.png" in ln and "skipped" in ln and "nmpc" in ln
                   for ln in err.splitlines()), name
    for name in made:
        assert (out / f"{name}.png").is_file(), name
    # one line per message
    assert all(ln.startswith("obsloc-plot: ") for ln in err.splitlines())
    rep = json.loads((out / "report.json").read_text())
    assert rep["kind"] == "log" and list(rep["controllers"]) == ["random"]


def test_formation_log_gives_formation_figures(data, tmp_path):
    ds = logs.load(data["formation"])
    res = plot.plot(ds, tmp_path / "form", formats=("png",),
                    only=["formation_states", "formation_world"])
    assert res.report["figures"] == ["formation_states.png", "formation_world.png"]
    assert res.skipped == []
    t = ds.all_trials()[0]
    assert t.scenario == "formation" and t.has("FORMATION_REFERENCE")
    fig = F.formation_states(t, t.cfg("task.circle_start"))
    ref = t.series["FORMATION_REFERENCE"]
    for ax, name in zip(fig.axes[:2], ("x", "y")):
        (line,) = _gid(ax, "reference")
        np.testing.assert_array_equal(line.get_ydata(), getattr(ref, name))
        assert _gid(ax, "estimate") and _gid(ax, "truth")
    fig = F.formation_world(t, (10.0, 20.0))
    ax = fig.axes[0]
    (li,), (lj,) = _gid(ax, "robot_i"), _gid(ax, "robot_j")
    gt = t.series["GROUND_TRUTH"]
    sel = (t.times(gt.utime) >= 10.0) & (t.times(gt.utime) <= 20.0)
    np.testing.assert_array_equal(li.get_xdata(), gt.xi[sel])
    np.testing.assert_array_equal(lj.get_ydata(), gt.yj[sel])
    assert ax.get_xlabel() == "world x [m]"


def test_live_recording_without_meta_and_truth(data, tmp_path, capsys):
    """An lcm-logger-like log: wall-clock event times, no TRIAL_META, no GROUND_TRUTH."""
    import lcm
    src = data["campaign"] / "logs" / "nmpc" / "trial-001.lcmlog"
    live = tmp_path / "lcmlog-live.00"
    w = lcm.EventLog(str(live), "w", overwrite=True)
    for ev in lcm.EventLog(str(src), "r"):
        if ev.channel not in ("TRIAL_META", "GROUND_TRUTH"):
            w.write_event(1_700_000_000_000_000 + ev.timestamp, ev.channel, ev.data)
    w.close()
    rc, _, err = _cli(capsys, live, "--format", "png", "--out", tmp_path / "f",
                      "--only", "states,errors,inputs_nmpc")
    assert rc == 0, err
    err = err.splitlines()
    assert any("errors_nmpc.png" in ln and "GROUND_TRUTH" in ln for ln in err)
    assert any("TRIAL_META" in ln for ln in err)
    assert (tmp_path / "f" / "states_nmpc.png").is_file()
    assert (tmp_path / "f" / "inputs_nmpc.png").is_file()
    t = logs.read_log(live)
    assert t.controller == "nmpc" and t.meta is None  # from CONTROLLER_STATUS
    fig = F.states(t, metrics.MetricsParams())
    assert all(not _gid(ax, "truth") and _gid(ax, "estimate") for ax in fig.axes)


def test_an_estimator_outage_is_a_break_not_a_line_or_a_wedge(data, tmp_path):
    """Issue 20, item 7: no RELATIVE_ESTIMATE for 2 s (an estimator down) is drawn as a gap in
    the estimate, its 2-sigma band and the errors, instead of straight lines across it."""
    import lcm
    src = data["campaign"] / "logs" / "nmpc" / "trial-001.lcmlog"
    cut = tmp_path / "outage.lcmlog"
    t0 = None
    w = lcm.EventLog(str(cut), "w", overwrite=True)
    for ev in lcm.EventLog(str(src), "r"):
        t0 = ev.timestamp if t0 is None else t0
        if ev.channel == "RELATIVE_ESTIMATE" and 2.0e6 <= ev.timestamp - t0 < 4.0e6:
            continue
        w.write_event(ev.timestamp, ev.channel, ev.data)
    w.close()
    t = logs.read_log(cut)
    tt = t.times(t.series["RELATIVE_ESTIMATE"].utime)
    fig = F.states(t, metrics.MetricsParams())
    for ax in fig.axes:
        (line,) = _gid(ax, "estimate")
        x, y = line.get_xdata(), line.get_ydata()
        hole = np.flatnonzero(np.isnan(y))
        assert len(hole) >= 1, "the line bridges the outage"
        assert any(x[k - 1] < 2.1 and x[k + 1] > 3.9 for k in hole)
        band = _gid(ax, "band")[0]
        verts = np.concatenate([p.vertices for p in band.get_paths()])
        assert not np.any((verts[:, 0] > 2.05) & (verts[:, 0] < 3.95)), "a wedge over the outage"
    fig = F.errors([t], metrics.MetricsParams(), "nmpc")
    for ax in fig.axes:
        (line,) = _gid(ax, "trial")
        assert np.isnan(line.get_ydata()).any()
    # Without an outage nothing is broken: the line has as many points as estimates.
    fig = F.states(logs.read_log(src), metrics.MetricsParams())
    (line,) = _gid(fig.axes[0], "estimate")
    assert not np.isnan(line.get_ydata()).any()
    assert len(tt) < len(line.get_ydata())


def test_the_solve_time_figure_draws_windows_and_the_report_explains_no_convergence(
        campaign, cli_campaign, data):
    """Issue 20, item 7: the solve time over the trial as per-second median/p99 lines and max
    dots (not a line through every step's max), and report.md says NO_CONVERGENCE is the
    expected iteration cap."""
    trials = campaign.trials["nmpc"]
    fig = F.solve_time(trials)
    ax = fig.axes[1]
    (mx,) = _gid(ax, "solve_max")
    assert mx.get_linestyle() == "None" and mx.get_marker() == "."
    steps = sum(len(tr.series["CONTROLLER_STATUS"].solve_ms) for tr in trials)
    assert len(mx.get_xdata()) < steps / 50
    (med,) = _gid(ax, "solve_median")
    allv = np.concatenate([tr.series["CONTROLLER_STATUS"].solve_ms for tr in trials])
    assert np.min(med.get_ydata()) >= np.min(allv) and np.max(med.get_ydata()) <= np.max(allv)
    assert cli_campaign.returncode == 0, cli_campaign.stderr
    text = (data["campaign"] / "figures" / "report.md").read_text()
    assert "NO_CONVERGENCE" in text  # the default real-time iteration: one iteration a step
    assert "its iteration cap, nmpc.max_iterations = 1, before its tolerances" in text


@pytest.mark.parametrize("content", [b"", b"this is not an LCM log\n", b"\xed\xa1\xda\x01\x00"])
def test_unreadable_input_exits_nonzero_naming_the_file(tmp_path, content, data, capsys):
    bad = tmp_path / "bad.lcmlog"
    bad.write_bytes(content)
    rc, _, err = _cli(capsys, bad)
    assert rc == 1  # a data error, as obsloc's (2: usage errors only)
    assert str(bad) in err and "error" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "bad-figures").exists()
    with pytest.raises(logs.LogError, match="bad.lcmlog"):
        logs.read_log(bad)


def test_missing_input_and_empty_directory(tmp_path, data, capsys):
    rc, _, err = _cli(capsys, tmp_path / "nothing-here")
    assert rc == 1 and "nothing-here" in err
    (tmp_path / "empty").mkdir()
    rc, _, err = _cli(capsys, tmp_path / "empty")
    assert rc == 1 and str(tmp_path / "empty") in err


def test_usage_lines_name_the_console_scripts_and_usage_errors_exit_2(tmp_path):
    """Issue 20, item 7: obsloc-plot's usage and errors name obsloc-plot, not python -m."""
    for args, code in (([], 2), (["--bogus", "x"], 2), (["x", "--trial", "k"], 2),
                       (["--help"], 0)):
        r = _run([WRAPPER, *args], env=_env())
        assert r.returncode == code, (args, r.stderr)
        text = r.stdout if code == 0 else r.stderr
        assert text.startswith("usage: obsloc-plot "), (args, text)
        assert "python -m" not in text and "{plot,compare}" not in text, (args, text)
        if code:
            assert "obsloc-plot: error: " in r.stderr, (args, r.stderr)
    r = _run([Path(sys.executable).with_name("obsloc-compare"), "--a", "x", "--b", "y", "--bogus"],
             env=_env())
    assert r.returncode == 2 and r.stderr.startswith("usage: obsloc-compare "), r.stderr
    assert "obsloc-compare: error: unrecognized arguments: --bogus" in r.stderr
    # python -m obsloc_analysis plot: the same parser.
    r = _run([sys.executable, "-m", "obsloc_analysis", "plot", "--bogus"], env=_env())
    assert r.returncode == 2 and r.stderr.startswith("usage: obsloc-plot "), r.stderr


def test_campaign_with_a_damaged_log(data, tmp_path, capsys):
    d = tmp_path / "camp"
    shutil.copytree(data["campaign"], d, ignore=shutil.ignore_patterns("figures"))
    (d / "logs" / "random" / "trial-001.lcmlog").write_bytes(b"garbage")
    log = d / "logs" / "nmpc" / "trial-001.lcmlog"
    raw = log.read_bytes()
    # Cut inside the first event header after 3/4 of the file (a cut at a fixed byte count
    # can land on an event boundary, and then the log is whole, only shorter).
    cut = raw.find(b"\xed\xa1\xda\x01", len(raw) * 3 // 4) + 10
    assert cut > 10
    log.write_bytes(raw[:cut])
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        ds = logs.load(d, jobs=1)
    texts = [str(w.message) for w in rec]
    assert any("trial-001.lcmlog" in s and "truncated" in s for s in texts)
    assert len(ds.unreadable) == 1 and "random/trial-001.lcmlog" in ds.unreadable[0]
    res = plot.plot(ds, d / "figures", formats=("png",), only=["convergence_time"])
    assert res.report["figures"] == ["convergence_time.png"]
    chk = res.report["check"]
    assert chk["truncated_not_compared"] == ["nmpc/1"]
    assert chk["missing_logs"] == ["random/1"]
    assert chk["mismatches"] == []  # the intact trials still equal summary.csv
    rc, _, err = _cli(capsys, d, "--format", "png", "--jobs", 1, "--only", "observability")
    assert rc == 1 and "unreadable" in err and "random/trial-001.lcmlog" in err
