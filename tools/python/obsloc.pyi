"""
obsloc from Python: the relative model (eq. 1-3), f_O (eq. 6) and the observability
matrix (eq. 5), the EKF and its bank (eq. 3-4), the NMPC (section 3) and the random
baseline, and whole closed-loop trials (run_trial), also with a controller written in
Python. Arrays are NumPy float64; states are [x_ij, y_ij, psi_ij], inputs
[v_i^x, v_i^y, r_i, v_j^x, v_j^y, r_j], planar inputs [v_i^x, v_i^y, v_j^x, v_j^y].
The LCM message types (obsloc.odometry_t, ...) are this package's too.
"""

from typing import Annotated

import numpy
import numpy.typing
from numpy.typing import NDArray

from obsloc.controller_status_t import (
    controller_status_t as controller_status_t
)
from obsloc.formation_reference_t import (
    formation_reference_t as formation_reference_t
)
from obsloc.ground_truth_t import ground_truth_t as ground_truth_t
from obsloc.odometry_t import odometry_t as odometry_t
from obsloc.range_t import range_t as range_t
from obsloc.relative_estimate_t import (
    relative_estimate_t as relative_estimate_t
)
from obsloc.swarm_command_t import swarm_command_t as swarm_command_t
from obsloc.swarm_estimate_t import (
    swarm_estimate_t as swarm_estimate_t
)
from obsloc.swarm_truth_t import swarm_truth_t as swarm_truth_t
from obsloc.trial_meta_t import trial_meta_t as trial_meta_t
from obsloc.velocity_command_t import (
    velocity_command_t as velocity_command_t
)


class ConfigError(ValueError):
    pass

__warningregistry__: dict = {'version' : 0}

class Config:
    """A validated configuration: default.yaml with any subset overridden."""

    def __init__(self, config: Config | dict[str, object] | str | None = None) -> None:
        """
        config: None (the default), a dict nested like default.yaml ({'ekf': {'range_std': 0.2}})
        or YAML text. Unknown keys, wrong types, non-finite and out-of-range values raise
        ConfigError naming the key and the value, with the CLI's messages.
        """

    @property
    def yaml(self) -> str:
        """Every value in effect, as YAML."""

    @property
    def dt(self) -> float:
        """trial.dt (s)"""

    @property
    def duration(self) -> float:
        """trial.duration (s)"""

    @property
    def steps(self) -> int:
        """Control steps of a trial: duration / dt."""

    def __repr__(self) -> str: ...

def default_config_yaml() -> str:
    """
    The embedded default configuration (core/config/default.yaml), with its comments.
    """

def relative_dynamics(x: numpy.typing.ArrayLike, u: numpy.typing.ArrayLike) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]:
    """Eq. 1: xdot = f(x, u) = [R(psi) v_j - v_i + r_i [y, -x], r_j - r_i]."""

def relative_dynamics_jacobians(x: numpy.typing.ArrayLike, u: numpy.typing.ArrayLike) -> tuple[Annotated[NDArray[numpy.float64], dict(shape=(3, 3), order='F')], Annotated[NDArray[numpy.float64], dict(shape=(3, 6), order='F')]]:
    """Eq. 1's Jacobians (df/dx 3 x 3, df/du 3 x 6)."""

def predict_state(x: numpy.typing.ArrayLike, u: numpy.typing.ArrayLike, dt: float) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]:
    """Eq. 3: F(x, u) = x + f(x, u) dt (yaw not wrapped)."""

def prediction_jacobians(x: numpy.typing.ArrayLike, u: numpy.typing.ArrayLike, dt: float) -> tuple[Annotated[NDArray[numpy.float64], dict(shape=(3, 3), order='F')], Annotated[NDArray[numpy.float64], dict(shape=(3, 6), order='F')]]:
    """Eq. 3's Jacobians A = dF/dx (3 x 3) and B = dF/du (3 x 6)."""

def range_model(x: numpy.typing.ArrayLike, dh: float = 0.0) -> float:
    """Eq. 2: d = sqrt(x^2 + y^2 + dh^2), dh = h_j - h_i (m)."""

def range_jacobian(x: numpy.typing.ArrayLike, dh: float = 0.0) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]:
    """Eq. 2's H = dd/dx = [x/d, y/d, 0]; zero where d = 0."""

