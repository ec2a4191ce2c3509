"""Live over LCM (issue 6): the simulator, estimator and controller as separate processes.

Every multi-process test runs in its own network namespace (``unshare -n``, loopback up, a
multicast route on it), so UDP multicast never leaves the test; it is skipped, with the
reason, when namespaces are not permitted. Also: replay and export-csv end to end, and the
CSV validation errors as a user sees them.
"""
from __future__ import annotations

import json
import re
import math
import os
import pathlib
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from obsloc_cli import BUILD, OBSLOC, ROOT
import obsloc_cli

TYPES = pathlib.Path(os.environ.get("OBSLOC_LCMTYPES_PYTHON") or BUILD / "lcmtypes" / "python")
VENV_PY = ROOT / ".venv" / "bin" / "python"
URL = "udpm://239.255.76.67:7667?ttl=0"

pytestmark = pytest.mark.skipif(not OBSLOC.exists(), reason=f"{OBSLOC} is not built")

NETNS_SETUP = "ip link set lo up && ip route add 224.0.0.0/4 dev lo"


def _netns_reason():
    try:
        p = subprocess.run(["unshare", "-n", "sh", "-c", NETNS_SETUP], capture_output=True,
                           text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired) as e:
        return f"unshare not available: {e}"
    if p.returncode != 0:
        return f"private network namespaces not permitted (unshare -n: {p.stderr.strip()})"
    return None


NETNS_REASON = _netns_reason()
needs_netns = pytest.mark.skipif(NETNS_REASON is not None, reason=NETNS_REASON or "")


def in_netns(script: str, cwd, timeout=60):
    """Runs a bash script in a fresh network namespace with multicast on loopback."""
    body = f"set -e\n{NETNS_SETUP}\n" + textwrap.dedent(script)
    return subprocess.run(["unshare", "-n", "bash", "-c", body], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)


def json_lines(text: str):
    out = []
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("{"):
            out.append(json.loads(line))
    return out


def by_node(text: str):
    return {j["node"]: j for j in json_lines(text) if "node" in j}


def read_log(path):
    """{channel: [decoded message, ...]} of an LCM log, with the generated Python types."""
    if str(TYPES) not in sys.path:
        sys.path.insert(0, str(TYPES))
    import lcm  # noqa: E402  (the venv's wheel)
    import obsloc  # noqa: E402,F401
    from obsloc import (controller_status_t, ground_truth_t, odometry_t, range_t,  # noqa: E402
                        relative_estimate_t, trial_meta_t, velocity_command_t)
    types = {"GROUND_TRUTH": ground_truth_t, "RELATIVE_ESTIMATE": relative_estimate_t,
             "VELOCITY_COMMAND": velocity_command_t, "CONTROLLER_STATUS": controller_status_t,
             "ODOMETRY_I": odometry_t, "ODOMETRY_J": odometry_t, "RANGE": range_t,
             "TRIAL_META": trial_meta_t, "WHATIF_VELOCITY_COMMAND": velocity_command_t,
             "WHATIF_CONTROLLER_STATUS": controller_status_t}
    out = {}
    for ev in lcm.EventLog(str(path), "r"):
        t = types.get(ev.channel)
        if t is not None:
            out.setdefault(ev.channel, []).append(t.decode(ev.data))
    return out


def final_error(log):
    truth = {m.utime: m for m in log["GROUND_TRUTH"]}
    for e in reversed(log["RELATIVE_ESTIMATE"]):
        t = truth.get(e.utime)
        if t is not None:
            dpsi = (e.psi - t.psi + math.pi) % (2 * math.pi) - math.pi
            return e.utime, math.hypot(e.x - t.x, e.y - t.y), abs(dpsi)
    raise AssertionError("no estimate with truth at its time")


def run(*args, **kw):
    """obsloc_cli.run with two minutes at most (the live runs are paced on the wall clock)."""
    return obsloc_cli.run(*args, timeout=120, **kw)


