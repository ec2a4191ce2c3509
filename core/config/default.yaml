# obsloc configuration: the paper's simulation set-up (section 4.1), with the reference
# code's values where the paper is silent. Any subset can be overridden with --config FILE.
#
# Noise convention: every *_std value is a STANDARD DEVIATION. The paper prints
# Q = diag(0.25, 0.25, 0.01) and R = diag(0.1); the reference code uses these numbers as
# standard deviations (velocity 0.25 m/s, yaw rate 0.01 rad/s, range 0.1 m) and the EKF
# uses their squares as variances. P0 entries are VARIANCES, as the paper prints them.

trial:
  dt: 0.01          # s, simulation, EKF and control step
  duration: 40.0    # s (4000 steps)

sim:
  velocity_noise_std: 0.25   # m/s, odometry velocity noise per axis (std)
  yaw_rate_noise_std: 0.01   # rad/s, odometry yaw-rate noise (std)
  range_noise_std: 0.1       # m, UWB range noise (std)
  range_period_steps: 1      # one range every N steps (1 = 100 Hz)
  height_i: 1.0              # m, robot i's flight height
  height_j: 1.0              # m, robot j's (equal heights: 2-D ranges, as the references)
  init_position_half_width: 3.0  # m, initial world x, y of each robot uniform in [-w, w]
  init_yaw_half_width: 3.0       # rad, initial world yaw of each robot uniform in [-w, w]
  robots: 2                  # M, 2..8: robot 0 is robot i, followers 1..M-1 (docs/swarm.md)
  range_pairs: all           # M > 2: which pairs share the range slots: all (every pair) or star (0-k)

faults:  # sensor faults the simulator injects (core/sim/include/obsloc/sim/faults.hpp); all off
  # A lower range rate is sim.range_period_steps (10-50 Hz = 10..2 steps at dt 0.01 s).
  # Durations and delays must be whole numbers of trial.dt steps.
  dropout_probability: 0.0       # each range is lost independently with this probability, [0, 1]
  dropout_burst_rate: 0.0        # 1/s, dropout bursts start at this rate (probability rate*dt a step)
  dropout_burst_duration: 1.0    # s, every range of a burst is lost
  nlos_burst_rate: 0.0           # 1/s, non-line-of-sight bursts start at this rate
  nlos_burst_duration: 1.0       # s, every range of a burst is too long by the burst's bias
  nlos_bias: [0.3, 2.0]          # m, [min, max]: each burst's bias is drawn uniform in it
  range_delay: 0.0               # s, ranges reach the estimator this late (see estimator.fusion_lag)
  odometry_delay: 0.0            # s, velocities reach the estimator this late (see estimator.fusion_lag)
  velocity_bias_i: [0.0, 0.0, 0.0]  # [m/s, m/s, rad/s] added to robot i's measured vx, vy, r
  velocity_bias_j: [0.0, 0.0, 0.0]  # the same for robot j
  speed_scale_i: 1.0             # robot i's measured vx, vy are this times the true ones (real: 0.8-1.2)
  speed_scale_j: 1.0             # the same for robot j
  yaw_rate_scale_i: 1.0          # robot i's measured yaw rate is this times the true one (real: up to 0.4-1.6)
  yaw_rate_scale_j: 1.0          # the same for robot j
  scale_walk_std: 0.0            # 1/sqrt(s): the four scales above drift as random walks from their values
  range_scale: 1.0               # an uncalibrated UWB pair: ranges are range_scale * d + range_offset
  range_offset: 0.0              # m (ref. [16]'s Crazyflies: about 1.048 and 0.65)
  range_outage: [0.0, 0.0]       # s, [start, end): no range in this window of trial time; [0, 0]: none

