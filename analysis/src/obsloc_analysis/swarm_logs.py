"""Reading swarm logs (``sim.robots`` M > 2) and swarm campaign directories.

A swarm log (lcmtypes/README.md) holds TRIAL_META, then per step SWARM_COMMAND,
ODOMETRY_I / ODOMETRY_J / ODOMETRY_J2.., RANGE (any pair), SWARM_GROUND_TRUTH (every
robot's world pose and every follower's relative truth in robot 0's frame) and
SWARM_ESTIMATE (robot 0's estimate and covariance of every follower). :func:`read_swarm_log`
decodes the truth, the estimates and the ranges into arrays (:class:`SwarmLog`);
:meth:`SwarmLog.follower` pairs one follower's estimate, covariance and truth by utime.

A swarm log is read whole or not at all: a log cut in the middle, with a corrupt stretch,
a message that does not decode or arrays that disagree with the number of robots raises
:class:`~obsloc_analysis.logs.LogError` naming the file (and the byte or event). The pair
reader (logs.read_log) instead reads a damaged two-robot log up to the break.

:func:`input_kind` tells a swarm input from a two-robot one by the first events of its
logs, so that ``obsloc-plot`` sends each to its own code.
"""

from __future__ import annotations

import json
import os
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .logs import (LCM_SYNC, Damage, LogContentWarning, LogError, _config_from_yaml,
                   is_campaign_dir, read_events, read_summary_csv, types)

# Channels only a swarm log has, and channels only a two-robot log has.
SWARM_CHANNELS = frozenset({"SWARM_ESTIMATE", "SWARM_GROUND_TRUTH", "SWARM_COMMAND"}
                           | {f"ODOMETRY_J{k}" for k in range(2, 8)})
PAIR_CHANNELS = frozenset({"RELATIVE_ESTIMATE", "GROUND_TRUTH", "VELOCITY_COMMAND",
                           "CONTROLLER_STATUS", "FORMATION_REFERENCE"})
_DECODED = {"TRIAL_META": "trial_meta_t", "SWARM_ESTIMATE": "swarm_estimate_t",
            "SWARM_GROUND_TRUTH": "swarm_truth_t", "RANGE": "range_t"}


def _step_times(utime: np.ndarray, utime0: int, dt: Optional[float]) -> np.ndarray:
    """Seconds since the start: k * dt on a simulation's step grid (the doubles the C++
    metrics use), else (utime - utime0) / 1e6 (as logs.TrialLog.times)."""
    rel = np.asarray(utime, dtype=np.int64) - utime0
    if dt and dt > 0 and len(rel):
        step = np.rint(rel / (dt * 1e6))
        if np.array_equal(np.rint(step * dt * 1e6).astype(np.int64), rel):
            return step * dt
    return rel * 1e-6


@dataclass
class FollowerSeries:
    """One follower's estimate and truth, paired at their common utimes."""
    robot: int
    utime: np.ndarray        # int64
    t: np.ndarray            # s since the start
    est: np.ndarray          # (n, 3): x, y (m), psi (rad) in robot 0's frame
    cov: np.ndarray          # (n, 3, 3)
    truth: Optional[np.ndarray]  # (n, 3), None without SWARM_GROUND_TRUTH
    err: Optional[np.ndarray]    # (n, 3): estimate - truth, yaw wrapped
    hypotheses: np.ndarray   # (n,) int
    joined: np.ndarray       # (n,) bool

    def sigma(self) -> np.ndarray:
        """(n, 3) standard deviations of x, y, psi (negative variances clipped to 0)."""
        return np.sqrt(np.clip(np.stack([self.cov[:, i, i] for i in range(3)], axis=1),
                               0.0, None))


