"""``neuroarm reproduce scenes``: draw the scenario files (once), run (or resume) every run of the
plan, then measure and write the results."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from neuroarm.arms import get_arm
from neuroarm.errors import UserError
from neuroarm.experiments.scene_setup import shipped_scene
from neuroarm.reproduce.runs import run_all, study_dir
from neuroarm.reproduce.scenes.plan import TEST_SEED, TRAIN_SEED_BASE, get_budget, pairs, plan, scenario_file
from neuroarm.reproduce.scenes.results import write_results
from neuroarm.scenes.generate import GENERATOR, drawn_header, generate_scenarios
from neuroarm.scenes.scenarios import read_scenario_file, write_scenarios
from neuroarm.scenes.schema import read_scene


def generate(path: Path, scene_name: str, arm_name: str, n: int, seed: int) -> None:
    """``n`` scenarios of the shipped scene for the arm, drawn with ``seed``, to ``path``, as
    ``neuroarm targets --scene`` writes them. An existing file is kept (drawn once per reproduction)
    if its header says it was drawn so; otherwise a :class:`UserError` says what changed."""
    scene, arm = read_scene(shipped_scene(scene_name)), get_arm(arm_name)
    header = drawn_header(scene, arm, seed)
    if path.is_file():
        check_drawn_as(path, {**header, "n": n})
        return
    if sys.stderr.isatty():
        print(f"scenes: drawing {n} scenarios -> {path.name} ...", file=sys.stderr, flush=True)
    scenarios, _ = generate_scenarios(scene, arm, n, seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_scenarios(path, header, scenarios)


def check_drawn_as(path: Path, expected: dict) -> None:
    """Refuse a kept scenario file whose header differs from ``expected`` (the scene file changed since,
    an older generator drew it); a file without ``scene_sha256`` (written before it was recorded) is
    checked on the rest."""
    got = read_scenario_file(path)[0].model_dump()
    keys = [k for k in expected if not (k == "scene_sha256" and got[k] is None)]
    why = {"scene_sha256": "the scene file's content",
           "generator": f"drawn by generator {got['generator'] or 1}, this one is {GENERATOR}: its admitted mix moved "
                        f"with the seed (docs/scenes.md)"}
    changed = [why.get(k, f"{k} {got[k]!r} -> {expected[k]!r}") for k in keys if got[k] != expected[k]]
    if changed:
        raise UserError(f"{path}: drawn for another plan ({'; '.join(changed)}); a reproduction draws its scenarios "
                        f"once: use a new --out, or remove {path.parent} and the runs trained on it")


def generate_all(out: Path, budget: str, runs: int) -> None:
    """Every scenario file of the plan: one test set per (arm, scene), one training set per run."""
    b = get_budget(budget)
    for arm, scene in pairs(budget):
        generate(scenario_file(out, arm, scene, "test"), scene, arm, b.n_test, TEST_SEED)
        for k in range(runs):
            generate(scenario_file(out, arm, scene, "train", k), scene, arm, b.n_train, TRAIN_SEED_BASE + k)


def reproduce_scenes(out: str | Path, budget: str = "quick", runs: int = 1, scale: float = 1.0,
                     progress: bool = True) -> dict:
    """Run (or resume) every experiment into ``out``; writes results.md/json, figures and animations."""
    out = Path(out)
    with study_dir(out, {"study": "scenes", "budget": budget, "runs": runs, "scale": scale}):
        t0 = time.perf_counter()
        generate_all(out, budget, runs)
        specs = plan(out, budget, runs, scale)
        run_all(specs, out, progress=progress, label="scenes")
        return write_results(out, specs, runs, wall_s=time.perf_counter() - t0)