def _runs(pid):
    """pid is alive and still one of ours (not a reused pid)."""
    try:
        cmd = pathlib.Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="ignore")
    except OSError:
        return False
    return "obsloc" in cmd or "lcm-logger" in cmd


# --- obsloc live ---------------------------------------------------------------------------

@needs_netns
def test_live_random_converges_at_speed_10(tmp_path):
    p = in_netns(f"""
        {OBSLOC} live --duration 12 --speed 10 --controller random --seed 3 --log live.lcm
        """, tmp_path)
    assert p.returncode == 0, p.stderr
    nodes = by_node(p.stdout)
    assert set(nodes) == {"sim", "estimator", "controller", "live"}, p.stdout
    live, sim, est, ctl = nodes["live"], nodes["sim"], nodes["estimator"], nodes["controller"]
    assert all(v == "exit 0" for v in live["exits"].values()), live["exits"]
    # The simulated clock ran at about 10x wall time, on its own.
    assert sim["steps"] == 1200 and sim["sim_time_s"] == pytest.approx(12.0)
    assert sim["speed_achieved"] > 6.0, sim
    # Messages flowed through every node: 100 Hz odometry, a range each step, an estimate each.
    assert sim["counts"]["published"]["ODOMETRY_I"] == 1201
    assert sim["counts"]["published"]["RANGE"] == 1200
    assert est["counts"]["received"]["ODOMETRY_I"] >= 1180
    assert est["estimates"] >= 1180 and est["ranges_used"] >= 1170
    assert ctl["answered"] + ctl["superseded"] >= 1150
    # Commands the sim did not get in time are flown as the last one held: under load on a
    # shared 2-core machine that can be a quarter of the steps.
    assert sim["counts"]["received"]["VELOCITY_COMMAND"] >= 600
    for n in (sim, est, ctl):  # (a late message under load would be "stale": legitimate)
        assert n["counts"]["malformed"] == {} and n["counts"]["invalid"] == {}, n
    # The recording is read by the same analysis: converged at the end.
    log = read_log(tmp_path / "live.lcm")
    assert len(log["TRIAL_META"]) == 1 and log["TRIAL_META"][0].controller == "random"
    assert len(log["RELATIVE_ESTIMATE"]) >= 1150
    utime, pos_err, yaw_err = final_error(log)
    assert utime >= 11_900_000
    assert pos_err < 0.5, pos_err
    assert yaw_err < 0.25, yaw_err
    assert live["final"]["position_error"] < 0.5
    assert live["metrics"]["converged"] is True


@needs_netns
def test_live_lockstep_reproduces_sim(tmp_path):
    run("sim", "--controller", "random", "--seed", 4, "--duration", 5, "--log",
        tmp_path / "sim.lcm", cwd=tmp_path)
    p = in_netns(f"""
        {OBSLOC} live --duration 5 --speed 10 --lockstep --range-wait-ms 50 \\
            --controller random --seed 4 --log live.lcm
        """, tmp_path)
    assert p.returncode == 0, p.stderr
    nodes = by_node(p.stdout)
    assert nodes["sim"]["lockstep_timeouts"] == 0
    assert nodes["sim"]["steps_with_old_command"] == 0
    ref = {m.utime: m for m in read_log(tmp_path / "sim.lcm")["RELATIVE_ESTIMATE"]}
    live = read_log(tmp_path / "live.lcm")["RELATIVE_ESTIMATE"]
    # lcm-logger may lose a few under load (at --speed 50 on a busy machine it lost 18 %:
    # its UDP receive buffer overflows at 40k messages/s; 10x real time is 8k/s).
    assert len(live) >= 0.95 * len(ref)
    for m in live:
        r = ref[m.utime]
        assert (m.x, m.y, m.psi, m.hypotheses) == (r.x, r.y, r.psi, r.hypotheses), m.utime


