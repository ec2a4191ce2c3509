"""Bad input end to end (issue 7): CLI arguments, config files, damaged LCM logs through
replay / export-csv / the analysis, a damaged campaign directory, and a campaign whose disk
fills. Every fatal case exits non-zero with one message naming the problem; damaged logs are
read up to and past the damage with a warning saying where; nothing finished is lost."""
from __future__ import annotations

import csv
import json
import os
import pathlib
import shutil
import subprocess
import warnings

import pytest

from obsloc_analysis import cli, logs, plot

from obsloc_cli import BUILD, OBSLOC, run

pytestmark = pytest.mark.skipif(not OBSLOC.exists(), reason=f"{OBSLOC} is not built")

TIMING = {"wall_s", "solve_ms_median", "solve_ms_p99", "solve_ms_max"}


def summary_rows(directory):
    with open(pathlib.Path(directory) / "summary.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k not in TIMING} for r in csv.DictReader(f)]


@pytest.fixture(scope="session")
def short_config(tmp_path_factory):
    path = tmp_path_factory.mktemp("bad_cfg") / "short.yaml"
    path.write_text("trial:\n  duration: 4.0\n")
    return path


@pytest.fixture(scope="session")
def sim_log(tmp_path_factory):
    log = tmp_path_factory.mktemp("bad_log") / "sim.lcmlog"
    run("sim", "--controller", "random", "--seed", "4", "--duration", "3", "--log", log)
    return log


@pytest.fixture(scope="session")
def reference(tmp_path_factory, short_config):
    out = tmp_path_factory.mktemp("bad_ref") / "ref"
    run("campaign", "--out", out, "--trials", "3", "--jobs", "1", "--config", short_config)
    return out


# ---------------------------------------------------------------------------------------
# CLI arguments: usage errors exit 2 with a message naming the option and the value

@pytest.mark.parametrize("args,expect", [
    (["sim", "--bogus"], ["--bogus"]),
    (["sim", "--seed"], ["--seed"]),
    (["sim", "--controller", "pid"], ["--controller", "pid"]),
    (["sim", "--duration", "nan"], ["--duration", "nan", "not a finite number"]),
    (["sim", "--duration", "-2"], ["--duration", "-2"]),
    (["sim", "--relative-yaw", "nan"], ["--relative-yaw", "nan"]),
    (["sim", "--config", "/nonexistent/c.yaml"], ["--config", "/nonexistent/c.yaml"]),
    (["campaign"], ["--out"]),
    (["campaign", "--out"], ["--out"]),
    (["campaign", "--out", "X", "--trials", "x"], ["--trials", "x"]),
    (["campaign", "--out", "X", "--trials", "0"], ["--trials", "0"]),
    (["campaign", "--out", "X", "--trials", "-3"], ["--trials", "-3"]),
    (["campaign", "--out", "X", "--jobs", "0"], ["--jobs", "0"]),
    (["campaign", "--out", "X", "--shard", "3/2"], ["--shard '3/2'", "K must be in 1..N"]),
    (["campaign", "--out", "X", "--shard", "0/2"], ["--shard '0/2'"]),
    (["campaign", "--out", "X", "--shard", "a/b"], ["--shard 'a/b'", "expected K/N"]),
    (["campaign", "--out", "X", "--shard", "1x/2"], ["--shard '1x/2'", "expected K/N"]),
    (["campaign", "--out", "X", "--shard", "1/2/3"], ["--shard '1/2/3'"]),
    (["campaign", "--out", "X", "--controllers", "foo"], ["unknown controller 'foo'"]),
    (["campaign", "--out", "X", "--controllers", ","], ["--controllers: none given"]),
    (["node", "estimator", "--range-wait-ms", "nan"], ["--range-wait-ms", "nan"]),
    (["node", "sim", "--speed", "inf"], ["--speed", "inf"]),
    (["node", "controller", "--estimate-timeout", "nan"], ["--estimate-timeout"]),
    (["live", "--duration", "nan"], ["--duration"]),
    (["live", "--speed", "0"], ["--speed: value 0 must be > 0"]),
    (["live", "--duration", "-1"], ["--duration: value -1 must be >= 0"]),
    (["sim", "--duration", "0"], ["--duration: value 0 must be > 0"]),
    (["replay", "/nonexistent/f.csv"], ["/nonexistent/f.csv"]),
    (["merge", "OUT"], ["shards"]),
])
def test_usage_errors_exit_2_naming_the_option(tmp_path, args, expect):
    p = run(*args, check=False, cwd=tmp_path)
    assert p.returncode == 2, (args, p.returncode, p.stderr)
    for e in expect:
        assert e in p.stderr, (args, e, p.stderr)
    # A usage line a person reads (CLI11's own range checks wrote DBL_MAX out: 300 digits).
    assert max(len(line) for line in p.stderr.splitlines()) < 200, p.stderr
    assert not (tmp_path / "X").exists()  # nothing written


def test_unwritable_out_and_a_non_campaign_merge_name_the_path(tmp_path, short_config):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory\n")
    p = run("campaign", "--out", blocker / "sub", "--trials", "1", "--controllers", "random",
            "--config", short_config, check=False)
    assert p.returncode == 1 and str(blocker) in p.stderr and "Not a directory" in p.stderr
    (tmp_path / "plain").mkdir()
    p = run("merge", tmp_path / "m", tmp_path / "plain", check=False)
    assert p.returncode == 1
    assert f"{tmp_path / 'plain'}: not a campaign directory" in p.stderr


@pytest.mark.parametrize("text,expect", [
    ("nmpc:\n  horizon: .nan\n", [":2: key 'nmpc.horizon': value '.nan' is not a finite number"]),
    ("nmpc:\n  horizon: 25\n  horizon: 30\n", [":3: key 'nmpc.horizon' is given twice"]),
    ("- 1\n- 2\n", [":1: expected a mapping of sections"]),
    ("", [": the file is empty"]),
    ("[a]: 1\n", [":1: a key must be a name"]),
    ("sim:\n  range_noise_std: x\n", [":2: key 'sim.range_noise_std': value 'x' is not a number"]),
])
def test_config_errors_exit_2_on_one_line_with_file_and_line(tmp_path, text, expect):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(text)
    for cmd in (["config", "--check", cfg], ["sim", "--config", cfg],
                ["campaign", "--out", tmp_path / "o", "--config", cfg]):
        p = run(*cmd, check=False)
        assert p.returncode == 2, (cmd, p.stderr)
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"obsloc: config error: {cfg}"), p.stderr
        for e in expect:
            assert e in p.stderr
    assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------------------------------
