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

import json
from pathlib import Path

import numpy as np

from neuroarm.reproduce.runs import RunSpec, check_budget, reproduce_study, run_dir, setting
from neuroarm.reproduce.stats import mean_std, rank_sum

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
    from neuroarm.experiments.protocols import get_protocol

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


def reproduce_thesis(out: str | Path, budget: str = "quick", runs: int = 5, scale: float = 1.0,
                     progress: bool = True) -> dict:
    """Run (or resume) the whole reproduction into ``out``; writes results.md/json and figures."""
    from neuroarm.reproduce.thesis_results import write_results

    return reproduce_study("thesis", plan(budget, runs, scale), out, budget, runs, scale, progress, write_results)


def disabled_joint_costs(out: Path, names: list[str], n_joints: int = 6) -> dict[str, dict]:
    """Test mean distance of each run's network with each joint disabled in turn (thesis §5.4),
    cached in ``DIR/evals/<run>-disabled.json``."""
    from neuroarm.experiments.evaluation import evaluate_run

    result: dict[str, list[float]] = {"none": []} | {str(j): [] for j in range(1, n_joints + 1)}
    for name in names:
        cache = out / "evals" / f"{name}-disabled.json"
        if cache.is_file():
            row = json.loads(cache.read_text())
        else:
            row = {"none": evaluate_run(run_dir(out, name))["mean_distance_m"]}
            for j in range(1, n_joints + 1):
                row[str(j)] = evaluate_run(run_dir(out, name), locked=(j,))["mean_distance_m"]
            cache.parent.mkdir(exist_ok=True)
            cache.write_text(json.dumps(row, indent=2) + "\n")
        for k, v in row.items():
            result[k].append(v)
    return {k: mean_std(v) for k, v in result.items()}


def fresh_costs(out: Path, names: list[str]) -> dict:
    """Test mean distance of each run on 1000 targets drawn with another seed (``neuroarm targets --seed``)."""
    from neuroarm.experiments.evaluation import evaluate_run
    from neuroarm.experiments.protocols import thesis_targets
    from neuroarm.tasks import write_targets_csv

    csv = out / "evals" / f"fresh-targets-seed{FRESH_TARGET_SEED}.csv"
    if not csv.is_file():
        csv.parent.mkdir(exist_ok=True)
        write_targets_csv(csv, thesis_targets(np.random.default_rng(FRESH_TARGET_SEED), 1000))
    return {"targets_seed": FRESH_TARGET_SEED,
            **mean_std([evaluate_run(run_dir(out, n), csv)["mean_distance_m"] for n in names])}


def comparisons(out: Path, runs: int) -> dict:
    """Every setting's train/test statistics and the thesis's statistical tests."""
    r = range(runs)
    names = lambda prefix: [f"{prefix}-{k}" for k in r]  # noqa: E731
    res = {
        "singlestep": {a: setting(out, names(f"ss-{a}")) for a in ("cmaes", "de", "pso")},
        "multistep": setting(out, names("ms")), "multistep-norel": setting(out, names("msnorel")),
        "imitation": setting(out, names("im")), "seeded-singlestep": setting(out, names("ssseed")),
        "singlestep-noj6": setting(out, names("ss-noj6")), "multistep-noj6": setting(out, names("ms-noj6")),
        "final-singlestep": setting(out, names("final-ss")), "final-multistep": setting(out, names("final-ms")),
        "singlestep-improved": setting(out, names("ssimp")), "multistep-improved": setting(out, names("msimp")),
    }
    test = lambda key, algo=None: (res[key][algo] if algo else res[key])["test"]["values"]  # noqa: E731
    res["tests"] = {
        "cmaes < de (single-step test)": rank_sum(test("singlestep", "cmaes"), test("singlestep", "de")),
        "cmaes < pso (single-step test)": rank_sum(test("singlestep", "cmaes"), test("singlestep", "pso")),
        "multi-step < single-step (test)": rank_sum(test("multistep"), test("singlestep", "cmaes")),
        "single-step < multi-step without relative (test)": rank_sum(test("singlestep", "cmaes"), test("multistep-norel")),
        "single-step < imitation (test distance)": rank_sum(test("singlestep", "cmaes"), test("imitation")),
        "seeded vs unseeded single-step (test)": rank_sum(test("seeded-singlestep"), test("singlestep", "cmaes"),
                                                          alternative="two-sided"),
    }
    res["disabled"] = {"singlestep": disabled_joint_costs(out, names("ss-cmaes")),
                       "multistep": disabled_joint_costs(out, names("ms"))}
    res["fresh"] = {"singlestep-improved": fresh_costs(out, names("ssimp")),
                    "multistep-improved": fresh_costs(out, names("msimp"))}
    return res
