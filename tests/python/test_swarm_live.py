"""Live over LCM for a swarm (issue 17): `obsloc live --robots M` runs the swarm's simulator,
estimator and controller as separate processes.

As in test_live.py every multi-process test runs in its own network namespace (``unshare -n``,
loopback up, a multicast route on it), so UDP multicast never leaves the test; skipped, with the
reason, when namespaces are not permitted.
"""
from __future__ import annotations

import json
import math
import textwrap

import pytest

from test_live import (NETNS_REASON, OBSLOC, TYPES, URL, VENV_PY, _runs, by_node, in_netns,
                       run)

pytestmark = pytest.mark.skipif(not OBSLOC.exists(), reason=f"{OBSLOC} is not built")
needs_netns = pytest.mark.skipif(NETNS_REASON is not None, reason=NETNS_REASON or "")

ODOMETRY = ["ODOMETRY_I", "ODOMETRY_J", "ODOMETRY_J2", "ODOMETRY_J3"]


def read_swarm_log(path):
    """{channel: [decoded message, ...]} of a swarm's LCM log, with the generated Python types."""
    import sys
    if str(TYPES) not in sys.path:
        sys.path.insert(0, str(TYPES))
    import lcm  # noqa: E402  (the venv's wheel)
    from obsloc import (controller_status_t, odometry_t, range_t, swarm_command_t,  # noqa: E402
                        swarm_estimate_t, swarm_truth_t, trial_meta_t)
    types = {"SWARM_ESTIMATE": swarm_estimate_t, "SWARM_COMMAND": swarm_command_t,
             "SWARM_GROUND_TRUTH": swarm_truth_t, "RANGE": range_t, "TRIAL_META": trial_meta_t,
             "CONTROLLER_STATUS": controller_status_t}
    types.update({ch: odometry_t for ch in ["ODOMETRY_I", "ODOMETRY_J"] +
                  [f"ODOMETRY_J{k}" for k in range(2, 8)]})
    out = {}
    for ev in lcm.EventLog(str(path), "r"):
        t = types.get(ev.channel)
        if t is not None:
            out.setdefault(ev.channel, []).append(t.decode(ev.data))
    return out


@needs_netns
def test_live_swarm_of_four_converges_logs_every_channel_and_replays(tmp_path):
    p = in_netns(f"""
        {OBSLOC} live --robots 4 --duration 10 --speed 10 --seed 6 --log live.lcm
        """, tmp_path)
    assert p.returncode == 0, p.stderr
    nodes = by_node(p.stdout)
    assert set(nodes) == {"sim", "estimator", "controller", "live"}, p.stdout
    live, sim, est, ctl = nodes["live"], nodes["sim"], nodes["estimator"], nodes["controller"]
    assert all(v == "exit 0" for v in live["exits"].values()), live["exits"]
    assert live["robots"] == sim["robots"] == est["robots"] == ctl["robots"] == 4
    # The simulated clock ran at about 10x, every robot's odometry, a range each step.
    assert sim["steps"] == 1000 and sim["sim_time_s"] == pytest.approx(10.0)
    assert sim["speed_achieved"] > 6.0, sim
    for ch in ODOMETRY:
        assert sim["counts"]["published"][ch] == 1001, ch
        assert est["counts"]["received"][ch] >= 980, ch
    assert sim["counts"]["published"]["RANGE"] == 1000
    assert sim["counts"]["published"]["SWARM_GROUND_TRUTH"] == 1001
    assert est["estimator"] == "joint" and est["estimates"] >= 980 and est["ranges_used"] >= 970
    assert ctl["answered"] + ctl["superseded"] >= 950
    assert sim["counts"]["received"]["SWARM_COMMAND"] >= 500  # late ones are flown as held
    for n in (sim, est, ctl):  # (a late message under load would be "stale": legitimate)
        assert n["counts"]["malformed"] == {} and n["counts"]["invalid"] == {}, n
    # The recording holds every channel of the swarm, and `live` evaluated it.
    chans = live["log_channels"]
    assert chans["TRIAL_META"] == 1
    for ch in ODOMETRY + ["RANGE", "SWARM_GROUND_TRUTH", "SWARM_ESTIMATE"]:
        assert chans[ch] >= 900, (ch, chans)
    # Under load the controller answers only the newest of the estimates queued meanwhile.
    assert chans["SWARM_COMMAND"] >= 500, chans
    log = read_swarm_log(tmp_path / "live.lcm")
    assert len(log["TRIAL_META"]) == 1 and log["TRIAL_META"][0].controller == "random"
    assert {(r.from_robot, r.to_robot) for r in log["RANGE"]} == \
        {(a, b) for a in range(4) for b in range(a + 1, 4)}  # all pairs share the slots
    assert all(m.robots == 4 for m in log["SWARM_COMMAND"])
    # Converged: every follower's final error, from the log's own messages.
    truth = {m.utime: m for m in log["SWARM_GROUND_TRUTH"]}
    last = next(e for e in reversed(log["SWARM_ESTIMATE"]) if e.utime in truth)
    assert last.utime >= 9_900_000 and last.followers == 3
    t = truth[last.utime]
    for k in range(3):
        assert math.hypot(last.x[k] - t.x[k], last.y[k] - t.y[k]) < 0.5, k
        assert abs((last.psi[k] - t.psi[k] + math.pi) % (2 * math.pi) - math.pi) < 0.25, k
    assert live["final"]["position_error"] < 0.5
    assert live["metrics"]["converged"] is True and live["metrics"]["robots"] == 4
    # `obsloc replay` of the live recording: the swarm estimator over it, to the same end.
    rep = json.loads(run("replay", tmp_path / "live.lcm", "--out", tmp_path / "r").stdout)
    assert rep["robots"] == 4 and rep["converged"] is True
    report = json.loads((tmp_path / "r" / "replay.json").read_text())
    # (one sample per step time the logger kept; it may lose a few messages under load)
    assert report["samples"] >= 900 and report["estimates"] == report["samples"], report
    assert report["ground_truth"] is True