@dataclass
class SwarmLog:
    path: Path
    n_events: int = 0
    counts: Counter = field(default_factory=Counter)
    meta: Optional[Dict[str, Any]] = None
    config: Dict[str, Any] = field(default_factory=dict)
    controller: str = "unknown"
    scenario: Optional[str] = None
    trial: Optional[int] = None
    seed: Optional[int] = None
    utime0: int = 0
    dt: Optional[float] = None
    robots: int = 0                      # M
    estimator: str = "unknown"           # "joint" or "star"
    range_pairs: str = "unknown"         # "all" or "star"
    followers: Tuple[int, ...] = ()      # follower ids, 1..M-1
    # SWARM_GROUND_TRUTH
    truth_utime: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    pose: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 4)))       # (n, M, 4)
    truth_rel: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))  # (n, M-1, 3)
    # SWARM_ESTIMATE
    est_utime: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    est: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))        # (n, M-1, 3)
    cov: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3, 3)))     # (n, M-1, 3, 3)
    hypotheses: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), np.int64))
    joined: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), bool))
    # RANGE
    range_utime: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    range_pair: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    range_value: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cache: Dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def has_truth(self) -> bool:
        return len(self.truth_utime) > 0

    def cfg(self, dotted: str, default=None):
        node: Any = self.config
        for part in dotted.split("."):
            if not isinstance(node, dict) or part not in node:
                return default
            node = node[part]
        return node

    def times(self, utime: np.ndarray) -> np.ndarray:
        return _step_times(utime, self.utime0, self.dt)

    @property
    def setup(self) -> Tuple[str, str, str, int]:
        """(controller, estimator, range_pairs, robots): what groups trials in a campaign."""
        return (self.controller, self.estimator, self.range_pairs, self.robots)

    def follower(self, k: int) -> FollowerSeries:
        """Follower k's estimate, covariance and truth at their common utimes (computed
        once)."""
        key = f"follower{k}"
        if key not in self.cache:
            self.cache[key] = self._follower(k)
        return self.cache[key]

    def _follower(self, k: int) -> FollowerSeries:
        from .metrics import wrap_angle
        if k not in self.followers:
            raise KeyError(f"{self.path}: no follower {k} (followers {list(self.followers)})")
        i = self.followers.index(k)
        if self.has_truth:
            _, ie, ig = np.intersect1d(self.est_utime, self.truth_utime, return_indices=True)
        else:
            ie, ig = np.arange(len(self.est_utime)), None
        est = self.est[ie, i]
        truth = err = None
        if ig is not None:
            truth = self.truth_rel[ig, i]
            err = est - truth
            err[:, 2] = wrap_angle(err[:, 2])
        u = self.est_utime[ie]
        return FollowerSeries(robot=k, utime=u, t=self.times(u), est=est, cov=self.cov[ie, i],
                              truth=truth, err=err, hypotheses=self.hypotheses[ie, i],
                              joined=self.joined[ie, i])

    def world_times(self) -> np.ndarray:
        return self.times(self.truth_utime)

    def label(self) -> str:
        k = f" trial {self.trial}" if self.trial is not None and self.trial >= 0 else ""
        return f"{self.estimator}{k}"


# ---------------------------------------------------------------------------------------
# One log

def _refuse_damage(path: Path, size: int, n_events: int, damage: List[Damage]) -> None:
    d = damage[0]
    if d.at_end:
        raise LogError(
            f"{path}: truncated swarm log: {n_events} whole events up to byte {d.offset} of "
            f"{size} ({d.what}); a swarm log is read whole or not at all, not plotted")
    raise LogError(
        f"{path}: corrupt swarm log: damaged stretch at byte {d.offset}, after "
        f"{d.events_before} events ({d.what}); a swarm log is read whole or not at all, "
        "not plotted")


