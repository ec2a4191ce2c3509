"""The Python module obsloc (tools/python): the model, the EKF and whole trials against the C++
results and the CLI, Python controllers in the closed loop, config errors, the GIL."""
import gc
import importlib
import json
import math
import os
import pathlib
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("OBSLOC_BUILD_DIR", ROOT / "build"))
MODULE_DIR = BUILD / "python"
OBSLOC = BUILD / "bin" / "obsloc"

if not list(MODULE_DIR.glob("obsloc*.so")):
    pytest.skip(f"the module is not built in {MODULE_DIR}", allow_module_level=True)
sys.path.insert(0, str(MODULE_DIR))  # this build's module, before the one the venv's .pth names
import obsloc  # noqa: E402

# What measures the machine, not the trial.
TIMING = {"wall_s", "solve_ms"}


def sim_json(*args):
    p = subprocess.run([str(OBSLOC), "sim", "--json", *map(str, args)], capture_output=True,
                       text=True, check=True)
    return json.loads(p.stdout)


def without_timing(d):
    return {k: v for k, v in d.items() if k not in TIMING}


def rot(psi):
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s], [s, c]])


def test_the_module_is_this_builds():
    assert pathlib.Path(obsloc.__file__).parent == MODULE_DIR


# --- model ------------------------------------------------------------------------------------

def f_O_eq6(x, v):
    """Eq. 6 as the paper factors it: f_O = 2 (v_i x R(psi) v_j) (p x v_rel)."""
    vi, vj = np.array(v[:2]), rot(x[2]) @ np.array(v[2:])
    vrel = vj - vi
    cross = lambda a, b: a[0] * b[1] - a[1] * b[0]
    return 2.0 * cross(vi, vj) * cross(x[:2], vrel)


def test_f_O_is_eq6_det_O_and_its_gradient_the_derivative():
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = rng.uniform([-3, -3, -math.pi], [3, 3, math.pi])
        v = rng.uniform(-0.5, 0.5, 4)
        f = obsloc.f_O(x, v)
        assert f == pytest.approx(f_O_eq6(x, v), rel=1e-12, abs=1e-14)
        u = np.array([v[0], v[1], 0.0, v[2], v[3], 0.0])
        O = obsloc.observability_matrix(x, u, "half_squared_range")
        assert np.linalg.det(O) == pytest.approx(f, rel=1e-9, abs=1e-12)
        d = math.hypot(x[0], x[1])
        assert np.linalg.det(obsloc.observability_matrix(x, u)) == pytest.approx(f / d**3, rel=1e-9, abs=1e-12)
        value, grad = obsloc.f_O_gradient(x, v)
        assert value == f and grad.shape == (7,)
        z, h = np.concatenate([x, v]), 1e-6
        for i in range(7):
            zp, zm = z.copy(), z.copy()
            zp[i] += h
            zm[i] -= h
            fd = (f_O_eq6(zp[:3], zp[3:]) - f_O_eq6(zm[:3], zm[3:])) / (2 * h)
            assert grad[i] == pytest.approx(fd, rel=1e-6, abs=1e-8)


def test_eq1_to_eq3():
    x, u, dt = np.array([1.0, 2.0, 0.3]), np.array([0.1, -0.2, 0.05, 0.3, 0.1, -0.02]), 0.01
    xdot = obsloc.relative_dynamics(x, u)
    vrel = rot(x[2]) @ u[3:5] - u[:2]
    assert np.allclose(xdot, [vrel[0] + u[2] * x[1], vrel[1] - u[2] * x[0], u[5] - u[2]], rtol=0, atol=1e-15)
    assert np.array_equal(obsloc.predict_state(x, u, dt), x + xdot * dt)
    A, B = obsloc.prediction_jacobians(x, u, dt)
    Ac, Bc = obsloc.relative_dynamics_jacobians(x, u)
    assert np.allclose(A, np.eye(3) + Ac * dt, atol=1e-15) and np.allclose(B, Bc * dt, atol=1e-15)
    assert obsloc.range_model(x, 0.5) == pytest.approx(math.sqrt(1 + 4 + 0.25), rel=1e-15)
    d = obsloc.range_model(x, 0.5)
    assert np.allclose(obsloc.range_jacobian(x, 0.5), [1 / d, 2 / d, 0], atol=1e-15)
    with pytest.raises(ValueError, match="dt must be > 0"):
        obsloc.predict_state(x, u, 0.0)


