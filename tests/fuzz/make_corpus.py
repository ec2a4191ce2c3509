#!/usr/bin/env python3
"""Writes the fuzzers' seed corpus (tests/fuzz/corpus/<target>/) and dictionaries.

Seeds are small valid inputs: a few configuration overrides (the default configuration is
read from core/config/default.yaml by the runners), a few flight-CSV
files, one encoded message of each obsloc LCM type (with the Python types lcm-gen makes in
the build). Rerun after changing the formats and commit the result:
    .venv/bin/python tests/fuzz/make_corpus.py [BUILD_DIR]
"""
import pathlib
import re
import sys

root = pathlib.Path(__file__).resolve().parents[2]
build = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else root / "build")
sys.path.insert(0, str(build / "lcmtypes" / "python"))
import obsloc  # noqa: E402  (generated)

corpus = root / "tests" / "fuzz" / "corpus"


def write(target, name, data):
    d = corpus / target
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data if isinstance(data, bytes) else data.encode())


# --- fuzz_config ---------------------------------------------------------------------------
# The default configuration itself is a seed too, read from core/config/default.yaml where it is
# used (tests/test_fuzz_inputs.cpp, tools/scripts/fuzz.sh): no committed copy to keep in step.
default_yaml = (root / "core" / "config" / "default.yaml").read_text()
write("fuzz_config", "short-trial.yaml", "trial:\n  duration: 5.0\n  dt: 0.02\n")
write("fuzz_config", "flow-style.yaml", "estimator: {kind: single}\nnmpc: {horizon: 25, x_lower: [-5, -5, -10]}\n")
write("fuzz_config", "formation.yaml", "task:\n  scenario: formation\n  formation: [2.0, 0.5]\n  w_C: 1.0\n")
write("fuzz_config", "booleans.yaml", "ekf:\n  gating: true\n  gate_chi2: 6.63\n")
write("fuzz_config", "unknown-key.yaml", "sim:\n  no_such_key: 1\n")  # an error path

keys = sorted(set(re.findall(r"^\s*([a-zA-Z_][a-zA-Z0-9_]*):", default_yaml, re.M)))
with open(root / "tests" / "fuzz" / "fuzz_config.dict", "w") as f:
    f.write("# libFuzzer dictionary: the configuration's keys (made by make_corpus.py)\n")
    for k in keys:
        f.write(f'"{k}:"\n')
    for tok in ["true", "false", "bank", "single", "localize", "formation", ".nan", ".inf",
                "-.inf", "1e308", "[", "]", "{", "}", ": ", "- ", "&a", "*a", "!!str", "? ",
                "\\x0A  "]:
        f.write(f'"{tok}"\n')

# --- fuzz_flight_csv -----------------------------------------------------------------------
cols = "t,vix,viy,ri,hi,vjx,vjy,rj,hj,range"
truth = ",xi,yi,yawi,xj,yj,yawj"
write("fuzz_flight_csv", "minimal.csv", "t,vix,viy,vjx,vjy,range\n0,0,0,0,0,\n0.01,0.1,0,0,0.2,2.5\n")
write("fuzz_flight_csv", "full.csv",
      "# obsloc flight CSV (docs/flight-csv.md); from sim.lcm\n" + cols + "\n"
      "0,,,,,,,,,3.1\n0.01,0.5,-0.25,0.01,1,0.3,0.2,-0.02,1,3.05\n"
      "0.02,0.5,-0.25,0.01,1,0.3,0.2,-0.02,1,\n0.03,0.49,-0.24,0.01,1.1,0.31,0.21,-0.02,1,3.02\n")
write("fuzz_flight_csv", "truth.csv",
      cols + truth + "\n"
      "0,,,,1,,,,1,2.2,0,0,0,1.5,1.5,0.7\n"
      "0.01,1,0,0,1,0,1,0,1,2.21,0.01,0,0,1.5,1.51,0.7\n")
write("fuzz_flight_csv", "messy.csv",
      "# comment\r\n vjy , t,vix ,battery, viy,vjx,range\r\n\r\n0,1e-3,0,87,0,0,nan\r\n"
      "# mid comment\r\n0,1.5e-3,+2,86,-0,0,1E1\r\n")
# The swarm's format (M robots), read by the same target.
swarm_cols = ("t,vx_0,vy_0,r_0,h_0,vx_1,vy_1,r_1,h_1,vx_2,vy_2,r_2,h_2,range_0_1,range_0_2,range_1_2,"
              "x_0,y_0,yaw_0,z_0,x_1,y_1,yaw_1,z_1,x_2,y_2,yaw_2,z_2")
