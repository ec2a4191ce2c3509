"""Inputs larger than any flight (issue 20, item 4): a 1-GB file of NUL bytes as an LCM log
and as a CSV, a valid CSV or log followed by 1 GB of NUL bytes, a 50-MB line, random bytes in
a CSV. Every reader streams (memory independent of the file's size: checked under an
address-space limit far below the file's size), a CSV line is capped, and what a message
quotes of the file is escaped and cut. The 1-GB files are sparse (truncate), so they take no
disk and read at memory speed: each case costs well under a second."""
from __future__ import annotations

import os
import pathlib
import resource
import subprocess
import sys
import warnings

import pytest

from obsloc_analysis import logs

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("OBSLOC_BUILD_DIR", ROOT / "build"))
OBSLOC = BUILD / "bin" / "obsloc"

pytestmark = pytest.mark.skipif(not OBSLOC.exists(), reason=f"{OBSLOC} is not built")

GB = 1 << 30
# The address space obsloc may use: about 100 MB is what it maps to replay a short log (its
# libraries, threads' stacks); a 1-GB file read or mapped whole does not fit.
OBSLOC_AS = 400 << 20


def _limit(nbytes):
    def set_limit():
        resource.setrlimit(resource.RLIMIT_AS, (nbytes, nbytes))
    return set_limit


def obsloc(*args, limit=OBSLOC_AS):
    return subprocess.run([str(OBSLOC), *map(str, args)], capture_output=True, timeout=120,
                          preexec_fn=_limit(limit))


def first_line(p):
    return p.stderr.decode("ascii").splitlines()[0]


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory):
    log = tmp_path_factory.mktemp("big_log") / "sim.lcmlog"
    subprocess.run([str(OBSLOC), "sim", "--controller", "random", "--seed", "4", "--duration",
                    "3", "--log", str(log)], check=True, capture_output=True)
    return log


@pytest.fixture(scope="module")
def sim_csv(tmp_path_factory, sim_log):
    out = tmp_path_factory.mktemp("big_csv") / "sim.csv"
    subprocess.run([str(OBSLOC), "export-csv", str(sim_log), "--out", str(out)], check=True,
                   capture_output=True)
    return out


def sparse(path, size, head=b""):
    path.write_bytes(head)
    os.truncate(path, len(head) + size)
    return path


def test_a_gigabyte_of_nul_bytes_is_refused_at_once_in_bounded_memory(tmp_path):
    # No sync word in its first 64 KiB: named as a CSV, read as one, whose first line never
    # ends; named as an LCM log, refused as a damaged one (not read as a CSV).
    f = sparse(tmp_path / "huge.csv", GB)
    p = obsloc("replay", f)
    assert p.returncode == 1, p.stderr
    assert first_line(p) == (
        f"obsloc: error: {f}:1: line longer than 65536 bytes (a flight CSV row is at most a "
        "few KB): not a flight CSV row; it starts '" + "\\x00" * 10 + "...'")
    assert len(p.stderr) < 300
    for name in ("huge.lcmlog", "huge.lcm", "lcmlog-2026-12-22.00"):
        f = sparse(tmp_path / name, GB)
        p = obsloc("replay", f)
        assert p.returncode == 1, p.stderr
        assert first_line(p) == (
            f"obsloc: error: {f}: not an LCM event log: no event sync word 0xEDA1DA01 in its "
            "first 64 KiB (named like one, so not read as a flight CSV)")
    f = tmp_path / "empty.lcmlog"
    f.write_bytes(b"")
    p = obsloc("replay", f)
    assert p.returncode == 1 and first_line(p) == (
        f"obsloc: error: {f}: not an LCM event log: the file is empty (named like one, so not "
        "read as a flight CSV)"), p.stderr


def test_a_valid_csv_followed_by_a_gigabyte_of_nul_bytes(sim_csv, tmp_path):
    lines = sim_csv.read_bytes().count(b"\n")
    f = sparse(tmp_path / "nul.csv", GB, sim_csv.read_bytes())
    p = obsloc("replay", f)
    assert p.returncode == 1, p.stderr
    assert first_line(p).startswith(f"obsloc: error: {f}:{lines + 1}: line longer than 65536 "
                                    "bytes"), p.stderr


