"""Column maps end to end (docs/flight-csv.md, "Another logger's columns: a column map";
docs/long-recording.md): a recording rewritten to another logger's layout replays through its
map to the very estimates of the original; a bad map exits 2 naming the map's line, key and
value; a file that does not match its map exits 1 naming both; --columns is refused for LCM
logs and swarm CSVs; plausibility warnings name the file's own column."""

from __future__ import annotations

import json

import pytest

from obsloc_cli import OBSLOC, ROOT, command as run
RELAYOUT = ROOT / "tools" / "scripts" / "relayout.py"
LONG = ROOT / "tools" / "scripts" / "long_recording.sh"
PYTHON = ROOT / ".venv" / "bin" / "python"

pytestmark = pytest.mark.skipif(not OBSLOC.exists(), reason=f"{OBSLOC} is not built")

RECORDING = """trial:
  duration: 20.0
sim:
  range_period_steps: 25
faults:
  speed_scale_i: 0.9
  yaw_rate_scale_j: 1.3
  dropout_burst_rate: 0.1
  range_outage: [8.0, 12.0]
"""


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    d = tmp_path_factory.mktemp("colmap")
    (d / "rec.yaml").write_text(RECORDING)
    run(OBSLOC, "sim", "--controller", "random", "--seed", 3, "--config", d / "rec.yaml",
        "--log", d / "sim.lcm")
    run(OBSLOC, "export-csv", d / "sim.lcm", "--out", d / "sim.csv")
    run(PYTHON, RELAYOUT, d / "sim.csv", "--out", d / "other.tsv", "--map", d / "map.yaml")
    return d


def replay(d, src, out, *extra, check=True):
    return run(OBSLOC, "replay", src, "--config", d / "rec.yaml", "--out", d / out, *extra, check=check)


def test_a_rewritten_recording_replays_to_the_same_estimates(flight):
    d = flight
    header = (d / "other.tsv").read_text().splitlines()[1]
    assert "\t" in header and "uwb_dist_mm" in header and "," not in header
    replay(d, d / "sim.csv", "r_csv")
    replay(d, d / "other.tsv", "r_other", "--columns", d / "map.yaml")
    a = (d / "r_csv" / "estimates.csv").read_text().splitlines()
    b = (d / "r_other" / "estimates.csv").read_text().splitlines()
    assert a[0].endswith("sim.csv") and b[0].endswith("other.tsv")
    assert len(a) == 2003 and a[1:] == b[1:]  # every estimate, covariance, NIS, error: same text
    ma, mb = (json.loads((d / r / "metrics.json").read_text()) for r in ("r_csv", "r_other"))
    ma.pop("wall_s"), mb.pop("wall_s")
    assert ma == mb
    rep = json.loads((d / "r_other" / "replay.json").read_text())
    assert rep["input"]["ignored_columns"] == ["battery_v"]
    cm = rep["input"]["column_map"]
    assert cm["delimiter"] == "tab" and cm["file"] == str(d / "map.yaml")
    assert cm["columns"]["range"] == {"name": "uwb_dist_mm", "unit": "mm"}
    assert cm["columns"]["yawj"] == {"name": "yaw_b", "unit": "deg"}
    assert rep["plausibility"]["warnings"] == 0


def test_plausibility_names_the_mapped_column(flight):
    d = flight
    # The map claims metres for a range column in millimetres: the warning says uwb_dist_mm.
    (d / "wrong-unit.yaml").write_text((d / "map.yaml").read_text().replace(
        "{name: uwb_dist_mm, unit: mm}", "{name: uwb_dist_mm, unit: m}"))
    p = replay(d, d / "other.tsv", "r_wrong", "--columns", d / "wrong-unit.yaml")
    assert "obsloc replay: warning: column 'uwb_dist_mm': median" in p.stderr
    assert "millimetres?" in p.stderr
    assert "column 'range'" not in p.stderr
    rep = json.loads((d / "r_wrong" / "replay.json").read_text())
    assert {w["column"] for w in rep["plausibility"]["list"]} >= {"uwb_dist_mm"}