# Damaged LCM logs: replay, export-csv and the analysis read past the damage and say where

def _events(path):
    damage = []
    evs = list(logs.read_events(pathlib.Path(path), damage))
    assert damage == []
    return evs


def _damaged(sim_log, tmp_path, kind):
    raw = bytearray(sim_log.read_bytes())
    evs = _events(sim_log)
    ev = next(e for e in evs[len(evs) // 2:] if e.channel == "GROUND_TRUTH")
    if kind == "sync":
        raw[ev.offset] ^= 0xFF
    elif kind == "huge":
        raw[ev.offset + 24:ev.offset + 28] = (0x7FFFFFFF).to_bytes(4, "big")
    elif kind == "payload":
        raw[ev.offset + 28 + len(ev.channel)] ^= 0xFF  # the type fingerprint
    elif kind == "cut":
        raw = raw[:ev.offset + 20]
    out = tmp_path / f"{kind}.lcmlog"
    out.write_bytes(bytes(raw))
    return out, ev, len(evs)


@pytest.mark.parametrize("kind", ["sync", "huge", "payload", "cut"])
def test_damaged_log_replays_with_a_warning_naming_the_byte(sim_log, tmp_path, kind):
    bad, ev, n = _damaged(sim_log, tmp_path, kind)
    p = run("replay", bad, "--out", tmp_path / "r")
    rep = json.loads((tmp_path / "r" / "replay.json").read_text())["input"]
    if kind == "payload":
        assert f"{bad}: event {ev.index} (byte {ev.offset}) on GROUND_TRUTH: does not decode " \
               "as ground_truth_t; skipped" in p.stderr, p.stderr
        assert rep["malformed"] == {"GROUND_TRUTH": 1} and rep["damage"] == []
        assert rep["events"] == n
    else:
        assert f"{bad}: byte {ev.offset}: " in p.stderr, p.stderr
        assert rep["damage"][0]["offset"] == ev.offset
        assert rep["damage"][0]["events_before"] == ev.index - 1
        assert rep["truncated"] == (kind == "cut")
        assert rep["events"] == (ev.index - 1 if kind == "cut" else n - 1)
    assert "warning" in p.stderr
    # export-csv says the same and writes what it read
    q = run("export-csv", bad, "--out", tmp_path / "x.csv")
    assert f"{bad}: " in q.stderr and "warning" in q.stderr
    assert (tmp_path / "x.csv").stat().st_size > 1000


@pytest.mark.parametrize("kind", ["sync", "huge", "payload", "cut"])
def test_damaged_log_in_the_analysis(sim_log, tmp_path, kind):
    bad, ev, n = _damaged(sim_log, tmp_path, kind)
    whole = logs.read_log(sim_log)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        t = logs.read_log(bad)  # the lcm module's reader crashed on "huge"
    texts = [str(w.message) for w in rec]
    if kind == "payload":
        assert any("1 GROUND_TRUTH message(s) could not be decoded" in s and
                   f"event {ev.index} at byte {ev.offset}" in s for s in texts), texts
        assert t.n_events == n and not t.truncated
    elif kind == "cut":
        assert any(f"truncated log, read {ev.index - 1} events up to byte {ev.offset}" in s
                   for s in texts), texts
        assert t.truncated and t.n_events == ev.index - 1
    else:
        assert any(f"corrupt stretch at byte {ev.offset}, after {ev.index - 1} events" in s
                   for s in texts), texts
        assert t.truncated and t.n_events == n - 1
    # nothing before the damage is lost, and after it only what the damage hit
    est, west = t.series["RELATIVE_ESTIMATE"], whole.series["RELATIVE_ESTIMATE"]
    upto = sum(1 for u in west.utime if u < ev.timestamp)
    assert list(est.utime[:upto]) == list(west.utime[:upto])
    if kind != "cut":
        assert len(est) == len(west)


def test_a_stray_time_stamp_is_dropped_and_named_not_the_end_of_the_replay(sim_log, tmp_path):
    """Issue 20, item 1: one ODOMETRY_I two hours ahead, then 200 random bit flips."""
    raw = bytearray(sim_log.read_bytes())
    evs = _events(sim_log)
    ev = [e for e in evs if e.channel == "ODOMETRY_I"][100]
    at = ev.offset + 28 + len(ev.channel) + 8  # the utime, after the type fingerprint
    utime = int.from_bytes(raw[at:at + 8], "big", signed=True)
    raw[at:at + 8] = (utime + 7_200_000_000).to_bytes(8, "big", signed=True)
    bad = tmp_path / "stray.lcmlog"
    bad.write_bytes(bytes(raw))
    p = run("replay", bad, "--out", tmp_path / "r")
    assert (f"{bad}: event {ev.index} (byte {ev.offset}) on ODOMETRY_I: time "
            f"{(utime + 7_200_000_000) / 1e6:.6f} s, +7200.0") in p.stderr, p.stderr
    rep = json.loads((tmp_path / "r" / "replay.json").read_text())
    assert rep["input"]["invalid"] == {"ODOMETRY_I": 1}
    whole = json.loads(run("replay", sim_log, "--out", tmp_path / "w").stdout)
    assert json.loads(p.stdout)["t_conv"] == whole["t_conv"]

    import random
    rng = random.Random(20)
    flipped = bytearray(sim_log.read_bytes())
    first = evs[1].offset  # TRIAL_META (the config) left whole
    for _ in range(200):
        i = rng.randrange(first, len(flipped))
        flipped[i] ^= 1 << rng.randrange(8)
    bad = tmp_path / "flips.lcmlog"
    bad.write_bytes(bytes(flipped))
    p = run("replay", bad, "--out", tmp_path / "f")
    assert "a corrupt or stray time stamp; skipped" in p.stderr, p.stderr  # (before: exit 1)
    assert json.loads(p.stdout)["converged"] in (True, False)


# ---------------------------------------------------------------------------------------
# A damaged campaign directory in the analysis

def test_campaign_with_truncated_summary_nan_cell_and_missing_log(reference, tmp_path, capsys):
    d = tmp_path / "camp"
    shutil.copytree(reference, d, ignore=shutil.ignore_patterns("figures"))
    text = (d / "summary.csv").read_text().splitlines(keepends=True)
    header = text[0].rstrip("\n").split(",")
    col = header.index("rmse_last5_x")
    row = text[2].rstrip("\n").split(",")  # nmpc trial 1
    row[col] = "nan"
    text[2] = ",".join(row) + "\n"
    cut_line = len(text)  # the last row (random trial 2), cut in the middle
    text[-1] = text[-1][: len(text[-1]) // 2]
    (d / "summary.csv").write_text("".join(text))
    (d / "logs" / "random" / "trial-001.lcmlog").unlink()
    cj = (d / "campaign.json").read_text()
    (d / "campaign.json").write_text(cj[: len(cj) // 2])

    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        rows = logs.read_summary_csv(d / "summary.csv")
    assert len(rows) == 5
    msgs = [str(w.message) for w in rec]
    assert any(f"{d / 'summary.csv'}:{cut_line}:" in m and "truncated" in m for m in msgs), msgs

    capsys.readouterr()
    rc = cli.main(["plot", str(d), "--format", "png", "--only", "convergence_time", "--jobs", "1"])
    err = capsys.readouterr().err
    assert rc == 0, err
    assert f"summary.csv:{cut_line}:" in err
    assert "recomputed metrics differ from summary.csv" in err
    assert "nmpc/1 rmse_last5_x" in err and "summary.csv empty or nan" in err
    assert "have no readable log: random/1" in err
    assert f"{d / 'campaign.json'}: cannot read" in err
    assert (d / "figures" / "convergence_time.png").is_file()


# ---------------------------------------------------------------------------------------
# A campaign whose disk fills: every finished trial is intact, the error names the file
# and the system's reason, and a rerun with space finishes the rest.

def _can_mount_tmpfs(tmp_path):
    if os.geteuid() != 0:
        return "needs root for a private tmpfs (unshare -m, mount -t tmpfs)"
    if shutil.which("unshare") is None:
        return "no unshare(1)"
    m = tmp_path / "probe"
    m.mkdir()
    p = subprocess.run(["unshare", "-m", "sh", "-c", f"mount -t tmpfs -o size=64k tmpfs '{m}'"],
                       capture_output=True, text=True)
    if p.returncode != 0:
        return f"cannot mount a tmpfs in a private mount namespace: {p.stderr.strip()}"
    return None


def _same_log(a, b):
    """Two campaign logs hold the same events (CONTROLLER_STATUS only counted: its solve_ms
    is wall time)."""
    def events(p):
        damage = []
        evs = [(e.channel, e.timestamp, e.data if e.channel != "CONTROLLER_STATUS" else b"")
               for e in logs.read_events(p, damage)]
        assert damage == [], (p, damage)
        return evs
    return events(a) == events(b)


def _pages(n):
    return (n + 4095) // 4096 * 4096


def test_a_campaign_whose_disk_fills_keeps_every_finished_trial(reference, tmp_path,
                                                                short_config):
    why = _can_mount_tmpfs(tmp_path)
    if why:
        pytest.skip(why)
    # The jobs run in this order with --jobs 1: (nmpc 0), (random 0), (nmpc 1), ...
    order = [(c, k) for k in range(3) for c in ("nmpc", "random")]
    files = lambda c, k: (reference / "logs" / c / f"trial-{k:03d}.lcmlog",  # noqa: E731
                          reference / "results" / c / f"trial-{k:03d}.json")
    room = _pages((reference / "campaign-setup.json").stat().st_size)
    for c, k in order[:3]:
        room += sum(_pages(f.stat().st_size) for f in files(c, k))
    room += _pages(files(*order[3])[0].stat().st_size // 2)  # half of the 4th trial's log

    mnt = tmp_path / "mnt"
    mnt.mkdir()
    full, resumed = tmp_path / "full", tmp_path / "resumed"
    out = mnt / "camp"
    obs = f"'{OBSLOC}' campaign --out '{out}' --trials 3 --jobs 1 --config '{short_config}'"
    script = f"""
set -u
mount -t tmpfs -o size={room} tmpfs '{mnt}' || exit 99
{obs} 2> '{tmp_path}/err1'; echo $? > '{tmp_path}/rc1'
cp -a '{out}' '{full}'
mount -o remount,size=64m tmpfs '{mnt}' || exit 98
{obs} 2> '{tmp_path}/err2'; echo $? > '{tmp_path}/rc2'
cp -a '{out}' '{resumed}'
"""
    p = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr
    rc1 = int((tmp_path / "rc1").read_text())
    err1 = (tmp_path / "err1").read_text()
    assert rc1 == 1, err1
    last = err1.strip().splitlines()[-1]
    assert last.startswith("obsloc: error: ") and str(out) in last, err1
    assert "No space left on device" in last, err1
    # Every finished trial is whole: its log holds the uninterrupted run's events.
    done = sorted(full.glob("results/*/*.json"))
    assert 2 <= len(done) <= 3, [str(x) for x in done]
    for r in done:
        c, name = r.parent.name, r.stem
        ref_log, ref_res = reference / "logs" / c / f"{name}.lcmlog", reference / "results" / c / r.name
        assert _same_log(full / "logs" / c / f"{name}.lcmlog", ref_log), r
        ours = {k: v for k, v in json.loads(r.read_text()).items() if k not in ("wall_s", "solve_ms")}
        theirs = {k: v for k, v in json.loads(ref_res.read_text()).items() if k not in ("wall_s", "solve_ms")}
        assert ours == theirs
        logs.read_log(full / "logs" / c / f"{name}.lcmlog")  # loadable, no damage
    # No half-written file is left under a final name (every log there is whole: a log
    # whose result did not fit is rerun), nor a temporary one taking space.
    assert not list(full.rglob("*.part")) and not list(full.rglob("*.tmp"))
    for f in full.glob("logs/*/*.lcmlog"):
        assert _same_log(f, reference / f.relative_to(full)), f
    # With space again, the rerun does only the rest and ends as the uninterrupted run.
    err2 = (tmp_path / "err2").read_text()
    assert int((tmp_path / "rc2").read_text()) == 0, err2
    assert f"{6 - len(done)} trials run, {len(done)} already done" in err2
    assert summary_rows(resumed) == summary_rows(reference)


def test_export_csv_and_obsloc_plot_on_a_full_disk_name_the_path_and_leave_no_half_file(
        sim_log, tmp_path):
    """Issue 20, item 5: export-csv leaves no .part, obsloc-plot no 0-byte or half PNG (each
    file is written under a temporary name and renamed), and both exit 1 naming the path."""
    why = _can_mount_tmpfs(tmp_path)
    if why:
        pytest.skip(why)
    import sys
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    plot_cmd = f"'{pathlib.Path(sys.executable).with_name('obsloc-plot')}'"
    script = f"""
set -u
mount -t tmpfs -o size=16k tmpfs '{mnt}' || exit 99
'{OBSLOC}' export-csv '{sim_log}' --out '{mnt}/f.csv' 2> '{tmp_path}/err1'; echo $? > '{tmp_path}/rc1'
ls -a '{mnt}' > '{tmp_path}/ls1'
mount -o remount,size=160k tmpfs '{mnt}' || exit 98
{plot_cmd} '{sim_log}' --out '{mnt}/figs' --format png --jobs 1 2> '{tmp_path}/err2'; echo $? > '{tmp_path}/rc2'
cp -a '{mnt}/figs' '{tmp_path}/figs'
"""
    env = dict(os.environ, OBSLOC_BUILD_DIR=str(BUILD), MPLBACKEND="Agg")
    p = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True,
                       timeout=300, env=env)
    assert p.returncode == 0, p.stderr
    err1 = (tmp_path / "err1").read_text()
    assert int((tmp_path / "rc1").read_text()) == 1, err1
    assert err1.strip().splitlines()[-1] == (f"obsloc: error: {mnt}/f.csv: writing failed: No "
                                             "space left on device; nothing written"), err1
    assert (tmp_path / "ls1").read_text().split() == [".", ".."]  # no f.csv, no f.csv.part
    err2 = (tmp_path / "err2").read_text()
    assert int((tmp_path / "rc2").read_text()) == 1, err2
    last = err2.strip().splitlines()[-1]
    assert last.startswith(f"obsloc-plot: error: {mnt}/figs/") and last.endswith(
        ".png: No space left on device"), err2
    # Every figure left is whole and is the figure a disk with room gets; none half written.
    left = sorted((tmp_path / "figs").iterdir())
    assert left and all(f.suffix == ".png" for f in left), left
    good = tmp_path / "good"
    assert plot.plot(logs.load(sim_log), good, formats=("png",)).written
    for f in left:
        assert f.read_bytes() == (good / f.name).read_bytes(), f
    failed = last.split(f"{mnt}/figs/")[1].split(":")[0]
    assert not (tmp_path / "figs" / failed).exists()


def test_two_campaigns_into_one_out_the_second_is_refused_at_once_naming_the_holder(
        tmp_path, short_config):
    """Issue 20, item 6: an advisory lock on DIR (DIR/campaign.lock, the holder's PID) taken
    before anything is written; the second run exits 1 at once; the lock dies with its
    process, so resuming after a SIGKILL or a normal end still works."""
    import signal
    import time
    cfg = tmp_path / "long.yaml"
    cfg.write_text("trial:\n  duration: 12.0\n")
    out = tmp_path / "c"
    args = ["campaign", "--out", out, "--trials", "3", "--jobs", "1", "--config", cfg]
    first = subprocess.Popen([str(OBSLOC), *map(str, args)], stderr=subprocess.DEVNULL)
    lock = out / "campaign.lock"
    deadline = time.time() + 30
    while time.time() < deadline and not (lock.exists() and lock.read_text().strip()):
        time.sleep(0.01)
    assert lock.read_text() == f"{first.pid}\n"
    try:
        t0 = time.monotonic()
        p = run(*args, check=False)
        took = time.monotonic() - t0
        still_running = first.poll() is None
        assert p.returncode == 1, p.stderr
        assert p.stderr == (f"obsloc: error: {out}: another obsloc run (PID {first.pid}) is writing "
                            f"into this directory (it holds {lock}); wait for it to end or use "
                            "another --out\n")
        assert took < 5 and still_running, (took, "the first run ended before the second started")
        # merge into it is refused the same way
        m = run("merge", out, out, check=False)
        assert m.returncode == 1 and f"(PID {first.pid})" in m.stderr, m.stderr
        # once a trial is whole, kill the first run
        while time.time() < deadline and not list((out / "results").rglob("*.json")):
            time.sleep(0.01)
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    done = len(list((out / "results").rglob("*.json")))
    assert 1 <= done < 6, "the kill came too late to test anything"
    r = run(*args)
    assert f"{6 - done} trials run, {done} already done" in r.stderr, r.stderr
    assert lock.read_text() != f"{first.pid}\n"  # the rerun held it
    r = run(*args)  # and after a normal end
    assert "0 trials run, 6 already done" in r.stderr, r.stderr
