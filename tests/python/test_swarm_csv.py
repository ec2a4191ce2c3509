"""The swarm's flight CSV through the CLI (docs/flight-csv.md, "M robots"): `obsloc export-csv`
of a swarm log writes it, `obsloc replay FILE.csv` runs the swarm estimator over it (sim.robots
taken from the CSV's columns) and gives what `obsloc sim --robots M --json` gave; a bad cell
stops the replay with exit 1 naming the file, line, column and value; the two-robot export
keeps its format.
"""
from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("OBSLOC_BUILD_DIR") or REPO / "build")
OBSLOC = BUILD / "bin" / "obsloc"

pytestmark = pytest.mark.skipif(not OBSLOC.exists(), reason=f"{OBSLOC} is not built")

# What only the LCM log's TRIAL_META knows (a CSV holds no configuration), and timing.
NOT_IN_A_CSV = {"controller", "seed", "trial", "wall_s"}


def run(*args, check=True):
    p = subprocess.run([str(OBSLOC), *map(str, args)], capture_output=True, text=True, timeout=300)
    if check:
        assert p.returncode == 0, (args, p.stderr)
    return p


def test_exported_swarm_csv_replays_to_the_simulated_trial(tmp_path):
    sim = json.loads(run("sim", "--robots", 4, "--seed", 3, "--duration", 6, "--log",
                         tmp_path / "s.lcm", "--json").stdout)
    run("export-csv", tmp_path / "s.lcm", "--out", tmp_path / "s.csv")
    lines = (tmp_path / "s.csv").read_text().splitlines()
    assert lines[0].startswith("# obsloc swarm flight CSV (docs/flight-csv.md), 4 robots")
    header = lines[1].split(",")
    assert header[:5] == ["t", "vx_0", "vy_0", "r_0", "h_0"]
    assert [c for c in header if c.startswith("range_")] == \
        ["range_0_1", "range_0_2", "range_0_3", "range_1_2", "range_1_3", "range_2_3"]
    assert header[-4:] == ["x_3", "y_3", "yaw_3", "z_3"]
    assert len(lines) == 2 + 601
    p = run("replay", tmp_path / "s.csv", "--out", tmp_path / "r")
    replayed = json.loads(p.stdout)
    assert replayed["controller"] == "replay"
    for k in sim:
        if k not in NOT_IN_A_CSV:
            assert replayed[k] == sim[k], k
    report = json.loads((tmp_path / "r" / "replay.json").read_text())
    assert report["robots"] == 4 and report["samples"] == 601 and report["ground_truth"] is True
    assert report["input"]["format"] == "csv"
    assert report["config"] == f"default; sim.robots from {tmp_path / 's.csv'} (4 robots)"


def test_bad_swarm_csv_exits_1_naming_line_column_and_value(tmp_path):
    text = ("t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_0_1,range_1_2\n"
            "0,0,0,0,0,0,0,1,1\n"
            "0.01,0,0,0,0,0,0,1,-2.5\n")
    (tmp_path / "bad.csv").write_text(text)
    p = run("replay", tmp_path / "bad.csv", "--out", tmp_path / "r", check=False)
    assert p.returncode == 1, p.stderr
    assert f"{tmp_path / 'bad.csv'}:3: column 'range_1_2' (field 9): value '-2.5': negative range" \
        in p.stderr
    q = run("replay", tmp_path / "bad.csv", "--skip-invalid", "--out", tmp_path / "s")
    report = json.loads((tmp_path / "s" / "replay.json").read_text())
    assert report["input"]["skipped_values"] == {"negative range": 1}
    assert report["ranges"] == 3  # the bad one left out
    assert "skipped: " in q.stderr
    # A configuration of another swarm size is refused, naming both.
    (tmp_path / "five.yaml").write_text("sim:\n  robots: 5\n")
    good = tmp_path / "good.csv"
    good.write_text(text.replace("-2.5", "2.5"))
    r = run("replay", good, "--config", tmp_path / "five.yaml", "--out", tmp_path / "f", check=False)
    assert r.returncode == 1 and "3 robots, but the configuration has sim.robots = 5" in r.stderr


def test_two_robot_export_keeps_its_format(tmp_path):
    run("sim", "--controller", "random", "--seed", 2, "--duration", 0.5, "--log", tmp_path / "p.lcm")
    run("export-csv", tmp_path / "p.lcm", "--out", tmp_path / "p.csv")
    lines = (tmp_path / "p.csv").read_text().splitlines()
    assert lines[0].startswith("# obsloc flight CSV (docs/flight-csv.md)")
    assert lines[1] == "t,vix,viy,ri,hi,vjx,vjy,rj,hj,range,xi,yi,yawi,xj,yj,yawj"
