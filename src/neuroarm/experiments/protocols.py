"""Protocols: arm + task + network + target sets of each study (docs/protocols.md says why).

``thesis-multistep`` (thesis §3.2.3): thesis6, inputs 6 joints + target x, y + target relative
to the tool x, y, z (11), 7 outputs (6 deltas within +-5 deg, stop), 20 steps, 50 stratified
training targets, 1000 uniform test targets drawn with another seed, cost = mean final distance.
``thesis-multistep-norel``: the same without the relative position (8 inputs).
``thesis-multistep-fine``: the same task and net reading the relative position in centimetres
(the thesis reads metres), so sub-millimetre errors still move the net.
``report-reach`` (report §3.1, used by the benchmark): oscar6 joints 1-3, tool at the wrist
centre, joints + target - tool in 10 cm units (6 inputs), 30 steps, 168 targets.
``thesis-singlestep`` (§3.2.2): 2-20-6 net, target x, y in, six joint angles out, one step.
``thesis-imitation`` (§3.2.4): the same net fitted to IK expert angles (MSE).
``thesis-singlestep-improved`` / ``thesis-multistep-improved``: more training targets, longer
default budgets (docs/protocols.md).
``thesis-multistep-anystart`` (beyond the thesis, pick-and-place §3.3): episodes start from
random poses (the IK pose over a random floor point, jittered, or the thesis start pose), so the
arm need not return to the start pose between sub-tasks; the tool position is an input.
``scene-reach``: any arm in a scene file (--arm, --scene; :mod:`neuroarm.experiments.scene_setup`).
``toy-reach``: a two-link planar arm, tiny and fast, for tests.

Beyond both studies (docs/protocols.md, "Beyond the studies"; worlds in :mod:`neuroarm.tasks.worlds`):
``beyond-tracking`` (a target moving at 10 cm/s), ``beyond-moving-obstacles`` (1-3 spheres, some
crossing the path), ``beyond-noise`` / ``beyond-noise-free`` (reaching with and without sensor and
actuation noise in training), ``beyond-failures`` (a random joint locked per episode, thesis arm),
``arm-reach`` (any arm: ``--arm puma560``, ``--arm ur5``).
"""

from __future__ import annotations

import dataclasses

import jax
import numpy as np

from neuroarm.arms import Arm, get_arm, tool_position
from neuroarm.arms.kinematics import chain_points_jf
from neuroarm.arms.numpy_fk import chain_points as chain_points_np
from neuroarm.baselines import expert_demonstrations
from neuroarm.controllers import MLP
from neuroarm.errors import UserError
from neuroarm.evaluate.rollout import World
from neuroarm.experiments.protocol_table import (DEG, PROTOCOL_SPECS, REPORT_START, TEST_SEED, THESIS_START, TRAIN_SEED,
                                                 ProtocolSpec)
# the target families live in NumPy (neuroarm targets draws them without JAX); their names stay importable here
from neuroarm.experiments.target_families import (ARM_SWEEP, ARM_TARGET_FAMILIES, MIN_OBSTACLE_START_DISTANCE,
                                                  OBSTACLE_RADIUS, REPORT_OBSTACLES_SHORT_BAND, REPORT_SHORT_BAND,
                                                  TARGET_FAMILIES, THESIS_SECTOR, arm_pose_targets, draw_targets,
                                                  midpoint_obstacles, protocol_obstacles, report_band_targets,
                                                  report_obstacle_targets, report_targets, thesis_targets, toy_targets)
from neuroarm.experiments.scene_setup import load_scene, task_slots
from neuroarm.scenes.mount import in_arm_frame
from neuroarm.tasks.actions_numpy import approach_cosine
from neuroarm.scenes.schema import Scene
from neuroarm.tasks import ReachTask
from neuroarm.tasks.worlds import failed_joints, moving_spheres, tracking_paths

__all__ = ["ARM_SWEEP", "ARM_TARGET_FAMILIES", "DEG", "FAILURE_INTACT_SHARE", "MIN_OBSTACLE_START_DISTANCE",
           "OBSTACLE_RADIUS", "PROTOCOLS", "REPORT_OBSTACLES_SHORT_BAND", "REPORT_SHORT_BAND", "REPORT_START",
           "START_FAMILIES", "START_JITTER", "START_POSE_SHARE", "START_REDRAWS", "TARGET_FAMILIES", "TEST_SEED",
           "THESIS_SECTOR", "THESIS_START", "TRACKING_SPEED", "TRAIN_SEED", "WORLDS", "Protocol", "arm_pose_targets",
           "below_floor", "floor_pose_starts",
           "get_protocol", "midpoint_obstacles", "report_band_targets", "report_obstacle_targets", "report_targets",
           "thesis_targets", "toy_targets"]

