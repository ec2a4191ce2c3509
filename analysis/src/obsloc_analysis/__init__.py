"""obsloc analysis: the paper's figures and metrics from obsloc LCM logs.

    obsloc-plot DIR|LOG [--out FIGDIR] [--trial K]    (python -m obsloc_analysis plot ...)
    obsloc-compare --a DIR... --b DIR...              (python -m obsloc_analysis compare ...)

Modules: ``logs`` (reading logs and campaign directories), ``metrics`` (the C++ metrics,
recomputed), ``figures`` (one function per figure, returning a matplotlib Figure),
``report`` (report.md / report.json), ``plot`` (all of it for one input), ``stats``,
``compare`` (two set-ups' campaigns paired trial by trial), ``cli``; for swarms
(sim.robots > 2): ``swarm_logs``, ``swarm_metrics``, ``swarm_figures``, ``swarm_report``,
``swarm_plot``.
"""

__all__ = ["logs", "metrics", "figures", "report", "plot", "stats", "compare", "cli",
           "swarm_logs", "swarm_metrics", "swarm_figures", "swarm_report", "swarm_plot"]
