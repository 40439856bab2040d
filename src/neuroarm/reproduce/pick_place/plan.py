"""``neuroarm reproduce pick-place``: the thesis's supervisor and pick-and-place (§3.3, §5.6), then beyond.

Movement networks (reach runs under ``DIR/runs``): ``mv-thesis`` (thesis-multistep, 500k, the §5.5
network), ``mv-improved`` (thesis-multistep-improved) and ``mv-anystart`` (from random start poses).
Pipelines (``DIR/pipelines/<setting>``, experiments.pickplace), one system per setting as in the
thesis, each scored on the same 1000 episodes:

- ``thesis``: mv-thesis, return to the start pose after grasping, supervisor fitted to 20,000
  scripted pairs by CMA-ES (400k evaluations), accuracy on 4000 unseen pairs;
- ``improved``: the same with mv-improved;
- ``anystart`` (issue part 5a): mv-anystart, no return to the start pose;
- ``success`` (part 5b): mv-improved, the supervisor evolved on episode success, no labels.
"""

from __future__ import annotations

from neuroarm.experiments.pickplace import PIPELINES
from neuroarm.reproduce.spec import RunSpec, check_budget

BUDGETS = ("paper", "quick")
MOVEMENT = {  # run name: protocol, paper evaluations, quick evaluations
    "mv-thesis": ("thesis-multistep", 500_000, 30_000),
    "mv-improved": ("thesis-multistep-improved", 300_000, 30_000),
    "mv-anystart": ("thesis-multistep-anystart", 300_000, 30_000),
}
SETTINGS = {  # name: description, movement run, pipeline fields, (paper, quick) supervisor evaluations
    "thesis": ("thesis §5.6: multi-step network (500k), back to the start pose after grasping, "
               "supervisor fitted to 20,000 labelled pairs", "mv-thesis",
               {"pipeline": "thesis-pickplace"}, (400_000, 10_000)),
    "improved": ("improved movement network (thesis-multistep-improved), labelled supervisor", "mv-improved",
                 {"pipeline": "thesis-pickplace"}, (50_000, 10_000)),
    "anystart": ("movement from random start poses, no return to the start pose (part 5a)", "mv-anystart",
                 {"pipeline": "thesis-pickplace-anystart"}, (50_000, 10_000)),
    "success": ("supervisor evolved on episode success (500 episodes per evaluation; quick 200), no labels (part 5b)",
                "mv-improved", {"pipeline": "thesis-pickplace", "supervisor": "success"}, (50_000, 20_000)),
}
QUICK_EPISODES = {"n_dataset_episodes": 1000, "n_success_episodes": 200}
PUBLISHED = {"accuracy": 0.995, "success": 927, "wrong_subtask": 33, "failed_grasp": 51, "n_episodes": 1000}
LIMIT_S = {"paper": 3600, "quick": 300}


def plan(budget: str, scale: float = 1.0) -> tuple[list[RunSpec], dict]:
    """Movement runs and pipeline configs (field dicts of PickPlaceConfig) of one budget."""
    check_budget(BUDGETS, budget)
    b = BUDGETS.index(budget)
    specs = [RunSpec(name, f"movement: {protocol}", {"protocol": protocol, "evals": max(200, int(ev[b] * scale)),
                                                     "seed": 0})
             for name, (protocol, *ev) in MOVEMENT.items()]
    pipelines = {}
    for name, (_, movement, fields, sup_evals) in SETTINGS.items():
        base = {k: v for k, v in PIPELINES[fields["pipeline"]].items() if k != "description"}
        pipelines[name] = {**base, **fields, "movement_evals": None, "supervisor_evals": max(100, int(sup_evals[b] * scale)),
                           **(QUICK_EPISODES if budget == "quick" else {}), "movement_protocol": MOVEMENT[movement][0]}
    return specs, pipelines
