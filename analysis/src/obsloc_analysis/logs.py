"""Reading obsloc LCM event logs and campaign directories.

A log is whatever ``obsloc sim --log``, a campaign or ``lcm-logger`` (live run) wrote. Every
channel the analysis needs is decoded into arrays (:class:`Series`); the others are only
counted. Nothing is assumed to be present: a live recording may lack ``TRIAL_META`` and
``GROUND_TRUTH``, a random-baseline log has no solver data. What is missing is left to the
figure code to report.

A log cut in the middle is read up to the break with a :class:`LogTruncatedWarning`;
an unreadable file raises :class:`LogError` naming the file.
"""

from __future__ import annotations

import csv
import importlib
import json
import os
import struct
import sys
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
import yaml


def _repo_root() -> Optional[Path]:
    """The obsloc checkout this package runs from (an editable install: analysis/src/...),
    or None for an installed copy."""
    root = Path(__file__).resolve().parents[3]
    return root if (root / "analysis" / "pyproject.toml").is_file() else None


REPO_ROOT = _repo_root()
LCM_SYNC = b"\xed\xa1\xda\x01"


class LogError(RuntimeError):
    """An input that cannot be read (the message names the file)."""


class LogTruncatedWarning(UserWarning):
    """A log ended in the middle of an event, or had unreadable stretches."""


class LogContentWarning(UserWarning):
    """A log's content is odd (undecodable messages, duplicated times, ...)."""


def build_dir() -> Optional[Path]:
    """$OBSLOC_BUILD_DIR, else the checkout's build/ (None for an installed copy)."""
    env = os.environ.get("OBSLOC_BUILD_DIR")
    if env:
        return Path(env)
    return REPO_ROOT / "build" if REPO_ROOT is not None else None


def lcmtypes_dir() -> Optional[Path]:
    """Where the generated ``obsloc`` LCM Python package is: $OBSLOC_LCMTYPES_PYTHON, else
    BUILD/lcmtypes/python (BUILD: $OBSLOC_BUILD_DIR or the checkout's build/)."""
    env = os.environ.get("OBSLOC_LCMTYPES_PYTHON")
    if env:
        return Path(env)
    build = build_dir()
    return build / "lcmtypes" / "python" if build is not None else None


_TYPES = None


def types():
    """The generated ``obsloc`` LCM Python package (imported once)."""
    global _TYPES
    if _TYPES is None:
        path = lcmtypes_dir()
        if path is None:
            raise LogError(
                "generated LCM Python types: this obsloc_analysis is not installed from an obsloc "
                "checkout, so there is no default build/; set OBSLOC_LCMTYPES_PYTHON to the "
                "build's lcmtypes/python")
        if not (path / "obsloc" / "__init__.py").is_file():
            raise LogError(
                f"{path}: generated LCM Python types not found (no obsloc/__init__.py); build "
                "the project (tools/scripts/setup.sh) or set OBSLOC_LCMTYPES_PYTHON to the "
                "build's lcmtypes/python")
        if str(path) not in sys.path:
            sys.path.insert(0, str(path))
        try:
            _TYPES = importlib.import_module("obsloc")
            importlib.import_module("obsloc.trial_meta_t")
        except ImportError as e:
            raise LogError(
                f"{path}: generated LCM Python types not found ({e}); build the project "
                "or set OBSLOC_LCMTYPES_PYTHON") from e
    return _TYPES


# ---------------------------------------------------------------------------------------
# The event-log format, read here rather than with lcm.EventLog: LCM's reader skips a bad
# sync word silently, stops at an impossible length without saying where, and trusts the
# claimed data length (a header claiming 2 GB crashes the interpreter). This one checks
# every header against the file, reports each damaged stretch and resumes at the next
# plausible event (the same rules as the C++ reader, core/io/src/event_log.cpp).

_HEADER = struct.Struct(">4sqqii")  # sync, event number, timestamp, channel len, data len
MAX_CHANNEL = 1000
MAX_DATA = 16 * 1024 * 1024  # most data an event may hold (obsloc's messages are a few KB)
WINDOW = 1 << 20             # bytes read at a time: a log is never mapped or loaded whole


@dataclass
class Event:
    index: int        # 1-based among the whole events read
    offset: int       # byte offset of the sync word
    eventnum: int
    timestamp: int
    channel: str
    data: bytes


