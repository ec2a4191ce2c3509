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


def read_swarm_log(path, every_channel=False):
    """{channel: [decoded message, ...]} of a swarm's LCM log, with the generated Python types;
    every_channel: a channel without a type (but LCM's own LCM_SELF_TEST) fails the test."""
    import sys
    if str(TYPES) not in sys.path:
        sys.path.insert(0, str(TYPES))
    import lcm  # noqa: E402  (the venv's wheel)
    from obsloc import (controller_status_t, odometry_t, range_t, swarm_command_t,  # noqa: E402
                        swarm_estimate_t, swarm_truth_t, trial_meta_t)
    types = {"SWARM_ESTIMATE": swarm_estimate_t, "SWARM_COMMAND": swarm_command_t,
             "SWARM_GROUND_TRUTH": swarm_truth_t, "RANGE": range_t, "TRIAL_META": trial_meta_t,
             "CONTROLLER_STATUS": controller_status_t, "WHATIF_SWARM_COMMAND": swarm_command_t,
             "WHATIF_CONTROLLER_STATUS": controller_status_t}
    types.update({ch: odometry_t for ch in ["ODOMETRY_I", "ODOMETRY_J"] +
                  [f"ODOMETRY_J{k}" for k in range(2, 8)]})
    out = {}
    for ev in lcm.EventLog(str(path), "r"):
        t = types.get(ev.channel)
        if t is not None:
            out.setdefault(ev.channel, []).append(t.decode(ev.data))
        else:
            assert not every_channel or ev.channel == "LCM_SELF_TEST", f"no decoder for {ev.channel}"
    return out


def wrapped(a):
    return abs((a + math.pi) % (2 * math.pi) - math.pi)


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
@pytest.mark.parametrize("controller", ["random", "nmpc"])
def test_live_swarm_lockstep_reproduces_sim(tmp_path, controller):
    run("sim", "--robots", 3, "--swarm-estimator", "star", "--range-pairs", "star", "--seed", 4,
        "--duration", 3, "--controller", controller, "--log", tmp_path / "sim.lcm", cwd=tmp_path)
    p = in_netns(f"""
        {OBSLOC} live --robots 3 --swarm-estimator star --range-pairs star --duration 3 \\
            --speed 10 --lockstep --range-wait-ms 50 --seed 4 --controller {controller} \\
            --log live.lcm
        """, tmp_path)
    assert p.returncode == 0, p.stderr
    nodes = by_node(p.stdout)
    assert nodes["sim"]["lockstep_timeouts"] == 0
    assert nodes["sim"]["steps_with_old_command"] == 0
    assert nodes["estimator"]["estimator"] == "star"
    assert nodes["controller"]["controller"] == controller
    sim_log, live_log = read_swarm_log(tmp_path / "sim.lcm"), read_swarm_log(tmp_path / "live.lcm")
    ref = {m.utime: m for m in sim_log["SWARM_ESTIMATE"]}
    live = live_log["SWARM_ESTIMATE"]
    assert len(ref) == 301
    assert len(live) >= 0.95 * len(ref)  # lcm-logger may lose a few under load
    for m in live:
        r = ref[m.utime]
        assert (m.x, m.y, m.psi, m.hypotheses, m.covariance) == \
            (r.x, r.y, r.psi, r.hypotheses, r.covariance), m.utime
    # Command for command (and the NMPC's reports, but their solve times).
    ref_cmd = {m.utime: m for m in sim_log["SWARM_COMMAND"]}
    assert len(ref_cmd) == 300 and len(live_log["SWARM_COMMAND"]) >= 0.95 * 300
    for m in live_log["SWARM_COMMAND"]:
        assert (m.controller, m.velocity) == (controller, ref_cmd[m.utime].velocity), m.utime
    if controller == "random":
        assert "CONTROLLER_STATUS" not in sim_log and "CONTROLLER_STATUS" not in live_log
        return
    ref_status = {m.utime: m for m in sim_log["CONTROLLER_STATUS"]}
    assert len(ref_status) == 300 and len(live_log["CONTROLLER_STATUS"]) >= 0.95 * 300
    fields = ("controller", "iterations", "cost", "cost_observability", "f_O", "termination",
              "fallback", "solver_failures", "max_violation_d_safe")
    for m in live_log["CONTROLLER_STATUS"]:
        r = ref_status[m.utime]
        assert [getattr(m, f) for f in fields] == [getattr(r, f) for f in fields], m.utime