ekf:
  initial_state: [0.0, 0.0, 0.0]  # [x, y, psi]: the paper starts from zero
  P0_diag: [10.0, 10.0, 0.1]      # variances
  velocity_std: 0.25   # m/s, Q on each robot's vx, vy (std; Q holds its square)
  yaw_rate_std: 0.01   # rad/s, Q on each yaw rate (std; the reference EKF used 0.4)
  range_std: 0.1       # m, R = range_std^2
  gating: false        # Mahalanobis gate on ranges (off in the paper)
  gate_chi2: 10.83     # NIS threshold: chi-square(1) at 99.9 %
  bias_states: false   # add the odometry biases' effect on the relative motion, [b_x, b_y,
                       #   b_psi] in i's frame, as states (core/estimation/include/obsloc/estimation/bias_ekf.hpp)
  bias_velocity_std: 0.1        # m/s, their prior std (velocity part)
  bias_yaw_rate_std: 0.01       # rad/s (yaw-rate part)
  bias_velocity_walk_std: 0.01  # m/s per sqrt(s): random walk, how fast they may drift
  bias_yaw_rate_walk_std: 0.001 # rad/s per sqrt(s)
  calibration_states: false     # calibrate online: each robot's speed and yaw-rate gain and the range
                                #   offset as states (core/estimation/include/obsloc/estimation/calibrating_ekf.hpp)
  speed_gain_std: 0.2           # their prior std: speed gains (start at 1)
  yaw_rate_gain_std: 0.5        # yaw-rate gains (start at 1)
  range_offset_std: 1.0         # m, range offset (starts at 0)
  gain_walk_std: 0.001          # 1/sqrt(s): random walk, how fast the gains may drift
  range_offset_walk_std: 0.001  # m per sqrt(s)

calibration:  # a known calibration of the pair's sensors, applied before the estimator (sensor_calibration.hpp)
  speed_gain_i: 1.0    # robot i's true speed = this x its measured vx, vy (ref. [16]'s flow: 0.88)
  speed_gain_j: 1.0    # the same for robot j
  yaw_rate_gain_i: 1.0 # robot i's true yaw rate = this x the measured one
  yaw_rate_gain_j: 1.0 # the same for robot j
  range_scale: 1.0     # the radio reports range_scale * d + range_offset (ref. [16] subtracted
  range_offset: 0.0    #   0.048 d_m + 0.6508 m: range_scale 1.0504, range_offset 0.6836 m)

estimator:
  kind: bank           # bank: a Gaussian-sum bank of the EKF above, against the mirror
                       #   ambiguity (obsloc's fix); single: the paper's one EKF from
                       #   ekf.initial_state with P0
  swarm: joint         # M > 2: joint (one EKF over all followers, every range) or star (a pair
                       #   estimator per follower, 0-k ranges only, as ref. [16])
  bearings: 8          # bank: hypotheses around the first range circle ...
  yaws: 8              # ... times relative-yaw hypotheses
  prune_log_ratio: -30.0  # bank: drop hypotheses this far below the best (log likelihood)
  nis_cap: 9.0         # bank: cap on one range's NIS in the weights (outlier tolerance)
  merge_distance: 0.3  # bank: merge hypotheses closer than this (m, rad)
  restart_median_nis: 3.0  # bank: start again on the current range circle when the median NIS
                       #   of the last restart_window fused (not gated) ranges is above this
                       #   (consistent: 0.45; 0 = never), keeping the hypothesis it reported
  restart_window: 200  # bank: ranges in that median (and at least between two restarts)
  restart_gated_run: 400  # bank (restart on): also restart after this many ranges in a row
                       #   rejected by the gate (its lock-out); longer than an NLOS burst
  fusion_lag: 0.0      # s: fuse time-stamped velocities and ranges this far behind now and
                       #   predict the estimate to now (exact for delays up to it; whole
                       #   steps of trial.dt); 0: fuse on arrival as current

random:
  v_max: 2.0     # m/s, per-axis velocity uniform in [-v_max, v_max]
  period: 1.0    # s between velocity changes

