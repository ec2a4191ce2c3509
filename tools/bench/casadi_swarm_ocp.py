"""The swarm NMPC's optimal control problem solved with CasADi + IPOPT, for obsloc_bench --robots M --casadi.

The problem of core/control/include/obsloc/control/swarm_nmpc.hpp (docs/swarm-nmpc.md) with its
constraints as constraints instead of penalties: multiple shooting per follower f = 1..M-1 over
N stages of dt, its position p_fk unknown and its relative yaw psi_0f data (eq. 1 has no yaw
rates); stage k has the 2M inputs [v_0, .., v_{M-1}].

  J_O  = sum_k sum_f w_O (a_O / (|g_fk| + eps_O))^2, g_fk = f_O(p_fk, psi_0f, [v_0k, v_fk]) / d_fk^q
         (eq. 10 on f_O / d^q, q = nmpc.observability_distance_power, stages k = 0..N-1: what the
         C++ ObservabilityCost sums), |g| smoothed as sqrt(g^2 + 1e-12) for IPOPT
  8b   p_f,k+1 = p_fk + dt (R(psi_0f) v_fk - v_0k), equalities
  8c   p_f0 = the closed loop's x_0 of follower f (sat(x_hat)), fixed
  8d   ||p_fk|| >= d_safe and ||p_fk - p_gk|| >= d_safe, k = 1..N, every pair of robots
  8e   v_min <= every input <= v_max
  8f   each follower's box [p_min, p_max], widened as the C++ NmpcProblem widens it when x_0 is
       outside (stage k's box reaches x_0 minus what robot 0 alone wins back in k stages)

Each replayed state is solved warm-started from the previous solution shifted by the stages
that elapsed between the two states (the last input held), with its multipliers; the first
from the swarm controller's cold start. J_O of obsloc's own plans is recomputed here from
their states and inputs (without the smoothing) as a check that both sides compute the same J_O.
"""
import argparse
import json
import math
import time

import casadi as ca
import numpy as np


def f_o(px, py, c, s, v0x, v0y, vfx, vfy):
    """Eq. 6: 2 (v_0 x w)(p x (w - v_0)), w = R(psi) v_f (core/model observability f_O)."""
    wx, wy = c * vfx - s * vfy, s * vfx + c * vfy
    a = v0x * wy - v0y * wx
    b = px * (wy - v0y) - py * (wx - v0x)
    return 2 * a * b


def stage_term(px, py, c, s, v0, vf, p, smooth):
    g = f_o(px, py, c, s, v0[0], v0[1], vf[0], vf[1])
    if p["distance_power"] > 0:
        d2 = px ** 2 + py ** 2
        g = g / (d2 ** (0.5 * p["distance_power"]))
    mag = ca.sqrt(g ** 2 + 1e-12) if smooth else abs(g)
    return p["w_O"] * (p["a_O"] / (mag + p["eps_O"])) ** 2


def plan_observability_cost(xs, us, p):
    """J_O of a plan: xs[f][k] = [x, y, psi] (k = 0..N), us[k] = 2M inputs; no smoothing."""
    j = 0.0
    for f, x in enumerate(xs, start=1):
        c, s = math.cos(x[0][2]), math.sin(x[0][2])
        for k in range(p["horizon"]):
            u = us[k]
            d2 = max(x[k][0] ** 2 + x[k][1] ** 2, 1e-12)
            g = f_o(x[k][0], x[k][1], c, s, u[0], u[1], u[2 * f], u[2 * f + 1])
            if p["distance_power"] > 0:
                g /= d2 ** (0.5 * p["distance_power"])
            j += p["w_O"] * (p["a_O"] / (abs(g) + p["eps_O"])) ** 2
    return j


def closest_pair(xs):
    """The smallest distance between two robots over stages 1..N; xs[f][k] = [x, y, ...]."""
    pts = np.asarray([[row[0:2] for row in x] for x in xs], dtype=float)[:, 1:, :]  # (M-1, N, 2)
    d = np.linalg.norm(pts, axis=2).min()
    for a in range(len(pts)):
        for b in range(a + 1, len(pts)):
            d = min(d, np.linalg.norm(pts[b] - pts[a], axis=1).min())
    return float(d)