# --- estimation -------------------------------------------------------------------------------

def test_an_ekf_step_is_eq3_and_the_joseph_update():
    cfg = obsloc.Config({"ekf": {"initial_state": [1.0, -1.0, 0.2], "P0_diag": [2.0, 3.0, 0.5],
                                 "velocity_std": 0.1, "yaw_rate_std": 0.02, "range_std": 0.3}})
    ekf = obsloc.Ekf(cfg)
    x, P = ekf.state, ekf.covariance
    assert np.array_equal(x, [1.0, -1.0, 0.2]) and np.array_equal(P, np.diag([2.0, 3.0, 0.5]))
    u, dt = np.array([0.2, 0.1, 0.01, -0.1, 0.3, 0.0]), 0.01
    ekf.predict(u, dt)
    A, B = obsloc.prediction_jacobians(x, u, dt)
    Q = np.diag([0.1**2, 0.1**2, 0.02**2] * 2)
    x1, P1 = obsloc.predict_state(x, u, dt), A @ P @ A.T + B @ Q @ B.T
    assert np.allclose(ekf.state, x1, rtol=0, atol=1e-14)
    assert np.allclose(ekf.covariance, P1, rtol=1e-13, atol=1e-15)
    z, dh = 1.9, 0.4
    upd = ekf.update(obsloc.RangeMeasurement(z, dh, 0.3))
    H = obsloc.range_jacobian(x1, dh).reshape(1, 3)
    S = (H @ P1 @ H.T).item() + 0.09
    K = P1 @ H.T / S
    innovation = z - obsloc.range_model(x1, dh)
    IKH = np.eye(3) - K @ H
    assert upd.used and not upd.gated
    assert upd.innovation == pytest.approx(innovation, rel=1e-13)
    assert upd.nis == pytest.approx(innovation**2 / S, rel=1e-12)
    assert np.allclose(ekf.state, x1 + (K * innovation).ravel(), rtol=0, atol=1e-13)
    assert np.allclose(ekf.covariance, IKH @ P1 @ IKH.T + 0.09 * K @ K.T, rtol=1e-12, atol=1e-15)


def replay(filt, run, dt):
    """The trial's measurements through a module filter, as the trial's estimator fuses them."""
    out = [filt.state]
    for k in range(len(run.command)):
        filt.predict(run.measured_velocities[k], dt)
        if not math.isnan(run.range[k]):
            filt.update_range(run.range[k], run.dh[k])
        out.append(filt.state)
    return np.array(out)


@pytest.mark.parametrize("kind", ["single", "bank"])
def test_the_module_filters_reproduce_a_trials_estimates(kind):
    cfg = obsloc.Config({"trial": {"duration": 10.0}, "estimator": {"kind": kind}})
    run = obsloc.run_trial(cfg, "random", 4)
    filt = obsloc.Ekf(cfg) if kind == "single" else obsloc.EkfBank(cfg)
    assert np.array_equal(replay(filt, run, cfg.dt), run.estimate)
    assert np.array_equal(filt.covariance, run.covariance[-1])


def test_bad_filter_inputs_raise():
    ekf = obsloc.Ekf()
    with pytest.raises(ValueError, match="u_measured must be finite"):
        ekf.predict([0, 0, 0, float("nan"), 0, 0], 0.01)
    with pytest.raises(ValueError, match="range must be > 0"):
        ekf.update_range(-1.0)


# --- run_trial against the CLI ----------------------------------------------------------------

@pytest.mark.skipif(not OBSLOC.exists(), reason=f"{OBSLOC} is not built")
@pytest.mark.parametrize("controller", ["nmpc", "random"])
def test_run_trial_metrics_equal_obsloc_sim_json(controller):
    cli = sim_json("--controller", controller, "--seed", 1)
    run = obsloc.run_trial(None, controller, 1)
    assert without_timing(run.metrics) == without_timing(cli)
    assert run.controller == controller and run.seed == 1


