"""Assemble task + controller + targets + optimizer from a config (the runner's inputs).

The optimizer comes from the registry whatever its family: a vector optimizer searches the
protocol's MLP (``n_params`` weights), NEAT grows networks from the task's observation to its
action (``n_in``, ``n_out``); the MLP is built for both (``--seed-from`` checks against it).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from neuroarm.arms import Arm, get_arm
from neuroarm.arms.shell import check_in_shell, tool_point
from neuroarm.controllers import MLP
from neuroarm.errors import UserError
from neuroarm.evaluate.rollout import World
from neuroarm.experiments.config import EvolveConfig
from neuroarm.experiments.controller_io import load_controller
from neuroarm.experiments.memory import check_fits
from neuroarm.experiments.protocols import TEST_SEED, TRAIN_SEED, Protocol, get_protocol
from neuroarm.experiments.scene_setup import SceneRun, scene_run
from neuroarm.optimizers import RANGES, Algorithm, get_optimizer
from neuroarm.scenes.scenarios import is_scenario_file
from neuroarm.tasks import ReachTask, read_scenarios_csv, read_targets_csv


@dataclasses.dataclass(frozen=True)
class Setup:
    protocol: Protocol
    arm: Arm
    task: ReachTask
    mlp: MLP
    train_targets: np.ndarray
    test_targets: np.ndarray
    optimizer: Algorithm  # a vector optimizer (family "vector") or NEAT ("genome")
    opt_params: object
    x0: np.ndarray | None = None  # seed network (--seed-from), or None
    train_obstacles: np.ndarray | None = None  # (E, K, 4) spheres per training episode, or None
    test_obstacles: np.ndarray | None = None
    train_starts: np.ndarray | None = None  # (E, J) start pose of each training episode (rad), or None
    test_starts: np.ndarray | None = None
    train_world: World | None = None  # moving targets/spheres, locked joints or scene of each training episode, or None
    test_world: World | None = None
    scene: SceneRun | None = None  # a scene protocol's scene and scenario sets (neuroarm.experiments.scene_setup)

    def split(self, name: str) -> dict:
        """The rollout arguments after ``targets`` of the ``train`` or ``test`` set:
        obstacles, starts, world and the noise key."""
        return {"obstacles": getattr(self, f"{name}_obstacles"), "starts": getattr(self, f"{name}_starts"),
                "world": getattr(self, f"{name}_world"), "key": self.protocol.noise_key(name)}


def check_reachable(arm: Arm, targets: np.ndarray, source: str) -> None:
    """Reject targets outside the arm's reach shell (:mod:`neuroarm.arms.shell`: too far from the base,
    or too close to a point no joint moves); row numbers 1-based, header excluded."""
    check_in_shell(arm, targets, source)


def refuse_scene_file(path: str | Path) -> None:
    """A scene's scenarios (several primitives each) are not a CSV of targets: one line saying so."""
    if is_scenario_file(path):
        raise UserError(f"{path}: a scene scenario file (neuroarm targets --scene); evaluating scenes needs a "
                        f"scene-reach run (neuroarm evolve --protocol scene-reach), this run's task has spheres only")


def load_targets(path: str | Path, arm: Arm) -> np.ndarray:
    refuse_scene_file(path)
    targets = read_targets_csv(path)
    check_reachable(arm, targets, str(path))
    return targets


def load_scenarios(path: str | Path, arm: Arm, start=None) -> tuple[np.ndarray, np.ndarray | None]:
    """Targets (E, 3) and, for a scenario file (x,y,z,ox,oy,oz,radius), obstacles (E, 1, 4);
    refused where a target is out of reach or a sphere holds its target or the tool at ``start``
    (the episodes' start pose, rad; default the arm's)."""
    refuse_scene_file(path)
    targets, obstacles = read_scenarios_csv(path)
    check_reachable(arm, targets, str(path))
    check_clear(arm, targets, obstacles, arm.start_pose if start is None else start, str(path))
    return targets, obstacles


def check_clear(arm: Arm, targets: np.ndarray, obstacles: np.ndarray | None, start, source: str) -> None:
    """Refuse the first row whose sphere (obstacles (E, K, 4): x, y, z, radius, m) holds its target
    or the tool point of the start pose ``start`` ((J,) or one per episode (E, J), rad): such an episode
    is lost before its first step."""
    if obstacles is None:
        return
    start = np.asarray(start, float)
    tools = np.stack([tool_point(arm, q) for q in start]) if start.ndim == 2 else np.broadcast_to(
        tool_point(arm, start), targets.shape)
    for what, point in (("target", targets), ("start tool position", tools)):
        inside = np.linalg.norm(point[:, None, :] - obstacles[..., :3], axis=-1) < obstacles[..., 3]  # (E, K)
        if inside.any():
            i, k = (int(v) for v in np.argwhere(inside)[0])
            o, p = obstacles[i, k], point[i]
            raise UserError(f"{source}: row {i + 2}: the obstacle at ({o[0]:.3f}, {o[1]:.3f}, {o[2]:.3f}) m of radius "
                            f"{o[3]:.3f} m holds the {what} ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m")