def build(p):
    m, n, dt = p["robots"], p["horizon"], p["dt"]
    opti = ca.Opti()
    pos = [opti.variable(2, n + 1) for _ in range(m - 1)]  # follower f at index f - 1
    u = opti.variable(2 * m, n)
    x0 = opti.parameter(2, m - 1)
    cs = opti.parameter(2, m - 1)  # cos, sin of psi_0f
    lower = opti.parameter(2 * (m - 1), n)  # 8f box of p_fk, k = 1..N
    upper = opti.parameter(2 * (m - 1), n)
    cost = 0
    for f in range(m - 1):
        x = pos[f]
        c, s = cs[0, f], cs[1, f]
        opti.subject_to(x[:, 0] == x0[:, f])  # 8c
        vf_col = 2 * (f + 1)
        for k in range(n):
            v0, vf = u[0:2, k], u[vf_col:vf_col + 2, k]
            w = ca.vertcat(c * vf[0] - s * vf[1], s * vf[0] + c * vf[1])
            opti.subject_to(x[:, k + 1] == x[:, k] + dt * (w - v0))  # 8b
            cost += stage_term(x[0, k], x[1, k], c, s, v0, vf, p, smooth=True)  # eq. 10
            opti.subject_to(x[0, k + 1] ** 2 + x[1, k + 1] ** 2 >= p["d_safe"] ** 2)  # 8d, 0-f
            opti.subject_to(opti.bounded(lower[2 * f:2 * f + 2, k], x[:, k + 1], upper[2 * f:2 * f + 2, k]))  # 8f
    for a in range(m - 1):  # 8d, follower pairs
        for b in range(a + 1, m - 1):
            for k in range(1, n + 1):
                d = pos[b][:, k] - pos[a][:, k]
                opti.subject_to(d[0] ** 2 + d[1] ** 2 >= p["d_safe"] ** 2)
    opti.subject_to(opti.bounded(p["v_min"], ca.vec(u), p["v_max"]))  # 8e
    opti.minimize(cost)
    opti.solver("ipopt", {"print_time": False, "record_time": True, "expand": True},
                {"print_level": 0, "sb": "yes", "max_iter": 500, "tol": 1e-6,
                 "warm_start_init_point": "yes"})
    return opti, pos, u, x0, cs, lower, upper


def box(p, x0):
    """8f per stage k = 1..N as NmpcProblem::set_step widens it for an x_0 outside the box."""
    n = p["horizon"]
    back = min(abs(p["v_min"]), abs(p["v_max"])) * p["dt"]
    win = back * np.arange(1, n + 1)
    lo = np.minimum(x0[:, None] + win[None, :], p["p_min"])
    hi = np.maximum(x0[:, None] - win[None, :], p["p_max"])
    return lo, hi


def cold_start(p):
    """The swarm controller's first plan: robot 0 at (v, 0), follower f turned by its slot angle."""
    m, v = p["robots"], 0.5 * p["v_max"]
    col = np.zeros(2 * m)
    col[0] = v
    for f in range(1, m):
        a = 2 * math.pi * (f - 1) / (m - 1)
        col[2 * f], col[2 * f + 1] = -math.sin(a) * v, math.cos(a) * v
    return np.tile(col.reshape(-1, 1), (1, p["horizon"]))


def roll_out(p, x0, c, s, u, f):
    x = np.zeros((2, p["horizon"] + 1))
    x[:, 0] = x0
    for k in range(p["horizon"]):
        v0, vf = u[0:2, k], u[2 * f:2 * f + 2, k]
        w = np.array([c * vf[0] - s * vf[1], s * vf[0] + c * vf[1]])
        x[:, k + 1] = x[:, k] + p["dt"] * (w - v0)
    return x


def shift(mat, stages):
    stages = min(stages, mat.shape[1] - 1)
    if stages <= 0:
        return mat.copy()
    return np.hstack([mat[:, stages:], np.repeat(mat[:, -1:], stages, axis=1)])