START_JITTER = 15 * DEG  # floor-pose starts: uniform +-15 deg on every joint around the IK pose
START_POSE_SHARE = 0.25  # floor-pose starts: this share of episodes starts at the protocol's start pose
START_REDRAWS = 20  # floor-pose starts: jitters drawn again while a link is below the floor


def floor_pose_starts(rng: np.random.Generator, n: int, arm: Arm, start) -> np.ndarray:
    """Start poses (n, J) rad where a pick-and-place move begins: the arm over an object on the floor
    (IK approach from above to a uniform floor-sector point, each joint jittered by up to
    ``START_JITTER``, clipped to the limits, the jitter drawn again, up to ``START_REDRAWS`` times,
    while a link is below the floor z = 0, else the start pose) or, for a ``START_POSE_SHARE`` of
    episodes, ``start``."""
    points = thesis_targets(rng, n)
    ik = expert_demonstrations(arm, points, start)["q"]
    q = np.clip(ik + rng.uniform(-START_JITTER, START_JITTER, (n, arm.n_joints)), arm.lower, arm.upper)
    for _ in range(START_REDRAWS):
        low = below_floor(arm, q)
        if not low.any():
            break
        q[low] = np.clip(ik[low] + rng.uniform(-START_JITTER, START_JITTER, (int(low.sum()), arm.n_joints)),
                         arm.lower, arm.upper)
    q[below_floor(arm, q)] = start
    q[rng.random(n) < START_POSE_SHARE] = start
    return q


def below_floor(arm: Arm, q: np.ndarray, floor_z: float = 0.0) -> np.ndarray:
    """Whether a link of each pose ``q`` (n, J) rad, but the first (standing on the floor), goes
    below ``floor_z`` (m): its chain points as the simulator computes them (float32, to the bit)."""
    return chain_points_np(arm, np.asarray(q, np.float32))[:, 1:, 2].min(axis=1) < floor_z


START_FAMILIES = {"floor-poses": floor_pose_starts}