def _scenarios(protocol: Protocol, arm: Arm, path: str | None, default: np.ndarray, seed: int):
    """A target set, its obstacles and world: a file's own obstacles, else the protocol's rule
    (a changing-world protocol draws its spheres and world with ``seed``)."""
    start = arm.start_pose if protocol.start is None else protocol.start
    targets, obstacles = load_scenarios(path, arm, start) if path else (default, None)
    world_obstacles, world = protocol.world_for(targets, seed, arm)
    if world_obstacles is not None and obstacles is None:
        obstacles = world_obstacles
    elif world_obstacles is not None and world is not None and world.obstacle_vel is not None:
        raise UserError(f"{path}: protocol {protocol.name!r} draws its own moving spheres; give a targets file without obstacles")
    if protocol.n_obstacles and obstacles is None:
        obstacles = protocol.obstacles_for(targets, arm, protocol.start)
    if obstacles is not None and obstacles.shape[1] != protocol.n_obstacles:
        raise UserError(f"{path}: has {obstacles.shape[1]} obstacle(s) per target; protocol {protocol.name!r} "
                        f"uses {protocol.n_obstacles} (choose an obstacle protocol, e.g. report-obstacles)")
    return targets, obstacles, world


def build(config: EvolveConfig) -> Setup:
    protocol = get_protocol(config.protocol)
    arm = get_arm(config.arm) if config.arm else get_arm(protocol.arm)
    if config.arm and arm.n_joints != get_arm(protocol.arm).n_joints and protocol.start is not None:
        protocol = dataclasses.replace(protocol, start=arm.start_pose)
    arm = disable_joints(arm, config.disabled_joints)
    if protocol.scene is not None or config.scene is not None:  # a scene's scenarios (neuroarm.experiments.scene_setup)
        scene = scene_run(protocol, arm, config.scene, config.train_targets, config.test_targets)
        task = protocol.make_task(arm, scene=scene.scene)
        train, train_obs, train_world = scene.train.targets, None, scene.train.world
        test, test_obs, test_world = scene.test.targets, None, scene.test.world
    else:
        scene = None
        task = protocol.make_task(arm)
        train, train_obs, train_world = _scenarios(protocol, arm, config.train_targets,
                                                   None if config.train_targets else protocol.train_targets(arm),
                                                   TRAIN_SEED + 2)
        test, test_obs, test_world = _scenarios(protocol, arm, config.test_targets,
                                                None if config.test_targets else protocol.test_targets(arm),
                                                TEST_SEED + 2)
    mlp = protocol.make_mlp(task, config.hidden)
    x0 = seed_parameters(config.seed_from, mlp, task.inputs) if config.seed_from else None
    starts = dict(train_starts=protocol.starts_for(train, TRAIN_SEED + 1, arm),
                  test_starts=protocol.starts_for(test, TEST_SEED + 1, arm), train_world=train_world, test_world=test_world)
    for path, targets, obstacles, drawn in ((config.train_targets, train, train_obs, starts["train_starts"]),
                                            (config.test_targets, test, test_obs, starts["test_starts"])):
        if path and drawn is not None:  # a file's spheres against each episode's drawn start pose
            check_clear(arm, targets, obstacles, drawn, path)
    episodes = max(len(train), len(test))
    if config.popsize:  # before the optimizer allocates its population-sized arrays
        check_fits(task, mlp, config.popsize, episodes, train_obs)
    optimizer = make_optimizer(get_optimizer(config.algo), task, mlp, config.popsize)
    params = optimizer.default_params()
    if "sigma0" in {f.name for f in dataclasses.fields(params)}:  # the spread of the start, where it has one
        params = dataclasses.replace(params, sigma0=config.sigma0)
    params = apply_overrides(optimizer, params, config.algo_params)
    if getattr(params, "restart_sigma", 0.0) >= config.sigma0:
        raise UserError(f"--set {config.algo}.restart_sigma={params.restart_sigma}: must be below sigma0 "
                        f"({config.sigma0}), or every generation would restart")
    check_fits(task, mlp, getattr(optimizer, "popsize", config.popsize or 1), episodes, train_obs, optimizer, params)
    return Setup(protocol, arm, task, mlp, train, test, optimizer, params, x0, train_obs, test_obs, **starts, scene=scene)


