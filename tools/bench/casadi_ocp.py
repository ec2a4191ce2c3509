"""The obsloc NMPC's optimal control problem solved with CasADi + IPOPT, for obsloc_bench.

Same problem as core/control/src/nmpc_problem.hpp: multiple shooting over N stages of dt, forward-Euler
dynamics (8b) as equalities, the initial state fixed (8c), ||p_k|| >= d_safe (8d) as an
inequality, input bounds (8e) and relative-position bounds (8f) as variable bounds, and
J_O (eq. 10) with |f_O| smoothed as sqrt(f_O^2 + 1e-12) for IPOPT. Each state of the
replayed closed loop is solved warm-started from the previous solution, shifted.
"""
import argparse
import json
import time

import casadi as ca
import numpy as np


def build(n, dt, a_o, eps_o, w_o, v_max, p_max, d_safe):
    opti = ca.Opti()
    x = opti.variable(3, n + 1)
    u = opti.variable(4, n)
    x0 = opti.parameter(3)
    opti.subject_to(x[:, 0] == x0)
    cost = 0
    for k in range(n):
        psi = x[2, k]
        c, s = ca.cos(psi), ca.sin(psi)
        vix, viy, vjx, vjy = u[0, k], u[1, k], u[2, k], u[3, k]
        f = ca.vertcat(c * vjx - s * vjy - vix, s * vjx + c * vjy - viy, 0)
        opti.subject_to(x[:, k + 1] == x[:, k] + dt * f)  # 8b
        wx, wy = c * vjx - s * vjy, s * vjx + c * vjy
        f_o = 2 * (vix * wy - viy * wx) * (x[0, k] * (wy - viy) - x[1, k] * (wx - vix))  # eq. 6
        cost += w_o * (a_o / (ca.sqrt(f_o ** 2 + 1e-12) + eps_o)) ** 2  # eq. 10
        opti.subject_to(opti.bounded(-v_max, u[:, k], v_max))  # 8e
        opti.subject_to(x[0, k + 1] ** 2 + x[1, k + 1] ** 2 >= d_safe ** 2)  # 8d
        opti.subject_to(opti.bounded(-p_max, x[0:2, k + 1], p_max))  # 8f
    opti.minimize(cost)
    opti.solver("ipopt", {"print_time": False},
                {"print_level": 0, "sb": "yes", "max_iter": 200, "tol": 1e-6,
                 "warm_start_init_point": "yes"})
    return opti, x, u, x0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--states", required=True)
    ap.add_argument("--horizon", type=int, default=50)
    ap.add_argument("--dt", type=float, default=0.02)
    ap.add_argument("--a-O", type=float, default=0.021)
    ap.add_argument("--eps-O", type=float, default=0.001)
    ap.add_argument("--w-O", type=float, default=1.0)
    ap.add_argument("--v-max", type=float, default=2.0)
    ap.add_argument("--p-max", type=float, default=4.0)
    ap.add_argument("--d-safe", type=float, default=0.1)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    states = np.loadtxt(a.states, delimiter=",", ndmin=2)
    opti, x, u, x0 = build(a.horizon, a.dt, a.a_O, a.eps_O, a.w_O, a.v_max, a.p_max, a.d_safe)
    u_guess = np.tile(np.array([[0.5 * a.v_max], [0.0], [0.0], [0.5 * a.v_max]]), (1, a.horizon))
    x_guess = None
    lam_guess = None
    times, failures = [], 0
    shift = lambda m: np.hstack([m[:, 1:], m[:, -1:]])
    for s in states:
        opti.set_value(x0, s)
        opti.set_initial(u, u_guess)
        if x_guess is None:
            opti.set_initial(x, np.tile(s.reshape(3, 1), (1, a.horizon + 1)))
        else:
            x_guess[:, 0] = s
            opti.set_initial(x, x_guess)
        if lam_guess is not None:
            opti.set_initial(opti.lam_g, lam_guess)
        t0 = time.perf_counter()
        try:
            sol = opti.solve()
            u_guess = shift(sol.value(u))
            x_guess = shift(sol.value(x))
            lam_guess = sol.value(opti.lam_g)
        except RuntimeError:
            failures += 1
        times.append(1e3 * (time.perf_counter() - t0))
    t = np.array(times)
    json.dump({"states": len(t), "failures": failures,
               "solve_ms": {"median": float(np.median(t)), "p90": float(np.percentile(t, 90)),
                            "max": float(t.max())}}, open(a.out, "w"), indent=2)


if __name__ == "__main__":
    main()
