"""Replay's outputs for people (issue 19, items 3 and 4; docs/replay.md): estimates.csv,
the long-recording metrics in metrics.json, obsloc-plot's figures of one long recording,
the plausibility warnings on the input, end to end through the CLI."""

from __future__ import annotations

import json
import math
import re
import pathlib
import subprocess

import numpy as np
import pytest

from obsloc_analysis import replay_figures as RF
from obsloc_analysis import replay_plot as RP
from obsloc_analysis.metrics import wrap_angle
from obsloc_analysis.stats import chi2_ppf

from obsloc_cli import OBSLOC, ROOT, run
PLOT = ROOT / ".venv" / "bin" / "obsloc-plot"

pytestmark = pytest.mark.skipif(not OBSLOC.exists(), reason=f"{OBSLOC} is not built")

# 30 s at 4 Hz ranges with dropout bursts and a 5-s range outage: a long recording, short.
RECORDING = """trial:
  duration: 30.0
sim:
  range_period_steps: 25
faults:
  dropout_burst_rate: 0.1
  dropout_burst_duration: 1.5
  range_outage: [14.0, 19.0]
"""


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    d = tmp_path_factory.mktemp("flight")
    (d / "rec.yaml").write_text(RECORDING)
    sim = json.loads(run("sim", "--controller", "random", "--seed", 4, "--config", d / "rec.yaml",
                         "--log", d / "sim.lcm", "--json").stdout)
    run("export-csv", d / "sim.lcm", "--out", d / "sim.csv")
    lcm = run("replay", d / "sim.lcm", "--out", d / "r_lcm")
    csv = run("replay", d / "sim.csv", "--out", d / "r_csv", "--config", d / "rec.yaml")
    return {"dir": d, "sim": sim, "lcm": lcm, "csv": csv}


def read_csv(path):
    return RP.read_estimates_csv(pathlib.Path(path))


def test_estimates_csv_has_a_row_per_sample_with_truth_error_and_nees(flight):
    d = flight["dir"]
    out = d / "r_csv"
    assert sorted(p.name for p in out.iterdir()) == ["estimates.csv", "metrics.json",
                                                     "replay.json", "replay.lcm"]  # no .part left
    head = (out / "estimates.csv").read_text().splitlines()[:2]
    assert head[0] == "# obsloc replay estimates (docs/replay.md); from " + str(d / "sim.csv")
    assert head[1].split(",")[:5] == ["t", "utime", "x", "y", "psi"]
    c = read_csv(out / "estimates.csv")
    rep = json.loads((out / "replay.json").read_text())
    assert len(c["t"]) == rep["samples"] == 3001
    assert np.array_equal(c["t"], np.round(c["utime"] / 1e4) * 0.01)  # the trial's k * dt
    # Ranges: the cells that have one; 4 Hz less the dropouts and the outage.
    has = np.isfinite(c["range"])
    assert int(has.sum()) == rep["estimator"]["ranges_used"] < 120
    assert not has[(c["t"] > 14.0) & (c["t"] < 19.0)].any()
    assert np.all(np.isnan(c["innovation"][~has]))
    # err = estimate - truth (psi wrapped), NEES = err' P^-1 err, from the columns themselves.
    e = np.stack([c["x"] - c["x_true"], c["y"] - c["y_true"], wrap_angle(c["psi"] - c["psi_true"])], 1)
    assert np.allclose(e, np.stack([c["err_x"], c["err_y"], c["err_psi"]], 1), atol=1e-12)
    k = 1500
    P = np.array([[c["P_xx"][k], c["P_xy"][k], c["P_xpsi"][k]],
                  [c["P_xy"][k], c["P_yy"][k], c["P_ypsi"][k]],
                  [c["P_xpsi"][k], c["P_ypsi"][k], c["P_psipsi"][k]]])
    assert c["nees"][k] == pytest.approx(e[k] @ np.linalg.solve(P, e[k]), rel=1e-9)
    # The CSV and the LCM log of one run replay to the same estimates.
    b = read_csv(d / "r_lcm" / "estimates.csv")
    assert np.array_equal(b["x"], c["x"]) and np.array_equal(b["P_xy"], c["P_xy"])


