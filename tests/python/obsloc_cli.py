"""What the end-to-end pytest files share: where the build is, and running a command or the
obsloc CLI with its output captured (an AssertionError with its stderr if it fails)."""

import os
import pathlib
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("OBSLOC_BUILD_DIR") or ROOT / "build")
OBSLOC = BUILD / "bin" / "obsloc"


def command(*args, check=True, timeout=300, **kw):
    """Runs args (paths and numbers as text); check: a non-zero exit raises."""
    p = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=timeout,
                       **kw)
    if check and p.returncode != 0:
        raise AssertionError(f"{' '.join(map(str, args))} failed ({p.returncode}):\n{p.stderr}")
    return p


def run(*args, **kw):
    """`obsloc ARGS...`, as command()."""
    return command(OBSLOC, *args, **kw)
