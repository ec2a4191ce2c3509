"""End-to-end tests of the obsloc CLI: sim, config errors, campaigns (jobs, resume, shards)."""
import csv
import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

from obsloc_cli import BUILD, OBSLOC, run
TYPES = pathlib.Path(os.environ.get("OBSLOC_LCMTYPES_PYTHON", BUILD / "lcmtypes" / "python"))

pytestmark = pytest.mark.skipif(not OBSLOC.exists(), reason=f"{OBSLOC} is not built")

# Columns that measure the machine, not the result.
TIMING = {"wall_s", "solve_ms_median", "solve_ms_p99", "solve_ms_max"}
# A short campaign keeps the suite quick.
SHORT = ["--trials", "3", "--config"]


@pytest.fixture(scope="session")
def short_config(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "short.yaml"
    path.write_text("trial:\n  duration: 6.0\n")
    return path


def read_summary(directory):
    with open(pathlib.Path(directory) / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return [{k: v for k, v in r.items() if k not in TIMING} for r in rows]


@pytest.fixture(scope="session")
def reference_campaign(tmp_path_factory, short_config):
    out = tmp_path_factory.mktemp("campaign") / "ref"
    run("campaign", "--out", out, "--jobs", "2", *SHORT, short_config)
    return out


def test_sim_json_has_the_documented_keys(tmp_path):
    log = tmp_path / "trial.lcmlog"
    p = run("sim", "--controller", "random", "--seed", "1", "--json", "--log", log, "--duration", "5")
    d = json.loads(p.stdout)
    for key in ["controller", "seed", "t_conv", "rmse_last5", "min_distance", "max_abs_input",
                "solve_ms", "solver_failures", "wall_s", "max_violation"]:
        assert key in d, key
    assert set(d["t_conv"]) == {"x", "y", "psi"}
    assert set(d["rmse_last5"]) == {"x", "y", "psi"}
    assert d["controller"] == "random" and d["seed"] == 1
    assert d["solve_ms"] == {"median": None, "p99": None, "max": None}
    assert 0.0 < d["max_abs_input"] <= 2.0
    assert log.exists() and not (tmp_path / "trial.lcmlog.part").exists()


def test_the_log_reads_message_by_message_in_python(tmp_path):
    log = tmp_path / "trial.lcmlog"
    run("sim", "--controller", "nmpc", "--seed", "2", "--log", log, "--duration", "2")
    sys.path.insert(0, str(TYPES))
    import lcm
    import obsloc as types

    decoders = {
        "TRIAL_META": types.trial_meta_t, "ODOMETRY_I": types.odometry_t,
        "ODOMETRY_J": types.odometry_t, "RANGE": types.range_t,
        "GROUND_TRUTH": types.ground_truth_t, "RELATIVE_ESTIMATE": types.relative_estimate_t,
        "VELOCITY_COMMAND": types.velocity_command_t, "CONTROLLER_STATUS": types.controller_status_t,
    }
    counts = {}
    for event in lcm.EventLog(str(log), "r"):
        msg = decoders[event.channel].decode(event.data)
        assert msg.utime == event.timestamp
        counts[event.channel] = counts.get(event.channel, 0) + 1
    assert counts["TRIAL_META"] == 1
    assert counts["VELOCITY_COMMAND"] == 200
    assert counts["RANGE"] == 200
    assert counts["RELATIVE_ESTIMATE"] == 201  # t = 0 too


def test_config_prints_the_default_and_rejects_bad_files(tmp_path):
    assert "STANDARD DEVIATION" in run("config").stdout
    bad = tmp_path / "bad.yaml"
    bad.write_text("nmpc:\n  horizon: 50\n  horizn: 3\n")
    p = run("sim", "--config", bad, check=False)
    assert p.returncode == 2
    assert f"{bad}:3" in p.stderr and "nmpc.horizn" in p.stderr
    bad.write_text("sim:\n  range_noise_std: .nan\n")
    p = run("sim", "--config", bad, check=False)
    assert p.returncode == 2 and "sim.range_noise_std" in p.stderr


def test_campaign_writes_logs_summary_and_aggregates(reference_campaign):
    rows = read_summary(reference_campaign)
    assert [(r["controller"], r["trial"]) for r in rows] == [
        (c, str(k)) for c in ("nmpc", "random") for k in range(3)]
    header = rows[0].keys()
    for col in ["seed", "t_conv_x", "t_conv_y", "t_conv_psi", "rmse_last5_x", "min_distance",
                "max_abs_input", "solver_failures"]:
        assert col in header
    for c in ("nmpc", "random"):
        for k in range(3):
            assert (reference_campaign / "logs" / c / f"trial-{k:03d}.lcmlog").stat().st_size > 10000
    # Paired trials: the same seed for trial k whatever the controller.
    assert rows[0]["seed"] == rows[3]["seed"] and rows[0]["seed"] != rows[1]["seed"]
    meta = json.loads((reference_campaign / "campaign.json").read_text())
    assert meta["aggregates"]["nmpc"]["trials"] == 3
    assert "horizon: 50" in meta["config_yaml"]
    assert meta["wall_s"] > 0


def test_results_do_not_depend_on_the_job_count(tmp_path, reference_campaign, short_config):
    run("campaign", "--out", tmp_path / "one", "--jobs", "1", *SHORT, short_config)
    assert read_summary(tmp_path / "one") == read_summary(reference_campaign)


def test_a_killed_campaign_resumes_to_the_same_result(tmp_path, reference_campaign, short_config):
    out = tmp_path / "killed"
    p = subprocess.Popen([str(OBSLOC), "campaign", "--out", str(out), "--jobs", "1", *SHORT,
                          str(short_config)], stderr=subprocess.DEVNULL)
    results = out / "results"
    deadline = time.time() + 60
    while time.time() < deadline:
        if results.exists() and sum(1 for _ in results.rglob("*.json")) >= 2:
            break
        time.sleep(0.02)
    p.send_signal(signal.SIGKILL)
    p.wait()
    done_before = sum(1 for _ in results.rglob("*.json"))
    assert 2 <= done_before < 6, "the kill came too late to test anything"
    r = run("campaign", "--out", out, "--jobs", "2", *SHORT, short_config)
    assert f"{done_before} already done" in r.stderr
    assert read_summary(out) == read_summary(reference_campaign)


def test_two_shards_merged_equal_the_full_run(tmp_path, reference_campaign, short_config):
    for k in (1, 2):
        run("campaign", "--out", tmp_path / f"s{k}", "--shard", f"{k}/2", *SHORT, short_config)
    assert len(read_summary(tmp_path / "s1")) == 4 and len(read_summary(tmp_path / "s2")) == 2
    run("merge", tmp_path / "merged", tmp_path / "s1", tmp_path / "s2")
    assert read_summary(tmp_path / "merged") == read_summary(reference_campaign)
    assert len(list((tmp_path / "merged" / "logs").rglob("*.lcmlog"))) == 6


def test_a_directory_of_another_set_up_is_refused_unless_forced(tmp_path, short_config):
    out = tmp_path / "c"
    run("campaign", "--out", out, "--trials", "1", "--controllers", "random", "--config", short_config)
    other = tmp_path / "other.yaml"
    other.write_text("trial:\n  duration: 4.0\n")
    p = run("campaign", "--out", out, "--trials", "1", "--controllers", "random", "--config", other,
            check=False)
    assert p.returncode != 0 and "another set-up" in p.stderr and "duration" in p.stderr
    run("campaign", "--out", out, "--trials", "1", "--controllers", "random", "--config", other, "--force")
    shard_a = tmp_path / "a"
    run("campaign", "--out", shard_a, "--trials", "1", "--controllers", "random", "--config", other)
    p = run("merge", tmp_path / "m", out, tmp_path / "c", check=False)
    assert p.returncode == 0  # same set-up after --force
    p = run("merge", tmp_path / "m2", shard_a, tmp_path / "missing", check=False)
    assert p.returncode != 0


def test_bad_campaign_arguments_are_clear_errors(tmp_path):
    p = run("campaign", "--out", tmp_path / "x", "--shard", "3/2", check=False)
    assert p.returncode == 2 and "--shard" in p.stderr
    p = run("campaign", "--out", tmp_path / "x", "--controllers", "nmpc,foo", check=False)
    assert p.returncode == 2 and "foo" in p.stderr


# Over a fixed set of seeds the NMPC converges faster than the random baseline on every
# axis, by a margin, and converges in every trial.
def test_nmpc_converges_faster_than_random_over_fixed_seeds(tmp_path):
    cfg = tmp_path / "stat.yaml"
    cfg.write_text("trial:\n  duration: 15.0\n")
    run("campaign", "--out", tmp_path / "stat", "--trials", "8", "--seed", "7", "--config", cfg)
    agg = json.loads((tmp_path / "stat" / "campaign.json").read_text())["aggregates"]
    assert agg["nmpc"]["converged_all_axes"] == 8
    for axis in ("x", "y", "psi"):
        n, r = agg["nmpc"][axis], agg["random"][axis]
        assert n["never_converged"] == 0
        # Never-converged random trials count as the full 15 s.
        r_mean = (r["t_conv_mean"] * (8 - r["never_converged"]) + 15.0 * r["never_converged"]) / 8
        assert n["t_conv_mean"] < 0.75 * r_mean, (axis, n, r)