@dataclasses.dataclass(frozen=True)
class Protocol(ProtocolSpec):
    """Everything a run needs besides the optimizer: the fields of
    :class:`~neuroarm.experiments.protocol_table.ProtocolSpec`, and what builds the run from them."""

    def make_task(self, arm: Arm | None = None, locked: tuple[int, ...] = (), scene: Scene | None = None) -> ReachTask:
        """The protocol's task on ``arm`` (default the protocol's); a scene protocol's with the slots
        and link radius of ``scene`` (default its shipped scene; :mod:`neuroarm.experiments.scene_setup`)."""
        extra, arm = {}, arm or get_arm(self.arm)
        if self.scene is not None:
            scene = scene or load_scene(self)
            approach = in_arm_frame(scene, arm.name).target.approach_unit() if self.residual_base == "straight-clear" else None
            extra = dict(scene_slots=task_slots(scene), link_radius=scene.link_radius, approach=approach)
        task = ReachTask(arm, self.n_steps, self.max_delta_deg * DEG, self.inputs, self.start,
                         mode=self.mode, locked=locked, n_obstacles=self.n_obstacles, residual=self.residual,
                         max_cartesian=self.max_cartesian, residual_base=self.residual_base,
                         safety_margin=self.safety_margin, residual_fade=self.residual_fade, run_full=self.run_full,
                         moving_obstacles=self.world == "moving-spheres", sensor_noise=self.sensor_noise,
                         actuation_noise=self.actuation_noise, floor_z=self.floor_z,
                         floor_link_radius=self.floor_link_radius, self_collision=self.self_collision,
                         filter_retries=self.filter_retries, filter_slide=self.filter_slide,
                         filter_links=self.filter_links, **extra)
        if task.approach is not None and approach_cosine(task.arm, task.start_pose, task.approach) < -1 + 1e-6:
            raise UserError(f"scene {scene.name!r}: target.approach {list(scene.target.approach)} is opposite to the tool's "
                            f"axis in {task.arm.name}'s start pose: the turn toward it has no gradient there and would "
                            f"never begin; tilt it by a degree or more")
        return task

    def obstacles_for(self, targets: np.ndarray, arm: Arm | None = None, start=None) -> np.ndarray | None:
        """The protocol's obstacles for ``targets`` (E, 1, 4), or ``None`` without obstacles
        (``start``: the start pose actually used, default the protocol's)."""
        return protocol_obstacles(self, targets, arm, start)

    def world_for(self, targets: np.ndarray, seed: int, arm: Arm | None = None, start=None):
        """``(obstacles (E, K, 4) or None, World or None)`` of a changing-world protocol for
        ``targets``, drawn with ``seed`` (:mod:`neuroarm.tasks.worlds`); ``(None, None)`` otherwise."""
        if self.world is None:
            return None, None
        arm = arm or get_arm(self.arm)
        start = self.start_for(arm) if start is None else start
        return WORLDS[self.world](self, np.random.default_rng(seed), targets, arm, start)

    def noise_key(self, split: str):
        """The fixed noise key of the ``train`` or ``test`` set of a noisy protocol, else ``None``."""
        if not (self.sensor_noise or self.actuation_noise):
            return None
        return jax.random.PRNGKey({"train": TRAIN_SEED, "test": TEST_SEED}[split] + 3)

    def starts_for(self, targets: np.ndarray, seed: int, arm: Arm | None = None) -> np.ndarray | None:
        """Each episode's start pose (E, J) rad, drawn with ``seed``, or ``None`` (all at ``start``)."""
        if self.starts is None:
            return None
        return START_FAMILIES[self.starts](np.random.default_rng(seed), len(targets), arm or get_arm(self.arm), self.start)

    def make_mlp(self, task: ReachTask, hidden: tuple[int, ...] | None = None) -> MLP:
        return MLP(task.obs_size, tuple(self.hidden if hidden is None else hidden), task.action_size)

    def train_targets(self, arm: Arm | None = None) -> np.ndarray:
        rng = np.random.default_rng(TRAIN_SEED)
        if self.stratified_train:
            return THESIS_SECTOR.stratified(rng, *self.grid)
        return self.draw_targets(rng, self.n_train, arm)

    def test_targets(self, arm: Arm | None = None) -> np.ndarray:
        return self.draw_targets(np.random.default_rng(TEST_SEED), self.n_test, arm)

    def draw_targets(self, rng: np.random.Generator, n: int, arm: Arm | None = None) -> np.ndarray:
        """``n`` targets (n, 3) m of the protocol's family drawn with ``rng`` (``arm``: the arm-poses family's arm)."""
        return draw_targets(self, rng, n, arm)


def _tracking_world(protocol: Protocol, rng, targets, arm, start):
    return None, World(target_path=tracking_paths(rng, targets, protocol.n_steps, TRACKING_SPEED).astype(np.float32))


def _sphere_world(protocol: Protocol, rng, targets, arm, start, n_spheres=None, n_moving=None):
    q0 = np.asarray(start, np.float32)
    chain0 = np.asarray(chain_points_jf(arm, q0[:, None]))[:, :, 0]
    tool0 = np.asarray(tool_position(arm, q0[None]), np.float64)[0]
    obstacles, vel = moving_spheres(rng, chain0, tool0, np.asarray(targets, np.float64), protocol.n_steps,
                                    protocol.n_obstacles, n_spheres, n_moving)
    return obstacles.astype(np.float32), World(obstacle_vel=vel.astype(np.float32))


def _failure_world(protocol: Protocol, rng, targets, arm, start):
    return None, World(free=failed_joints(rng, len(targets), arm.active, FAILURE_INTACT_SHARE))


TRACKING_SPEED = 0.10  # m/s, beyond-tracking's target speed
FAILURE_INTACT_SHARE = 1 / 7  # beyond-failures: episodes with no joint locked (one in seven, as one of six joints each)
WORLDS = {"tracking": _tracking_world, "moving-spheres": _sphere_world, "failures": _failure_world}

PROTOCOLS: dict[str, Protocol] = {name: Protocol(**{f.name: getattr(spec, f.name) for f in dataclasses.fields(spec)})
                                  for name, spec in PROTOCOL_SPECS.items()}

def get_protocol(name: str) -> Protocol:
    if name not in PROTOCOLS:
        raise UserError(f"unknown protocol {name!r}; available: {', '.join(sorted(PROTOCOLS))}")
    return PROTOCOLS[name]