@dataclass
class Damage:
    offset: int         # first byte not part of a whole event
    events_before: int  # whole events read before it
    skipped: int        # bytes skipped
    at_end: bool        # nothing readable after it: the log is truncated there
    what: str


class _Window:
    """A file read as a stream: the bytes at any position through a window of WINDOW bytes,
    so that a log takes the same memory whatever its size."""

    def __init__(self, f, size: int):
        self.f, self.size = f, size
        self.at, self.buf = 0, b""

    def get(self, pos: int, n: int) -> bytes:
        """The file's bytes [pos, pos + n), fewer at its end."""
        if pos < self.at or pos + n > self.at + len(self.buf):
            if n > WINDOW:  # an event's data larger than the window: read it directly
                self.f.seek(pos)
                return self.f.read(n)
            self.f.seek(pos)
            self.at, self.buf = pos, self.f.read(WINDOW)
        return self.buf[pos - self.at:pos - self.at + n]

    def find(self, sub: bytes, pos: int) -> int:
        """The offset of the first ``sub`` at or after pos, -1 if none."""
        while pos + len(sub) <= self.size:
            if pos < self.at or pos + len(sub) > self.at + len(self.buf):
                self.f.seek(pos)
                self.at, self.buf = pos, self.f.read(WINDOW)
            i = self.buf.find(sub, pos - self.at)
            if i >= 0:
                return self.at + i
            end = self.at + len(self.buf)
            if end >= self.size:
                return -1
            pos = end - len(sub) + 1  # a match across the window's edge
            self.f.seek(pos)
            self.at, self.buf = pos, self.f.read(WINDOW)
        return -1


def _check_header(win: _Window, pos: int):
    """(problem or "", cut): why the event header at pos is unusable; cut: the file ends
    inside the event."""
    left = win.size - pos
    if left < _HEADER.size:
        head = win.get(pos, 4)
        cut = LCM_SYNC.startswith(head)
        return (f"event header cut off ({left} of {_HEADER.size} bytes)" if cut
                else "bad sync word"), cut
    sync, _, _, chlen, datalen = _HEADER.unpack(win.get(pos, _HEADER.size))
    if sync != LCM_SYNC:
        return f"bad sync word 0x{sync.hex()}", False
    if chlen <= 0 or chlen >= MAX_CHANNEL:
        return f"impossible channel-name length {chlen}", False
    if datalen < 0:
        return f"impossible data length {datalen}", False
    need = _HEADER.size + chlen + datalen
    if need > left:
        return f"event claims {need} bytes ({datalen} of data), the file has {left} from there", True
    if datalen > MAX_DATA:
        return (f"data length {datalen} above the {MAX_DATA >> 20} MiB an event may hold here "
                "(obsloc's messages are a few KB)"), False
    ch = win.get(pos + _HEADER.size, chlen)
    if not (ch.isascii() and ch.decode("ascii").isprintable()):
        return "channel name is not printable text", False
    return "", False


def read_events(path: Path, damage: List[Damage]):
    """Yields the whole events of an LCM event log, read as a stream (memory independent of
    the file's size); damaged stretches are skipped to the next plausible event header and
    appended to ``damage``."""
    with open(path, "rb", buffering=0) as f:
        size = os.fstat(f.fileno()).st_size
        win = _Window(f, size)
        pos, n = 0, 0
        while pos < size:
            why, cut = _check_header(win, pos)
            if why:
                good = -1
                cand = win.find(LCM_SYNC, pos + 1)
                while cand >= 0:
                    if not _check_header(win, cand)[0]:
                        good = cand
                        break
                    cand = win.find(LCM_SYNC, cand + 1)
                at_end = good < 0
                if at_end and cut:
                    why = "the last event is cut off: " + why
                damage.append(Damage(pos, n, (size if at_end else good) - pos, at_end, why))
                if at_end:
                    return
                pos = good
            _, eventnum, timestamp, chlen, datalen = _HEADER.unpack(win.get(pos, _HEADER.size))
            start = pos + _HEADER.size
            channel = win.get(start, chlen).decode("ascii")
            data = win.get(start + chlen, datalen)
            if len(data) != datalen:
                raise OSError(0, f"read error at byte {start + chlen} (the file shrank)")
            n += 1
            yield Event(n, pos, eventnum, timestamp, channel, data)
            pos = start + chlen + datalen


# ---------------------------------------------------------------------------------------
# Channel decoding: channel -> (type name, column names, row extractor)