write("fuzz_flight_csv", "swarm.csv",
      "# obsloc swarm flight CSV (docs/flight-csv.md), 3 robots; from s.lcm\n" + swarm_cols + "\n"
      "0,,,,,,,,,,,,,,,,0.5,-1,2.5,1,2,1,-0.5,1,-1,1.5,1,1\n"
      "0.01,0.2,-0.1,0.01,1,0.3,0.1,-0.02,1,-0.2,0.4,0,1,2.1,,,0.5,-1,2.5,1,2,1,-0.5,1,-1,1.5,1,1\n"
      "0.02,0.2,-0.1,0.01,1,,,,,-0.2,0.4,0,1,,,1.9,0.51,-1,2.5,1,2,1,-0.5,1,-1,1.5,1,1\n")
write("fuzz_flight_csv", "swarm_messy.csv",
      "# hand-written\r\n range_2_3 , t,vx_0,vy_0,vx_1,vy_1,vx_2,vy_2,vx_3,vy_3,h_3,mocap\r\n\r\n"
      "4.5,0,0.1,0,,,0,0,1e-3,0,1.2,ok\r\n# mid comment\r\nnan,0.02,,0.5,1,1,,,0,0,,87\r\n")
with open(root / "tests" / "fuzz" / "fuzz_flight_csv.dict", "w") as f:
    f.write("# libFuzzer dictionary: flight-CSV column names and number forms (make_corpus.py)\n")
    for k in (cols + truth).split(","):
        f.write(f'"{k}"\n')
    for k in ["vx_0", "vy_0", "r_1", "h_1", "vx_2", "vy_7", "vx_8", "range_0_1", "range_1_2",
              "range_2_1", "x_0", "yaw_2", "z_1", "_"]:
        f.write(f'"{k}"\n')
    for tok in [",", "#", "\\x0D\\x0A", "nan", "inf", "-inf", "1e12", "1e-320", "+", "-0", "0x1p3"]:
        f.write(f'"{tok}"\n')

# --- fuzz_lcm_decode -----------------------------------------------------------------------
m = obsloc.controller_status_t()
m.utime, m.controller, m.solve_ms, m.iterations = 120000, "nmpc", 0.61, 1
m.cost, m.cost_observability, m.f_O, m.termination = 3.2, 1.1, 0.02, "NO_CONVERGENCE"
m.fallback, m.solver_failures = False, 0
m.max_violation_dynamics, m.max_violation_d_safe, m.max_violation_position = 1e-4, 0.0, 0.0
write("fuzz_lcm_decode", "controller_status_t", m.encode())

m = obsloc.formation_reference_t()
m.utime, m.x, m.y, m.weight = 120000, 2.0, 0.5, 1.0
write("fuzz_lcm_decode", "formation_reference_t", m.encode())

m = obsloc.ground_truth_t()
m.utime, m.x, m.y, m.psi = 120000, 1.2, -0.4, 1.7
m.pose_i, m.pose_j = [0.0, 0.0, 0.1, 1.0], [1.3, -0.3, 1.8, 1.0]
write("fuzz_lcm_decode", "ground_truth_t", m.encode())

m = obsloc.odometry_t()
m.utime, m.robot, m.vx, m.vy, m.yaw_rate, m.height = 120000, 1, 0.5, -0.25, 0.01, 1.0
write("fuzz_lcm_decode", "odometry_t", m.encode())

m = obsloc.range_t()
m.utime, m.from_robot, m.to_robot, m.range = 120000, 0, 1, 2.5
write("fuzz_lcm_decode", "range_t", m.encode())

m = obsloc.relative_estimate_t()
m.utime, m.x, m.y, m.psi = 120000, 1.1, -0.5, 1.6
m.covariance = [[0.2, 0.01, 0.0], [0.01, 0.3, 0.0], [0.0, 0.0, 0.05]]
m.range_used, m.range_gated, m.innovation, m.nis, m.hypotheses = True, False, 0.03, 0.4, 12
write("fuzz_lcm_decode", "relative_estimate_t", m.encode())

m = obsloc.trial_meta_t()
m.utime, m.controller, m.seed, m.trial, m.scenario = 0, "random", 6, -1, "localize"
m.obsloc_version, m.config_yaml = "0.1.0 (abc123)", "trial:\n  duration: 3\n"
write("fuzz_lcm_decode", "trial_meta_t", m.encode())

m = obsloc.velocity_command_t()
m.utime, m.vi, m.ri, m.vj, m.rj = 120000, [0.5, -0.25], 0.0, [0.3, 0.2], 0.0
write("fuzz_lcm_decode", "velocity_command_t", m.encode())

print(f"wrote {sum(1 for p in corpus.rglob('*') if p.is_file())} seed files under {corpus}")
