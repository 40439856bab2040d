"""The episodes of a scene protocol (``scene-reach``): its scene file, task slots and scenario sets.

A scene protocol (:attr:`~neuroarm.experiments.protocol_table.ProtocolSpec.scene`) draws its
episodes from a scene file (docs/scenes.md): ``--scene FILE``, else the protocol's shipped scene
``examples/scenes/NAME.yaml``. Its training set is ``n_train`` scenarios generated with
``TRAIN_SEED``, its test set ``n_test`` with ``TEST_SEED``
(:func:`neuroarm.scenes.generate.generate_scenarios`: seeded and deterministic, so a resumed run
draws the same ones), or either is a scenario file of ``neuroarm targets --scene``
(``--train-targets`` / ``--test-targets``). The task has one slot per primitive a scenario of the
scene can hold (:func:`neuroarm.scenes.generate.slots`), the scene's ``link_radius`` for an arm
without collision capsules of its own, and self-collision where the protocol says so. A run
directory keeps both sets (:data:`SCENARIO_FILES`), which ``neuroarm evaluate`` reads back.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

from neuroarm.arms import Arm
from neuroarm.atomic import atomic_write_bytes
from neuroarm.errors import UserError
from neuroarm.evaluate.rollout import World
from neuroarm.experiments.protocol_table import TEST_SEED, TRAIN_SEED
from neuroarm.scenes.generate import drawn_header, generate_scenarios, slots
from neuroarm.scenes.scenarios import Scenario, as_arrays, is_scenario_file, read_scenario_file, write_scenarios
from neuroarm.scenes.schema import Scene, read_scene
from neuroarm.tasks import scene as scene_core

SCENARIO_FILES = {"train": "scenarios-train.jsonl", "test": "scenarios-test.jsonl"}  # in a scene run's directory


def shipped_scene(name: str) -> Path:
    """The shipped scene ``name``: ``examples/scenes/NAME.yaml`` under the working directory or the
    source checkout this module lies in."""
    for root in (Path.cwd(), Path(__file__).resolve().parents[3]):
        p = root / "examples" / "scenes" / f"{name}.yaml"
        if p.is_file():
            return p
    raise UserError(f"examples/scenes/{name}.yaml not found under {Path.cwd()} or the source checkout; "
                    f"give the scene file with --scene")


def scene_path(protocol, path: str | Path | None = None) -> Path:
    """The scene file of a run of ``protocol``: ``path`` (``--scene``), else the protocol's shipped one."""
    if protocol.scene is None:
        if path is not None:
            raise UserError(f"--scene: protocol {protocol.name!r} has no scene; choose a scene protocol (scene-reach)")
        raise ValueError(f"protocol {protocol.name!r} has no scene")
    return Path(path) if path is not None else shipped_scene(protocol.scene)


def load_scene(protocol, path: str | Path | None = None) -> Scene:
    return read_scene(scene_path(protocol, path))


def task_slots(scene: Scene) -> tuple[tuple[str, int], ...]:
    """The task's ``scene_slots``: every primitive kind a scenario of ``scene`` can hold, with as many slots."""
    most = slots(scene)
    return tuple((k, most[k]) for k in scene_core.PRIMITIVE_KINDS if most.get(k))


@dataclasses.dataclass(frozen=True)
class SceneSplit:
    """One set of a scene run: targets (E, 3) m, the scenarios (file rows), their :class:`World` and
    the seed they were drawn with."""

    targets: np.ndarray
    scenarios: list[Scenario]
    world: World
    seed: int
    source: dict | None = None  # a scenario file's header (scene, link_radius, scene_sha256, generator): what a copy of it keeps


def scene_split(scene: Scene, arm: Arm, n: int, seed: int, scene_slots, path: str | Path | None = None) -> SceneSplit:
    """``n`` scenarios of ``scene`` for ``arm`` drawn with ``seed``, or those of the scenario file
    ``path``, as the task's episodes (each padded to ``scene_slots``)."""
    if path is None:
        if sys.stderr.isatty():  # a minute or more before the run's own progress line starts
            print(f"{scene.name}: drawing {n} scenarios for {arm.name} (seed {seed}; neuroarm targets --scene writes "
                  f"them to a file once) ...", file=sys.stderr, flush=True)
        scenarios, _ = generate_scenarios(scene, arm, n, seed)
        return split_of(scenarios, scene_slots, scene.name, seed)
    return file_split(path, arm, scene_slots)


