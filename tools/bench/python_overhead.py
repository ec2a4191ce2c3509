"""What the Python module costs against the CLI (docs/python.md).

1. The same trial as `obsloc sim --json` (a whole process) and as obsloc.run_trial (one call in
   an interpreter that has imported obsloc), interleaved, median of --runs each: wall time, the
   trial loop's own wall_s, and CPU time (the child's user + system time; the calling thread's
   for run_trial), which a machine shared with other jobs disturbs far less than wall time.
2. A controller written in Python: run_trial with a Python controller that returns a constant
   command, against the C++ random baseline (a few draws a second): the difference per step is
   what a Python command() costs (the GIL, two arrays in, one out).
3. Two trials in two threads against one (the GIL is released in run_trial).

  .venv/bin/python tools/bench/python_overhead.py [--build build] [--runs 7] [--controller nmpc]

The programs link tcmalloc, a plain python does not: tools/python/obsloc-python (the venv's
python with libtcmalloc_minimal.so.4 preloaded) gives the module the programs' allocator (the
script says which one it runs with).
"""
import argparse
import json
import pathlib
import resource
import statistics
import subprocess
import sys
import threading
import time


def tcmalloc_loaded():
    return "tcmalloc" in pathlib.Path("/proc/self/maps").read_text()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default="build", help="build directory (bin/obsloc, python/)")
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--controller", default="nmpc")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    build = pathlib.Path(a.build).resolve()
    sys.path.insert(0, str(build / "python"))
    import numpy as np
    import obsloc

    cli = [str(build / "bin" / "obsloc"), "sim", "--controller", a.controller, "--seed", str(a.seed), "--json"]
    print(f"obsloc {obsloc.__version__}; allocator in this python: "
          f"{'tcmalloc' if tcmalloc_loaded() else 'glibc malloc'}; {a.runs} runs each, interleaved")

    # 1. CLI process against run_trial.
    proc, call, proc_loop, call_loop, proc_cpu, call_cpu = [], [], [], [], [], []

    def child_cpu():
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        return r.ru_utime + r.ru_stime

    obsloc.run_trial(None, a.controller, a.seed)  # warm: pages, caches
    for _ in range(a.runs):
        c0, t0 = child_cpu(), time.perf_counter()
        out = subprocess.run(cli, capture_output=True, text=True, check=True).stdout
        proc.append(time.perf_counter() - t0)
        proc_cpu.append(child_cpu() - c0)
        proc_loop.append(json.loads(out)["wall_s"])
        c0, t0 = time.thread_time(), time.perf_counter()
        run = obsloc.run_trial(None, a.controller, a.seed)
        call.append(time.perf_counter() - t0)
        call_cpu.append(time.thread_time() - c0)
        call_loop.append(run.metrics["wall_s"])
    med = statistics.median
    print(f"1. {a.controller} seed {a.seed}: obsloc sim process {med(proc):.3f} s wall, {med(proc_cpu):.3f} s CPU "
          f"(loop {med(proc_loop):.3f} s); run_trial call {med(call):.3f} s wall, {med(call_cpu):.3f} s CPU "
          f"(loop {med(call_loop):.3f} s): call / process: wall {med(call) / med(proc):.3f}, "
          f"CPU {med(call_cpu) / med(proc_cpu):.3f}, loop {med(call_loop) / med(proc_loop):.3f}")

    # 2. A Python controller's cost per step.
    class Constant(obsloc.Controller):
        u = np.array([0.5, 0.0, 0.0, -0.5, 0.0, 0.0])

        def command(self, estimate, covariance, t):
            return self.u

    cfg = obsloc.Config()
    steps = cfg.steps
    py, cpp = [], []
    for _ in range(a.runs):
        t0 = time.perf_counter()
        obsloc.run_trial(cfg, Constant(), a.seed)
        py.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        obsloc.run_trial(cfg, "random", a.seed)
        cpp.append(time.perf_counter() - t0)
    per_step = (med(py) - med(cpp)) / steps * 1e6
    print(f"2. {steps} steps: Python controller trial {med(py) * 1e3:.1f} ms, C++ random {med(cpp) * 1e3:.1f} ms: "
          f"a Python command() costs {per_step:.2f} us a step")

    # 3. Two threads.
    def one():
        obsloc.run_trial(None, a.controller, a.seed)

    def two():
        threads = [threading.Thread(target=one) for _ in range(2)]
        for th in threads:
            th.start()
        for th in threads:
            th.join()

    t1, t2 = [], []
    for _ in range(max(3, a.runs // 2)):
        t0 = time.perf_counter()
        one()
        t1.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        two()
        t2.append(time.perf_counter() - t0)
    print(f"3. one trial {med(t1):.3f} s, two trials in two threads {med(t2):.3f} s: ratio {med(t2) / med(t1):.2f}")


if __name__ == "__main__":
    main()