def test_metrics_json_keeps_every_key_of_sim_json_and_adds_the_long_recording_figures(flight):
    sim, d = flight["sim"], flight["dir"]
    m = json.loads((d / "r_lcm" / "metrics.json").read_text())
    assert list(m)[:-1] == list(sim) and list(m)[-1] == "recording"
    for k in sim:
        if k != "wall_s":
            assert m[k] == sim[k], k
    assert json.loads(flight["lcm"].stdout) == m
    r = m["recording"]
    assert r["duration_s"] == 30.0 and r["samples"] == 3001
    assert r["longest_range_gap_s"] >= 5.0  # the outage, and then some of its neighbours' dropouts
    # The chi-square bands: computed (closed forms in C++), against the incomplete-gamma
    # implementation of the analysis package.
    for band, dof in ((r["nees"]["band_95"], 3), (r["nis"]["band_95"], 1)):
        assert band["dof"] == dof
        assert band["lower"] == pytest.approx(chi2_ppf(0.025, dof), rel=1e-9)
        assert band["upper"] == pytest.approx(chi2_ppf(0.975, dof), rel=1e-9)
    # The trial converged by its end, so it locked on, no later than its slowest axis.
    assert m["converged"] and r["lock_on_s"] is not None
    assert r["lock_on_s"] <= max(m["t_conv"].values())
    assert 0.0 < r["inside_after_lock_on"] <= 1.0
    assert r["rmse"]["after_lock_on"]["position"] < r["rmse"]["all"]["position"]
    # The seed: the recording's (TRIAL_META) for the log; the replay's --seed for the CSV,
    # as its replay.lcm's TRIAL_META and the figures say (was 0 beside "seed 1").
    assert m["seed"] == 4
    assert json.loads((d / "r_csv" / "metrics.json").read_text())["seed"] == 1
    assert json.loads((d / "r_csv" / "replay.json").read_text())["seed"] == {
        "value": 1, "from": "--seed (the recording has none)"}