def _row_truth(m):
    return (m.utime, m.x, m.y, m.psi, *m.pose_i, *m.pose_j)


def _row_estimate(m):
    p = m.covariance
    return (m.utime, m.x, m.y, m.psi, *p[0], *p[1], *p[2], float(m.range_used),
            float(m.range_gated), m.innovation, m.nis, m.hypotheses)


def _row_command(m):
    return (m.utime, m.vi[0], m.vi[1], m.ri, m.vj[0], m.vj[1], m.rj)


def _row_status(m):
    return (m.utime, m.solve_ms, m.iterations, m.cost, m.cost_observability, m.f_O,
            float(m.fallback), m.solver_failures, m.max_violation_dynamics,
            m.max_violation_d_safe, m.max_violation_position)


def _row_reference(m):
    return (m.utime, m.x, m.y, m.weight)


def _row_odometry(m):
    return (m.utime, m.vx, m.vy, m.yaw_rate, m.height)


def _row_range(m):
    return (m.utime, m.range)


CHANNELS: Dict[str, Tuple[str, Tuple[str, ...], Callable]] = {
    "GROUND_TRUTH": ("ground_truth_t", (
        "x", "y", "psi", "xi", "yi", "yawi", "hi", "xj", "yj", "yawj", "hj"), _row_truth),
    "RELATIVE_ESTIMATE": ("relative_estimate_t", (
        "x", "y", "psi", "P00", "P01", "P02", "P10", "P11", "P12", "P20", "P21", "P22",
        "range_used", "range_gated", "innovation", "nis", "hypotheses"), _row_estimate),
    "VELOCITY_COMMAND": ("velocity_command_t", (
        "vix", "viy", "ri", "vjx", "vjy", "rj"), _row_command),
    "CONTROLLER_STATUS": ("controller_status_t", (
        "solve_ms", "iterations", "cost", "cost_observability", "f_O", "fallback",
        "solver_failures", "max_violation_dynamics", "max_violation_d_safe",
        "max_violation_position"), _row_status),
    "FORMATION_REFERENCE": ("formation_reference_t", ("x", "y", "weight"), _row_reference),
    "ODOMETRY_I": ("odometry_t", ("vx", "vy", "yaw_rate", "height"), _row_odometry),
    "ODOMETRY_J": ("odometry_t", ("vx", "vy", "yaw_rate", "height"), _row_odometry),
    "RANGE": ("range_t", ("range",), _row_range),
}
# Decoded by default; ODOMETRY_* and RANGE are only counted unless asked for.
DEFAULT_DECODE = ("TRIAL_META", "GROUND_TRUTH", "RELATIVE_ESTIMATE", "VELOCITY_COMMAND",
                  "CONTROLLER_STATUS", "FORMATION_REFERENCE")


class Series:
    """One channel as arrays: ``utime`` (int64, sorted) and one float array per field."""

    def __init__(self, utime: np.ndarray, columns: Dict[str, np.ndarray]):
        self.utime = utime
        self.columns = columns

    def __len__(self) -> int:
        return len(self.utime)

    def __getattr__(self, name: str) -> np.ndarray:
        columns = self.__dict__.get("columns", {})
        if name in columns:
            return columns[name]
        raise AttributeError(name)

    def cov(self) -> np.ndarray:
        """(n, 3, 3) covariance of a RELATIVE_ESTIMATE series."""
        c = self.columns
        return np.stack([c[f"P{r}{k}"] for r in range(3) for k in range(3)],
                        axis=1).reshape(-1, 3, 3)

    def upto(self, n: int) -> "Series":
        return Series(self.utime[:n], {k: v[:n] for k, v in self.columns.items()})


