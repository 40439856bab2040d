"""``neuroarm reproduce scenes``: budgets, scenario files and run names (issue 17 parts 8-9).

One ``scene-reach`` run per (arm, scene) and run index, ``DIR/runs/<arm>-<scene>-<k>``, trained on
``DIR/scenarios/<arm>-<scene>-train-<k>.jsonl`` (drawn with ``TRAIN_SEED_BASE + k``) and tested, with
every baseline, on ``DIR/scenarios/<arm>-<scene>-test.jsonl`` (drawn with :data:`TEST_SEED`, a seed no
training set uses). Each scenario file is generated once per reproduction and reused.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from neuroarm.experiments.protocols import get_protocol
from neuroarm.experiments.scene_setup import shipped_scene
from neuroarm.reproduce.spec import RunSpec, check_budget

TRAIN_SEED_BASE = 7100  # run k trains on scenarios drawn with TRAIN_SEED_BASE + k
TEST_SEED = 7919  # the test scenarios of every (arm, scene): never a training seed


@dataclasses.dataclass(frozen=True)
class Budget:
    """What one budget runs: ``arms`` x ``scenes``, ``n_train`` / ``n_test`` scenarios, ``evals``
    per run (None: the protocol's default), ``popsize`` (None: the algorithm's), ``ompl_n`` test
    scenarios given to OMPL (the first ones), ``ompl_time_limit_s`` per query and ``animate``
    episodes per animation."""

    arms: tuple[str, ...]
    scenes: tuple[str, ...]
    n_train: int
    n_test: int
    evals: int | None
    popsize: int | None
    ompl_n: int
    ompl_time_limit_s: float = 5.0
    animate: int = 3


BUDGETS = {
    "quick": Budget(("ur5",), ("table-boxes",), n_train=16, n_test=32, evals=320, popsize=16, ompl_n=8, animate=2),
    # paper: the protocol's own 64 training scenarios. 256 cost 4x the evolution (about 95 min for the
    # four runs on the 2-core machine) and, on the UR5's table-boxes, changed the fair-set rate by about
    # 1 point (docs/results.md, "drawn with a seed-dependent mix")
    "paper": Budget(("ur5", "panda"), ("table-boxes", "shelf"), n_train=64, n_test=1000, evals=None, popsize=None,
                    ompl_n=100),
}
_TEST_BUDGETS: dict[str, Budget] = {}  # a test's own tiny budget (register_budget)


def register_budget(name: str, budget: Budget) -> None:
    """Add a budget (tests: a tiny one); a name of :data:`BUDGETS` cannot be replaced."""
    if name in BUDGETS:
        raise ValueError(f"budget {name!r} exists")
    _TEST_BUDGETS[name] = budget


def get_budget(budget: str) -> Budget:
    names = {**BUDGETS, **_TEST_BUDGETS}
    check_budget(names, budget)
    return names[budget]


def pairs(budget: str) -> list[tuple[str, str]]:
    """Every (arm, scene) of ``budget``, arm-major."""
    b = get_budget(budget)
    return [(a, s) for a in b.arms for s in b.scenes]


def scenario_file(out: Path, arm: str, scene: str, split: str, k: int = 0) -> Path:
    """``DIR/scenarios/<arm>-<scene>-test.jsonl`` or ``...-train-<k>.jsonl``."""
    name = f"{arm}-{scene}-test.jsonl" if split == "test" else f"{arm}-{scene}-train-{k}.jsonl"
    return Path(out).resolve() / "scenarios" / name


def run_name(arm: str, scene: str, k: int) -> str:
    return f"{arm}-{scene}-{k}"


def plan(out: Path, budget: str, runs: int = 1, scale: float = 1.0) -> list[RunSpec]:
    """One ``scene-reach`` run per (arm, scene) and k < ``runs``, on the reproduction's scenario files."""
    b = get_budget(budget)
    specs = []
    for k in range(runs):
        for arm, scene in pairs(budget):
            config = {"protocol": "scene-reach", "algo": "cmaes", "seed": k, "arm": arm,
                      "scene": str(shipped_scene(scene)),
                      "train_targets": str(scenario_file(out, arm, scene, "train", k)),
                      "test_targets": str(scenario_file(out, arm, scene, "test"))}
            # always written: the progress ETA and results.json read every spec's evals
            config["evals"] = max(b.popsize or 16, int((b.evals or get_protocol("scene-reach").default_evals) * scale))
            if b.popsize is not None:
                config["popsize"] = b.popsize
            specs.append(RunSpec(run_name(arm, scene, k), f"scene-reach {arm} {scene}", config))
    return specs
