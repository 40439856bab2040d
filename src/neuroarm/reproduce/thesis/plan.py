"""``neuroarm reproduce thesis``: the thesis's experiments (chapters 3-5), 5 runs per setting.

Experiments (run names under ``DIR/runs``): §5.1 single-step CMA-ES / DE / PSO (``ss-<algo>-<k>``);
§5.2 multi-step with and without the relative position (``ms-<k>``, ``msnorel-<k>``); §5.3
imitation of IK experts (``im-<k>``) and single-step CMA-ES seeded with it (``ssseed-<k>``);
§5.4 networks retrained without joint 6 (``ss-noj6-<k>``, ``ms-noj6-<k>``), the disabled-joint
tests being evaluations of the §5.1/§5.2 networks; §5.5 final networks at 500k evaluations
(``final-ss-<k>`` seeded by ``im-<k>``, ``final-ms-<k>``); and the improved protocols
(``ssimp-<k>``, ``msimp-<k>``), also tested on freshly drawn targets.
"""

from __future__ import annotations

from neuroarm.experiments.protocols import get_protocol
from neuroarm.reproduce.spec import RunSpec, check_budget

BUDGETS = {"paper": 1.0, "quick": 0.06}  # fraction of the thesis's evaluation budgets
THESIS_EVALS, FINAL_EVALS = 100_000, 500_000
FRESH_TARGET_SEED = 777  # "freshly drawn" test targets for the improved protocols
PUBLISHED = {  # thesis Table 5.2 (m) and §5.5 (cm -> m)
    "singlestep": {"train": 0.0195, "train_std": 0.0037, "test": 0.0272, "test_std": 0.0039},
    "multistep": {"train": 0.0122, "train_std": 0.0016, "test": 0.0165, "test_std": 0.0021},
    "multistep-norel": {"train": 0.0322, "train_std": 0.0067, "test": 0.0394, "test_std": 0.0056},
    "final-singlestep": {"test": 0.019}, "final-multistep": {"test": 0.015},
}


def plan(budget: str, runs: int = 5, scale: float = 1.0) -> list[RunSpec]:
    """Every run of the reproduction, in an order where seeds come before the runs they seed."""
    check_budget(BUDGETS, budget)
    f = BUDGETS[budget] * scale
    ev = max(200, int(THESIS_EVALS * f))
    final = max(400, int(FINAL_EVALS * f))
    specs: list[RunSpec] = []

    def add(name, experiment, protocol, evals, seed, **extra):
        specs.append(RunSpec(name, experiment, {"protocol": protocol, "evals": evals, "seed": seed, **extra}))

    for k in range(runs):
        for algo in ("cmaes", "de", "pso"):
            add(f"ss-{algo}-{k}", "§5.1 single-step", "thesis-singlestep", ev, k, algo=algo)
        add(f"ms-{k}", "§5.2 multi-step", "thesis-multistep", ev, k)
        add(f"msnorel-{k}", "§5.2 multi-step, no relative input", "thesis-multistep-norel", ev, k)
        add(f"im-{k}", "§5.3 imitation", "thesis-imitation", ev, k)
        add(f"ssseed-{k}", "§5.3 seeded single-step", "thesis-singlestep", ev, k, seed_from=f"im-{k}")
        add(f"ss-noj6-{k}", "§5.4 single-step without joint 6", "thesis-singlestep", ev, k, disabled_joints=[6])
        add(f"ms-noj6-{k}", "§5.4 multi-step without joint 6", "thesis-multistep", ev, k, disabled_joints=[6])
    for k in range(runs):
        add(f"final-ss-{k}", "§5.5 final single-step", "thesis-singlestep", final, k, seed_from=f"im-{k}")
        add(f"final-ms-{k}", "§5.5 final multi-step", "thesis-multistep", final, k)
    for k in range(runs):
        for short, name in (("ssimp", "thesis-singlestep-improved"), ("msimp", "thesis-multistep-improved")):
            evals = max(400, int(get_protocol(name).default_evals * f))
            add(f"{short}-{k}", f"improved: {name}", name, evals, k)
    return specs