@dataclass
class TrialLog:
    path: Path
    n_events: int = 0
    truncated: bool = False                        # cut, or with a corrupt stretch skipped
    damage: List["Damage"] = field(default_factory=list)
    counts: Counter = field(default_factory=Counter)
    series: Dict[str, Series] = field(default_factory=dict)
    meta: Optional[Dict[str, Any]] = None          # TRIAL_META fields
    config: Dict[str, Any] = field(default_factory=dict)  # parsed meta config_yaml
    controller: str = "unknown"
    scenario: Optional[str] = None
    trial: Optional[int] = None
    seed: Optional[int] = None
    terminations: Counter = field(default_factory=Counter)
    utime0: int = 0
    dt: Optional[float] = None
    cache: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    # -- conveniences -------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.path.name

    def has(self, channel: str) -> bool:
        return channel in self.series and len(self.series[channel]) > 0

    def get(self, channel: str) -> Optional[Series]:
        return self.series.get(channel) if self.has(channel) else None

    def cfg(self, dotted: str, default=None):
        node: Any = self.config
        for part in dotted.split("."):
            if not isinstance(node, dict) or part not in node:
                return default
            node = node[part]
        return node

    def times(self, utime: np.ndarray) -> np.ndarray:
        """Seconds since the start of the trial.

        On a simulation's step grid (utime = llround(k dt 1e6)) this is k * dt, the very
        doubles the C++ metrics use; otherwise (live logs) (utime - utime0) / 1e6.
        """
        rel = np.asarray(utime, dtype=np.int64) - self.utime0
        if self.dt and self.dt > 0 and len(rel):
            step = np.rint(rel / (self.dt * 1e6))
            if np.array_equal(np.rint(step * self.dt * 1e6).astype(np.int64), rel):
                return step * self.dt
        return rel * 1e-6

    def label(self) -> str:
        k = f" trial {self.trial}" if self.trial is not None and self.trial >= 0 else ""
        return f"{self.controller}{k}"


def _config_from_yaml(text: str, path: Path) -> Dict[str, Any]:
    try:
        cfg = yaml.safe_load(text) if text.strip() else {}
        return cfg if isinstance(cfg, dict) else {}
    except yaml.YAMLError as e:
        msg = " ".join(str(e).split())
        warnings.warn(LogContentWarning(f"{path}: TRIAL_META config_yaml is not valid YAML "
                                        f"({msg}); default metric parameters used"))
        return {}


def read_log(path, decode: Sequence[str] = DEFAULT_DECODE) -> TrialLog:
    """Reads one LCM event log. Raises LogError if nothing can be read from it."""
    path = Path(path)
    if not path.exists():
        raise LogError(f"{path}: no such file")
    if not path.is_file():
        raise LogError(f"{path}: not a regular file")
    size = path.stat().st_size
    if size == 0:
        raise LogError(f"{path}: empty file, not an LCM event log")
    try:
        with open(path, "rb") as f:
            magic = f.read(4)
    except OSError as e:
        raise LogError(f"{path}: cannot read ({e.strerror})") from e
    if magic != LCM_SYNC:
        raise LogError(f"{path}: not an LCM event log (no LCM sync word at the start)")
    t = types()
    decoders = {ch: getattr(t, CHANNELS[ch][0]) for ch in decode if ch in CHANNELS}

    out = TrialLog(path=path)
    rows: Dict[str, list] = {ch: [] for ch in decoders}
    bad: Counter = Counter()
    first_bad: Dict[str, Event] = {}
    damage: List[Damage] = []
    last_eventnum = None
    missing_events = 0
    try:
        for ev in read_events(path, damage):
            out.n_events += 1
            if last_eventnum is not None and ev.eventnum > last_eventnum + 1:
                missing_events += ev.eventnum - last_eventnum - 1
            last_eventnum = ev.eventnum
            ch = ev.channel
            out.counts[ch] += 1
            if ch == "TRIAL_META" and "TRIAL_META" in decode:
                try:
                    m = t.trial_meta_t.decode(ev.data)
                except Exception:  # noqa: BLE001
                    bad[ch] += 1
                    first_bad.setdefault(ch, ev)
                    continue
                if out.meta is None:
                    out.meta = dict(utime=m.utime, controller=m.controller, seed=m.seed,
                                    trial=m.trial, scenario=m.scenario,
                                    obsloc_version=m.obsloc_version, config_yaml=m.config_yaml)
                continue
            dec = decoders.get(ch)
            if dec is None:
                continue
            try:
                m = dec.decode(ev.data)
            except Exception:  # noqa: BLE001 - wrong fingerprint, short buffer
                bad[ch] += 1
                first_bad.setdefault(ch, ev)
                continue
            rows[ch].append(CHANNELS[ch][2](m))
            if ch == "CONTROLLER_STATUS":
                out.terminations[m.termination] += 1
                if out.controller == "unknown" and m.controller:
                    out.controller = m.controller
    except OSError as e:
        raise LogError(f"{path}: cannot read ({e.strerror})") from e

    if out.n_events == 0:
        what = f" ({damage[0].what})" if damage else ""
        raise LogError(f"{path}: no complete LCM event in {size} bytes{what} "
                       "(truncated or not an LCM event log)")
    out.damage = damage
    for d in damage:
        out.truncated = True
        if d.at_end:
            warnings.warn(LogTruncatedWarning(
                f"{path}: truncated log, read {out.n_events} events up to byte {d.offset} of "
                f"{size} ({d.what}); the rest is ignored"))
        else:
            warnings.warn(LogTruncatedWarning(
                f"{path}: corrupt stretch at byte {d.offset}, after {d.events_before} events "
                f"({d.what}): skipped {d.skipped} bytes to the next event"))
    if missing_events and not damage:
        out.truncated = True
        warnings.warn(LogTruncatedWarning(
            f"{path}: {missing_events} events missing (gaps in the event numbers: a corrupt "
            "stretch was skipped)"))
    for ch, n in bad.items():
        e = first_bad[ch]
        warnings.warn(LogContentWarning(
            f"{path}: {n} {ch} message(s) could not be decoded (type mismatch?) and were skipped "
            f"(the first: event {e.index} at byte {e.offset})"))

    for ch, rs in rows.items():
        cols = CHANNELS[ch][1]
        if not rs:
            continue
        a = np.array(rs, dtype=float)
        utime = np.array([r[0] for r in rs], dtype=np.int64)
        order = np.argsort(utime, kind="stable")
        if not np.all(order == np.arange(len(order))):
            warnings.warn(LogContentWarning(f"{path}: {ch} messages out of time order; sorted"))
            utime, a = utime[order], a[order]
        out.series[ch] = Series(utime, {c: a[:, i + 1] for i, c in enumerate(cols)})

    if out.meta is not None:
        m = out.meta
        out.controller = m["controller"] or out.controller
        out.scenario = m["scenario"] or None
        out.trial = m["trial"]
        out.seed = m["seed"] & 0xFFFFFFFFFFFFFFFF  # uint64 seed carried in an int64 field
        out.config = _config_from_yaml(m["config_yaml"], path)
        out.utime0 = int(m["utime"])
    else:
        firsts = [s.utime[0] for s in out.series.values() if len(s)]
        out.utime0 = int(min(firsts)) if firsts else 0
    if out.scenario is None and out.has("FORMATION_REFERENCE"):
        out.scenario = "formation"
    dt = out.cfg("trial.dt")
    if isinstance(dt, (int, float)) and dt > 0:
        out.dt = float(dt)
    return out