nmpc:
  horizon: 50        # N
  dt: 0.02           # s, delta_t (T_f = 1 s)
  a_O: 0.021         # eq. 10 amplitude
  eps_O: 0.001       # eq. 10 regularizer
  w_O: 1.0           # eq. 10 weight
  observability_distance_power: 2  # J_O on f_O / d^k, k in 0..3. 0: eq. 10 as printed (f_O grows
                                   #   with d, so pairs fly to the box corners); 2: f_O / d^2, the
                                   #   velocities' cross product times the bearing rate (obsloc's
                                   #   default, docs/nmpc.md); 3: det O of the range d
  swarm_observability_pairs: star  # M > 2: J_O over the 0-f pairs (star) or every pair (all: also the
                                   #   follower pairs k-l, eq. 6 on their relative state; needs
                                   #   sim.range_pairs: all and estimator.swarm: joint)
  swarm_observability_form: sum    # M > 2: sum (eq. 10 per pair, summed) | soft_min (per stage the
                                   #   L_2p norm of the pairs' eq. 10 terms: the least observable pair
                                   #   dominates; docs/swarm-nmpc.md)
  swarm_observability_p: 4.0       # p of soft_min, >= 1 (1: the sum's cost; large: the worst pair alone)
  swarm_solver: stagewise          # M > 2: stagewise (Ceres' LM iteration on the stages' block-tridiagonal
                                   #   normal equations, docs/swarm-nmpc.md) | ceres (ceres::Solve, as M = 2)
  w_U: 0.0           # eq. 12 input smoothing weight (the paper's runs use none)
  w_C_follows_trace_P: false   # Remark 3: scale w_C down while tr(P) is large
  x_lower: [-4.0, -4.0, -15.0]  # 8c: saturation of the initial state
  x_upper: [4.0, 4.0, 15.0]
  saturate_above_trace_P: 0.25  # m^2: 8c saturates x0 while tr(P_xy) is above this
                                #   (0 = always, as printed; see Remark 2)
  d_safe: 0.1        # m, 8d
  v_min: -2.0        # m/s, 8e
  v_max: 2.0
  p_min: -4.0        # m, 8f
  p_max: 4.0
  dynamics_weight: 10000.0   # penalty on the multiple-shooting gaps (8b)
  d_safe_weight: 1000000.0     # penalty on (d_safe - ||p||)+ (8d)
  swarm_safety_rate: 5.0       # 1/s, M > 2: the first command filtered so that no pair's
                               #   estimated distance d falls faster than rate (d - r); 0 = off
  position_bound_weight: 10000.0  # penalty on p's excursion from the 8f box (> 0)
  max_iterations: 1          # Ceres iterations per control step (1 = real-time iteration)
  max_solve_ms: 0.0          # wall-time cap per control step; 0 = none. A cap makes results
                             # depend on the machine's speed (no bit-for-bit reproducibility)
  initial_trust_region_radius: 10000.0
  line_search_iterations: 4          # Ceres' projected line search: step sizes tried; 0 = none
  line_search_interpolation: quadratic  # cubic (costs and gradients) | quadratic (costs only)
  warm_start_states: shift  # shift: the previous plan's states, moved and translated to
                            #   start at x_0, their gaps kept; roll_out: re-integrated from x_0

task:
  scenario: localize      # localize (J_C = 0, section 4.2) | formation (section 4.3)
  formation: [1.0, 1.0]   # m, constant reference of the formation scenario
  w_C: 2.0                # eq. 11 weight in the formation scenario
  circle_start: 15.0      # s, then the reference is [r cos t, r sin t]
  circle_radius: 2.0      # m (the reference code used 3)

metrics:
  position_threshold: 0.5   # m, convergence threshold on |x| and |y| errors
  yaw_threshold: 0.25       # rad, on the wrapped yaw error
  last_window: 5.0          # s, post-convergence window