def test_obsloc_plot_on_a_replay_directory_draws_the_long_recording_figures(flight, tmp_path):
    out = tmp_path / "fig"
    p = subprocess.run([str(PLOT), str(flight["dir"] / "r_csv"), "--out", str(out),
                        "--format", "png"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert sorted(f.name for f in out.glob("*.png")) == [
        "replay_errors.png", "replay_nees.png", "replay_residuals.png"]
    md = (out / "report.md").read_text()
    assert "# obsloc replay report" in md and "| lock-on |" in md
    assert "against metrics.json \"recording\": all equal" in md  # recomputed in Python
    assert "None" not in md and not re.search(r"(: |\| )-1\b", md)  # no "trial -1", "None"
    rep = json.loads((out / "report.json").read_text())
    assert rep["check"]["ok"] is True
    assert rep["outages"] >= 1


def test_outages_are_shaded_and_gaps_in_the_rows_not_bridged(flight, tmp_path):
    # The replay directory with 10..12 s of rows cut out of estimates.csv (a logger that stopped).
    src = flight["dir"] / "r_csv"
    d = tmp_path / "cut"
    d.mkdir()
    for f in ("replay.json", "metrics.json"):
        (d / f).write_text((src / f).read_text())
    lines = (src / "estimates.csv").read_text().splitlines(keepends=True)
    keep = lines[:2] + [ln for ln in lines[2:] if not 10.0 < float(ln.split(",", 1)[0]) < 12.0]
    (d / "estimates.csv").write_text("".join(keep))
    run_ = RP.load(d)
    run_.lock_on = RP.recompute(run_, RP.params_of(run_))["lock_on_s"]
    spans = run_.outages()
    assert any(a <= 14.0 + 0.3 and b >= 19.0 for a, b in spans), spans  # the 5-s outage
    fig = RF.errors(run_, RP.params_of(run_))
    ax = fig.axes[0]
    assert sum(1 for a in ax.patches if a.get_gid() == "outage") == len(spans)
    (t, y), = [(ln.get_xdata(), ln.get_ydata()) for ln in ax.lines if ln.get_gid() == "error"]
    k = int(np.flatnonzero(np.isnan(y))[0])
    assert t[k - 1] < 10.0 + 1e-9 and t[k + 1] >= 12.0  # broken there, not drawn across
    assert np.isfinite(y).sum() == len(run_.col["t"])


def _rewrite(src: pathlib.Path, dst: pathlib.Path, column: str, factor: float):
    lines = src.read_text().splitlines()
    hdr = lines[1].split(",")
    k = hdr.index(column)
    out = lines[:2]
    for ln in lines[2:]:
        c = ln.split(",")
        if c[k]:
            c[k] = repr(float(c[k]) * factor)
        out.append(",".join(c))
    dst.write_text("\n".join(out) + "\n")


def test_millimetre_ranges_warn_once_each_metres_do_not(flight, tmp_path):
    d = flight["dir"]
    assert "warning" not in flight["csv"].stderr and "warning" not in flight["lcm"].stderr
    assert json.loads((d / "r_csv" / "replay.json").read_text())["plausibility"] == {
        "warnings": 0, "list": []}
    _rewrite(d / "sim.csv", tmp_path / "mm.csv", "range", 1000.0)
    p = run("replay", tmp_path / "mm.csv", "--out", tmp_path / "r_mm", "--config", d / "rec.yaml")
    warn = [ln for ln in p.stderr.splitlines() if ln.startswith("obsloc replay: warning: ")]
    assert warn[0].startswith("obsloc replay: warning: column 'range': median ")
    assert warn[0].endswith("(> 100 m): millimetres?")
    assert "faster than the recorded velocities allow" in warn[1]
    assert len(warn) == 2  # once each, not once per row
    pl = json.loads((tmp_path / "r_mm" / "replay.json").read_text())["plausibility"]
    assert pl["warnings"] == 2 and [w["check"] for w in pl["list"]] == ["range_median", "range_rate"]
    assert p.returncode == 0  # warnings, not errors
    # Velocities in mm/s: one warning per column.
    _rewrite(d / "sim.csv", tmp_path / "v.csv", "vix", 1000.0)
    p = run("replay", tmp_path / "v.csv", "--out", tmp_path / "r_v", "--config", d / "rec.yaml")
    assert [ln for ln in p.stderr.splitlines() if "warning" in ln] == [
        ln for ln in p.stderr.splitlines() if ln.startswith("obsloc replay: warning: column 'vix': ")]
    assert "mm/s?" in p.stderr


def test_an_estimates_csv_that_cannot_be_written_names_the_path(flight, tmp_path):
    out = tmp_path / "r"
    (out / "estimates.csv.part").mkdir(parents=True)  # in the way of the temporary file
    p = run("replay", flight["dir"] / "sim.csv", "--out", out, check=False)
    assert p.returncode == 1
    assert (f"{out / 'estimates.csv'}: cannot open {out / 'estimates.csv.part'} for writing: "
            "Is a directory") in p.stderr
    assert not (out / "estimates.csv").exists()


def test_the_report_of_one_log_names_no_trial_minus_one_and_no_none(flight, tmp_path):
    # A sim log that has not converged after 0.3 s and one that has: the single-run report says
    # so instead of "trials not converged: -1" and "example trial: None".
    for seconds, converged in ((0.3, "no"), (6, "yes")):
        log = tmp_path / f"sim{seconds}.lcm"
        run("sim", "--controller", "random", "--seed", 4, "--duration", seconds, "--log", log)
        out = tmp_path / f"fig{seconds}"
        p = subprocess.run([str(PLOT), str(log), "--out", str(out), "--format", "png"],
                           capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        md = (out / "report.md").read_text()
        assert "example trial (figs. 2, 3, 8)" not in md and "- one run (figs. 2, 3, 8" in md
        assert "trials not converged" not in md
        assert f"- converged (every axis below its threshold at the end): {converged}" in md