@pytest.mark.skipif(not OBSLOC.exists(), reason=f"{OBSLOC} is not built")
def test_a_config_dict_and_yaml_text_are_the_clis_config():
    cli = sim_json("--controller", "nmpc", "--seed", 2, "--duration", 8, "--scenario", "formation",
                   "--relative-yaw", 1.7)
    as_dict = obsloc.run_trial({"trial": {"duration": 8.0}, "task": {"scenario": "formation"}},
                               "nmpc", 2, relative_yaw=1.7)
    as_yaml = obsloc.run_trial("trial:\n  duration: 8\ntask:\n  scenario: formation\n",
                               obsloc.NmpcController({"task": {"scenario": "formation"}}), 2,
                               relative_yaw=1.7)
    assert without_timing(as_dict.metrics) == without_timing(cli)
    assert without_timing(as_yaml.metrics) == without_timing(cli)


def test_a_trials_series_are_consistent_read_only_views():
    cfg = obsloc.Config({"trial": {"duration": 5.0}, "sim": {"range_period_steps": 4}})
    run = obsloc.run_trial(cfg, "nmpc", 1)
    n = cfg.steps
    assert run.t.shape == (n + 1,) and run.truth.shape == (n + 1, 3) and run.covariance.shape == (n + 1, 3, 3)
    assert run.command.shape == (n, 6) and run.range.shape == (n,)
    assert np.allclose(run.t, np.arange(n + 1) * cfg.dt, rtol=0, atol=1e-12)
    assert not run.truth.flags.writeable and not run.truth.flags.owndata
    # The NMPC reports f_O at the estimate and the command it returns (eq. 6).
    k = n // 2
    assert run.f_O[k] == obsloc.f_O(run.estimate[k], run.command[k][[0, 1, 3, 4]])
    assert np.array_equal(run.covariance[k], run.covariance[k].T) or np.allclose(
        run.covariance[k], run.covariance[k].T, rtol=1e-12)
    # A range every range_period_steps steps, NaN between them.
    assert np.count_nonzero(~np.isnan(run.range)) == n // 4
    estimate = run.estimate
    del run
    gc.collect()
    assert np.isfinite(estimate).all()  # the view keeps the trial alive


# --- Python controllers -----------------------------------------------------------------------

class Circler(obsloc.Controller):
    """Robot j circles robot i's estimate; records what it was given and what it returned."""

    def __init__(self):
        super().__init__()
        self.calls = []

    def command(self, estimate, covariance, t):
        v = 0.4 * np.array([-estimate[1], estimate[0]]) / max(np.hypot(*estimate[:2]), 0.1)
        u = np.array([0.0, 0.0, 0.0, *(rot(-estimate[2]) @ v), 0.0])
        status = obsloc.ControllerStatus()
        status.f_O = 7.0
        self.calls.append((t, estimate.copy(), covariance.copy(), u))
        return u, status


def test_a_python_controllers_commands_reach_the_simulator():
    cfg = obsloc.Config({"trial": {"duration": 4.0}})
    ctl = Circler()
    run = obsloc.run_trial(cfg, ctl, 5)
    n = cfg.steps
    assert run.controller == "Circler" and len(ctl.calls) == n
    t, est, cov, u = (np.array([c[i] for c in ctl.calls]) for i in range(4))
    assert np.allclose(t, np.arange(n) * cfg.dt, rtol=0, atol=1e-12)
    assert np.array_equal(est, run.estimate[:-1]) and np.array_equal(cov, run.covariance[:-1])
    assert np.array_equal(run.command, u) and (run.f_O == 7.0).all()
    # The simulator flew them: the truth moves by eq. 1 under the commands, and the odometry
    # measures the commands with the configured noise.
    step = np.array([obsloc.predict_state(run.truth[k], run.command[k], cfg.dt) - run.truth[k]
                     for k in range(n)])
    moved = np.diff(run.truth, axis=0)
    assert np.allclose(moved[:, :2], step[:, :2], rtol=0, atol=1e-9)
    noise = (run.measured_velocities - run.command)[:, [0, 1, 3, 4]]
    std = yaml.safe_load(cfg.yaml)["sim"]["velocity_noise_std"]
    assert abs(noise.mean()) < 0.1 * std and abs(noise.std() / std - 1) < 0.1
    assert np.abs(np.diff(u[:, 3:5], axis=0)).max() > 0  # a closed loop: u follows the estimate


