"""Tests of the paired comparison of two set-ups (obsloc_analysis/compare.py, `obsloc-compare`).

Synthetic campaign directories (campaign.json + summary.csv in the CLI's column layout)
with known differences: the statistics must find them, not find differences that are not
there, pair trials by trial seed whatever the row order, and refuse inputs that cannot be
paired or read, naming the file and line.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from obsloc_analysis import cli, compare

HEADER = ("controller,trial,seed,t_conv_x,t_conv_y,t_conv_psi,rmse_last5_x,rmse_last5_y,"
          "rmse_last5_psi,converged,solve_ms_median")


def campaign(directory: Path, rows, duration=40.0):
    """rows: (trial seed, t_slow or None (never converged), rmse, solve_ms) for nmpc, plus
    one random trial per row that the comparison must leave out."""
    directory.mkdir(parents=True)
    (directory / "campaign.json").write_text(json.dumps(
        {"config_yaml": f"trial:\n  dt: 0.01\n  duration: {duration}\n"}))
    lines = [HEADER]
    for k, (seed, t, rmse, solve) in enumerate(rows):
        conv = t is not None
        tx = f"{0.5 * t:.6f}" if conv else "nan"
        ty = f"{t:.6f}" if conv else ""
        r = rmse / math.sqrt(2.0)
        lines.append(f"nmpc,{k},{seed},{tx},{ty},0.5,{r:.9f},{r:.9f},0.01,{int(conv)},{solve}")
        lines.append(f"random,{k},{seed},9,9,9,5,5,1,1,0")
    (directory / "summary.csv").write_text("\n".join(lines) + "\n")
    return directory


def rng_rows(n, seed, shift_t=0.0, scale_rmse=1.0, base=1000):
    g = np.random.default_rng(seed)
    t = 1.0 + g.exponential(1.0, n)
    r = 0.05 + 0.02 * g.random(n)
    return [(base + k, float(t[k] + shift_t), float(r[k] * scale_rmse), 0.3) for k in range(n)]


def stat(result, name):
    return next(r for r in result["stats"] if r["name"].startswith(name))


def test_identical_set_ups_differ_by_exactly_nothing(tmp_path):
    rows = rng_rows(40, 1)
    a = compare.read_trials("A", [campaign(tmp_path / "a", rows)], "nmpc")
    b = compare.read_trials("B", [campaign(tmp_path / "b", rows)], "nmpc")
    res = compare.compare(a, b, resamples=2000, seed=3)
    assert res["trials"] == 40  # the random trials are left out
    assert res["converged"] == dict(a=40, b=40, only_a=0, only_b=0, mcnemar_p=1.0)
    for r in res["stats"]:
        assert r["diff"] == 0.0 and r["ci"] == [0.0, 0.0], r


def test_a_real_shift_is_found_and_a_zero_one_is_not(tmp_path):
    # B converges 0.5 s later on every trial, with the same RMSE: the interval of the mean
    # difference is about +0.5 and excludes 0; the RMSE interval contains 0.
    a_rows = rng_rows(60, 2)
    b_rows = [(s, t + 0.5 + 0.05 * math.sin(s), r, solve) for s, t, r, solve in a_rows]
    a = compare.read_trials("A", [campaign(tmp_path / "a", a_rows)], "nmpc")
    b = compare.read_trials("B", [campaign(tmp_path / "b", b_rows)], "nmpc")
    res = compare.compare(a, b, resamples=4000, seed=1)
    mean = stat(res, "slowest-axis t_conv, mean")
    assert 0.45 < mean["diff"] < 0.55
    assert 0.4 < mean["ci"][0] < 0.5 < mean["ci"][1] < 0.6
    pooled = stat(res, "position RMSE last 5 s, pooled")
    assert pooled["ci"][0] <= 0.0 <= pooled["ci"][1]


def test_unpaired_noise_gives_an_interval_around_zero(tmp_path):
    # Two independent draws of the same distribution: the mean-time interval contains 0.
    a = compare.read_trials("A", [campaign(tmp_path / "a", rng_rows(80, 4))], "nmpc")
    b = compare.read_trials("B", [campaign(tmp_path / "b", rng_rows(80, 5))], "nmpc")
    res = compare.compare(a, b, resamples=4000, seed=1)
    lo, hi = stat(res, "slowest-axis t_conv, mean")["ci"]
    assert lo < 0.0 < hi


def test_trials_pair_by_seed_across_directories_and_row_order(tmp_path):
    rows = rng_rows(20, 6)
    a = compare.read_trials("A", [campaign(tmp_path / "a1", rows[:10]),
                                  campaign(tmp_path / "a2", rows[10:])], "nmpc")
    b_rows = [(s, t + 1.0, r, solve) for s, t, r, solve in reversed(rows)]
    b = compare.read_trials("B", [campaign(tmp_path / "b", b_rows)], "nmpc")
    res = compare.compare(a, b, resamples=500)
    mean = stat(res, "slowest-axis t_conv, mean")
    assert mean["diff"] == pytest.approx(1.0) and mean["ci"] == pytest.approx([1.0, 1.0])


def test_a_trial_that_never_converged_counts_its_duration_and_mcnemar(tmp_path):
    rows = rng_rows(30, 7)
    lost = [(s, None if k < 6 else t, r, solve) for k, (s, t, r, solve) in enumerate(rows)]
    a = compare.read_trials("A", [campaign(tmp_path / "a", lost, duration=25.0)], "nmpc")
    b = compare.read_trials("B", [campaign(tmp_path / "b", rows)], "nmpc")
    assert np.count_nonzero(a.t_slow == 25.0) == 6
    res = compare.compare(a, b, resamples=500)
    c = res["converged"]
    assert (c["a"], c["b"], c["only_a"], c["only_b"]) == (24, 30, 0, 6)
    assert c["mcnemar_p"] == pytest.approx(2.0 / 64.0)  # 6 discordant pairs, all one way
    assert stat(res, "pooled RMSE, the 24 trials")["a"] > 0.0


def test_the_bootstrap_is_reproducible_for_a_seed(tmp_path):
    a = compare.read_trials("A", [campaign(tmp_path / "a", rng_rows(50, 8))], "nmpc")
    b = compare.read_trials("B", [campaign(tmp_path / "b", rng_rows(50, 9))], "nmpc")
    one, two = compare.compare(a, b, 1000, seed=5), compare.compare(a, b, 1000, seed=5)
    other = compare.compare(a, b, 1000, seed=6)
    assert one == two
    assert stat(one, "slowest-axis t_conv, mean")["ci"] != stat(other, "slowest-axis t_conv, mean")["ci"]


def test_mcnemar_exact_values():
    assert compare.mcnemar_p(0, 0) == 1.0
    assert compare.mcnemar_p(1, 1) == 1.0
    assert compare.mcnemar_p(0, 5) == pytest.approx(2.0 / 32.0)
    assert compare.mcnemar_p(2, 8) == pytest.approx(2.0 * (1 + 10 + 45) / 1024.0)


def write_bad(tmp_path, edit):
    d = campaign(tmp_path / "bad", rng_rows(5, 10))
    lines = (d / "summary.csv").read_text().splitlines()
    lines = edit(lines)
    (d / "summary.csv").write_text("\n".join(lines) + "\n")
    return d


def set_cell(i, column, value):
    """An edit of line i (0 = the header) that sets one column."""
    def edit(lines):
        cells = lines[i].split(",")
        cells[HEADER.split(",").index(column)] = value
        return lines[:i] + [",".join(cells)] + lines[i + 1:]
    return edit


@pytest.mark.parametrize("edit, expected", [
    (lambda l: l[:3] + [",".join(l[3].split(",")[:5])] + l[4:],
     ["summary.csv:4:", "5 cells, the header has 11", "truncated or damaged"]),
    (set_cell(1, "rmse_last5_x", "nan"), ["summary.csv:2:", "'rmse_last5_x' is empty or nan"]),
    (set_cell(1, "rmse_last5_y", "inf"), ["summary.csv:2:", "'rmse_last5_y': 'inf' is not finite"]),
    (set_cell(3, "t_conv_y", "-1"), ["summary.csv:4:", "'t_conv_y': '-1' is negative"]),
    (set_cell(1, "t_conv_x", "1.2.3"), ["summary.csv:2:", "'t_conv_x': '1.2.3' is not a number"]),
    (set_cell(1, "converged", "yes"), ["summary.csv:2:", "'converged': 'yes' is not 0 or 1"]),
    (set_cell(0, "rmse_last5_y", "rmse_y"), ["summary.csv:1:", "no column rmse_last5_y"]),
])
def test_bad_summaries_name_file_line_and_value(tmp_path, edit, expected):
    d = write_bad(tmp_path, edit)
    with pytest.raises(compare.CompareError) as e:
        compare.read_trials("A", [d], "nmpc")
    for s in expected:
        assert s in str(e.value), str(e.value)


SWARM_HEADER = ("controller,trial,seed,robots,estimator,range_pairs,converged,t_conv_slowest,"
                "rmse_pooled_x,rmse_pooled_y,rmse_pooled_psi,nees_mean,min_distance")


def swarm_campaign(directory: Path, rows, duration=40.0, d_safe=0.1):
    """A swarm campaign (obsloc campaign --robots 3): rows (trial seed, t_conv_slowest or None
    (a follower never converged), pooled x, pooled y, min distance)."""
    directory.mkdir(parents=True)
    (directory / "campaign.json").write_text(json.dumps(
        {"config_yaml": f"trial:\n  dt: 0.01\n  duration: {duration}\nnmpc:\n  d_safe: {d_safe}\n"}))
    lines = [SWARM_HEADER]
    for k, (seed, t, x, y, closest) in enumerate(rows):
        conv = t is not None
        lines.append(f"nmpc,{k},{seed},3,joint,all,{int(conv)},{t if conv else ''},{x},{y},0.01,"
                     f"3.1,{closest}")
    (directory / "summary.csv").write_text("\n".join(lines) + "\n")
    return directory


def test_swarm_campaigns_pair_on_the_slowest_follower_and_report_min_distance(tmp_path):
    a_rows = [(100 + k, 2.0 + 0.1 * k, 0.03, 0.04, 0.3 + 0.01 * k) for k in range(20)]
    # B: two trials closer than d_safe (0.05, 0.08 m), one with a follower that never converged.
    b_rows = [(s, t + 0.5, x, y, c) for s, t, x, y, c in a_rows]
    b_rows[3] = (103, None, 0.03, 0.04, 0.05)
    b_rows[7] = (107, 2.4, 0.03, 0.04, 0.08)
    a = compare.read_trials("A", [swarm_campaign(tmp_path / "a", a_rows)], "nmpc")
    b = compare.read_trials("B", [swarm_campaign(tmp_path / "b", b_rows, duration=30.0)], "nmpc")
    assert a.rmse == pytest.approx(np.full(20, 0.05))  # hypot of the pooled x and y
    assert b.t_slow[3] == 30.0  # the trial's duration when a follower never converged
    res = compare.compare(a, b, resamples=500)
    assert (res["converged"]["a"], res["converged"]["b"]) == (20, 19)
    closest = stat(res, "min distance, closest trial")
    assert (closest["a"], closest["b"]) == (pytest.approx(0.3), pytest.approx(0.05))
    closer = stat(res, "trials closer than d_safe")
    assert (closer["a"], closer["b"], closer["diff"]) == (0, 2, 2)
    assert "| trials closer than d_safe | 0 | 2 | +2 |" in compare.markdown(res)
    # Without min_distance (an older summary) the rows are left out, nothing else changes.
    p = tmp_path / "a" / "summary.csv"
    p.write_text("\n".join(",".join(l.split(",")[:-1]) for l in p.read_text().splitlines()) + "\n")
    res = compare.compare(compare.read_trials("A", [tmp_path / "a"], "nmpc"), b, resamples=500)
    assert not any(r["name"].startswith("min distance") for r in res["stats"])


def test_unpaired_duplicate_and_missing_inputs_are_refused(tmp_path):
    rows = rng_rows(10, 11)
    a = compare.read_trials("A", [campaign(tmp_path / "a", rows)], "nmpc")
    b = compare.read_trials("B", [campaign(tmp_path / "b", rows[:8])], "nmpc")
    with pytest.raises(compare.CompareError, match=r"2 trial\(s\) only in A"):
        compare.compare(a, b)
    twice = campaign(tmp_path / "again", rows)
    with pytest.raises(compare.CompareError, match="the same campaign seed twice"):
        compare.read_trials("A", [tmp_path / "a", twice], "nmpc")
    with pytest.raises(compare.CompareError, match="campaign.json: no such file"):
        compare.read_trials("A", [tmp_path / "nowhere"], "nmpc")
    with pytest.raises(compare.CompareError, match="no trials of controller 'pid'"):
        compare.read_trials("A", [tmp_path / "a"], "pid")


def test_two_controllers_of_one_campaign_pair_by_trial_seed(tmp_path):
    # The synthetic random trials converge at 9 s on every seed: NMPC vs random pairs them.
    d = campaign(tmp_path / "a", rng_rows(20, 14))
    nmpc = compare.read_trials("nmpc", [d], "nmpc")
    rnd = compare.read_trials("random", [d], "random")
    res = compare.compare(nmpc, rnd, resamples=500)
    assert res["trials"] == 20
    mean = stat(res, "slowest-axis t_conv, mean")
    assert mean["b"] == pytest.approx(9.0) and mean["diff"] == pytest.approx(9.0 - mean["a"])
    assert cli.main(["compare", "--a", str(d), "--b", str(d), "--controller-b", "random",
                     "--resamples", "200"]) == 0


def test_cli_prints_the_table_writes_json_and_exits_2_on_bad_input(tmp_path, capsys):
    a = campaign(tmp_path / "a", rng_rows(30, 12))
    b = campaign(tmp_path / "b", rng_rows(30, 12, shift_t=2.0))
    out = tmp_path / "cmp.json"
    assert cli.main(["compare", "--a", str(a), "--b", str(b), "--labels", "old", "new",
                     "--resamples", "500", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "A = old, B = new" in text and "| slowest-axis t_conv, mean (s) |" in text
    assert "+2.00" in text
    data = json.loads(out.read_text())
    assert data["trials"] == 30 and stat(data, "slowest-axis t_conv, mean")["diff"] == pytest.approx(2.0)
    bad = campaign(tmp_path / "c", rng_rows(29, 12))
    assert cli.main(["compare", "--a", str(a), "--b", str(bad), "--resamples", "500"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("obsloc-compare: error: ") and "1 trial(s) only in A" in err
    assert cli.main(["compare", "--a", str(a), "--b", str(b), "--resamples", "10"]) == 2
    assert "--resamples 10" in capsys.readouterr().err


def test_the_tools_link_runs_the_comparison(tmp_path):
    tool = Path(sys.executable).with_name("obsloc-compare")  # the venv's console script
    if not tool.exists():
        pytest.skip(f"{tool}: obsloc_analysis is not installed in this interpreter's venv")
    a = campaign(tmp_path / "a", rng_rows(10, 13))
    p = subprocess.run([str(tool), "--a", str(a), "--b", str(a), "--resamples", "200"],
                       capture_output=True, text=True, env={**os.environ})
    assert p.returncode == 0, p.stderr
    assert "Paired comparison of 10 trials" in p.stdout