def read_swarm_log(path) -> SwarmLog:
    """Reads one swarm LCM event log. Raises LogError (naming the file) for anything that
    is not a whole, consistent swarm log."""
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
    dec = {ch: getattr(t, ty) for ch, ty in _DECODED.items()}

    out = SwarmLog(path=path)
    damage: List[Damage] = []
    est_msgs, truth_msgs, ranges = [], [], []
    last_eventnum = None
    gap = None
    try:
        for ev in read_events(path, damage):
            out.n_events += 1
            if last_eventnum is not None and ev.eventnum > last_eventnum + 1 and gap is None:
                gap = (ev.eventnum - last_eventnum - 1, ev)
            last_eventnum = ev.eventnum
            if damage:
                break  # refused below
            ch = ev.channel
            out.counts[ch] += 1
            d = dec.get(ch)
            if ch == "SWARM_COMMAND" and out.controller == "unknown":
                d = t.swarm_command_t  # the controller of a log without TRIAL_META
            if d is None:
                continue
            try:
                m = d.decode(ev.data)
            except Exception as e:  # noqa: BLE001 - wrong fingerprint, short buffer
                raise LogError(
                    f"{path}: garbled swarm log: event {ev.index} at byte {ev.offset} on {ch} "
                    f"does not decode as {_DECODED.get(ch, 'swarm_command_t')} "
                    f"({type(e).__name__}); not "
                    "plotted") from None
            if ch == "TRIAL_META":
                if out.meta is None:
                    out.meta = dict(utime=m.utime, controller=m.controller, seed=m.seed,
                                    trial=m.trial, scenario=m.scenario,
                                    obsloc_version=m.obsloc_version, config_yaml=m.config_yaml)
            elif ch == "SWARM_ESTIMATE":
                est_msgs.append((ev, m))
            elif ch == "SWARM_GROUND_TRUTH":
                truth_msgs.append((ev, m))
            elif ch == "SWARM_COMMAND":
                out.controller = m.controller or "unknown"
            else:
                ranges.append((m.utime, m.from_robot, m.to_robot, m.range))
    except OSError as e:
        raise LogError(f"{path}: cannot read ({e.strerror})") from e
    if out.n_events == 0:
        what = f" ({damage[0].what})" if damage else ""
        raise LogError(f"{path}: no complete LCM event in {size} bytes{what} "
                       "(truncated or not an LCM event log)")
    if damage:
        _refuse_damage(path, size, out.n_events, damage)
    if gap is not None:
        raise LogError(
            f"{path}: corrupt swarm log: {gap[0]} events missing before event {gap[1].index} "
            f"at byte {gap[1].offset} (gap in the event numbers); not plotted")

    if out.meta is not None:
        m = out.meta
        out.controller = m["controller"] or out.controller
        out.scenario = m["scenario"] or None
        out.trial = m["trial"]
        out.seed = m["seed"] & 0xFFFFFFFFFFFFFFFF  # uint64 seed carried in an int64 field
        out.config = _config_from_yaml(m["config_yaml"], path)
        out.utime0 = int(m["utime"])
    dt = out.cfg("trial.dt")
    if isinstance(dt, (int, float)) and dt > 0:
        out.dt = float(dt)
    if not est_msgs:
        kinds = ", ".join(sorted(out.counts)) or "none"
        raise LogError(f"{path}: no SWARM_ESTIMATE message, not a swarm log "
                       f"(channels: {kinds})")
    _fill_estimates(out, est_msgs)
    _fill_truth(out, truth_msgs)
    cfg_m = out.cfg("sim.robots")
    if isinstance(cfg_m, int) and cfg_m != out.robots:
        raise LogError(f"{path}: inconsistent swarm log: TRIAL_META's sim.robots is {cfg_m}, "
                       f"the messages carry {out.robots} robots")
    if ranges:
        r = np.array(ranges, dtype=float)
        out.range_utime = r[:, 0].astype(np.int64)
        out.range_pair = r[:, 1:3].astype(np.int64)
        out.range_value = r[:, 3]
        bad = (out.range_pair[:, 0] < 0) | (out.range_pair[:, 1] >= out.robots) | \
              (out.range_pair[:, 0] >= out.range_pair[:, 1])
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise LogError(f"{path}: inconsistent swarm log: RANGE between robots "
                           f"{out.range_pair[i, 0]} and {out.range_pair[i, 1]} of "
                           f"{out.robots}")
    pairs = out.cfg("sim.range_pairs")
    if isinstance(pairs, str) and pairs:
        out.range_pairs = pairs
    elif len(out.range_pair):  # no configuration: what the ranges show
        out.range_pairs = "all" if np.any(out.range_pair[:, 0] > 0) else "star"
    if out.meta is None:
        firsts = [a[0] for a in (out.est_utime, out.truth_utime) if len(a)]
        out.utime0 = int(min(firsts))
    return out


def _first_event(msgs, bad) -> str:
    ev = msgs[int(np.flatnonzero(bad)[0])][0]
    return f"event {ev.index} at byte {ev.offset}"


def _fill_estimates(out: SwarmLog, msgs) -> None:
    path = out.path
    nf = np.array([m.followers for _, m in msgs])
    if np.any(nf != nf[0]) or nf[0] < 1:
        raise LogError(f"{path}: inconsistent swarm log: SWARM_ESTIMATE carries "
                       f"{sorted(set(nf.tolist()))} followers ({_first_event(msgs, nf != nf[0])})")
    F = int(nf[0])
    ids = [tuple(m.robot) for _, m in msgs]
    badid = np.array([i != ids[0] or len(i) != F or len(set(i)) != F or min(i, default=0) < 1
                      for i in ids])
    if badid.any():
        raise LogError(f"{path}: inconsistent swarm log: SWARM_ESTIMATE's follower ids "
                       f"change, repeat or are not 1..M-1 ({_first_event(msgs, badid)})")
    out.followers = tuple(int(k) for k in ids[0])
    out.robots = max(F + 1, max(out.followers) + 1)
    names = {m.estimator for _, m in msgs}
    out.estimator = names.pop() if len(names) == 1 else "/".join(sorted(names))
    out.est_utime = np.array([m.utime for _, m in msgs], dtype=np.int64)
    out.est = np.stack([np.array([m.x, m.y, m.psi], dtype=float).T for _, m in msgs])
    out.cov = np.array([m.covariance for _, m in msgs], dtype=float).reshape(len(msgs), F, 3, 3)
    out.hypotheses = np.array([m.hypotheses for _, m in msgs], dtype=np.int64)
    out.joined = np.array([m.joined for _, m in msgs], dtype=bool)
    out.est_utime, perm = _in_time_order(out, out.est_utime, "SWARM_ESTIMATE")
    if perm is not None:
        out.est, out.cov = out.est[perm], out.cov[perm]
        out.hypotheses, out.joined = out.hypotheses[perm], out.joined[perm]