@needs_netns
def test_live_sigint_stops_every_process(tmp_path):
    script = f"""
        {OBSLOC} live --duration 0 --speed 5 --controller random --log live.lcm > out.json &
        L=$!
        sleep 2.0
        kill -INT $L
        wait $L
        """
    p = in_netns(script, tmp_path)
    assert p.returncode == 0, p.stderr
    nodes = by_node((tmp_path / "out.json").read_text())
    live = nodes["live"]
    assert live["interrupted"] is True
    assert all(v == "exit 0" for v in live["exits"].values()), live["exits"]
    for name, pid in live["pids"].items():
        assert not _runs(pid), f"{name} (pid {pid}) still running"
    assert nodes["sim"]["steps"] > 300
    log = read_log(tmp_path / "live.lcm")
    assert len(log["RELATIVE_ESTIMATE"]) > 300


@needs_netns
def test_estimator_killed_and_restarted_resumes(tmp_path):
    logger = next((ROOT / ".venv" / "lib").glob("python3*/site-packages/bin/lcm-logger"))
    script = f"""
        {logger} --force --quiet log.lcm & LP=$!
        sleep 0.3
        {OBSLOC} node estimator > est1.json 2> est1.err & E=$!
        {OBSLOC} node controller --controller random --seed 3 --estimate-timeout 0.2 \\
            > ctl.json 2> ctl.err & C=$!
        sleep 0.3
        {OBSLOC} node sim --seed 3 --duration 24 --speed 6 > sim.json & S=$!
        sleep 1.0; kill -TERM $E; wait $E
        sleep 0.6
        {OBSLOC} node estimator > est2.json 2> est2.err & E=$!
        wait $S
        sleep 0.3; kill -TERM $E $C; wait $E; wait $C
        kill -INT $LP; wait $LP
        """
    p = in_netns(script, tmp_path)
    assert p.returncode == 0, p.stderr
    est1 = json.loads((tmp_path / "est1.json").read_text())
    est2 = json.loads((tmp_path / "est2.json").read_text())
    ctl = json.loads((tmp_path / "ctl.json").read_text())
    assert est1["estimates"] > 200  # the first one ran, and printed its counts at SIGTERM
    assert est2["estimates"] > 600 and est2["last_utime"] == 24_000_000
    assert ctl["failsafe_episodes"] >= 1 and ctl["failsafe_commands"] >= 1
    assert "commanding zero velocity" in (tmp_path / "ctl.err").read_text()

    log = read_log(tmp_path / "log.lcm")
    times = [m.utime for m in log["RELATIVE_ESTIMATE"]]
    gaps = [(b - a) for a, b in zip(times, times[1:])]
    assert max(gaps) >= 300_000, "no gap while the estimator was down"
    resumed = times[gaps.index(max(gaps)) + 1]
    assert est1["last_utime"] < resumed
    assert times[-1] == 24_000_000
    # While it was down the controller commanded zero velocity ...
    failsafe = [s for s in log["CONTROLLER_STATUS"] if s.termination == "FAILSAFE_NO_ESTIMATE"]
    assert failsafe
    zero = [c for c in log["VELOCITY_COMMAND"]
            if c.utime == failsafe[0].utime and c.vi == (0.0, 0.0) and c.vj == (0.0, 0.0)]
    assert zero
    # ... and after the restart the estimate converged again.
    _, pos_err, yaw_err = final_error(log)
    assert pos_err < 0.5 and yaw_err < 0.25, (pos_err, yaw_err)