def test_a_fifty_megabyte_line_and_random_bytes_are_quoted_escaped_and_cut(sim_csv, tmp_path):
    f = tmp_path / "line.csv"
    f.write_bytes(b"t," + b"7" * (50 << 20) + b"\n")
    p = obsloc("replay", f)
    assert p.returncode == 1
    assert first_line(p) == (f"obsloc: error: {f}:1: line longer than 65536 bytes (a flight CSV "
                             "row is at most a few KB): not a flight CSV row; it starts 't,"
                             + "7" * 38 + "...'")
    assert len(p.stderr) < 300
    import random
    rng = random.Random(4)
    text = sim_csv.read_bytes()
    for case in range(20):
        noise = bytes(rng.randrange(256) for _ in range(300))
        at = rng.randrange(len(text))
        f = tmp_path / f"noise{case}.csv"
        f.write_bytes(text[:at] + noise + text[at:])
        p = obsloc("replay", f, "--out", tmp_path / "r")
        if p.returncode == 0:
            continue  # the bytes fell in a comment
        assert p.returncode == 1, p.stderr
        # Only printable ASCII reaches the terminal: no CR, no escape sequence, no raw byte.
        assert all(0x20 <= b < 0x7F or b == 0x0A for b in p.stderr), p.stderr
        assert first_line(p).startswith(f"obsloc: error: {f}:")
        assert len(p.stderr) < 600, p.stderr


def test_a_valid_log_followed_by_a_gigabyte_of_zeros_replays_in_bounded_memory(sim_log,
                                                                                tmp_path):
    size = sim_log.stat().st_size
    f = sparse(tmp_path / "tail.lcmlog", GB, sim_log.read_bytes())
    whole = obsloc("replay", sim_log, "--out", tmp_path / "w")
    p = obsloc("replay", f, "--out", tmp_path / "r")
    assert p.returncode == 0, p.stderr
    assert (f"{f}: byte {size}: bad sync word 0x00000000; the log is truncated there (the last "
            f"{GB} bytes are ignored)") in p.stderr.decode(), p.stderr
    assert p.stdout == whole.stdout or _same_metrics(p.stdout, whole.stdout)


def _same_metrics(a, b):
    import json
    strip = lambda d: {k: v for k, v in d.items() if "ms" not in k and "wall" not in k}  # noqa: E731
    return strip(json.loads(a)) == strip(json.loads(b))


# The analysis (Python) reader: the same file under an address-space limit, in a child
# process (its own numpy, yaml and LCM types need a few hundred MB of address space: the
# limit is what it uses on the short log plus 256 MB, far below the 1-GB file).
_CHILD = """
import sys, warnings
from obsloc_analysis import logs
with warnings.catch_warnings(record=True) as w:
    warnings.simplefilter("always")
    t = logs.read_log(sys.argv[1])
for line in open("/proc/self/status"):
    if line.startswith("VmPeak:"):
        peak = int(line.split()[1]) * 1024
print(t.n_events, len(t.damage), t.damage[0].skipped if t.damage else 0, peak)
print(*(str(x.message) for x in w), sep="\\n")
"""


def _read_in_child(path, limit=None):
    env = dict(os.environ, OBSLOC_BUILD_DIR=str(BUILD))
    return subprocess.run([sys.executable, "-c", _CHILD, str(path)], capture_output=True,
                          text=True, timeout=120, env=env,
                          preexec_fn=_limit(limit) if limit else None)


def test_the_analysis_reads_a_log_followed_by_a_gigabyte_of_zeros_in_bounded_memory(
        sim_log, tmp_path):
    small = _read_in_child(sim_log)
    assert small.returncode == 0, small.stderr
    n, n_damage, _, peak = map(int, small.stdout.split("\n")[0].split())
    assert n_damage == 0
    f = sparse(tmp_path / "tail.lcmlog", GB, sim_log.read_bytes())
    big = _read_in_child(f, limit=peak + (256 << 20))
    assert big.returncode == 0, big.stderr
    n2, n_damage2, skipped, _ = map(int, big.stdout.split("\n")[0].split())
    assert (n2, n_damage2, skipped) == (n, 1, GB)
    assert f"{f}: truncated log, read {n} events up to byte {sim_log.stat().st_size}" in big.stdout


def test_the_analysis_reader_finds_a_sync_word_across_its_window_and_caps_the_data(
        sim_log, tmp_path):
    raw = sim_log.read_bytes()
    whole = list(logs.read_events(sim_log, []))
    for pad in range(logs.WINDOW - 4, logs.WINDOW + 1):
        f = tmp_path / "edge.lcmlog"
        f.write_bytes(b"\0" * pad + raw)
        damage = []
        evs = list(logs.read_events(f, damage))
        assert len(evs) == len(whole), pad
        assert [(d.offset, d.skipped) for d in damage] == [(0, pad)]
    # An event claiming more than MAX_DATA bytes (which the file holds): damage, skipped.
    head = (logs.LCM_SYNC + (0).to_bytes(8, "big") * 2 + (3).to_bytes(4, "big")
            + (logs.MAX_DATA + 1).to_bytes(4, "big") + b"BIG")
    f = sparse(tmp_path / "over.lcmlog", logs.MAX_DATA + 1, head)
    with open(f, "ab") as out:
        out.write(raw)
    damage = []
    evs = list(logs.read_events(f, damage))
    assert len(evs) == len(whole)
    assert len(damage) == 1 and damage[0].offset == 0
    assert damage[0].what.startswith(f"data length {logs.MAX_DATA + 1} above the 16 MiB")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert logs.read_log(f).n_events == len(whole)
