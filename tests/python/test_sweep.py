"""End-to-end tests of `obsloc sweep` (2 cells x 2 seeds x 2 trials x nmpc, random, 2-s trials):
sweep.csv's rows equal the campaigns' own campaign.json and summary.csv, trials are paired
across cells, a rerun runs nothing, the job count changes no result, --dry-run writes nothing,
a bad value in any cell stops it before anything runs; obsloc-sweep-report pairs every cell with
the baseline as obsloc-compare would."""
import csv
import json
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from obsloc_analysis import compare

from obsloc_cli import OBSLOC, run

pytestmark = pytest.mark.skipif(not OBSLOC.exists(), reason=f"{OBSLOC} is not built")

CELLS = ["sim.range_noise_std=0.1", "sim.range_noise_std=0.3"]
SEEDS = ["1", "2"]
CONTROLLERS = ["nmpc", "random"]
TIMING = ("_solve_ms_median", "_wall_s")


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "base.yaml"
    path.write_text("trial:\n  duration: 2.0\n")
    return path


def sweep_args(out, base, jobs, seeds="1-2"):
    return ["sweep", "--out", out, "--set", "sim.range_noise_std=0.1,0.3", "--config", base,
            "--seeds", seeds, "--trials", "2", "--jobs", jobs]


@pytest.fixture(scope="module")
def swept(tmp_path_factory, base):
    out = tmp_path_factory.mktemp("sweep") / "s"
    r = run(*sweep_args(out, base, 2))
    assert "16 trials run, 0 already done, 4 campaigns" in r.stderr
    return out