def f_O(x: numpy.typing.ArrayLike, v: numpy.typing.ArrayLike) -> float:
    """
    Eq. 6: f_O(x, u) = det O for h = (x^2 + y^2)/2, inputs held constant, yaw rates zero;
    v = [v_i^x, v_i^y, v_j^x, v_j^y].
    """

def f_O_gradient(x: numpy.typing.ArrayLike, v: numpy.typing.ArrayLike) -> tuple[float, Annotated[NDArray[numpy.float64], dict(shape=(7), order='C')]]:
    """
    Eq. 6 and its gradient with respect to z = [x, y, psi, v_i^x, v_i^y, v_j^x, v_j^y]:
    (f_O, df_O/dz).
    """

def observability_matrix(x: numpy.typing.ArrayLike, u: numpy.typing.ArrayLike, measurement: str = 'range', dh: float = 0.0) -> Annotated[NDArray[numpy.float64], dict(shape=(3, 3), order='F')]:
    """
    Eq. 5: O = [grad L^0 h; grad L^1 h; grad L^2 h], Lie derivatives along eq. 1 with u
    held constant (nested Ceres jets). measurement 'range': h = d of eq. 2 (det O =
    f_O / d^3 at dh = 0); 'half_squared_range': h = (x^2 + y^2)/2 (det O = f_O).
    """

def wrap_angle(a: float) -> float:
    """An angle wrapped to [-pi, pi)."""

class MeasurementUpdate:
    """What one eq. 4 update did."""

    @property
    def used(self) -> bool:
        """The update was applied."""

    @property
    def gated(self) -> bool:
        """Rejected by the Mahalanobis gate."""

    @property
    def innovation(self) -> float:
        """z - h(x_prior)"""

    @property
    def innovation_variance(self) -> float:
        """S = H P H^T + R"""

    @property
    def nis(self) -> float:
        """innovation^2 / S"""

    def __repr__(self) -> str: ...

class Measurement:
    """A scalar measurement as eq. 4 takes it."""

    @property
    def value(self) -> float:
        """z"""

    @property
    def variance(self) -> float:
        """R"""

    def predict(self, x: numpy.typing.ArrayLike) -> float:
        """h(x)"""

    def jacobian(self, x: numpy.typing.ArrayLike) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]:
        """H = dh/dx at x"""

class RangeMeasurement(Measurement):
    """The range of eq. 2."""

    def __init__(self, range: float, dh: float, stddev: float, gate: bool = False, gate_chi2: float = 10.83) -> None:
        """
        range d (m), dh = h_j - h_i (m), its noise std (m); gate: reject when NIS > gate_chi2.
        """

    @property
    def dh(self) -> float: ...

class BearingMeasurement(Measurement):
    """The bearing b = atan2(y_ij, x_ij) of robot j seen from robot i."""

    def __init__(self, bearing: float, stddev: float, gate: bool = False, gate_chi2: float = 10.83) -> None:
        """bearing (rad) and its noise std (rad)."""

class Ekf:
    """The relative EKF of the paper (eq. 3-4), `ekf:` of the config."""

    def __init__(self, config: Config | dict[str, object] | str | None = None) -> None:
        """
        Starts at ekf.initial_state with P = diag(ekf.P0_diag) of the configuration.
        """

    def reset(self, x: numpy.typing.ArrayLike, P: numpy.typing.ArrayLike) -> None:
        """Restarts the filter at x with covariance P."""

    def predict(self, u_measured: numpy.typing.ArrayLike, dt: float) -> None:
        """
        Eq. 3: x <- x + f(x, u) dt, P <- A P A^T + B Q B^T, with the measured inputs
        u = [v_i^x, v_i^y, r_i, v_j^x, v_j^y, r_j] held over dt (s).
        """

    def update(self, measurement: Measurement) -> MeasurementUpdate:
        """
        Eq. 4 for one measurement (RangeMeasurement, BearingMeasurement): Joseph-form update;
        returns what was fused (used, gated, innovation, NIS).
        """

    def update_range(self, range: float, dh: float = 0.0) -> MeasurementUpdate:
        """
        Eq. 4 for a range d (m) of eq. 2 with the configured noise and gate (ekf.range_std,
        ekf.gating); dh = h_j - h_i (m).
        """

    @property
    def state(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]:
        """The estimate [x_ij, y_ij, psi_ij] (a copy)."""

    @property
    def covariance(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3, 3), order='F')]:
        """Its covariance P (3 x 3, a copy)."""