# ---------------------------------------------------------------------------------------
# Inputs: a campaign directory, a single log, or a directory of logs

@dataclass
class Dataset:
    path: Path
    kind: str                                   # "campaign", "log", "logdir"
    trials: Dict[str, List[TrialLog]] = field(default_factory=dict)  # controller -> trials
    summary: Optional[List[Dict[str, str]]] = None   # summary.csv rows
    campaign: Optional[Dict[str, Any]] = None        # campaign.json
    results: Dict[Tuple[str, int], Dict[str, Any]] = field(default_factory=dict)
    unreadable: List[str] = field(default_factory=list)  # LogError messages

    @property
    def controllers(self) -> List[str]:
        return list(self.trials)

    def all_trials(self) -> List[TrialLog]:
        return [t for ts in self.trials.values() for t in ts]


def is_campaign_dir(path: Path) -> bool:
    return path.is_dir() and ((path / "logs").is_dir() or (path / "summary.csv").is_file()
                              or (path / "campaign.json").is_file())


def _read_json(path: Path) -> Optional[Dict[str, Any]]:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        warnings.warn(LogContentWarning(f"{path}: cannot read ({e}); ignored"))
        return None


def read_summary_csv(path: Path) -> List[Dict[str, str]]:
    """summary.csv rows as dicts of cells. A row with fewer or more cells than the header (a
    truncated file, a damaged line) is left out with a LogContentWarning naming the line;
    a cell that is not a number where numbers are expected is kept (the check then reports
    it as a mismatch)."""
    rows: List[Dict[str, str]] = []
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if not header:
            warnings.warn(LogContentWarning(f"{path}: empty file (no header); ignored"))
            return rows
        for cells in reader:
            if not cells:
                continue
            if len(cells) != len(header):
                warnings.warn(LogContentWarning(
                    f"{path}:{reader.line_num}: {len(cells)} cells, the header has "
                    f"{len(header)} (truncated or damaged line); row ignored"))
                continue
            rows.append(dict(zip(header, cells)))
    return rows


