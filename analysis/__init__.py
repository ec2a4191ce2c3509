"""obsloc analysis: the paper's figures and metrics from obsloc LCM logs.

    python -m analysis plot DIR|LOG [--out FIGDIR] [--trial K]

Modules: ``logs`` (reading logs and campaign directories), ``metrics`` (the C++ metrics,
recomputed), ``figures`` (one function per figure, returning a matplotlib Figure),
``report`` (report.md / report.json), ``plot`` (all of it for one input), ``cli``.
"""

__all__ = ["logs", "metrics", "figures", "report", "plot", "stats", "cli"]