@needs_netns
def test_live_swarm_lockstep_reproduces_sim(tmp_path):
    run("sim", "--robots", 3, "--swarm-estimator", "star", "--range-pairs", "star", "--seed", 4,
        "--duration", 3, "--log", tmp_path / "sim.lcm", cwd=tmp_path)
    p = in_netns(f"""
        {OBSLOC} live --robots 3 --swarm-estimator star --range-pairs star --duration 3 \\
            --speed 10 --lockstep --range-wait-ms 50 --seed 4 --log live.lcm
        """, tmp_path)
    assert p.returncode == 0, p.stderr
    nodes = by_node(p.stdout)
    assert nodes["sim"]["lockstep_timeouts"] == 0
    assert nodes["sim"]["steps_with_old_command"] == 0
    assert nodes["estimator"]["estimator"] == "star"
    ref = {m.utime: m for m in read_swarm_log(tmp_path / "sim.lcm")["SWARM_ESTIMATE"]}
    live = read_swarm_log(tmp_path / "live.lcm")["SWARM_ESTIMATE"]
    assert len(ref) == 301
    assert len(live) >= 0.95 * len(ref)  # lcm-logger may lose a few under load
    for m in live:
        r = ref[m.utime]
        assert (m.x, m.y, m.psi, m.hypotheses, m.covariance) == \
            (r.x, r.y, r.psi, r.hypotheses, r.covariance), m.utime


@needs_netns
def test_live_swarm_sigint_stops_every_process_and_nodes_drop_bad_messages(tmp_path):
    sender = tmp_path / "send_bad.py"
    sender.write_text(textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {str(TYPES)!r})
        import lcm
        from obsloc import odometry_t, range_t, swarm_command_t, swarm_estimate_t
        lc = lcm.LCM({URL!r})
        seen = []  # the loop is closed once a command is seen: every node is subscribed
        lc.subscribe("SWARM_COMMAND", lambda ch, data: seen.append(1))
        deadline = time.time() + 20
        while not seen and time.time() < deadline:
            lc.handle_timeout(50)
        assert seen, "no SWARM_COMMAND: the nodes did not start"
        for _ in range(3):
            lc.publish("ODOMETRY_J2", b"\\x00\\x01garbage")
            o = odometry_t(); o.utime = 1; o.robot = 3; o.vx = float("nan"); o.height = 1.0
            lc.publish("ODOMETRY_J3", o.encode())
            r = range_t(); r.utime = 1; r.from_robot = 1; r.to_robot = 6; r.range = 2.0
            lc.publish("RANGE", r.encode())  # robot 6 of a swarm of four
            e = swarm_estimate_t(); e.utime = 1; e.estimator = "joint"; e.followers = 1
            e.robot = [1]; e.x = [float("inf")]; e.y = [0.0]; e.psi = [0.0]
            e.covariance = [[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]]; e.hypotheses = [1]; e.joined = [False]
            lc.publish("SWARM_ESTIMATE", e.encode())
            c = swarm_command_t(); c.utime = 1; c.controller = "x"; c.robots = 2
            c.velocity = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
            lc.publish("SWARM_COMMAND", c.encode())  # a command for two robots
            lc.publish("SWARM_COMMAND", b"")
            time.sleep(0.05)
        """))
    script = f"""
        {OBSLOC} live --robots 4 --duration 0 --speed 5 --log live.lcm > out.json &
        L=$!
        {VENV_PY} {sender}
        sleep 0.5
        kill -INT $L
        wait $L
        """
    p = in_netns(script, tmp_path)
    assert p.returncode == 0, p.stderr
    nodes = by_node((tmp_path / "out.json").read_text())
    live, sim, est, ctl = nodes["live"], nodes["sim"], nodes["estimator"], nodes["controller"]
    assert live["interrupted"] is True
    assert all(v == "exit 0" for v in live["exits"].values()), live["exits"]
    for name, pid in live["pids"].items():
        assert not _runs(pid), f"{name} (pid {pid}) still running"
    assert est["counts"]["malformed"] == {"ODOMETRY_J2": 3}
    assert est["counts"]["invalid"] == {"ODOMETRY_J3": 3, "RANGE": 3}
    assert ctl["counts"]["invalid"] == {"SWARM_ESTIMATE": 3}
    assert sim["counts"]["malformed"] == {"SWARM_COMMAND": 3}
    assert sim["counts"]["invalid"] == {"SWARM_COMMAND": 3}
    # ... and the real traffic went on.
    assert sim["steps"] > 100 and est["estimates"] > 100 and ctl["answered"] > 90
    assert live["log_channels"]["SWARM_ESTIMATE"] > 100
    # The recording holds the bad messages too (the stray range among them): its reader counts
    # them and reads on.
    assert live["log_input"]["malformed"] == {"ODOMETRY_J2": 3}, live["log_input"]
    assert live["log_input"]["invalid"] == {"ODOMETRY_J3": 3, "RANGE": 3, "SWARM_ESTIMATE": 3}


def test_live_swarm_refuses_the_pair_example():
    p = run("live", "--robots", 3, "--relative-yaw", 1.0, check=False)
    assert p.returncode == 2 and "--relative-yaw" in p.stderr, p.stderr