@pytest.mark.parametrize("text, message", [
    ("columns:\n  rnage: {name: uwb}\n", "MAP:2: unknown key 'columns.rnage' (known here: t, vix,"),
    ("columns:\n  range: {name: uwb_dist_mm, unit: deg}\n",
     "MAP:2: key 'columns.range.unit': value 'deg' is not a unit of 'range' (a length: m, cm, mm)"),
    ("columns:\n  range: {name: uwb_dist_mm, unit: parsec}\n",
     "MAP:2: key 'columns.range.unit': value 'parsec' is not a unit obsloc knows for 'range'"),
    ("delimiter: pipe\n", "MAP:1: key 'delimiter': value 'pipe' is not one of: comma, semicolon, tab, whitespace"),
    ("delimiter: tab\ncolumns:\n  vix: vel\n  vjx: vel\n",
     "MAP:4: key 'columns.vjx': value 'vel' is also the column of field 'vix' (mapped at MAP:3)"),
    ("columns:\n  range: [a, b]\n",
     "MAP:2: key 'columns.range': expected a column name or {name: ..., unit: ...}, got [a, b]"),
    ("columns:\n  range: {name: {x: 1}}\n", "MAP:2: key 'columns.range.name': value '{x: 1}' is not a column name"),
])
def test_a_bad_map_exits_2_naming_line_key_and_value(flight, text, message):
    d = flight
    m = d / "bad.yaml"
    m.write_text(text)
    p = replay(d, d / "other.tsv", "r_bad", "--columns", m, check=False)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("obsloc: config error: ")
    assert message.replace("MAP", str(m)) in lines[0]
    assert not (d / "r_bad").exists()  # nothing written


def test_a_file_that_does_not_match_its_map_exits_1_naming_both(flight):
    d = flight
    (d / "typo.yaml").write_text((d / "map.yaml").read_text().replace("uwb_dist_mm", "uwb_dist"))
    p = replay(d, d / "other.tsv", "r_typo", "--columns", d / "typo.yaml", check=False)
    assert p.returncode == 1
    assert (f"obsloc: error: {d / 'other.tsv'}:2: column 'uwb_dist' is missing: the column map "
            f"{d / 'typo.yaml'}:4 names it for field 'range'") in p.stderr
    # A cell error names the file's own column and the value as written.
    lines = (d / "other.tsv").read_text().splitlines()
    cells = lines[5].split("\t")
    cells[0] = "-1500"
    lines[5] = "\t".join(cells)
    (d / "neg.tsv").write_text("\n".join(lines) + "\n")
    p = replay(d, d / "neg.tsv", "r_neg", "--columns", d / "map.yaml", check=False)
    assert p.returncode == 1
    assert f"{d / 'neg.tsv'}:6: column 'uwb_dist_mm' (field 1): value '-1500': negative range" in p.stderr


def test_columns_is_refused_for_lcm_logs_and_swarm_csvs(flight, tmp_path):
    d = flight
    p = replay(d, d / "sim.lcm", "r_lcm", "--columns", d / "map.yaml", check=False)
    assert p.returncode == 2
    assert f"--columns {d / 'map.yaml'}: {d / 'sim.lcm'} is an LCM log" in p.stderr
    swarm = tmp_path / "s.csv"
    swarm.write_text("t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,range_0_1\n0,,,,,,,\n0.1,1,0,0,0,0,0,2\n")
    p = run(OBSLOC, "replay", swarm, "--columns", d / "map.yaml", "--out", tmp_path / "r", check=False)
    assert p.returncode == 2
    assert "is a swarm CSV; swarm CSVs do not take a column map yet" in p.stderr


def test_long_recording_script_checks_the_two_replays(tmp_path):
    # The script of docs/long-recording.md, 120 s instead of 900 (a few seconds), no figures.
    p = run("bash", LONG, "--out", tmp_path / "lr", "--duration", 120, "--no-plot", "--no-remedies")
    assert "same estimates from the CSV and the other logger's file (12001 rows)" in p.stdout
    assert "| as recorded (other logger's file) |" in p.stdout
    cfg = (tmp_path / "lr" / "config.yaml").read_text()
    assert "range_outage: [53.333333333333336, 69.33333333333333]" in cfg
    rec = json.loads((tmp_path / "lr" / "replay" / "metrics.json").read_text())["recording"]
    assert rec["longest_range_gap_s"] >= 16.0  # the outage
    # The check is not vacuous: a map reading the ranges as centimetres gives other estimates.
    lr = tmp_path / "lr"
    (lr / "cm.yaml").write_text((lr / "other-logger-map.yaml").read_text().replace(
        "{name: uwb_dist_mm, unit: mm}", "{name: uwb_dist_mm, unit: cm}"))
    run(OBSLOC, "replay", lr / "other-logger.tsv", "--columns", lr / "cm.yaml", "--config",
        lr / "config.yaml", "--out", lr / "replay-cm")
    a = (lr / "replay-csv" / "estimates.csv").read_text().splitlines()[1:]
    b = (lr / "replay-cm" / "estimates.csv").read_text().splitlines()[1:]
    assert a != b