class EkfBank:
    """
    The bank of relative EKFs (a Gaussian sum) against the mirror ambiguity: started on the
    first range circle, one EKF per (bearing, yaw) hypothesis, reporting the most likely
    (`estimator:` and `ekf:` of the config; estimator.kind is not read: always a bank).
    """

    def __init__(self, config: Config | dict[str, object] | str | None = None) -> None: ...

    @property
    def hypotheses(self) -> int:
        """Live hypotheses."""

    @property
    def restarts(self) -> int:
        """Times the bank restarted on inconsistent innovations."""

    @property
    def log_weights(self) -> list[float]:
        """Log-weights of the live hypotheses (max = 0)."""

    def predict(self, u_measured: numpy.typing.ArrayLike, dt: float) -> None:
        """
        Eq. 3: x <- x + f(x, u) dt, P <- A P A^T + B Q B^T, with the measured inputs
        u = [v_i^x, v_i^y, r_i, v_j^x, v_j^y, r_j] held over dt (s).
        """

    def update(self, measurement: Measurement) -> MeasurementUpdate:
        """
        Eq. 4 for one measurement (RangeMeasurement, BearingMeasurement): Joseph-form update;
        returns what was fused (used, gated, innovation, NIS).
        """

    def update_range(self, range: float, dh: float = 0.0) -> MeasurementUpdate:
        """
        Eq. 4 for a range d (m) of eq. 2 with the configured noise and gate (ekf.range_std,
        ekf.gating); dh = h_j - h_i (m).
        """

    @property
    def state(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]:
        """The estimate [x_ij, y_ij, psi_ij] (a copy)."""

    @property
    def covariance(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3, 3), order='F')]:
        """Its covariance P (3 x 3, a copy)."""

class ControllerStatus:
    """What a controller reports about one step (CONTROLLER_STATUS)."""

    def __init__(self) -> None: ...

    @property
    def solve_ms(self) -> float: ...

    @solve_ms.setter
    def solve_ms(self, arg: float, /) -> None: ...

    @property
    def iterations(self) -> int: ...

    @iterations.setter
    def iterations(self, arg: int, /) -> None: ...

    @property
    def cost(self) -> float:
        """J = J_O + J_C + J_U (eq. 9) at the plan"""

    @cost.setter
    def cost(self, arg: float, /) -> None: ...

    @property
    def cost_observability(self) -> float:
        """J_O (eq. 10)"""

    @cost_observability.setter
    def cost_observability(self, arg: float, /) -> None: ...

    @property
    def f_O(self) -> float:
        """eq. 6 at the estimate and the applied input"""

    @f_O.setter
    def f_O(self, arg: float, /) -> None: ...

    @property
    def termination(self) -> str: ...

    @termination.setter
    def termination(self, arg: str, /) -> None: ...

    @property
    def fallback(self) -> bool:
        """the shifted plan was flown"""

    @fallback.setter
    def fallback(self, arg: bool, /) -> None: ...

    @property
    def solver_failures(self) -> int:
        """cumulative"""

    @solver_failures.setter
    def solver_failures(self, arg: int, /) -> None: ...

    @property
    def max_violation_dynamics(self) -> float:
        """8b"""

    @max_violation_dynamics.setter
    def max_violation_dynamics(self, arg: float, /) -> None: ...

    @property
    def max_violation_d_safe(self) -> float:
        """8d"""

    @max_violation_d_safe.setter
    def max_violation_d_safe(self, arg: float, /) -> None: ...

    @property
    def max_violation_position(self) -> float:
        """8f"""

    @max_violation_position.setter
    def max_violation_position(self, arg: float, /) -> None: ...

    def __repr__(self) -> str: ...

class Controller:
    """
    The velocity controller interface. Subclass it in Python (call super().__init__()) and
    define command(self, estimate, covariance, t) returning u = [v_i^x, v_i^y, r_i, v_j^x,
    v_j^y, r_j] (6 numbers) or (u, ControllerStatus); name() defaults to the class name.
    run_trial calls it once a control step with the GIL held.
    """

    def __init__(self) -> None: ...

    def name(self) -> str:
        """The name logged and reported for this controller."""

    def command(self, estimate: NDArray[numpy.float64], covariance: NDArray[numpy.float64], t: float) -> numpy.typing.ArrayLike | tuple[numpy.typing.ArrayLike, ControllerStatus]:
        """
        The command for the next step from the estimate (3,), its covariance (3, 3) and the
        time t (s).
        """

