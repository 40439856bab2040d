"""``neuroarm reproduce beyond``: the claims both studies make for neurocontrollers and never test.

:mod:`~neuroarm.reproduce.beyond.plan` lists the runs, :mod:`~neuroarm.reproduce.beyond.measure`
evaluates the finished ones beside the baselines, :mod:`~neuroarm.reproduce.beyond.figures` draws
them, :mod:`~neuroarm.reproduce.beyond.results` writes results.md / results.json and
:mod:`~neuroarm.reproduce.beyond.run` does it all; each imports only the ones before it.
"""

from neuroarm.reproduce.beyond.measure import (
    MOVING_OBSTACLE_ROWS,
    PARTS,
    ZeroNetwork,
    cached,
    delta_task,
    dynamics,
    evaluate_net,
    evaluate_policy,
    failures,
    filtered_planner_task,
    load_net,
    moving_obstacles,
    noise,
    other_arms,
    over_runs,
    sphere_scenarios,
    tracking,
)
from neuroarm.reproduce.beyond.plan import (
    ACTUATION_LEVELS_DEG,
    BUDGETS,
    GOAL_SCENARIO_SEED,
    MIN_EVALS,
    REACHED_M,
    SENSOR_LEVELS_CM,
    SETTINGS,
    names,
    plan,
)
from neuroarm.reproduce.beyond.results import goals, write_results
from neuroarm.reproduce.beyond.run import reproduce_beyond

__all__ = ["ACTUATION_LEVELS_DEG", "BUDGETS", "GOAL_SCENARIO_SEED", "MIN_EVALS", "MOVING_OBSTACLE_ROWS", "PARTS",
           "REACHED_M", "SENSOR_LEVELS_CM", "SETTINGS", "ZeroNetwork", "cached", "delta_task", "dynamics", "evaluate_net",
           "evaluate_policy", "failures", "filtered_planner_task", "goals", "load_net", "moving_obstacles", "names",
           "noise", "other_arms", "over_runs", "plan",
           "reproduce_beyond", "sphere_scenarios", "tracking", "write_results"]
