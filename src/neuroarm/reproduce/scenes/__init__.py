"""``neuroarm reproduce scenes``: scene-reach on both shipped scenes and arms against the baselines
of issue 17 part 8, on identical test scenarios.

:mod:`~neuroarm.reproduce.scenes.plan` lists the budgets, scenario files and runs,
:mod:`~neuroarm.reproduce.scenes.measure` evaluates the finished runs beside the baselines,
:mod:`~neuroarm.reproduce.scenes.figures` draws them, :mod:`~neuroarm.reproduce.scenes.results`
writes results.md / results.json and :mod:`~neuroarm.reproduce.scenes.run` does it all; each imports
only the ones before it.
"""

from neuroarm.reproduce.scenes.measure import ROWS, measure_all, measure_pair
from neuroarm.reproduce.scenes.plan import BUDGETS, TEST_SEED, Budget, get_budget, pairs, plan, register_budget
from neuroarm.reproduce.scenes.results import goals, write_results
from neuroarm.reproduce.scenes.run import reproduce_scenes

__all__ = ["BUDGETS", "ROWS", "TEST_SEED", "Budget", "get_budget", "goals", "measure_all", "measure_pair", "pairs",
           "plan", "register_budget", "reproduce_scenes", "write_results"]