class NmpcController(Controller):
    """
    The observability-maximizing NMPC (section 3): min J_O + J_C + J_U (eq. 9-12) under
    8b-8f, one Levenberg-Marquardt iteration of Ceres a step, warm-started from its last
    plan (so one instance flies one trial; run_trial(config, 'nmpc', seed) makes its own).
    """

    def __init__(self, config: Config | dict[str, object] | str | None = None) -> None:
        """`nmpc:` and `task:` of the configuration; trial.dt apart."""

    @property
    def planned_states(self) -> list[Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]]:
        """The current plan's states x_0..x_N (a list of (3,) arrays)."""

    @property
    def planned_inputs(self) -> list[Annotated[NDArray[numpy.float64], dict(shape=(4), order='C')]]:
        """The current plan's planar inputs u_0..u_{N-1} (a list of (4,) arrays)."""

    def command(self, estimate: numpy.typing.ArrayLike, covariance: numpy.typing.ArrayLike, t: float) -> tuple[Annotated[NDArray[numpy.float64], dict(shape=(6), order='C')], ControllerStatus]:
        """
        One NMPC step at time t (s; the step index is t / trial.dt): (u, status). u is the
        plan's first input (yaw rates zero). Releases the GIL while it solves.
        """

class RandomController(Controller):
    """
    The random-motion baseline of ref. [16]: piecewise-constant random velocities, reversed
    every other period (`random:` of the configuration).
    """

    def __init__(self, config: Config | dict[str, object] | str | None = None, seed: int = 1) -> None:
        """
        Draws from the controller stream of trial seed `seed` (as run_trial(config, 'random', seed)).
        """

    def command(self, estimate: numpy.typing.ArrayLike, covariance: numpy.typing.ArrayLike, t: float) -> tuple[Annotated[NDArray[numpy.float64], dict(shape=(6), order='C')], ControllerStatus]:
        """The command at time t (s): (u, status)."""

class TrialRun:
    """
    One trial's per-step values (read-only NumPy views, no copies) and its metrics. N steps:
    t, truth, estimate, covariance have N + 1 rows (k = 0..N); command, f_O, solve_ms,
    measured_velocities, range, dh have N (what was commanded at step k and measured over
    it, fused at k + 1).
    """

    @property
    def metrics(self) -> dict:
        """
        The `obsloc sim --json` object: t_conv, rmse_last5, converged, min_distance, ...
        """

    @property
    def controller(self) -> str: ...

    @property
    def seed(self) -> int: ...

    @property
    def t(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]:
        """(N + 1,) s"""

    @property
    def truth(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]:
        """(N + 1, 3) the relative truth"""

    @property
    def estimate(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]:
        """(N + 1, 3) the estimator's"""

    @property
    def covariance(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]:
        """(N + 1, 3, 3) its P"""

    @property
    def command(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]:
        """(N, 6) u_k"""

    @property
    def f_O(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]:
        """(N,) eq. 6, as the controller reported it"""

    @property
    def solve_ms(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]:
        """(N,) the NMPC's solve times (ms)"""

    @property
    def measured_velocities(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]:
        """(N, 6) odometry arriving at k + 1"""

    @property
    def range(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]:
        """(N,) m, the range at k + 1, NaN if none"""

    @property
    def dh(self) -> Annotated[NDArray[numpy.float64], dict(writable=False)]:
        """(N,) m, h_j - h_i at k + 1"""

    def __repr__(self) -> str: ...

def run_trial(config: Config | dict[str, object] | str | None = None, controller: str | Controller = 'random', seed: int = 1, *, relative_yaw: float | None = None, trial_index: int = -1) -> TrialRun:
    """
    One closed-loop trial in memory (no log, nothing written), as `obsloc sim` runs it:
    simulator -> EKF bank -> controller -> commands, for trial.duration. controller:
    'random', 'nmpc' or an obsloc.Controller (one written in Python flies here; a C++ one
    keeps its state, so pass a new one per trial). relative_yaw: the paper's example
    start (robot i's yaw 0, robot j's this). The GIL is released for the trial (a Python
    controller takes it for its command() alone), so trials in threads run in parallel.
    Raises ConfigError (a ValueError) naming the key and value of a bad config.
    """
