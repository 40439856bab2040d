"""Measurements of the thesis reproduction over its finished runs: every setting's train/test
statistics, the thesis's rank-sum tests (chapter 5), the disabled-joint tests (§5.4) and the
improved protocols on freshly drawn targets."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from neuroarm.experiments.evaluation import evaluate_run
from neuroarm.experiments.protocols import thesis_targets
from neuroarm.reproduce.runs import setting
from neuroarm.reproduce.spec import run_dir
from neuroarm.reproduce.stats import mean_std, rank_sum
from neuroarm.reproduce.thesis.plan import FRESH_TARGET_SEED
from neuroarm.tasks import write_targets_csv


def disabled_joint_costs(out: Path, names: list[str], n_joints: int = 6) -> dict[str, dict]:
    """Test mean distance of each run's network with each joint disabled in turn (thesis §5.4),
    cached in ``DIR/evals/<run>-disabled.json``."""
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