def test_a_python_controllers_name_errors_and_exceptions():
    class Zero(obsloc.Controller):
        def name(self):
            return "zero"

        def command(self, estimate, covariance, t):
            return [0, 0, 0, 0, 0, 0]

    class Broken(obsloc.Controller):
        def command(self, estimate, covariance, t):
            if t > 0.5:
                raise KeyError("no estimate today")
            return np.zeros(6)

    class NotFinite(obsloc.Controller):
        def command(self, estimate, covariance, t):
            return np.full(6, np.nan)

    class Lazy(obsloc.Controller):
        pass

    short = {"trial": {"duration": 1.0}}
    assert obsloc.run_trial(short, Zero(), 1).controller == "zero"
    with pytest.raises(KeyError, match="no estimate today"):
        obsloc.run_trial(short, Broken(), 1)
    with pytest.raises(ValueError, match="NotFinite.command returned a non-finite u at t = 0"):
        obsloc.run_trial(short, NotFinite(), 1)
    with pytest.raises(TypeError, match="Lazy does not define command"):
        obsloc.run_trial(short, Lazy(), 1)
    with pytest.raises(ValueError, match="unknown controller 'pid'"):
        obsloc.run_trial(short, "pid", 1)


def test_the_cpp_controllers_one_step_from_python():
    cfg = obsloc.Config()
    nmpc, rnd = obsloc.NmpcController(cfg), obsloc.RandomController(cfg, 1)
    x, P = np.array([2.0, 1.0, 0.5]), np.eye(3)
    u, status = nmpc.command(x, P, 0.0)
    assert u.shape == (6,) and u[2] == 0 and u[5] == 0 and np.isfinite(u).all()
    assert status.f_O == obsloc.f_O(x, u[[0, 1, 3, 4]]) and status.solve_ms > 0
    assert len(nmpc.planned_states) == len(nmpc.planned_inputs) + 1
    u_r, s_r = rnd.command(x, P, 0.0)
    assert s_r.f_O == obsloc.f_O(x, u_r[[0, 1, 3, 4]])
    # A RandomController of the trial seed flies the trial run_trial(config, 'random', seed) flies.
    short = {"trial": {"duration": 3.0}}
    a = obsloc.run_trial(short, obsloc.RandomController(short, 9), 9)
    b = obsloc.run_trial(short, "random", 9)
    assert np.array_equal(a.command, b.command) and np.array_equal(a.estimate, b.estimate)


# --- configuration errors ---------------------------------------------------------------------

@pytest.mark.parametrize("config, key, value", [
    ({"ekf": {"range_std": -1.0}}, "ekf.range_std", "-1"),
    ({"ekf": {"range_std": float("nan")}}, "ekf.range_std", "nan"),
    ({"trial": {"dt": "fast"}}, "trial.dt", "fast"),
    ({"nmpc": {"horizon_steps": 3}}, "nmpc.horizon_steps", None),  # unknown key
    ({"ekf": {"P0_diag": [1.0, 1.0]}}, "ekf.P0_diag", None),
    ("sim:\n  range_noise_std: .inf\n", "sim.range_noise_std", "inf"),
])
def test_bad_config_values_raise_naming_the_key(config, key, value):
    with pytest.raises(obsloc.ConfigError) as e:
        obsloc.run_trial(config, "random", 1)
    assert isinstance(e.value, ValueError)
    assert key in str(e.value), str(e.value)
    if value is not None:
        assert value in str(e.value).lower(), str(e.value)


@pytest.mark.skipif(not OBSLOC.exists(), reason=f"{OBSLOC} is not built")
def test_config_errors_are_the_clis_messages(tmp_path):
    text = "trial:\n  duration: 10\nekf:\n  range_std: -0.5\n"
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    p = subprocess.run([str(OBSLOC), "sim", "--config", str(path)], capture_output=True, text=True)
    assert p.returncode == 2
    cli = p.stderr.strip().removeprefix("obsloc: config error: ").removeprefix(str(path))
    with pytest.raises(obsloc.ConfigError) as e:
        obsloc.Config(text)
    assert str(e.value).removeprefix("<yaml>") == cli  # ":4: key 'ekf.range_std': value -0.5 ..."
    with pytest.raises(TypeError, match="config key 'ekf.range_std'"):
        obsloc.Config({"ekf": {"range_std": object()}})
    with pytest.raises(TypeError, match="config must be None, an obsloc.Config, a dict or YAML"):
        obsloc.Config(3)