def file_split(path: str | Path, arm: Arm, scene_slots) -> SceneSplit:
    """The scenarios of the file ``path`` (drawn for ``arm``) as the task's episodes."""
    if not is_scenario_file(path):
        raise UserError(f"{path}: a scene run takes scenario files (neuroarm targets --scene FILE --arm ARM), "
                        f"not a targets CSV")
    header, scenarios = read_scenario_file(path)
    if header.arm != arm.name:
        raise UserError(f"{path}: scenarios drawn for arm {header.arm!r} (its start pose, reach and links); "
                        f"this run's arm is {arm.name!r}: draw them for it with neuroarm targets --scene")
    split = split_of(scenarios, scene_slots, str(path), header.seed)
    return dataclasses.replace(split, source={"scene": header.scene, "link_radius": header.link_radius,
                                                "scene_sha256": header.scene_sha256, "generator": header.generator})


def split_of(scenarios: list[Scenario], scene_slots, source: str, seed: int) -> SceneSplit:
    """The :class:`SceneSplit` of ``scenarios`` padded to the task's ``scene_slots`` (None: the
    scenarios' own kinds and counts); a one-line UserError where a scenario has a kind or more
    primitives of a kind than the task has slots."""
    targets, obstacles = as_arrays(scenarios)
    try:
        scene = scene_core.from_obstacle_set(obstacles, scene_slots)
    except ValueError as exc:
        raise UserError(f"{source}: {exc}") from None
    return SceneSplit(targets, scenarios, World(scene=scene), seed)


@dataclasses.dataclass(frozen=True)
class SceneRun:
    """A scene run's scene, its file, and its two sets."""

    scene: Scene
    path: Path
    train: SceneSplit
    test: SceneSplit

    def digest(self) -> str:
        """sha256 of the scene file and both sets' scenarios: a resumed run must draw the very same
        episodes (``resolved`` in config.yaml records it; :func:`neuroarm.experiments.rundir.check_resolved_unchanged`)."""
        h = hashlib.sha256(self.path.read_bytes())
        for name in SCENARIO_FILES:
            for row in getattr(self, name).scenarios:
                h.update(json.dumps(row.model_dump(exclude_none=True), sort_keys=True).encode())
        return h.hexdigest()

    def write(self, run_path: Path, arm: Arm) -> None:
        """Both sets into the run directory (:data:`SCENARIO_FILES`), for ``neuroarm evaluate`` and
        readers, and a copy of the scene file (``scene.yaml``)."""
        atomic_write_bytes(run_path / "scene.yaml", self.path.read_bytes())
        for name in SCENARIO_FILES:
            split = getattr(self, name)
            # drawn here, or copied from a file: then its own provenance (scene, digest, generator)
            header = {**drawn_header(self.scene, arm, split.seed), **(split.source or {})}
            write_scenarios(run_path / SCENARIO_FILES[name], header, split.scenarios)


def scene_run(protocol, arm: Arm, path=None, train_file=None, test_file=None) -> SceneRun:
    """The scene (``path`` or the protocol's shipped one) and the training and test sets of a run of
    ``protocol`` on ``arm``: the scenario files given, else ``n_train`` / ``n_test`` scenarios drawn
    with ``TRAIN_SEED`` / ``TEST_SEED``."""
    file = scene_path(protocol, path)
    scene = read_scene(file)
    task_slots_ = task_slots(scene)
    train = scene_split(scene, arm, protocol.n_train, TRAIN_SEED, task_slots_, train_file)
    test = scene_split(scene, arm, protocol.n_test, TEST_SEED, task_slots_, test_file)
    return SceneRun(scene, file, train, test)


def run_split(run_dir: str | Path, name: str, scene_slots) -> SceneSplit:
    """The ``train`` or ``test`` set a scene run kept in its directory."""
    path = Path(run_dir) / SCENARIO_FILES[name]
    if not path.is_file():
        raise UserError(f"{run_dir}: no {SCENARIO_FILES[name]} (a scene run keeps its scenarios there); "
                        f"give scenarios with --targets")
    header, scenarios = read_scenario_file(path)
    return split_of(scenarios, scene_slots, str(path), header.seed)