def _fill_truth(out: SwarmLog, msgs) -> None:
    if not msgs:
        return
    path = out.path
    M = np.array([m.robots for _, m in msgs])
    F = np.array([m.followers for _, m in msgs])
    bad = (M != out.robots) | (F != out.robots - 1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise LogError(f"{path}: inconsistent swarm log: SWARM_GROUND_TRUTH carries {M[i]} "
                       f"robots and {F[i]} followers, SWARM_ESTIMATE {len(out.followers)} "
                       f"followers ({_first_event(msgs, bad)})")
    out.truth_utime = np.array([m.utime for _, m in msgs], dtype=np.int64)
    out.pose = np.array([m.pose for _, m in msgs], dtype=float)
    # truth index k-1 is follower k; reorder to the estimate's follower order
    rel = np.stack([np.array([m.x, m.y, m.psi], dtype=float).T for _, m in msgs])
    out.truth_rel = rel[:, [k - 1 for k in out.followers]]
    out.truth_utime, perm = _in_time_order(out, out.truth_utime, "SWARM_GROUND_TRUTH")
    if perm is not None:
        out.pose, out.truth_rel = out.pose[perm], out.truth_rel[perm]


def _in_time_order(out: SwarmLog, utime: np.ndarray, ch: str):
    order = np.argsort(utime, kind="stable")
    perm = None
    if not np.all(order == np.arange(len(order))):
        warnings.warn(LogContentWarning(f"{out.path}: {ch} messages out of time order; sorted"))
        utime, perm = utime[order], order
    if len(np.unique(utime)) != len(utime):
        warnings.warn(LogContentWarning(
            f"{out.path}: repeated utimes in {ch}; the first of each is used"))
    return utime, perm


# ---------------------------------------------------------------------------------------
# Which code an input is for

def is_swarm_log(path: Path, look: int = 64) -> Optional[bool]:
    """True for a swarm log, False for a two-robot log, None when the first `look` events
    do not tell (unreadable, damaged at the start, or only shared channels)."""
    try:
        with open(path, "rb") as f:
            if f.read(4) != LCM_SYNC:
                return None
        for i, ev in enumerate(read_events(Path(path), [])):
            if ev.channel in SWARM_CHANNELS:
                return True
            if ev.channel in PAIR_CHANNELS:
                return False
            if ev.channel == "TRIAL_META":
                m = _meta_robots(ev.data)
                if m is not None:
                    return m > 2
            if i + 1 >= look:
                break
    except (OSError, ValueError):
        return None
    return None


def _meta_robots(data: bytes) -> Optional[int]:
    try:
        import yaml
        m = types().trial_meta_t.decode(data)
        cfg = yaml.safe_load(m.config_yaml) if m.config_yaml.strip() else None
        r = cfg.get("sim", {}).get("robots") if isinstance(cfg, dict) else None
        return r if isinstance(r, int) else None
    except Exception:  # noqa: BLE001 - undecodable: cannot tell
        return None


def _input_logs(path: Path) -> List[Path]:
    if is_campaign_dir(path):
        return sorted((path / "logs").glob("*/*.lcmlog"))
    files = []
    for p in sorted(path.iterdir()):
        if p.is_file():
            try:
                with open(p, "rb") as f:
                    if f.read(4) == LCM_SYNC:
                        files.append(p)
            except OSError:
                continue
    return files


def input_kind(path) -> Tuple[str, List[Path], List[Path]]:
    """("swarm" | "pair" | "mixed", swarm logs, two-robot logs) of a log, a campaign
    directory or a directory of logs. An input that cannot be told is "pair": the pair
    code then says what is wrong with it, as before."""
    path = Path(path)
    try:
        if path.is_file():
            files = [path]
        elif path.is_dir():
            files = _input_logs(path)
        else:
            return "pair", [], []
    except OSError:
        return "pair", [], []
    swarm, pair = [], []
    for f in files:
        k = is_swarm_log(f)
        if k is True:
            swarm.append(f)
        elif k is False:
            pair.append(f)
    if swarm and pair:
        return "mixed", swarm, pair
    return ("swarm" if swarm else "pair"), swarm, pair


# ---------------------------------------------------------------------------------------
# A campaign directory, a single log or a directory of logs

@dataclass
class SwarmDataset:
    path: Path
    kind: str                                         # "campaign", "log", "logdir"
    trials: List[SwarmLog] = field(default_factory=list)
    summary: Optional[List[Dict[str, str]]] = None    # summary.csv rows
    campaign: Optional[Dict[str, Any]] = None         # campaign.json
    results: Dict[Tuple[str, int], Dict[str, Any]] = field(default_factory=dict)
    unreadable: List[str] = field(default_factory=list)

    def setups(self) -> Dict[Tuple[str, str, str, int], List[SwarmLog]]:
        """Trials grouped by (controller, estimator, range_pairs, robots), in trial order."""
        out: Dict[Tuple[str, str, str, int], List[SwarmLog]] = {}
        for t in self.trials:
            out.setdefault(t.setup, []).append(t)
        return out


def _read_json(path: Path) -> Optional[Dict[str, Any]]:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        warnings.warn(LogContentWarning(f"{path}: cannot read ({e}); ignored"))
        return None


def _trial_index(p: Path) -> int:
    try:
        return int(p.stem.rsplit("-", 1)[-1])
    except ValueError:
        return -1


_CATEGORIES = {"LogContentWarning": LogContentWarning}


def _read_job(path: Path):
    """Worker: (SwarmLog or None, LogError text or None, [(category, message)])."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            t, err = read_swarm_log(path), None
        except LogError as e:
            t, err = None, str(e)
    return t, err, [(w.category.__name__, str(w.message)) for w in caught]


def _read_many(files: List[Path], jobs: Optional[int]):
    n = jobs if jobs is not None else (os.cpu_count() or 1)
    n = max(1, min(n, len(files)))
    if n == 1 or len(files) < 4:
        results = [_read_job(f) for f in files]
    else:
        from concurrent.futures import ProcessPoolExecutor
        try:
            with ProcessPoolExecutor(max_workers=n) as pool:
                results = list(pool.map(_read_job, files))
        except (OSError, RuntimeError):
            results = [_read_job(f) for f in files]
    for _, _, ws in results:
        for cat, msg in ws:
            warnings.warn(_CATEGORIES.get(cat, LogContentWarning)(msg))
    return results


def load_swarm(path, files: Optional[Sequence[Path]] = None,
               jobs: Optional[int] = None) -> SwarmDataset:
    """Loads a swarm campaign directory, a single swarm log or a directory of swarm logs
    (`files`: the logs to read, default all of them). Raises LogError for a single
    unusable log or a directory with no readable one; in a directory, unreadable logs are
    listed in ``unreadable`` (with a warning)."""
    path = Path(path)
    if not path.exists():
        raise LogError(f"{path}: no such file or directory")
    if path.is_file():
        return SwarmDataset(path=path, kind="log", trials=[read_swarm_log(path)])
    ds = SwarmDataset(path=path, kind="campaign" if is_campaign_dir(path) else "logdir")
    if ds.kind == "campaign":
        if (path / "campaign.json").is_file():
            ds.campaign = _read_json(path / "campaign.json")
        if (path / "summary.csv").is_file():
            try:
                ds.summary = read_summary_csv(path / "summary.csv")
            except OSError as e:
                warnings.warn(LogContentWarning(f"{path / 'summary.csv'}: cannot read ({e})"))
        for rf in sorted((path / "results").glob("*/*.json")):
            r = _read_json(rf)
            if r is not None:
                ds.results[(rf.parent.name, _trial_index(rf))] = r
    files = list(files) if files is not None else _input_logs(path)
    if not files:
        raise LogError(f"{path}: no swarm log in the directory")
    types()  # missing generated types: one error, not one per log
    for f, (t, err, _) in zip(files, _read_many(files, jobs)):
        if t is None:
            ds.unreadable.append(err)
            warnings.warn(LogContentWarning(f"{err}; skipped"))
            continue
        if ds.kind == "campaign":
            if t.controller == "unknown":
                t.controller = f.parent.name
            if t.trial is None:
                t.trial = _trial_index(f)
        ds.trials.append(t)
    if not ds.trials:
        raise LogError(f"{path}: no readable swarm log ({len(ds.unreadable)} unreadable)")
    ds.trials.sort(key=lambda t: (t.setup, t.trial if t.trial is not None else 10**9,
                                  str(t.path)))
    return ds