def rows(directory):
    with open(pathlib.Path(directory) / "sweep.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_sweep_csv_rows_equal_the_campaigns_own_numbers(swept, base):
    table = rows(swept)
    assert [(r["cell"], r["seed"]) for r in table] == [(c, s) for c in CELLS for s in SEEDS]
    assert [r["sim.range_noise_std"] for r in table] == ["0.1", "0.1", "0.3", "0.3"]
    for r in table:
        d = swept / "cells" / r["cell"] / f"seed-{r['seed']}"
        meta = json.loads((d / "campaign.json").read_text())
        assert meta["seed"] == int(r["seed"]) and meta["trials"] == 2
        assert "range_noise_std: 0.3" in meta["config_yaml"] if r["cell"].endswith("0.3") \
            else "range_noise_std: 0.1" in meta["config_yaml"]
        assert "duration: 2" in meta["config_yaml"]  # the base config under the cell
        for c in CONTROLLERS:
            agg = meta["aggregates"][c]
            assert int(r[f"{c}_trials"]) == agg["trials"] == 2
            assert int(r[f"{c}_converged"]) == agg["converged_all_axes"]
            assert int(r[f"{c}_solver_failures"]) == agg["solver_failures"]
            pooled = math.hypot(agg["x"]["rmse_last5_pooled"], agg["y"]["rmse_last5_pooled"])
            assert float(r[f"{c}_rmse_pos_pooled"]) == pytest.approx(pooled, rel=1e-12)
            assert float(r[f"{c}_rmse_psi_pooled"]) == pytest.approx(
                agg["psi"]["rmse_last5_pooled"], rel=1e-12)
            # obsloc-compare's per-trial figures from summary.csv
            t = compare.read_trials(c, [d], c)
            assert float(r[f"{c}_t_slow_mean"]) == pytest.approx(t.t_slow.mean(), rel=1e-12)
            assert float(r[f"{c}_t_slow_median"]) == pytest.approx(np.median(t.t_slow), rel=1e-12)
            assert float(r[f"{c}_t_slow_max"]) == pytest.approx(t.t_slow.max(), rel=1e-12)
            assert float(r[f"{c}_rmse_pos_median"]) == pytest.approx(np.median(t.rmse), rel=1e-12)
        assert r["random_solve_ms_median"] == ""  # no solver
        assert float(r["nmpc_solve_ms_median"]) > 0 and float(r["nmpc_wall_s"]) > 0


def test_trials_are_paired_across_cells(swept):
    def seeds(cell, s):
        with open(swept / "cells" / cell / f"seed-{s}" / "summary.csv", newline="") as f:
            return [(r["controller"], r["trial"], r["seed"]) for r in csv.DictReader(f)]
    for s in SEEDS:
        assert seeds(CELLS[0], s) == seeds(CELLS[1], s)
    assert seeds(CELLS[0], "1") != seeds(CELLS[0], "2")
    # and obsloc-compare pairs two cells' campaigns trial by trial
    a = compare.read_trials("a", [swept / "cells" / CELLS[0] / f"seed-{s}" for s in SEEDS], "nmpc")
    b = compare.read_trials("b", [swept / "cells" / CELLS[1] / f"seed-{s}" for s in SEEDS], "nmpc")
    assert compare.compare(a, b, resamples=200)["trials"] == 4


def test_sweep_json_holds_the_definition(swept, base):
    d = json.loads((swept / "sweep.json").read_text())
    assert d["sets"] == [{"key": "sim.range_noise_std", "values": ["0.1", "0.3"]}]
    assert d["base_config_yaml"] == base.read_text()
    assert d["seeds"] == [1, 2] and d["trials"] == 2 and d["controllers"] == CONTROLLERS
    assert d["robots"] is None and d["baseline"] == CELLS[0] and d["cells"] == CELLS


def test_a_rerun_runs_nothing_and_the_job_count_changes_no_result(swept, base, tmp_path):
    before = (swept / "sweep.csv").read_text()
    r = run(*sweep_args(swept, base, 2))
    assert "0 trials run, 16 already done" in r.stderr
    strip = lambda t: [{k: v for k, v in row.items() if not k.endswith(TIMING)} for row in t]  # noqa: E731
    assert strip(rows(swept)) == strip(list(csv.DictReader(before.splitlines())))
    run(*sweep_args(tmp_path / "one", base, 1))
    assert strip(rows(tmp_path / "one")) == strip(rows(swept))
    # whole trial results too, timing aside
    for cell in CELLS:
        for s in SEEDS:
            for c in CONTROLLERS:
                for k in range(2):
                    rel = pathlib.Path("cells", cell, f"seed-{s}", "results", c, f"trial-{k:03d}.json")
                    a, b = (json.loads((root / rel).read_text()) for root in (swept, tmp_path / "one"))
                    for x in (a, b):
                        x.pop("wall_s"), x.pop("solve_ms")
                    assert a == b, rel


def test_another_definition_is_refused(swept, base):
    r = run(*sweep_args(swept, base, 2, seeds="1-3"), check=False)
    assert r.returncode == 1
    assert "another definition" in r.stderr and "'seeds' is [1,2] there, [1,2,3] here" in r.stderr


def test_dry_run_prints_the_plan_and_writes_nothing(base, tmp_path):
    out = tmp_path / "dry"
    r = run("sweep", "--out", out, "--set", "sim.range_noise_std=0.1,0.3", "--set", "nmpc.w_O=1,2",
            "--config", base, "--seeds", "1-20", "--dry-run")
    assert not out.exists()
    assert "4 cells x 20 seeds x 30 trials x 2 controllers = 4800 trials in 80 campaigns" in r.stdout
    assert "sim.range_noise_std=0.1,nmpc.w_O=1  (baseline)" in r.stdout
    assert "core-hours" in r.stdout


def test_a_bad_value_in_any_cell_fails_before_anything_runs(base, tmp_path):
    out = tmp_path / "bad"
    r = run("sweep", "--out", out, "--set", "sim.range_noise_std=0.1,0.3",
            "--set", "nmpc.horizon=50,abc", "--config", base, "--seeds", "1", check=False)
    assert r.returncode == 2
    assert "--set nmpc.horizon=50,abc" in r.stderr and "'abc'" in r.stderr
    assert not out.exists()
    r = run("sweep", "--out", out, "--set", "nmpc.horizn=5", "--seeds", "1", check=False)
    assert r.returncode == 2 and "unknown key 'nmpc.horizn'" in r.stderr and not out.exists()
    r = run("sweep", "--out", out, "--set", "nmpc.horizon=5", "--seeds", "2-1", check=False)
    assert r.returncode == 2 and "--seeds '2-1'" in r.stderr and not out.exists()


REPORT = pathlib.Path(sys.executable).with_name("obsloc-sweep-report")  # the venv's console script


def test_the_sweep_report_pairs_every_cell_with_the_baseline(swept, tmp_path):
    r = subprocess.run([str(REPORT), str(swept), "--resamples", "300", "--format", "png"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rep = json.loads((swept / "comparison.json").read_text())
    assert rep["baseline"] == CELLS[0] and rep["controller"] == "nmpc"
    assert [c["b"] for c in rep["comparisons"]] == CELLS
    base = compare.read_trials(CELLS[0], [swept / "cells" / CELLS[0] / f"seed-{s}" for s in SEEDS], "nmpc")
    for c, cell in zip(rep["comparisons"], CELLS):
        b = compare.read_trials(cell, [swept / "cells" / cell / f"seed-{s}" for s in SEEDS], "nmpc")
        direct = json.loads(json.dumps(compare.compare(base, b, 300, 1)))
        assert {k: v for k, v in c.items() if k != "values"} == direct
        assert c["values"] == {"sim.range_noise_std": cell.split("=")[1]}
    md = (swept / "comparison.md").read_text()
    assert f"## {CELLS[1]}" in md and f"## {CELLS[0]}" not in md
    figs = sorted(p.name for p in (swept / "figures").glob("sweep_*.png"))
    # A figure per statistic of obsloc-compare's table, the closest approach among them.
    assert len(figs) == 8 and "sweep_slowest-axis_t_conv_mean_sim.range_noise_std.png" in figs
    assert "sweep_min_distance_closest_trial_sim.range_noise_std.png" in figs
    r = subprocess.run([str(REPORT), str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 2 and "sweep.json: no such file" in r.stderr


def test_many_campaigns_raise_the_open_file_limit_or_say_why_not(base, tmp_path):
    # 2 cells x 40 seeds: 80 campaign locks held at once, over a soft limit of 64.
    cmd = (f"'{OBSLOC}' sweep --out '{tmp_path}/{{out}}' --set random.period=1,2 --seeds 1-40 "
           f"--trials 1 --controllers random --config '{base}' --jobs 2")
    r = subprocess.run(["bash", "-c", "ulimit -Sn 64 && " + cmd.format(out="soft")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "80 trials run" in r.stderr
    r = subprocess.run(["bash", "-c", "ulimit -n 64 && " + cmd.format(out="hard")],
                       capture_output=True, text=True)
    assert r.returncode == 1
    assert "a sweep of 80 campaigns holds 208 files open" in r.stderr and "ulimit -Hn" in r.stderr


def test_a_cell_and_seed_is_the_campaign_obsloc_campaign_makes(swept, tmp_path):
    cfg = tmp_path / "cell.yaml"
    cfg.write_text("trial:\n  duration: 2.0\nsim:\n  range_noise_std: 0.3\n")
    out = tmp_path / "campaign"
    run("campaign", "--out", out, "--seed", "2", "--trials", "2", "--config", cfg, "--jobs", "2")
    cell = swept / "cells" / CELLS[1] / "seed-2"
    assert (out / "campaign-setup.json").read_text() == (cell / "campaign-setup.json").read_text()

    def summary(d):
        with open(d / "summary.csv", newline="") as f:
            return [{k: v for k, v in r.items() if not k.startswith(("wall_s", "solve_ms"))}
                    for r in csv.DictReader(f)]
    assert summary(out) == summary(cell)
