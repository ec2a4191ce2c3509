"""Command line: ``obsloc-plot DIR|LOG [--out FIGDIR] [--trial K]`` and
``obsloc-compare --a DIR... --b DIR...`` (compare.py), the console scripts of
analysis/pyproject.toml; also ``python -m obsloc_analysis plot|compare ...``.

Exit status (as ``obsloc``'s): 0 when the figures and the report were written (figures the
input cannot support are skipped with a one-line message on stderr); 1 for data and I/O
errors: some logs of a directory unreadable or a figure failed (the rest is still plotted),
an unusable input (an unreadable log, a directory without logs, a directory mixing two-robot
and swarm logs), a figure or report that cannot be written (a full disk: the message names
the file, and no half file is left under its name); 2 for usage errors (an unknown option or
figure name, a --trial K the input does not hold).

A swarm input (sim.robots > 2: a swarm log, a swarm campaign directory or a directory of
swarm logs, told apart by their channels) gets the swarm figures and report
(swarm_plot.py); a swarm log is read whole or refused (exit 1).
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path
from typing import List, Optional

PROG = "obsloc-plot"
COMPARE_PROG = "obsloc-compare"


def _say(msg: str, prog: str = PROG) -> None:
    print(f"{prog}: {msg}", file=sys.stderr, flush=True)


def _showwarning(message, category, filename, lineno, file=None, line=None):
    text = " ".join(str(message).split())  # one line
    _say(f"warning: {text}")


def plot_parser(p: Optional[argparse.ArgumentParser] = None) -> argparse.ArgumentParser:
    """obsloc-plot's options (on `p`, a subparser, or a parser of its own)."""
    pl = p or argparse.ArgumentParser(prog=PROG)
    pl.description = ("Plots whatever the input holds: a campaign directory (DIR/logs/...), "
                      "a single .lcmlog from 'obsloc sim --log', a log recorded by lcm-logger, "
                      "or a directory of logs. Writes PNG + PDF figures, report.md and "
                      "report.json.")
    pl.add_argument("input", metavar="DIR|LOG", type=Path)
    pl.add_argument("--out", type=Path, default=None,
                    help="figure directory (default: DIR/figures, or LOGSTEM-figures/ "
                         "beside a single log)")
    pl.add_argument("--trial", type=int, default=None, metavar="K",
                    help="trial index of the single-trial figures (default: the first)")
    pl.add_argument("--format", default="png,pdf",
                    help="comma-separated output formats (default: png,pdf)")
    pl.add_argument("--only", default=None, metavar="NAMES",
                    help="comma-separated figures to make (e.g. states_nmpc,nees; "
                         "'states' = every states_*); default: all")
    pl.add_argument("--jobs", type=int, default=None,
                    help="processes reading logs (default: one per core)")
    return pl


def compare_parser(cp: Optional[argparse.ArgumentParser] = None) -> argparse.ArgumentParser:
    """obsloc-compare's options (on `cp`, a subparser, or a parser of its own)."""
    cp = cp or argparse.ArgumentParser(prog=COMPARE_PROG)
    cp.description = ("Compares set-up B with set-up A trial by trial on campaigns run with the "
                      "same campaign seeds and trial counts (obsloc campaign --seed S, one "
                      "directory per seed and set-up): convergence counts with McNemar's "
                      "exact test, convergence time and RMSE with paired-bootstrap 95 %% "
                      "intervals. Prints a markdown table. Exit 2 for inputs that cannot be "
                      "paired or read, with the file and line.")
    cp.add_argument("--a", nargs="+", type=Path, required=True, metavar="DIR",
                    help="set-up A's campaign directories")
    cp.add_argument("--b", nargs="+", type=Path, required=True, metavar="DIR",
                    help="set-up B's campaign directories (the same campaign seeds)")
    cp.add_argument("--labels", nargs=2, default=("A", "B"), metavar=("A", "B"))
    cp.add_argument("--controller", default="nmpc",
                    help="the controller whose trials are compared (default: nmpc)")
    cp.add_argument("--controller-b", default=None, metavar="NAME",
                    help="B's controller if it is another (e.g. --a DIR --b DIR "
                         "--controller-b random: the paper's NMPC-vs-random pairing)")
    cp.add_argument("--resamples", type=int, default=10000,
                    help="bootstrap resamples (default: 10000)")
    cp.add_argument("--seed", type=int, default=1, help="bootstrap seed (default: 1)")
    cp.add_argument("--json", type=Path, default=None, metavar="FILE",
                    help="also write the figures as JSON here")
    return cp