def make_optimizer(cls: type[Algorithm], task: ReachTask, mlp: MLP, popsize: int | None) -> Algorithm:
    """The registry's class built for this problem: the MLP's weights for a vector optimizer, the
    task's observation and action sizes for a genome one."""
    shape = (mlp.n_params,) if cls.family == "vector" else (task.obs_size, task.action_size)
    try:
        return cls(*shape, popsize)
    except ValueError as exc:
        raise UserError(f"field 'popsize': {exc}") from None


def disable_joints(arm: Arm, joints: tuple[int, ...]) -> Arm:
    """The arm with the 1-based ``joints`` made inactive (they keep the start pose)."""
    if not joints:
        return arm
    bad = [j for j in joints if j > arm.n_joints]
    if bad:
        raise UserError(f"field 'disabled_joints': joint {bad[0]} does not exist; arm {arm.name!r} has joints 1..{arm.n_joints}")
    active = tuple(on and (j + 1) not in joints for j, on in enumerate(arm.active))
    if not any(active):
        raise UserError("field 'disabled_joints': no active joint left")
    return arm.with_active(active)


def seed_parameters(run_dir: str, mlp: MLP, inputs: tuple[str, ...] | None = None) -> np.ndarray:
    """The controller of another run, which must have this run's network shape, or fewer inputs
    that are a prefix of this run's ``inputs`` blocks: then the extra inputs get zero weights, so
    the seed behaves as before until evolution gives them weight (e.g. a reach network seeding an
    obstacle network whose inputs add the sensors)."""
    meta, theta = load_controller(run_dir)
    sizes = tuple(meta["network"]["sizes"])
    seed_inputs = tuple(b["block"] for b in meta.get("inputs", []))
    if sizes == mlp.sizes and inputs is not None and seed_inputs and seed_inputs != tuple(inputs):
        raise UserError(f"--seed-from {run_dir}: its network reads {', '.join(seed_inputs)}, "
                        f"this run reads {', '.join(inputs)}")
    if sizes != mlp.sizes:
        prefix = inputs is not None and inputs[:len(seed_inputs)] == seed_inputs and sizes[1:] == mlp.sizes[1:]
        if not prefix or sizes[0] > mlp.sizes[0]:
            raise UserError(f"--seed-from {run_dir}: its network is {'-'.join(map(str, sizes))}, "
                            f"this run needs {'-'.join(map(str, mlp.sizes))}")
        seed_mlp = MLP(sizes[0], tuple(sizes[1:-1]), sizes[-1])
        layers = [(np.asarray(w), np.asarray(b)) for w, b in seed_mlp.unflatten(np.asarray(theta, np.float32))]
        w0 = np.zeros((mlp.sizes[0], sizes[1]), np.float32)
        w0[:sizes[0]] = layers[0][0]
        layers[0] = (w0, layers[0][1])
        theta = np.concatenate([np.concatenate([w.ravel(), b.ravel()]) for w, b in layers])
    return np.asarray(theta, np.float32)


def param_names(optimizer: Algorithm) -> list[str]:
    if hasattr(optimizer, "param_names"):
        return optimizer.param_names()
    return [f.name for f in dataclasses.fields(optimizer.default_params())]


def apply_overrides(optimizer: Algorithm, params, overrides: dict) -> object:
    """``--set algo.field=value`` overrides: known field, finite number (or bool), documented range."""
    allowed = param_names(optimizer)
    top, nested = {}, {}
    for key, value in overrides.items():
        if key not in allowed:
            raise UserError(f"--set {optimizer.name}.{key}: unknown parameter; {optimizer.name} has: {', '.join(allowed)}")
        if not isinstance(value, (bool, int, float)) or (not isinstance(value, bool) and not math.isfinite(value)):
            raise UserError(f"--set {optimizer.name}.{key}={value!r}: expected a finite number or true/false")
        lo, hi = RANGES.get(key, (-math.inf, math.inf))
        current = getattr(params, key, getattr(getattr(params, "es", None), key, None))
        if current is not None and isinstance(current, bool) != isinstance(value, bool):  # true is not 1.0
            kind = "true or false" if isinstance(current, bool) else "a number"
            raise UserError(f"--set {optimizer.name}.{key}={str(value).lower()}: expected {kind}")
        if key == "sigma0" and not isinstance(value, bool) and value <= 0:  # as --sigma0: a spread > 0
            raise UserError(f"--set {optimizer.name}.{key}={value}: must be > 0")
        if not isinstance(value, bool) and not lo <= value <= hi:
            raise UserError(f"--set {optimizer.name}.{key}={value}: outside the allowed range [{lo}, {hi}]")
        (top if key in {f.name for f in dataclasses.fields(params)} else nested)[key] = value
    params = dataclasses.replace(params, **top)
    if nested:
        params = dataclasses.replace(params, es=params.es.replace(**nested))
    return params