def _trial_index(p: Path) -> int:
    stem = p.stem
    try:
        return int(stem.rsplit("-", 1)[-1])
    except ValueError:
        return -1


def _sorted_trials(trials: List[TrialLog]) -> List[TrialLog]:
    return sorted(trials, key=lambda t: (t.trial if t.trial is not None else 10**9, str(t.path)))


_CATEGORIES = {"LogTruncatedWarning": LogTruncatedWarning, "LogContentWarning": LogContentWarning}


def _read_job(path: Path, decode: Sequence[str]):
    """Worker: (TrialLog or None, LogError text or None, [(category, message)])."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            t, err = read_log(path, decode), None
        except LogError as e:
            t, err = None, str(e)
    return t, err, [(w.category.__name__, str(w.message)) for w in caught]


def _read_many(files: List[Path], decode: Sequence[str], jobs: Optional[int]):
    """Reads logs, in worker processes when there are many; warnings re-raised here in
    file order."""
    n = jobs if jobs is not None else (os.cpu_count() or 1)
    n = max(1, min(n, len(files)))
    if n == 1 or len(files) < 4:
        results = [_read_job(f, decode) for f in files]
    else:
        from concurrent.futures import ProcessPoolExecutor
        try:
            with ProcessPoolExecutor(max_workers=n) as pool:
                results = list(pool.map(_read_job, files, [decode] * len(files)))
        except (OSError, RuntimeError):  # no process pool here: read them in turn
            results = [_read_job(f, decode) for f in files]
    for _, _, ws in results:
        for cat, msg in ws:
            warnings.warn(_CATEGORIES.get(cat, LogContentWarning)(msg))
    return results


def load(path, decode: Sequence[str] = DEFAULT_DECODE, jobs: Optional[int] = None) -> Dataset:
    """Loads a campaign directory, a single log, or a directory holding logs.

    Raises LogError for a single unreadable log or a directory with no readable log;
    in a directory, unreadable logs are listed in ``Dataset.unreadable`` (with a warning).
    """
    path = Path(path)
    if not path.exists():
        raise LogError(f"{path}: no such file or directory")
    if path.is_file():
        t = read_log(path, decode)
        return Dataset(path=path, kind="log", trials={t.controller: [t]})

    ds = Dataset(path=path, kind="campaign" if is_campaign_dir(path) else "logdir")
    files: List[Path] = []
    if ds.kind == "campaign":
        if (path / "campaign.json").is_file():
            ds.campaign = _read_json(path / "campaign.json")
        if (path / "summary.csv").is_file():
            try:
                ds.summary = read_summary_csv(path / "summary.csv")
            except (OSError, csv.Error) as e:
                warnings.warn(LogContentWarning(f"{path / 'summary.csv'}: cannot read ({e})"))
        for rf in sorted((path / "results").glob("*/*.json")):
            r = _read_json(rf)
            if r is not None:
                ds.results[(rf.parent.name, _trial_index(rf))] = r
        files = sorted((path / "logs").glob("*/*.lcmlog"))
        if not files:
            raise LogError(f"{path}: campaign directory without logs (no logs/*/*.lcmlog)")
    else:
        for p in sorted(path.iterdir()):
            if p.is_file():
                try:
                    with open(p, "rb") as f:
                        if f.read(4) == LCM_SYNC:
                            files.append(p)
                except OSError:
                    continue
        if not files:
            raise LogError(f"{path}: neither a campaign directory nor a directory of LCM logs")

    types()  # missing generated types: one error, not one per log
    by_ctrl: Dict[str, List[TrialLog]] = {}
    for f, (t, err, _) in zip(files, _read_many(files, decode, jobs)):
        if t is None:
            ds.unreadable.append(err)
            warnings.warn(LogContentWarning(f"{err}; skipped"))
            continue
        if ds.kind == "campaign":
            if t.controller == "unknown":
                t.controller = f.parent.name
            if t.trial is None:
                t.trial = _trial_index(f)
        by_ctrl.setdefault(t.controller, []).append(t)
    if not by_ctrl:
        raise LogError(f"{path}: no readable log ({len(ds.unreadable)} unreadable)")

    order: List[str] = []
    if ds.campaign and isinstance(ds.campaign.get("controllers"), list):
        order = [c for c in ds.campaign["controllers"] if c in by_ctrl]
    order += sorted(c for c in by_ctrl if c not in order)
    ds.trials = {c: _sorted_trials(by_ctrl[c]) for c in order}
    return ds