def percentiles(values):
    t = np.asarray(values, dtype=float)
    if t.size == 0:
        return None
    return {"median": float(np.median(t)), "p90": float(np.percentile(t, 90)), "max": float(t.max())}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", required=True, help="JSON written by obsloc_bench: set-up and replayed states")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    with open(a.problem) as fh:
        p = json.load(fh)
    m, n = p["robots"], p["horizon"]
    opti, pos, u, x0, cs, lower, upper = build(p)
    u_guess, x_guess, lam_guess = cold_start(p), None, None
    times, ipopt_times, iterations, j_o, failures = [], [], [], [], 0
    ratio_capped, ratio_converged, check = [], [], []
    closest_ipopt, closest_obsloc = [], []
    for state in p["states"]:
        start = np.asarray(state["x0"], dtype=float)  # (M-1) x 3
        trig = np.vstack([np.cos(start[:, 2]), np.sin(start[:, 2])])
        opti.set_value(x0, start[:, 0:2].T)
        opti.set_value(cs, trig)
        lo, hi = zip(*(box(p, start[f, 0:2]) for f in range(m - 1)))
        opti.set_value(lower, np.vstack(lo))
        opti.set_value(upper, np.vstack(hi))
        opti.set_initial(u, u_guess)
        for f in range(m - 1):
            if x_guess is None:
                guess = roll_out(p, start[f, 0:2], trig[0, f], trig[1, f], u_guess, f + 1)
            else:
                guess = x_guess[f]
                guess[:, 0] = start[f, 0:2]
            opti.set_initial(pos[f], guess)
        if lam_guess is not None:
            opti.set_initial(opti.lam_g, lam_guess)
        t0 = time.perf_counter()
        try:
            sol = opti.solve()
            ok = True
        except RuntimeError:
            ok = False
            failures += 1
        times.append(1e3 * (time.perf_counter() - t0))
        stats = opti.stats()
        if "t_wall_total" in stats:
            ipopt_times.append(1e3 * stats["t_wall_total"])
        iterations.append(stats.get("iter_count", 0))
        if ok:
            us = sol.value(u)
            xs = [sol.value(x) for x in pos]
            plan_x = [[[xs[f][0, k], xs[f][1, k], start[f, 2]] for k in range(n + 1)] for f in range(m - 1)]
            jo = plan_observability_cost(plan_x, us.T.tolist(), p)
            j_o.append(jo)
            closest_ipopt.append(closest_pair(plan_x))
            if state.get("jo_capped", 0) > 0:
                ratio_capped.append(jo / state["jo_capped"])
            if state.get("jo_converged", 0) > 0:
                ratio_converged.append(jo / state["jo_converged"])
            u_guess = shift(us, p["shift_stages"])
            x_guess = [shift(x, p["shift_stages"]) for x in xs]
            lam_guess = sol.value(opti.lam_g)
        else:  # the next state from the last good guess, shifted
            u_guess = shift(u_guess, p["shift_stages"])
            x_guess = None if x_guess is None else [shift(x, p["shift_stages"]) for x in x_guess]
            lam_guess = None
        if "converged_plan" in state:
            plan = state["converged_plan"]
            mine = plan_observability_cost(plan["x"], plan["u"], p)
            closest_obsloc.append(closest_pair(plan["x"]))
            if state["jo_converged"] > 0:
                check.append(abs(mine / state["jo_converged"] - 1.0))
    out = {"robots": m, "horizon": n, "states": len(times), "failures": failures,
           "solve_ms": percentiles(times), "ipopt_ms": percentiles(ipopt_times),
           "iterations": percentiles(iterations), "observability_cost": percentiles(j_o),
           "over_capped": percentiles(ratio_capped), "over_converged": percentiles(ratio_converged),
           "closest_pair_m": {"ipopt": percentiles(closest_ipopt), "obsloc_converged": percentiles(closest_obsloc)},
           "j_o_check_max_relative_difference": max(check) if check else None}
    with open(a.out, "w") as fh:
        json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