def parser() -> argparse.ArgumentParser:
    """``python -m obsloc_analysis plot|compare``: the two commands' parsers under one."""
    p = argparse.ArgumentParser(prog="python -m obsloc_analysis",
                                description="Figures and report of obsloc runs.")
    sub = p.add_subparsers(dest="command", required=True)
    plot_parser(sub.add_parser(
        "plot", prog=PROG, help="plot a campaign directory, a sim log or a live recording"))
    compare_parser(sub.add_parser(
        "compare", prog=COMPARE_PROG, help="paired comparison of two set-ups' campaigns"))
    return p


def plot_main(argv: Optional[List[str]] = None) -> int:
    """The ``obsloc-plot`` console script."""
    return main(["plot", *(sys.argv[1:] if argv is None else argv)])


def compare_main(argv: Optional[List[str]] = None) -> int:
    """The ``obsloc-compare`` console script."""
    return main(["compare", *(sys.argv[1:] if argv is None else argv)])


def main(argv: Optional[List[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # A command's own parser reads its options: its usage and errors name obsloc-plot /
    # obsloc-compare (the combined parser would answer an unknown option with its own usage).
    commands = {"plot": plot_parser, "compare": compare_parser}
    if argv and argv[0] in commands:
        args = commands[argv[0]]().parse_args(argv[1:])
        args.command = argv[0]
    else:
        args = parser().parse_args(argv)
    if args.command == "compare":
        return _compare(args)
    from . import logs  # after argparse: --help needs no matplotlib

    with warnings.catch_warnings():  # restores the caller's warning set-up afterwards
        warnings.showwarning = _showwarning
        warnings.simplefilter("always", logs.LogTruncatedWarning)
        warnings.simplefilter("always", logs.LogContentWarning)
        return _plot(args)


def _plot(args) -> int:
    from . import logs, plot, swarm_logs

    formats = [f.strip() for f in args.format.split(",") if f.strip()]
    kind, swarm_files, pair_files = swarm_logs.input_kind(args.input)
    if kind == "mixed":
        _say(f"error: {args.input}: holds both two-robot logs ({len(pair_files)}, e.g. "
             f"{pair_files[0].name}) and swarm logs ({len(swarm_files)}, e.g. "
             f"{swarm_files[0].name}); plot them from separate directories")
        return 1
    if kind == "swarm":
        return _plot_swarm(args, formats)
    try:
        ds = logs.load(args.input, jobs=args.jobs)
    except logs.LogError as e:
        _say(f"error: {e}")
        return 1
    try:
        only = args.only.split(",") if args.only else None
        unknown = [n for n in (only or []) if n.strip() and n.strip().removesuffix(".png")
                   not in plot.FIGURES and n.strip() not in {f.split("_")[0] for f in plot.FIGURES}]
        if unknown:
            _say(f"error: unknown figure(s) {', '.join(unknown)}; known: {', '.join(plot.FIGURES)}")
            return 2
        res = plot.plot(ds, args.out, args.trial, formats, only)
    except plot.TrialKError as e:
        _say(f"error: {e}")
        return 2
    except OSError as e:
        return _write_error(e, args)
    for s in res.skipped:
        _say(s)
    for s in res.failed:
        _say(f"error: {s}")
    n_fig = sum(1 for p in res.written if p.endswith(".png"))
    print(f"{PROG}: {n_fig} figures, report.md and report.json in {res.out_dir}")
    chk = res.report.get("check", {})
    if chk.get("ok") is False:
        first = (chk.get("mismatches") or chk.get("aggregate_mismatches") or [{}])[0]
        where = first.get("trial") or first.get("controller")
        show = lambda v: "empty or nan" if v is None else v  # noqa: E731 - nan is null in JSON
        example = (f"; the first: {where} {first.get('key')}: recomputed {show(first.get('ours'))}, "
                   f"{chk.get('against')} {show(first.get('reference'))}" if first else "")
        _say(f"warning: recomputed metrics differ from {chk.get('against')}: "
             f"{len(chk.get('mismatches', []))} values, "
             f"{len(chk.get('aggregate_mismatches', []))} aggregates{example} (see report.md)")
    if chk.get("missing_logs"):
        _say(f"warning: {len(chk['missing_logs'])} trial(s) of {chk.get('against')} have no "
             f"readable log: {', '.join(chk['missing_logs'])}")
    if ds.unreadable:
        _say(f"error: {len(ds.unreadable)} unreadable log(s) skipped: "
             + "; ".join(ds.unreadable))
    return 1 if (ds.unreadable or res.failed) else 0


def _write_error(e: OSError, args) -> int:
    """A figure or report that cannot be written (a full disk, no permission): exit 1 naming
    the file (or, when the system names none, the figure directory)."""
    where = e.filename or args.out or args.input
    _say(f"error: {where}: {e.strerror or e}")
    return 1


def _plot_swarm(args, formats) -> int:
    """obsloc-plot for a swarm log, campaign or directory of swarm logs (swarm_plot.py)."""
    from . import logs, plot, swarm_logs, swarm_plot

    only = [n for n in args.only.split(",") if n.strip()] if args.only else None
    try:
        ds = swarm_logs.load_swarm(args.input, jobs=args.jobs)
    except logs.LogError as e:
        _say(f"error: {e}")
        return 1
    unknown = swarm_plot.unknown(ds, only or [])
    if unknown:
        _say(f"error: unknown figure(s) {', '.join(unknown)} for this swarm input; known: "
             f"{', '.join(swarm_plot.figure_names(ds))} (or a prefix, with or without "
             "'swarm_': states, errors, world, convergence)")
        return 2
    try:
        res = swarm_plot.plot(ds, args.out, args.trial, formats, only)
    except plot.TrialKError as e:
        _say(f"error: {e}")
        return 2
    except OSError as e:
        return _write_error(e, args)
    for s in res.skipped:
        _say(s)
    for s in res.failed:
        _say(f"error: {s}")
    n_fig = sum(1 for p in res.written if p.endswith(".png"))
    print(f"{PROG}: {n_fig} swarm figures, report.md and report.json in {res.out_dir}")
    chk = res.report.get("check", {})
    if chk.get("ok") is False:
        first = (chk.get("mismatches") or chk.get("aggregate_mismatches") or [{}])[0]
        where = first.get("trial") or first.get("controller")
        show = lambda v: "empty or nan" if v is None else v  # noqa: E731 - nan is null in JSON
        example = (f"; the first: {where} {first.get('key')}: recomputed {show(first.get('ours'))}, "
                   f"{chk.get('against')} {show(first.get('reference'))}" if first else "")
        _say(f"warning: recomputed swarm metrics differ from {chk.get('against')}: "
             f"{len(chk.get('mismatches', []))} values, "
             f"{len(chk.get('aggregate_mismatches', []))} aggregates{example} (see report.md)")
    if chk.get("missing_logs"):
        _say(f"warning: {len(chk['missing_logs'])} trial(s) of {chk.get('against')} have no "
             f"readable log: {', '.join(chk['missing_logs'])}")
    if ds.unreadable:
        _say(f"error: {len(ds.unreadable)} unreadable log(s) skipped: "
             + "; ".join(ds.unreadable))
    return 1 if (ds.unreadable or res.failed) else 0


def _compare(args) -> int:
    from . import compare

    if args.resamples < 100:
        _say(f"error: --resamples {args.resamples}: at least 100 are needed for a 95 % interval",
             COMPARE_PROG)
        return 2
    try:
        a = compare.read_trials(args.labels[0], args.a, args.controller)
        b = compare.read_trials(args.labels[1], args.b, args.controller_b or args.controller)
        result = compare.compare(a, b, args.resamples, args.seed)
    except compare.CompareError as e:
        _say(f"error: {e}", COMPARE_PROG)
        return 2
    sys.stdout.write(compare.markdown(result))
    if args.json is not None:
        try:
            args.json.write_text(json.dumps(result, indent=1) + "\n")
        except OSError as e:
            _say(f"error: {args.json}: {e.strerror or e}", COMPARE_PROG)
            return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
