"""``neuroarm reproduce report``: the obstacle report's experiments (chapters 2-3), 5 runs per setting.

:mod:`~neuroarm.reproduce.report.plan` lists the runs (and the published figures),
:mod:`~neuroarm.reproduce.report.measure` evaluates the finished ones beside the baselines,
:mod:`~neuroarm.reproduce.report.results` writes results.md / results.json / figures and
:mod:`~neuroarm.reproduce.report.run` does it all; each imports only the ones before it.
"""

from neuroarm.reproduce.report.measure import (
    best_run,
    comparisons,
    episodes_of,
    joint_distances,
    scenario_metrics,
    setting_metrics,
    zero_residual,
)
from neuroarm.reproduce.report.plan import (
    BUDGETS,
    FAITHFUL,
    FRESH_SCENARIO_SEED,
    NEAT_GENERATIONS,
    NEAT_POP,
    PUBLISHED,
    SETTINGS,
    plan,
)
from neuroarm.reproduce.report.results import goals, make_figures, write_results
from neuroarm.reproduce.report.run import reproduce_report

__all__ = ["BUDGETS", "FAITHFUL", "FRESH_SCENARIO_SEED", "NEAT_GENERATIONS", "NEAT_POP", "PUBLISHED", "SETTINGS",
           "best_run", "comparisons", "episodes_of", "goals", "joint_distances", "make_figures", "plan",
           "reproduce_report", "scenario_metrics", "setting_metrics", "write_results", "zero_residual"]
