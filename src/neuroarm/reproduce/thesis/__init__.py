"""``neuroarm reproduce thesis``: the thesis's experiments (chapters 3-5), 5 runs per setting.

:mod:`~neuroarm.reproduce.thesis.plan` lists the runs (and the published figures),
:mod:`~neuroarm.reproduce.thesis.measure` evaluates the finished ones,
:mod:`~neuroarm.reproduce.thesis.results` writes results.md / results.json / figures and
:mod:`~neuroarm.reproduce.thesis.run` does it all; each imports only the ones before it.
"""

from neuroarm.reproduce.thesis.measure import comparisons, disabled_joint_costs, fresh_costs
from neuroarm.reproduce.thesis.plan import BUDGETS, FINAL_EVALS, FRESH_TARGET_SEED, PUBLISHED, THESIS_EVALS, plan
from neuroarm.reproduce.thesis.results import goals, make_figures, write_results
from neuroarm.reproduce.thesis.run import reproduce_thesis

__all__ = ["BUDGETS", "FINAL_EVALS", "FRESH_TARGET_SEED", "PUBLISHED", "THESIS_EVALS", "comparisons",
           "disabled_joint_costs", "fresh_costs", "goals", "make_figures", "plan", "reproduce_thesis", "write_results"]
