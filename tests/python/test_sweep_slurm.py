"""`obsloc sweep --slurm` on a real one-node Slurm (tests/slurm/one_node_slurm.sh): a 2-cell x
2-seed sweep of 3-trial campaigns in 2 shards each (8 array tasks, at most 2 at once, then the
dependent merge job) gives the same sweep.csv and trial results as the same sweep run here
(timing aside); `--dry-run` sizes the tasks and writes nothing; `--status` follows it; rerunning the command submits nothing when all is done,
and only the missing task after one was lost; a failing task leaves the merge job unrun and is
reported failed with its log, and the rerun resubmits just that task. A cluster that does not
start fails the test (slurm_cluster.py), it does not skip."""
import csv
import json
import pathlib
import re
import time

import pytest

from obsloc_cli import OBSLOC, run
from slurm_cluster import one_node_slurm

pytestmark = pytest.mark.skipif(not OBSLOC.exists(), reason=f"{OBSLOC} is not built")

TIMING_COLUMNS = ("_solve_ms_median", "_wall_s")
TIMING_KEYS = ("wall_s", "solve_ms")


def definition(out, base):
    return ["sweep", "--out", out, "--set", "sim.range_noise_std=0.1,0.3", "--config", base,
            "--seeds", "1-2", "--trials", "3"]


def table(directory):
    with open(pathlib.Path(directory) / "sweep.csv", newline="") as f:
        return [{k: v for k, v in row.items() if not k.endswith(TIMING_COLUMNS)}
                for row in csv.DictReader(f)]


def results(directory):
    """Every trial result of the sweep, less its timing, by its path under cells/."""
    root = pathlib.Path(directory) / "cells"
    out = {}
    for path in sorted(root.glob("*/seed-*/results/*/trial-*.json")):
        j = json.loads(path.read_text())
        for k in TIMING_KEYS:
            j.pop(k, None)
        out[str(path.relative_to(root))] = j
    return out


def wait_until(env, out, done, timeout=180):
    """Polls `obsloc sweep --status OUT` until done(status text); returns the last text."""
    deadline = time.monotonic() + timeout
    while True:
        text = run("sweep", "--status", out, env=env).stdout
        if done(text):
            return text
        if time.monotonic() > deadline:
            raise AssertionError(f"not done within {timeout} s; the last status:\n{text}")
        time.sleep(0.5)


def submitted(text):
    m = re.search(r"(\d+) submitted now", text)
    assert m, text
    return int(m.group(1))


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "base.yaml"
    path.write_text("trial:\n  duration: 2.0\n")
    return path


def test_a_slurm_sweep_equals_the_local_one_and_resubmits_only_what_is_missing(tmp_path, base):
    local, remote = tmp_path / "local", tmp_path / "remote"
    run(*definition(local, base), "--jobs", "2")
    submit = [*definition(remote, base), "--slurm", "--shards", "2", "--max-running", "2"]
    dry = run(*submit, "--dry-run").stdout
    assert "slurm: 8 array tasks (2 cells x 2 seeds x 2 shards) of up to 2 trials per controller" in dry, dry
    assert not remote.exists()
    with one_node_slurm(tmp_path) as env:
        first = run(*submit, env=env).stdout
        assert "8 array tasks (2 cells x 2 seeds x 2 shards): 0 finished" in first, first
        assert submitted(first) == 8
        assert re.search(r"array job \d+: tasks 0-7, at most 2 at once", first), first
        assert re.search(r"merge job \d+", first), first
        status = wait_until(env, remote, lambda s: re.search(r"merge job \d+: done", s))
        assert "24 of 24 trials finished" in status, status
        assert "8 finished" in status, status
        assert table(remote) == table(local)
        assert results(remote) == results(local)
        assert len(results(local)) == 2 * 2 * 3 * 2

        again = run(*submit, env=env).stdout
        assert submitted(again) == 0 and "nothing to submit" in again, again

        # A lost trial (both copies: the merged one and its shard's); trial 1 of cell 0, seed 2
        # is shard 2's: task 3. Its shard's set-up file broken too, so that the task fails.
        name = "sim.range_noise_std=0.1/seed-2"
        shard = remote / "slurm/shards" / name / "shard-2-of-2"
        (remote / "cells" / name / "results/random/trial-001.json").unlink()
        (shard / "results/random/trial-001.json").unlink()
        status = run("sweep", "--status", remote, env=env).stdout
        assert re.search(r"task 3: failed \(1/2 trials\) " + re.escape(name), status), status
        (shard / "campaign-setup.json").write_text("{ not json")
        third = run(*submit, env=env).stdout
        assert submitted(third) == 1 and "tasks 3," in third, third
        status = wait_until(env, remote, lambda s: "running" not in s and "queued" not in s)
        m = re.search(r"task 3: failed \(1/2 trials\) \S+ shard 2/2: (\S+/slurm/logs/task-\d+_3.out)", status)
        assert m, status
        assert "not valid JSON" in pathlib.Path(m.group(1)).read_text()
        assert re.search(r"merge job \d+: did not run or failed", status), status  # afterok

        (shard / "campaign-setup.json").unlink()  # mended: the task rewrites it and resumes
        fourth = run(*submit, env=env).stdout
        assert submitted(fourth) == 1 and "tasks 3," in fourth, fourth
        status = wait_until(env, remote, lambda s: re.search(r"merge job \d+: done", s))
        assert "24 of 24 trials finished" in status, status
        assert table(remote) == table(local)
        assert results(remote) == results(local)