@needs_netns
def test_malformed_and_non_finite_messages_are_dropped_and_counted(tmp_path):
    sender = tmp_path / "send_bad.py"
    sender.write_text(textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {str(TYPES)!r})
        import lcm
        from obsloc import odometry_t, range_t, relative_estimate_t, velocity_command_t
        lc = lcm.LCM({URL!r})
        def odo(robot, vx):
            m = odometry_t(); m.utime = 1; m.robot = robot; m.vx = vx; m.height = 1.0
            return m.encode()
        # Wait until the loop is closed (a command seen): all three nodes are subscribed.
        seen = []
        lc.subscribe("VELOCITY_COMMAND", lambda ch, data: seen.append(1))
        deadline = time.time() + 20
        while not seen and time.time() < deadline:
            lc.handle_timeout(50)
        assert seen, "no VELOCITY_COMMAND: the nodes did not start"
        for _ in range(3):
            lc.publish("ODOMETRY_I", b"\\x00\\x01garbage")
            lc.publish("ODOMETRY_J", odo(1, float("nan")))
            r = range_t(); r.utime = 1; r.from_robot = 0; r.to_robot = 1; r.range = -1.0
            lc.publish("RANGE", r.encode())
            lc.publish("RELATIVE_ESTIMATE", b"\\xff" * 40)
            e = relative_estimate_t(); e.utime = 1; e.x = float("inf"); e.hypotheses = 1
            e.covariance = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
            lc.publish("RELATIVE_ESTIMATE", e.encode())
            c = velocity_command_t(); c.utime = 1; c.vi = (float("nan"), 0.0)
            lc.publish("VELOCITY_COMMAND", c.encode())
            lc.publish("VELOCITY_COMMAND", b"")
            time.sleep(0.05)
        """))
    p = in_netns(f"""
        {OBSLOC} node estimator > est.json & E=$!
        {OBSLOC} node controller --controller random > ctl.json & C=$!
        {OBSLOC} node sim --duration 3 --speed 2 > sim.json & S=$!
        {VENV_PY} {sender}
        wait $S
        sleep 0.2; kill -TERM $E $C; wait $E; wait $C
        """, tmp_path)
    assert p.returncode == 0, p.stderr
    est = json.loads((tmp_path / "est.json").read_text())
    ctl = json.loads((tmp_path / "ctl.json").read_text())
    sim = json.loads((tmp_path / "sim.json").read_text())
    assert est["counts"]["malformed"] == {"ODOMETRY_I": 3}
    assert est["counts"]["invalid"] == {"ODOMETRY_J": 3, "RANGE": 3}
    assert ctl["counts"]["malformed"] == {"RELATIVE_ESTIMATE": 3}
    assert ctl["counts"]["invalid"] == {"RELATIVE_ESTIMATE": 3}
    assert sim["counts"]["malformed"] == {"VELOCITY_COMMAND": 3}
    assert sim["counts"]["invalid"] == {"VELOCITY_COMMAND": 3}
    # ... and the real traffic went on: every node kept working.
    assert est["estimates"] >= 290 and ctl["answered"] >= 250
    # (under load a late message is also counted, as stale: legitimate)
    assert re.search(r"obsloc node estimator: dropped \d+ messages \(malformed 3, invalid 6, stale \d+\)",
                     p.stderr), p.stderr


# --- replay and export-csv -------------------------------------------------------------------

def test_replay_of_sim_log_and_exported_csv_matches_sim(tmp_path):
    sim = json.loads(run("sim", "--controller", "random", "--seed", 7, "--duration", 8,
                         "--log", tmp_path / "sim.lcm", "--json").stdout)
    lcm_json = json.loads(run("replay", tmp_path / "sim.lcm", "--out", tmp_path / "r_lcm").stdout)
    for k in sim:
        if k != "wall_s":
            assert lcm_json[k] == sim[k], k
    run("export-csv", tmp_path / "sim.lcm", "--out", tmp_path / "sim.csv")
    csv_text = (tmp_path / "sim.csv").read_text().splitlines()
    assert csv_text[1].startswith("t,vix,viy,ri,hi,vjx,vjy,rj,hj,range,xi,yi,yawi,xj,yj,yawj")
    assert len(csv_text) == 2 + 801
    csv_json = json.loads(run("replay", tmp_path / "sim.csv", "--out", tmp_path / "r_csv").stdout)
    for k in ("t_conv", "rmse_last5", "converged", "min_distance"):
        assert csv_json[k] == sim[k], k
    # Same estimates, message for message.
    a = read_log(tmp_path / "r_csv" / "replay.lcm")["RELATIVE_ESTIMATE"]
    b = read_log(tmp_path / "sim.lcm")["RELATIVE_ESTIMATE"]
    assert [(m.utime, m.x, m.y, m.psi) for m in a] == [(m.utime, m.x, m.y, m.psi) for m in b]
    assert json.loads((tmp_path / "r_csv" / "metrics.json").read_text()) == csv_json
    report = json.loads((tmp_path / "r_csv" / "replay.json").read_text())
    assert report["samples"] == 801 and report["ground_truth"] is True


def test_replay_what_if_nmpc(tmp_path):
    run("sim", "--controller", "random", "--seed", 2, "--duration", 1.5, "--log",
        tmp_path / "sim.lcm")
    run("replay", tmp_path / "sim.lcm", "--out", tmp_path / "w", "--controller-what-if", "nmpc")
    log = read_log(tmp_path / "w" / "replay.lcm")
    whatif = log["WHATIF_VELOCITY_COMMAND"]
    assert len(whatif) == len(log["RELATIVE_ESTIMATE"]) == 151
    assert all(s.controller == "nmpc" for s in log["WHATIF_CONTROLLER_STATUS"])
    assert max(abs(v) for c in whatif for v in (*c.vi, *c.vj)) > 0.5
    # The recorded random commands are passed through unchanged next to the what-if.
    flown = read_log(tmp_path / "sim.lcm")["VELOCITY_COMMAND"]
    assert [(c.utime, c.vi, c.vj) for c in log["VELOCITY_COMMAND"]] == \
           [(c.utime, c.vi, c.vj) for c in flown]


def test_replay_csv_errors_and_skips(tmp_path):
    head = "t,vix,viy,ri,hi,vjx,vjy,rj,hj,range\n"
    good = "0,0.1,0,0,1,0.2,0,0,1,2\n0.01,0.1,0,0,1,0.2,0,0,1,2\n"
    cases = {
        "nan.csv": (head + good + "0.02,nan,0,0,1,0.2,0,0,1,2\n",
                    ["nan.csv:4:", "column 'vix'", "value 'nan'"]),
        "missing.csv": ("t,vix,viy,vjx,vjy\n0,0,0,0,0\n", ["missing.csv:1:", "'range' is missing"]),
        "back.csv": (head + good + "0.005,0.1,0,0,1,0.2,0,0,1,2\n",
                     ["back.csv:4:", "column 't'", "value '0.005'", "non-monotonic"]),
        "short.csv": (head + good + "0.02,0.1,0\n", ["short.csv:4:", "3 fields"]),
        "neg.csv": (head + good + "0.02,0.1,0,0,1,0.2,0,0,1,-1.5\n",
                    ["neg.csv:4:", "column 'range'", "value '-1.5'", "negative range"]),
    }
    for name, (text, expect) in cases.items():
        (tmp_path / name).write_text(text)
        p = run("replay", tmp_path / name, "--out", tmp_path / ("o_" + name), check=False)
        assert p.returncode == 1, (name, p.stderr)
        for e in expect:
            assert e in p.stderr, (name, e, p.stderr)
        # With --skip-invalid the same file replays, and says what it skipped.
        if name != "missing.csv":
            q = run("replay", tmp_path / name, "--skip-invalid", "--out",
                    tmp_path / ("s_" + name))
            report = json.loads((tmp_path / ("s_" + name) / "replay.json").read_text())
            skipped = sum(report["input"]["skipped_rows"].values()) + \
                sum(report["input"]["skipped_values"].values())
            assert skipped == 1, (name, report["input"])
            assert "skipped" in q.stderr


def test_export_csv_refuses_a_csv(tmp_path):
    (tmp_path / "x.csv").write_text("t,vix,viy,vjx,vjy,range\n0,0,0,0,0,\n")
    p = run("export-csv", tmp_path / "x.csv", check=False)
    assert p.returncode == 1 and "not an LCM event log" in p.stderr
