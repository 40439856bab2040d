"""``neuroarm reproduce report``: the obstacle report's experiments (chapters 2-3), 5 runs per setting.

Runs under ``DIR/runs``: NEAT for 400 generations of 150 (report §3.1, §3.2) on ``report-reach``
(``neat-reach-<k>``) and ``report-obstacles`` (``neat-obst-<k>``); the MLP + CMA-ES at the same
budget (``cma-reach-<k>``, ``cma-obst-<k>``); and the improved protocols (``imp-reach-<k>``,
``imp-obst-<k>``), and NEAT on the short faithful protocols (``neat-reach-short-<k>``,
``neat-obst-short-<k>``: targets near the start, issue 20, docs/protocols.md). The baselines (analytical IK, potential field, path planner) run batched on
the same task and targets. The report compares its *best* network with the baselines on the
training set; so do we, and give mean ± std over runs beside it.
"""

from __future__ import annotations

from neuroarm.experiments.protocols import get_protocol
from neuroarm.reproduce.spec import RunSpec, check_budget

BUDGETS = {"paper": 1.0, "quick": 0.05}
NEAT_GENERATIONS, NEAT_POP = 400, 150
FRESH_SCENARIO_SEED = 777
PUBLISHED = {  # report Tables 3.1-3.3, §3.1, §3.2, chapter 4
    "reach": {"fitness": 0.78, "distance_cm": 4.45, "path_cm": 50.81},  # Table 3.2 (chapter 4 says 4.43)
    "obstacles": {"fitness": 0.70, "distance_cm": 10.43, "path_cm": 48.49, "reached": 59},
    "potential_field": {"distance_cm": 0.84, "path_cm": 31.04},
    "path_planner": {"distance_cm": 2.83, "path_cm": 69.45},
    "ik_joint_distance_deg": {"L1": [6.97, 5.19, 4.90], "L2": [8.49, 6.47, 6.14], "Linf": [15.49, 12.20, 11.75]},
}
SETTINGS = {"neat-reach": ("report-reach", "neat"), "cma-reach": ("report-reach", "cmaes"),
            "neat-obst": ("report-obstacles", "neat"), "cma-obst": ("report-obstacles", "cmaes"),
            "imp-reach": ("report-reach-improved", "cmaes"), "imp-obst": ("report-obstacles-improved", "cmaes"),
            "neat-reach-short": ("report-reach-short", "neat"), "neat-obst-short": ("report-obstacles-short", "neat")}
FAITHFUL = {"report-reach-improved": "report-reach", "report-obstacles-improved": "report-obstacles"}


def plan(budget: str, runs: int = 5, scale: float = 1.0) -> list[RunSpec]:
    check_budget(BUDGETS, budget)
    f = BUDGETS[budget] * scale
    specs = []
    for k in range(runs):
        for name, (protocol, algo) in SETTINGS.items():
            base = get_protocol(protocol).default_evals if name.startswith("imp") else NEAT_GENERATIONS * NEAT_POP
            evals = max(2 * NEAT_POP, int(base * f))
            specs.append(RunSpec(f"{name}-{k}", f"{protocol} {algo}", {"protocol": protocol, "algo": algo,
                                                                         "evals": evals, "seed": k}))
    return specs