# --- the GIL ----------------------------------------------------------------------------------

def test_the_gil_is_released_during_run_trial():
    """Another Python thread keeps running while a trial runs: the longest pause it sees is a
    small part of the trial (with the GIL held it would be the whole trial)."""
    cfg = obsloc.Config({"trial": {"duration": 20.0}})
    done, result = threading.Event(), {}

    def trial():
        t0 = time.perf_counter()
        obsloc.run_trial(cfg, "nmpc", 1)
        result["wall"] = time.perf_counter() - t0
        done.set()

    th = threading.Thread(target=trial)
    last, longest = time.perf_counter(), 0.0
    th.start()
    while not done.is_set():
        now = time.perf_counter()
        longest, last = max(longest, now - last), now
    th.join()
    assert result["wall"] > 0.2
    assert longest < 0.25 * result["wall"], (longest, result["wall"])


def busy_seconds():
    """CPU seconds every process on the machine has used (/proc/stat)."""
    with open("/proc/stat") as f:
        fields = [int(v) for v in f.readline().split()[1:]]
    idle = fields[3] + fields[4]
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def timed(fn):
    """fn's wall time and the CPU time other processes used meanwhile (cores' worth)."""
    b0, own0, t0 = busy_seconds(), time.process_time(), time.perf_counter()
    fn()
    wall = time.perf_counter() - t0
    others = (busy_seconds() - b0) - (time.process_time() - own0)
    return wall, others / wall


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two cores")
def test_two_threads_run_two_trials_in_about_the_time_of_one():
    """Only measured while the two cores are free (others used < 0.3 core meanwhile): with
    ctest -j or a build beside it, the test says so and skips."""
    cfg = obsloc.Config({"trial": {"duration": 20.0}})
    one = lambda: obsloc.run_trial(cfg, "nmpc", 1)

    def two():
        threads = [threading.Thread(target=one) for _ in range(2)]
        for th in threads:
            th.start()
        for th in threads:
            th.join()

    seen = []
    for _ in range(3):
        (t1, o1), (t2, o2) = timed(one), timed(two)
        seen.append((round(t1, 3), round(t2, 3), round(max(o1, o2), 2)))
        if max(o1, o2) < 0.3:
            assert t2 < 1.6 * t1, seen
            return
    pytest.skip(f"two cores were not free: (one, two, others' cores) = {seen}")


# --- stubs ------------------------------------------------------------------------------------

def test_the_committed_stubs_are_the_modules(tmp_path):
    out = tmp_path / "obsloc.pyi"
    subprocess.run([sys.executable, "-m", "nanobind.stubgen", "-q", "-i", str(MODULE_DIR), "-m", "obsloc",
                    "-o", str(out)], check=True)
    committed = (ROOT / "tools" / "python" / "obsloc.pyi").read_text()
    assert out.read_text() == committed, "regenerate: cmake --build BUILD --target obsloc_python_stubs"


def test_the_lcm_message_types_are_the_modules_too(tmp_path):
    """The generated LCM Python package is named obsloc as well: the module serves it, so a
    log reads in the same process (obsloc_analysis imports 'obsloc' for the types)."""
    assert obsloc.odometry_t.__name__ == "odometry_t" and hasattr(obsloc.trial_meta_t, "decode")
    importlib.import_module("obsloc.range_t")  # a submodule import leaves the class in place
    assert isinstance(obsloc.range_t, type)
    from obsloc_analysis import logs
    assert logs.types() is obsloc
    if OBSLOC.exists():
        log = tmp_path / "trial.lcmlog"
        subprocess.run([str(OBSLOC), "sim", "--seed", "1", "--duration", "2", "--log", str(log)],
                       check=True, capture_output=True)
        read = logs.read_log(log)
        assert read.seed == 1 and read.controller == "random" and read.n_events > 0
