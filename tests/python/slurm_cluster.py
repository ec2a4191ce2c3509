"""A private one-node Slurm cluster for a test (tests/slurm/one_node_slurm.sh): started in a
directory of the test's tmp_path, stopped whatever the test does. A cluster that does not start
is an error of the test (it fails with the script's output), never a skip."""

import contextlib
import os
import shlex
import subprocess

from obsloc_cli import ROOT

SCRIPT = ROOT / "tests" / "slurm" / "one_node_slurm.sh"


def read_env_file(path):
    """The variables of the script's env file: lines `export NAME=VALUE` (VALUE shell-quoted)."""
    env = {}
    for number, line in enumerate(path.read_text().splitlines(), 1):
        words = shlex.split(line)
        if not words:
            continue
        if len(words) != 2 or words[0] != "export" or "=" not in words[1]:
            raise RuntimeError(f"{path}:{number}: not `export NAME=VALUE`: {line!r}")
        name, value = words[1].split("=", 1)
        env[name] = value
    return env


@contextlib.contextmanager
def one_node_slurm(tmp_path, timeout=60):
    """Starts the cluster in tmp_path/slurm; yields the environment for the Slurm commands
    (os.environ without its SLURM_* variables, plus the env file's); stops it at the end."""
    state = tmp_path / "slurm"
    try:
        start = subprocess.run(["bash", str(SCRIPT), "start", str(state)], capture_output=True,
                               text=True, timeout=timeout)
        if start.returncode != 0:
            raise RuntimeError(f"{SCRIPT} start {state} failed ({start.returncode}):\n"
                               f"{start.stdout}{start.stderr}")
        env = {k: v for k, v in os.environ.items() if not k.startswith("SLURM_")}
        env.update(read_env_file(state / "env"))
        yield env
    finally:
        stop = subprocess.run(["bash", str(SCRIPT), "stop", str(state)], capture_output=True,
                              text=True, timeout=timeout)
        if stop.returncode != 0:
            raise RuntimeError(f"{SCRIPT} stop {state} failed ({stop.returncode}):\n"
                               f"{stop.stdout}{stop.stderr}")
