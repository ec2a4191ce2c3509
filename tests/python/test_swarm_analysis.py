"""The analysis of swarm runs (sim.robots M > 2) on real logs made by the obsloc CLI.

A module fixture runs a small swarm campaign (3 trials, M = 3, 8 s) and one swarm sim
(with its --json); the tests check the swarm log reader against the log's own geometry,
the recomputed metrics against the C++ numbers (sim --json, results/*.json, campaign.json)
within 1e-9, with the C++ files removed to show the numbers come from the logs, the
figures (files and artists) and report, and the refusal of damaged swarm logs.
Skipped (with the reason) only when the obsloc binary is not built.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from obsloc_analysis import cli, logs, report
from obsloc_analysis import swarm_figures as SF
from obsloc_analysis import swarm_logs as S
from obsloc_analysis import swarm_metrics as SM

REPO = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("OBSLOC_BUILD_DIR") or REPO / "build")
OBSLOC = BUILD / "bin" / "obsloc"
DURATION = 8.0
TRIALS = 3
M = 3
TOL = 1e-9
NOT_IN_LOGS = {"wall_s", "reseeds"}
FIGS = ["swarm_states_f1", "swarm_states_f2", "swarm_errors_f1", "swarm_errors_f2",
        "swarm_world", "swarm_convergence_time"]


def _run(*args):
    p = subprocess.run([str(OBSLOC), *map(str, args)], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, f"obsloc {' '.join(map(str, args))}: {p.stderr}"
    return p


def _cli(capsys, *args):
    capsys.readouterr()
    rc = cli.main(["plot", *[str(a) for a in args]])
    out, err = capsys.readouterr()
    return rc, out, err


def _close(ours, theirs, what):
    """Equal within TOL (relative above 1), None for None, exact for the rest."""
    if theirs is None or ours is None or isinstance(theirs, (str, bool)):
        assert ours == theirs, (what, ours, theirs)
        return
    assert abs(float(ours) - float(theirs)) <= TOL * max(1.0, abs(float(theirs))), \
        (what, ours, theirs)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    if not OBSLOC.is_file() or not os.access(OBSLOC, os.X_OK):
        pytest.skip(f"obsloc binary not built ({OBSLOC})")
    root = tmp_path_factory.mktemp("swarm")
    cfg = root / "short.yaml"
    cfg.write_text(f"trial:\n  duration: {DURATION}\n")
    camp = root / "campaign"
    _run("campaign", "--out", camp, "--controllers", "random", "--trials", TRIALS,
         "--robots", M, "--config", cfg, "--jobs", 2)
    one = root / "one.lcmlog"
    p = _run("sim", "--robots", M, "--seed", 5, "--duration", DURATION, "--log", one, "--json")
    # The formation task, its circle starting inside the run: the slot-tracking figures.
    form_cfg = root / "formation.yaml"
    form_cfg.write_text(f"trial:\n  duration: {DURATION}\ntask:\n  scenario: formation\n"
                        f"  circle_start: {DURATION / 2}\n")
    form = root / "formation.lcmlog"
    q = _run("sim", "--robots", M, "--seed", 5, "--config", form_cfg, "--log", form, "--json")
    return {"root": root, "campaign": camp, "one": one, "one_json": json.loads(p.stdout),
            "formation": form, "formation_json": json.loads(q.stdout)}


@pytest.fixture(scope="module")
def plotted(data):
    """The campaign plotted once with every figure (PNG only)."""
    rc = cli.main(["plot", str(data["campaign"]), "--format", "png", "--jobs", "1"])
    out = data["campaign"] / "figures"
    return rc, out, json.loads((out / "report.json").read_text())


# ---------------------------------------------------------------------------------------
# The reader

def test_reader_gives_every_follower_and_robot(data):
    log = S.read_swarm_log(data["one"])
    n = int(DURATION * 100) + 1
    assert (log.robots, log.followers, log.estimator, log.range_pairs) == (M, (1, 2), "joint", "all")
    assert log.controller == "random" and log.seed == 5 and log.trial == -1
    assert log.pose.shape == (n, M, 4) and log.truth_rel.shape == (n, M - 1, 3)
    assert log.est.shape == (n, M - 1, 3) and log.cov.shape == (n, M - 1, 3, 3)
    assert log.counts["ODOMETRY_J2"] == n - 1 and log.counts["RANGE"] == n - 1
    np.testing.assert_allclose(log.cov, np.swapaxes(log.cov, 2, 3), atol=1e-12)
    # shared ranging, every pair in turn
    pairs, count = np.unique(log.range_pair, axis=0, return_counts=True)
    assert [tuple(p) for p in pairs] == [(0, 1), (0, 2), (1, 2)]
    assert count.max() - count.min() <= 1
    # the relative truth is the world poses seen from robot 0
    p0, yaw0 = log.pose[:, 0, :2], log.pose[:, 0, 2]
    for i, k in enumerate(log.followers):
        d = log.pose[:, k, :2] - p0
        np.testing.assert_allclose(np.cos(yaw0) * d[:, 0] + np.sin(yaw0) * d[:, 1],
                                   log.truth_rel[:, i, 0], atol=1e-9)
        np.testing.assert_allclose(-np.sin(yaw0) * d[:, 0] + np.cos(yaw0) * d[:, 1],
                                   log.truth_rel[:, i, 1], atol=1e-9)
        f = log.follower(k)
        assert f.t[0] == 0.0 and f.t[-1] == DURATION and len(f.t) == n
        np.testing.assert_array_equal(f.est, log.est[:, i])
        assert np.all(np.abs(f.err[:, 2]) <= math.pi)
    assert S.input_kind(data["one"])[0] == "swarm"
    assert S.input_kind(data["campaign"])[0] == "swarm"


def test_single_log_metrics_equal_sim_json(data):
    log = S.read_swarm_log(data["one"])
    row = SM.trial_row(log, SM.params_of(log)[0])
    ref = report._flatten(data["one_json"])
    assert set(ref) - set(row) == NOT_IN_LOGS
    for key in set(ref) - NOT_IN_LOGS:
        _close(row[key], ref[key], key)


def test_formation_tracking_from_the_log_equals_sim_json(data):
    log = S.read_swarm_log(data["formation"])
    row = SM.trial_row(log, SM.params_of(log)[0])
    ref = report._flatten(data["formation_json"])
    keys = [k for k in ref if "tracking" in k]
    assert len(keys) == 3 + (M - 1)
    assert ref["tracking_rmse_last5"] is not None and ref["tracking_rmse_last5"] > 0.0
    for key in keys:
        _close(row[key], ref[key], key)
    # The world figure marks each follower's slot at its instants (formation only); the slot
    # is where the reference puts it: robot 0's true pose and the slot's reference.
    fig = SF.world(log, at=[DURATION])
    slots = [a for a in fig.axes[0].lines if a.get_gid() == "slot_at"]
    assert len(slots) == M - 1
    i = len(log.world_times()) - 1
    x0, y0, yaw0 = log.pose[i, 0, :3]
    for k, line in zip(log.followers, slots):
        sx, sy = SM.slot_reference(log.cfg("task"), k, M, np.array([log.world_times()[i]]))[0]
        np.testing.assert_allclose([line.get_xdata()[0], line.get_ydata()[0]],
                                   [x0 + math.cos(yaw0) * sx - math.sin(yaw0) * sy,
                                    y0 + math.sin(yaw0) * sx + math.cos(yaw0) * sy])
    assert not [a for a in SF.world(S.read_swarm_log(data["one"])).axes[0].lines
                if a.get_gid() == "slot_at"]
    # Without the task: none, in both.
    plain = report._flatten(data["one_json"])
    assert all(plain[k] is None for k in plain if "tracking" in k)


def test_aggregate_rules():
    rows = [{"converged": True, "t_conv_slowest": 2.0, "rmse_pooled_x": 0.3,
             "rmse_pooled_y": 0.4, "rmse_pooled_psi": 0.1, "nees_mean": 3.0},
            {"converged": False, "t_conv_slowest": None, "rmse_pooled_x": 0.4,
             "rmse_pooled_y": 0.3, "rmse_pooled_psi": 0.2, "nees_mean": 5.0},
            {"converged": True, "t_conv_slowest": 6.0, "rmse_pooled_x": 0.0,
             "rmse_pooled_y": 0.0, "rmse_pooled_psi": 0.2, "nees_mean": 4.0},
            {"controller": "random"}]  # no truth: not counted
    a = SM.aggregate(rows)
    assert a["trials"] == 3 and a["converged_all_followers"] == 2
    assert a["t_conv_slowest_mean"] == 4.0 and a["t_conv_slowest_max"] == 6.0
    assert a["t_conv_slowest_median"] == 4.0
    assert a["rmse_last5_pooled"]["x"] == pytest.approx(math.sqrt(0.25 / 3))
    assert a["nees_mean"] == 4.0


# ---------------------------------------------------------------------------------------
# A campaign: figures, report, and the numbers against the C++ files

def test_campaign_figures_and_report(data, plotted):
    rc, out, rep = plotted
    assert rc == 0
    for name in FIGS:
        assert (out / f"{name}.png").stat().st_size > 10_000, name
    assert rep["swarm"] and rep["figures"] == sorted(f"{n}.png" for n in FIGS)
    assert rep["skipped"] == [] and rep["example_trial"] == 0
    md = (out / "report.md").read_text()
    for text in ("## The swarm per set-up", "all followers converged", "slowest t_conv mean",
                 "pooled RMSE x / y (m) / ψ (rad)", "mean NEES", "## Per follower",
                 "verdict: all equal"):
        assert text in md, text
    chk = rep["check"]
    assert chk["ok"] is True and chk["against"] == "results/*.json"
    assert chk["compared_trials"] == TRIALS and chk["mismatches"] == []
    assert chk["aggregate_mismatches"] == []
    assert chk["reference_keys_not_recomputed"] == sorted(NOT_IN_LOGS)


def _reference(camp: Path):
    res = {int(p.stem.split("-")[1]): report._flatten(json.loads(p.read_text()))
           for p in sorted((camp / "results" / "random").glob("*.json"))}
    agg = json.loads((camp / "campaign.json").read_text())["aggregates"]["random"]
    return res, agg


def _check_against(rep, res, agg):
    (setup,) = rep["setups"].values()
    assert (setup["robots"], setup["estimator"], setup["range_pairs"]) == (M, "joint", "all")
    trials = {r["trial"]: r for r in rep["trials"]}
    assert sorted(trials) == sorted(res) == list(range(TRIALS))
    n = 0
    for k, ref in res.items():
        for key in set(ref) - NOT_IN_LOGS:
            _close(trials[k][key], ref[key], f"trial {k} {key}")
            n += 1
    assert n == TRIALS * (len(res[0]) - len(NOT_IN_LOGS))
    ours = report._flatten(setup["aggregates"])
    assert set(ours) == set(report._flatten(agg))
    for key, v in report._flatten(agg).items():
        _close(ours[key], v, f"aggregate {key}")


def test_report_numbers_equal_the_cpp_results(data, plotted):
    res, agg = _reference(data["campaign"])
    _check_against(plotted[2], res, agg)


def test_numbers_come_from_the_logs(data, tmp_path, capsys):
    """Without results/, summary.csv and campaign.json the report has the same numbers."""
    res, agg = _reference(data["campaign"])
    d = tmp_path / "logs-only"
    shutil.copytree(data["campaign"] / "logs", d / "logs")
    rc, _, err = _cli(capsys, d, "--format", "png", "--only", "convergence", "--jobs", 1)
    assert rc == 0, err
    rep = json.loads((d / "figures" / "report.json").read_text())
    assert rep["check"]["against"] is None and rep["figures"] == ["swarm_convergence_time.png"]
    _check_against(rep, res, agg)


def test_figure_contents(data, plotted):
    ds = S.load_swarm(data["campaign"], jobs=1)
    log = ds.trials[0]
    params = SM.params_of(log)[0]
    fig = SF.world(log)
    ax = fig.axes[0]
    paths = {a.get_gid(): a for a in ax.get_lines() if (a.get_gid() or "").startswith("path_")}
    assert sorted(paths) == [f"path_{r}" for r in range(M)]
    np.testing.assert_array_equal(paths["path_0"].get_xdata(), log.pose[:, 0, 0])
    est = [a for a in ax.get_lines() if a.get_gid() == "estimate_at"]
    assert len(est) == 3 * (M - 1)  # 1 s, 5 s, end
    # the last estimate of follower 2 in the world: p_0 + R(yaw_0) [x_02, y_02]
    x0, y0, yaw0 = log.pose[-1, 0, :3]
    x, y = log.est[-1, 1, :2]
    np.testing.assert_allclose([est[-1].get_xdata()[0], est[-1].get_ydata()[0]],
                               [x0 + math.cos(yaw0) * x - math.sin(yaw0) * y,
                                y0 + math.sin(yaw0) * x + math.cos(yaw0) * y])
    fig = SF.follower_states(log, 2, params)
    for a, ax in enumerate(fig.axes):
        (line,) = [ln for ln in ax.get_lines() if ln.get_gid() == "estimate"]
        if a < 2:
            np.testing.assert_array_equal(line.get_ydata(), log.est[:, 1, a])
        assert [ln for ln in ax.get_lines() if ln.get_gid() == "truth"]
        assert [c for c in ax.collections if c.get_gid() == "band"]
    rows = {lab: [SM.trial_row(t, params) for t in ts] for lab, ts in
            (("set-up", ds.trials),)}
    fig = SF.convergence_time(rows, DURATION, params)
    keys = ("followers_1_t_conv", "followers_2_t_conv", "t_conv_slowest")
    boxes = [p for p in fig.axes[0].patches if p.get_gid() == "box_set-up"]
    assert len(boxes) == sum(any(r[k] is not None for r in rows["set-up"]) for k in keys)
    never = [c for c in fig.axes[0].collections if c.get_gid() == "never"]
    assert len(never) == sum(any(r[k] is None for r in rows["set-up"]) for k in keys)
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == \
        ["follower 1", "follower 2", "slowest follower"]


def test_single_log_is_plotted_beside_it(data, capsys):
    rc, _, err = _cli(capsys, data["one"], "--format", "png", "--only", "world,errors_f1")
    assert rc == 0, err
    out = data["one"].parent / "one-figures"
    assert sorted(p.name for p in out.glob("*.png")) == ["swarm_errors_f1.png", "swarm_world.png"]
    rep = json.loads((out / "report.json").read_text())
    assert rep["kind"] == "log" and rep["check"]["ok"] is None
    (row,) = rep["trials"]
    for key, v in report._flatten(data["one_json"]).items():
        if key not in NOT_IN_LOGS:
            _close(row[key], v, key)


# ---------------------------------------------------------------------------------------
# Bad input

def _damaged(src: Path, dst: Path, kind: str):
    raw = bytearray(src.read_bytes())
    evs = list(logs.read_events(src, []))
    ev = next(e for e in evs[len(evs) // 2:] if e.channel == "SWARM_ESTIMATE")
    if kind == "cut":
        raw = raw[:ev.offset + 20]  # inside the event header
    else:
        raw[ev.offset + 28 + len(ev.channel)] ^= 0xFF  # the type fingerprint
    dst.write_bytes(bytes(raw))
    return ev


@pytest.mark.parametrize("kind,what", [("cut", "truncated swarm log"),
                                       ("payload", "does not decode as swarm_estimate_t")])
def test_damaged_swarm_log_exits_1_naming_the_file(data, tmp_path, capsys, kind, what):
    bad = tmp_path / f"{kind}.lcmlog"
    ev = _damaged(data["one"], bad, kind)
    rc, _, err = _cli(capsys, bad, "--format", "png")
    assert rc == 1, err  # a data error (issue 20, item 7: as obsloc's; 2 for usage errors)
    assert len(err.splitlines()) == 1 and err.startswith("obsloc-plot: error: ")
    assert str(bad) in err and what in err and f"byte {ev.offset}" in err, err
    assert not (tmp_path / f"{kind}-figures").exists()
    with pytest.raises(logs.LogError, match=what):
        S.read_swarm_log(bad)


def test_campaign_with_a_truncated_swarm_log(data, tmp_path, capsys):
    d = tmp_path / "camp"
    shutil.copytree(data["campaign"], d, ignore=shutil.ignore_patterns("figures"))
    log = d / "logs" / "random" / "trial-001.lcmlog"
    _damaged(log, log, "cut")
    rc, _, err = _cli(capsys, d, "--format", "png", "--only", "convergence", "--jobs", 1)
    assert rc == 1 and "1 unreadable log(s) skipped" in err and str(log) in err, err
    rep = json.loads((d / "figures" / "report.json").read_text())
    chk = rep["check"]
    assert chk["missing_logs"] == ["random/1"] and chk["compared_trials"] == TRIALS - 1
    assert chk["mismatches"] == [] and "aggregate_mismatches" not in chk
    assert rep["unreadable_logs"] and str(log) in rep["unreadable_logs"][0]


def test_swarm_usage_errors(data, tmp_path, capsys):
    rc, _, err = _cli(capsys, data["campaign"], "--only", "states_nmpc", "--out", tmp_path / "a")
    assert rc == 2 and "states_nmpc" in err and "swarm" in err
    rc, _, err = _cli(capsys, data["campaign"], "--trial", 9, "--out", tmp_path / "b")
    assert rc == 2 and "no trial 9" in err and str(data["campaign"]) in err
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    shutil.copy(data["one"], mixed / "swarm.lcmlog")
    _run("sim", "--controller", "random", "--seed", 2, "--duration", 1, "--log",
         mixed / "pair.lcmlog")
    rc, _, err = _cli(capsys, mixed)
    assert rc == 1 and "two-robot" in err and "swarm" in err and str(mixed) in err
    assert not (mixed / "figures").exists()