@needs_netns
def test_live_swarm_nmpc_converges_keeps_d_safe_and_reports_every_solve(tmp_path):
    """`obsloc live --robots 3 --controller nmpc`: the swarm NMPC flies the swarm over LCM."""
    p = in_netns(f"""
        {OBSLOC} live --robots 3 --controller nmpc --duration 8 --speed 2 --seed 1 --log live.lcm
        """, tmp_path)
    assert p.returncode == 0, p.stderr
    nodes = by_node(p.stdout)
    live, sim, est, ctl = nodes["live"], nodes["sim"], nodes["estimator"], nodes["controller"]
    assert all(v == "exit 0" for v in live["exits"].values()), live["exits"]
    assert live["controller"] == ctl["controller"] == "nmpc" and live["robots"] == 3
    assert sim["steps"] == 800 and sim["speed_achieved"] > 1.5, sim
    for n in (sim, est, ctl):
        assert n["counts"]["malformed"] == {} and n["counts"]["invalid"] == {}, n
    # The controller answered (the newest of what queued meanwhile), never fell back to zero.
    assert ctl["answered"] >= 200 and ctl["answered"] + ctl["superseded"] >= 780, ctl
    assert ctl["failsafe_commands"] == 0 and ctl["solver_failures"] == 0, ctl
    assert ctl["counts"]["published"]["CONTROLLER_STATUS"] == ctl["answered"]
    assert 0.0 < ctl["solve_ms_mean"] <= ctl["solve_ms_max"], ctl

    # Every channel of the recording decodes with the generated types.
    log = read_swarm_log(tmp_path / "live.lcm", every_channel=True)
    assert set(log) == {"TRIAL_META", "ODOMETRY_I", "ODOMETRY_J", "ODOMETRY_J2", "RANGE",
                        "SWARM_GROUND_TRUTH", "SWARM_ESTIMATE", "SWARM_COMMAND",
                        "CONTROLLER_STATUS"}, set(log)
    assert log["TRIAL_META"][0].controller == "nmpc"
    # The commands come from the NMPC: each with its solver report at the estimate's time.
    cmds, status = log["SWARM_COMMAND"], log["CONTROLLER_STATUS"]
    assert len(cmds) >= 0.95 * ctl["answered"] and len(status) >= 0.95 * ctl["answered"]
    assert all(c.controller == "nmpc" and c.robots == 3 for c in cmds)
    # Real time at the control rate: the median solve well inside trial.dt (10 ms). (Not the
    # longest: solve_ms is wall time, and a busy machine deschedules a solve now and then.)
    solve_ms = sorted(s.solve_ms for s in status)
    assert solve_ms[len(solve_ms) // 2] < 10.0, solve_ms[len(solve_ms) // 2]
    # (lcm-logger may lose a few messages under load)
    assert len({s.utime for s in status} & {c.utime for c in cmds}) >= 0.9 * len(cmds)
    answered = {s.utime for s in status} & {e.utime for e in log["SWARM_ESTIMATE"]}
    assert len(answered) >= 0.9 * len(status)  # each answers an estimate, at its time
    for s in status:
        assert s.controller == "nmpc" and s.termination != "FAILSAFE_NO_ESTIMATE", s.termination
        assert s.solve_ms > 0.0 and s.iterations >= 1 and not s.fallback
    # 8e: every commanded velocity within the NMPC's box (nmpc.v_max 2 m/s), yaw rates zero.
    assert all(abs(v) <= 2.0 + 1e-9 for c in cmds for row in c.velocity for v in row[:2])
    assert all(row[2] == 0.0 for c in cmds for row in c.velocity)

    # Every follower converged: its error at the end far below its error at the start.
    truth = {m.utime: m for m in log["SWARM_GROUND_TRUTH"]}
    with_truth = [e for e in log["SWARM_ESTIMATE"] if e.utime in truth]
    first, last = with_truth[0], with_truth[-1]
    assert first.utime == 0 and last.utime >= 7_900_000

    def error(e, k):
        t = truth[e.utime]
        return math.hypot(e.x[k] - t.x[k], e.y[k] - t.y[k]), wrapped(e.psi[k] - t.psi[k])

    for k in range(2):
        p0, _ = error(first, k)
        p1, y1 = error(last, k)
        assert p1 < 0.3 and y1 < 0.1, (k, p1, y1)
        assert p1 < 0.1 * p0, (k, p0, p1)
    assert live["metrics"]["converged"] is True
    assert live["final"]["position_error"] < 0.3
    # 8d in truth: no two robots closer than d_safe (0.1 m) at any step of the flight.
    closest = min(math.hypot(a[0] - b[0], a[1] - b[1])
                  for m in log["SWARM_GROUND_TRUTH"]
                  for i, a in enumerate(m.pose) for b in m.pose[i + 1:])
    assert closest >= 0.1, closest
    assert live["metrics"]["min_distance"] >= closest - 1e-12  # (over the steps with an estimate)

    # `obsloc replay --controller-what-if nmpc` of the recording: the swarm NMPC at every
    # replayed estimate, on its own channels; what was flown is not copied.
    rep = json.loads(run("replay", tmp_path / "live.lcm", "--out", tmp_path / "r",
                         "--controller-what-if", "nmpc").stdout)
    assert rep["robots"] == 3 and rep["converged"] is True
    report = json.loads((tmp_path / "r" / "replay.json").read_text())
    w = report["whatif"]
    assert (w["controller"], w["channel"], w["status_channel"]) == \
        ("nmpc", "WHATIF_SWARM_COMMAND", "WHATIF_CONTROLLER_STATUS")
    assert w["commands"] == report["samples"] == w["solve_ms"]["count"] and w["solver_failures"] == 0
    assert 0.0 < w["solve_ms"]["median"] <= w["solve_ms"]["max"]
    replayed = read_swarm_log(tmp_path / "r" / "replay.lcm", every_channel=True)
    assert set(replayed) == {"TRIAL_META", "SWARM_ESTIMATE", "WHATIF_SWARM_COMMAND",
                             "WHATIF_CONTROLLER_STATUS"}, set(replayed)
    whatif = replayed["WHATIF_SWARM_COMMAND"]
    assert len(whatif) == len(replayed["WHATIF_CONTROLLER_STATUS"]) == report["samples"]
    assert [c.utime for c in whatif] == [e.utime for e in replayed["SWARM_ESTIMATE"]]
    assert all(c.controller == "nmpc" and c.robots == 3 for c in whatif)
    assert all(s.iterations >= 1 and s.solve_ms > 0.0 for s in replayed["WHATIF_CONTROLLER_STATUS"])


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
