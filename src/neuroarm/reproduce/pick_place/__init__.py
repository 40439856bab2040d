"""``neuroarm reproduce pick-place``: the thesis's supervisor and pick-and-place (§3.3, §5.6), then beyond.

:mod:`~neuroarm.reproduce.pick_place.plan` lists the movement runs and pipelines (and the published
figures), :mod:`~neuroarm.reproduce.pick_place.figures` draws the finished ones,
:mod:`~neuroarm.reproduce.pick_place.results` writes results.md / results.json and
:mod:`~neuroarm.reproduce.pick_place.run` does it all; each imports only the ones before it.
"""

from neuroarm.reproduce.pick_place.figures import make_figures
from neuroarm.reproduce.pick_place.plan import BUDGETS, LIMIT_S, MOVEMENT, PUBLISHED, QUICK_EPISODES, SETTINGS, plan
from neuroarm.reproduce.pick_place.results import goals, write_results
from neuroarm.reproduce.pick_place.run import reproduce_pick_place

__all__ = ["BUDGETS", "LIMIT_S", "MOVEMENT", "PUBLISHED", "QUICK_EPISODES", "SETTINGS", "goals", "make_figures",
           "plan", "reproduce_pick_place", "write_results"]
