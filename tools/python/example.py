"""The worked example of docs/python.md: one trial and a plot of its estimate, then a controller
written in Python against the C++ NMPC over 10 paired trials (trial k of both: the same initial
truth and noise, seed k).

  .venv/bin/python tools/python/example.py [--out estimate.png] [--seeds 10]
"""
import argparse
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import obsloc  # noqa: E402


class GreedyObservability(obsloc.Controller):
    """Climbs |f_O| / d^2 (eq. 6) in the four planar velocities by one normalized gradient step a
    control step, and moves robot i along the line of sight to hold the distance near d_ref."""

    def __init__(self, v_max=1.5, step=0.05, d_ref=2.5, k_d=0.5):
        super().__init__()
        self.v_max, self.step, self.d_ref, self.k_d = v_max, step, d_ref, k_d
        self.v = np.array([0.5, 0.0, 0.0, 0.5])  # [v_i^x, v_i^y, v_j^x, v_j^y]

    def command(self, estimate, covariance, t):
        f, grad = obsloc.f_O_gradient(estimate, self.v)
        g = math.copysign(1.0, f) * grad[3:]  # ascent on |f_O|
        self.v = np.clip(self.v + self.step * g / max(np.linalg.norm(g), 1e-9), -self.v_max, self.v_max)
        p = estimate[:2]
        d = max(np.linalg.norm(p), 0.1)
        vi = self.v[:2] + self.k_d * (d - self.d_ref) * p / d  # robot i closes or opens the gap
        vi = np.clip(vi, -self.v_max, self.v_max)
        return [vi[0], vi[1], 0.0, self.v[2], self.v[3], 0.0]


def slowest(metrics):
    """The trial's convergence time: its slowest axis (None if one never converged)."""
    t = [metrics["t_conv"][a] for a in ("x", "y", "psi")]
    return None if None in t else max(t)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="estimate.png")
    ap.add_argument("--seeds", type=int, default=10)
    a = ap.parse_args()

    # 1. One trial: the paper's example start (relative yaw 1.7 rad), the NMPC, seed 1.
    run = obsloc.run_trial(None, "nmpc", 1, relative_yaw=1.7)
    print("seed 1, nmpc: t_conv", run.metrics["t_conv"], "rmse_last5", run.metrics["rmse_last5"])
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 6))
    sd = np.sqrt(np.diagonal(run.covariance, axis1=1, axis2=2))
    for i, (ax, name) in enumerate(zip(axes, ["x_ij (m)", "y_ij (m)", "psi_ij (rad)"])):
        ax.plot(run.t, run.truth[:, i], "k", lw=1, label="truth")
        ax.plot(run.t, run.estimate[:, i], "C0", lw=1, label="estimate")
        ax.fill_between(run.t, run.estimate[:, i] - 2 * sd[:, i], run.estimate[:, i] + 2 * sd[:, i],
                        color="C0", alpha=0.2, lw=0, label="2 sigma")
        ax.set_ylabel(name)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t (s)")
    axes[-1].set_xlim(0, 15)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print("figure:", a.out)

    # 2. The Python controller against the NMPC (and the random baseline) on the same trials.
    cfg = obsloc.Config()
    names = ("nmpc", "greedy", "random")
    runs = {n: [] for n in names}
    for seed in range(1, a.seeds + 1):
        runs["nmpc"].append(obsloc.run_trial(cfg, "nmpc", seed).metrics)
        runs["greedy"].append(obsloc.run_trial(cfg, GreedyObservability(), seed).metrics)
        runs["random"].append(obsloc.run_trial(cfg, "random", seed).metrics)
    fmt = lambda t: "never" if t is None else f"{t:.2f}"
    print("slowest axis' t_conv (s)\nseed " + "".join(f"{n:>8}" for n in names))
    for k in range(a.seeds):
        print(f"{k + 1:4d} " + "".join(f"{fmt(slowest(runs[n][k])):>8}" for n in names))
    for n in names:
        ts = [slowest(m) for m in runs[n] if slowest(m) is not None]
        pos = np.sqrt(np.mean([[m["rmse_last5"]["x"] ** 2, m["rmse_last5"]["y"] ** 2] for m in runs[n]]))
        yaw = np.sqrt(np.mean([m["rmse_last5"]["psi"] ** 2 for m in runs[n]]))
        print(f"{n}: converged {len(ts)}/{a.seeds}, t_conv mean {np.mean(ts):.2f} s, max {max(ts):.2f} s; "
              f"RMSE over the last 5 s: position {pos:.3f} m, yaw {yaw:.4f} rad")
    sooner = sum(1 for tn, tg in zip(map(slowest, runs["nmpc"]), map(slowest, runs["greedy"]))
                 if tn is not None and (tg is None or tn < tg))
    print(f"the NMPC converged sooner than the Python controller in {sooner} of {a.seeds} paired trials")


if __name__ == "__main__":
    main()
