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
``toy-reach``: a two-link planar arm, tiny and fast, for tests.

Beyond both studies (docs/protocols.md, "Beyond the studies"; worlds in :mod:`neuroarm.tasks.worlds`):
``beyond-tracking`` (a target moving at 10 cm/s), ``beyond-moving-obstacles`` (1-3 spheres, some
crossing the path), ``beyond-noise`` / ``beyond-noise-free`` (reaching with and without sensor and
actuation noise in training), ``beyond-failures`` (a random joint locked per episode, thesis arm),
``arm-reach`` (any arm: ``--arm puma560``, ``--arm ur5``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable

import jax
import numpy as np

from neuroarm.arms import Arm, frames, get_arm, tool_position
from neuroarm.arms.kinematics import chain_points_jf
from neuroarm.baselines import expert_demonstrations
from neuroarm.controllers import MLP
from neuroarm.errors import UserError
from neuroarm.evaluate.rollout import World
from neuroarm.tasks import FloorSector, ReachTask
from neuroarm.tasks.obstacles import collides
from neuroarm.tasks.worlds import failed_joints, moving_spheres, tracking_paths

DEG = math.pi / 180.0
THESIS_START = tuple(v * DEG for v in (0, 20, 70, 0, 60, 0))
THESIS_SECTOR = FloorSector()
TRAIN_SEED, TEST_SEED = 1000, 2000  # fixed data sets, shared by every run (as in the thesis)


def thesis_targets(rng: np.random.Generator, n: int) -> np.ndarray:
    """Uniform targets on the thesis floor sector, (n, 3) metres."""
    return THESIS_SECTOR.uniform(rng, n)


def report_targets(rng: np.random.Generator, n: int) -> np.ndarray:
    """Targets uniform in joint space of oscar6 joints 1-3 (joint 1 within a 180 deg sweep), wrist centre, (n, 3) m.

    Joint 2 in [-60, 30] deg and joint 3 in [-150, -30] deg keep the wrist in front of and
    around shoulder height (docs/protocols.md).
    """
    arm = get_arm("oscar6-wrist")
    q = np.zeros((n, 6))
    q[:, 0] = rng.uniform(-90, 90, n) * DEG
    q[:, 1] = rng.uniform(-60, 30, n) * DEG
    q[:, 2] = rng.uniform(-150, -30, n) * DEG
    return np.asarray(frames(arm, q.astype(np.float32), upto=4)[:, 4], dtype=np.float64)


REPORT_START = tuple(v * DEG for v in (0, -30, -90, 0, 0, 0))
OBSTACLE_RADIUS = 0.08  # m, report §3.2 gives none (docs/protocols.md)
MIN_OBSTACLE_START_DISTANCE = 0.30  # m: closer targets leave no room for a sphere between tool and target


def midpoint_obstacles(arm: Arm, start, targets: np.ndarray, radius: float = OBSTACLE_RADIUS) -> np.ndarray:
    """One sphere per target at the midpoint between the start tool position and the target, (E, 1, 4)."""
    tool = np.asarray(tool_position(arm, np.asarray(start, np.float32)[None])[0], np.float64)
    centre = 0.5 * (tool + np.asarray(targets, np.float64))
    return np.concatenate([centre, np.full((len(centre), 1), radius)], axis=1)[:, None, :]


# Short faithful protocols (issue 20, docs/protocols.md): report targets whose distance from the start
# tool position lies in a band. The reach band makes the potential field's mean path on the 168
# training targets 31.8 cm (report Table 3.2: 31.04 cm); the obstacle band is the narrowest of the same
# width that leaves room for the midpoint sphere (MIN_OBSTACLE_START_DISTANCE).
REPORT_SHORT_BAND = (0.10, 0.25)  # m
REPORT_OBSTACLES_SHORT_BAND = (0.30, 0.45)  # m


def report_band_targets(rng: np.random.Generator, n: int, band: tuple[float, float] = REPORT_SHORT_BAND) -> np.ndarray:
    """Report targets (n, 3) m whose distance from the start tool position lies in ``band`` (rejection
    sampling: still uniform in the report's joint-space reach space within the band)."""
    tool = np.asarray(tool_position(get_arm("oscar6-wrist"), np.asarray(REPORT_START, np.float32)[None])[0], np.float64)
    keep: list[np.ndarray] = []
    while sum(len(k) for k in keep) < n:
        cand = report_targets(rng, 4 * n)
        d = np.linalg.norm(cand - tool, axis=1)
        keep.append(cand[(d >= band[0]) & (d <= band[1])])
    return np.concatenate(keep)[:n]


def report_obstacle_targets(rng: np.random.Generator, n: int, band: tuple[float, float] | None = None) -> np.ndarray:
    """Report targets (n, 3) that leave room for the midpoint obstacle: at least 0.30 m from the
    start tool position, and the sphere clear of the arm in its start pose (rejection sampling);
    ``band``: only targets at such a distance from the start tool position (short protocol)."""
    arm = get_arm("oscar6-wrist")
    points = chain_points_jf(arm, np.asarray(REPORT_START, np.float32)[:, None])
    keep: list[np.ndarray] = []
    while sum(len(k) for k in keep) < n:
        cand = report_targets(rng, 2 * n) if band is None else report_band_targets(rng, 2 * n, band)
        obs = midpoint_obstacles(arm, REPORT_START, cand)
        far = 2 * np.linalg.norm(obs[:, 0, :3] - cand, axis=1) >= MIN_OBSTACLE_START_DISTANCE
        free = ~np.asarray(collides(np.broadcast_to(np.asarray(points), points.shape[:2] + (len(cand),)),
                                    np.transpose(obs, (1, 2, 0)).astype(np.float32), 0.03))
        keep.append(cand[far & free])
    return np.concatenate(keep)[:n]


def toy_targets(rng: np.random.Generator, n: int) -> np.ndarray:
    """Planar targets at radius 0.3-0.8 m, azimuth -90..90 deg, z = 0."""
    return FloorSector(0.3, 0.8, -math.pi / 2, math.pi / 2).uniform(rng, n)


START_JITTER = 15 * DEG  # floor-pose starts: uniform +-15 deg on every joint around the IK pose
START_POSE_SHARE = 0.25  # floor-pose starts: this share of episodes starts at the protocol's start pose


def floor_pose_starts(rng: np.random.Generator, n: int, arm: Arm, start) -> np.ndarray:
    """Start poses (n, J) rad where a pick-and-place move begins: the arm over an object on the floor
    (IK approach from above to a uniform floor-sector point, each joint jittered by up to
    ``START_JITTER``, clipped to the limits) or, for a ``START_POSE_SHARE`` of episodes, ``start``."""
    points = thesis_targets(rng, n)
    q = expert_demonstrations(arm, points, start)["q"] + rng.uniform(-START_JITTER, START_JITTER, (n, arm.n_joints))
    q = np.clip(q, arm.lower, arm.upper)
    q[rng.random(n) < START_POSE_SHARE] = start
    return q


START_FAMILIES = {"floor-poses": floor_pose_starts}
ARM_SWEEP = 60 * DEG  # arm-poses targets: every active joint uniform within +-60 deg of the start pose


def arm_pose_targets(rng: np.random.Generator, n: int, arm: Arm, start) -> np.ndarray:
    """Tool positions (n, 3) m of poses uniform within ``ARM_SWEEP`` of ``start`` on every active joint
    (clipped to the limits): the reach space around the start pose of any arm, as the report's
    targets are for OSCAR-6."""
    q = np.tile(np.asarray(start, np.float64), (n, 1))
    idx = list(arm.active_indices)
    q[:, idx] += rng.uniform(-ARM_SWEEP, ARM_SWEEP, (n, len(idx)))
    q = np.clip(q, arm.lower, arm.upper)
    return np.asarray(tool_position(arm, q.astype(np.float32)), np.float64)


ARM_TARGET_FAMILIES = {"arm-poses": arm_pose_targets}

TARGET_FAMILIES: dict[str, Callable[[np.random.Generator, int], np.ndarray]] = {
    "thesis": thesis_targets, "report": report_targets, "report-obstacles": report_obstacle_targets,
    "report-short": report_band_targets,
    "report-obstacles-short": functools.partial(report_obstacle_targets, band=REPORT_OBSTACLES_SHORT_BAND),
    "toy": toy_targets,
}


@dataclasses.dataclass(frozen=True)
class Protocol:
    """Everything a run needs besides the optimizer."""

    name: str
    description: str
    arm: str
    n_steps: int
    inputs: tuple[str, ...]
    start: tuple[float, ...] | None
    hidden: tuple[int, ...]
    targets: str  # target family
    n_train: int
    n_test: int
    stratified_train: bool = False
    grid: tuple[int, int] = (5, 10)  # rings x sectors of the stratified training set
    default_evals: int = 100_000  # budget when a run does not give one
    max_delta_deg: float = 5.0
    max_cartesian: float = 0.05  # cartesian mode: largest tool displacement per axis and step, m
    residual: bool = False  # cartesian mode: the network's displacement adds to a step toward the target
    residual_base: str = "straight"  # that step: "straight", "cylindrical" or "ik" (ReachTask.residual_base)
    safety_margin: float = 0.0  # m, > 0: the task's safety filter between controller and arm (ReachTask)
    mode: str = "delta"  # ReachTask mode: "delta" (multi-step) or "absolute" (single-step)
    objective: str = "distance"  # "distance" (mean final distance), "imitation" (MSE to IK experts), "report"
    n_obstacles: int = 0  # spheres per episode, at the midpoint between start tool and target
    starts: str | None = None  # start-pose family (START_FAMILIES) per episode; None: every episode at ``start``
    world: str | None = None  # changing world (WORLDS): "tracking", "moving-spheres", "failures"; None: fixed
    residual_fade: bool = True  # cartesian residual fades near the target (ReachTask.residual_fade)
    run_full: bool = False  # the stop value is ignored; every episode runs n_steps
    sensor_noise: float = 0.0  # m, training's sensor noise (ReachTask.sensor_noise)
    actuation_noise: float = 0.0  # rad, training's executed-delta noise (ReachTask.actuation_noise)

    def make_task(self, arm: Arm | None = None, locked: tuple[int, ...] = ()) -> ReachTask:
        return ReachTask(arm or get_arm(self.arm), self.n_steps, self.max_delta_deg * DEG, self.inputs, self.start,
                         mode=self.mode, locked=locked, n_obstacles=self.n_obstacles, residual=self.residual,
                         max_cartesian=self.max_cartesian, residual_base=self.residual_base,
                         safety_margin=self.safety_margin, residual_fade=self.residual_fade, run_full=self.run_full,
                         moving_obstacles=self.world == "moving-spheres", sensor_noise=self.sensor_noise,
                         actuation_noise=self.actuation_noise)

    def obstacles_for(self, targets: np.ndarray, arm: Arm | None = None, start=None) -> np.ndarray | None:
        """The protocol's obstacles for ``targets`` (E, 1, 4), or ``None`` without obstacles
        (``start``: the start pose actually used, default the protocol's)."""
        if not self.n_obstacles:
            return None
        return midpoint_obstacles(arm or get_arm(self.arm), self.start if start is None else start, targets)

    def world_for(self, targets: np.ndarray, seed: int, arm: Arm | None = None, start=None):
        """``(obstacles (E, K, 4) or None, World or None)`` of a changing-world protocol for
        ``targets``, drawn with ``seed`` (:mod:`neuroarm.tasks.worlds`); ``(None, None)`` otherwise."""
        if self.world is None:
            return None, None
        arm = arm or get_arm(self.arm)
        start = self.start_for(arm) if start is None else start
        return WORLDS[self.world](self, np.random.default_rng(seed), targets, arm, start)

    def start_for(self, arm: Arm) -> tuple[float, ...]:
        return tuple(arm.start_pose) if self.start is None else self.start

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
        if self.targets in ARM_TARGET_FAMILIES:  # the arm's own reach space (arm-reach --arm ...)
            arm = arm or get_arm(self.arm)
            return ARM_TARGET_FAMILIES[self.targets](rng, n, arm, self.start_for(arm))
        return TARGET_FAMILIES[self.targets](rng, n)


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

_THESIS = dict(arm="thesis6", n_steps=20, start=THESIS_START, hidden=(20,), targets="thesis",
               n_train=50, n_test=1000, stratified_train=True)

_REPORT = dict(arm="oscar6-wrist", n_steps=30, inputs=("joints", "relative_scaled"), start=REPORT_START, hidden=(20,),
               targets="report", n_train=168, n_test=1000)
_SINGLE = dict(_THESIS, n_steps=1, inputs=("target_xy",), mode="absolute")

PROTOCOLS: dict[str, Protocol] = {p.name: p for p in (
    Protocol("thesis-singlestep", "thesis §3.2.2: 2-20-6 net outputs the six joint angles (sigmoid scaled to the limits), one step",
             **_SINGLE),
    Protocol("thesis-imitation", "thesis §3.2.4: the 2-20-6 single-step net fitted (MSE, rad²) to IK expert joint angles",
             objective="imitation", **_SINGLE),
    Protocol("thesis-multistep", "thesis §3.2.3: 11-20-7 net, relative target input, 20 steps",
             inputs=("joints", "target_xy", "relative"), **_THESIS),
    Protocol("thesis-multistep-norel", "thesis §5.2: multi-step without the relative target input (8-20-7)",
             inputs=("joints", "target_xy"), **_THESIS),
    Protocol("thesis-multistep-fine", "thesis-multistep (same arm, start, targets, 11-20-7 net) with target - tool "
             "read in centimetres instead of metres", inputs=("joints", "target_xy", "relative_cm"), **_THESIS),
    Protocol("thesis-singlestep-improved",
             "beyond the thesis: single-step 2-20-6 on 200 stratified targets, 300k evaluations by default",
             **dict(_SINGLE, grid=(10, 20), n_train=200, default_evals=300_000)),
    Protocol("thesis-multistep-improved",
             "beyond the thesis: multi-step 11-20-7 on 100 stratified targets, 300k evaluations by default",
             inputs=("joints", "target_xy", "relative"), **dict(_THESIS, grid=(10, 10), n_train=100, default_evals=300_000)),
    Protocol("thesis-multistep-anystart",
             "beyond the thesis: multi-step from random start poses (over the floor or the start pose), "
             "tool position in, target - tool in 10 cm units (14-20-7), 30 steps, 200 stratified targets, "
             "300k evaluations by default",
             inputs=("joints", "tool_xyz", "target_xy", "relative_scaled"),
             **dict(_THESIS, n_steps=30, grid=(10, 20), n_train=200, default_evals=300_000, starts="floor-poses")),
    Protocol("report-reach", "report §3.1: oscar6 joints 1-3, wrist centre, joints + relative target (10 cm units) in (6), "
             "3 deltas + stop out, 30 steps, fitness 0.6 TDR + 0.4 PLR", objective="report", **_REPORT),
    Protocol("report-obstacles", "report §3.2: report-reach plus a sphere between start and target, "
             "collisions along the arm, 3 obstacle sensors (15 inputs)", objective="report", n_obstacles=1,
             **dict(_REPORT, inputs=("joints", "relative_scaled", "obstacle_sensors"), targets="report-obstacles", n_train=96)),
    Protocol("report-reach-short", "report-reach (same arm, inputs, outputs, 30 steps, fitness) on short scenarios: "
             "targets 10-25 cm from the start tool position, calibrated so that the potential field's path matches "
             "report Table 3.2", objective="report", **dict(_REPORT, targets="report-short")),
    Protocol("report-obstacles-short", "report-obstacles (same sphere at the midpoint, sensors, fitness) on short "
             "scenarios: targets 30-45 cm from the start tool position, the shortest that leave room for the sphere",
             objective="report", n_obstacles=1, **dict(_REPORT, inputs=("joints", "relative_scaled", "obstacle_sensors"),
                                                        targets="report-obstacles-short", n_train=96)),
    Protocol("report-reach-improved", "beyond the report: report-reach with the cost distance + path beyond the "
             "straight line, target xyz and the relative target in 10 cm units as inputs (9-20-4), CMA-ES",
             objective="report-improved",
             **dict(_REPORT, inputs=("joints", "target_xyz", "relative_scaled"), default_evals=150_000)),
    Protocol("report-obstacles-improved", "beyond the report: report-obstacles with a residual Cartesian controller "
             "behind a safety filter: the network (joints, target - tool in 10 cm, the sphere's centre - tool and radius: "
             "10-20-4) corrects a 10 cm step toward the target along the cylindrical path around the base, turned into "
             "joint deltas by damped least squares; a control barrier function keeps every link 1 cm clear of the "
             "sphere; improved cost; 512 training scenarios", objective="report-improved", mode="cartesian",
             residual=True, residual_base="cylindrical", safety_margin=0.01, max_cartesian=0.10, n_obstacles=1,
             **dict(_REPORT, inputs=("joints", "relative_scaled", "obstacle_relative"), targets="report-obstacles",
                    n_train=512, default_evals=60_000)),
    Protocol("beyond-tracking", "beyond both studies: the report arm follows a target moving at 10 cm/s on a random "
             "smooth path (40 steps of 0.1 s; cost: mean distance over the second half); a residual Cartesian "
             "controller reading the target's last displacement (joints, target - tool in 10 cm, target velocity "
             "in cm per step: 9-20-4)", objective="tracking", mode="cartesian", residual=True,
             residual_base="cylindrical", residual_fade=False, max_cartesian=0.10, run_full=True, world="tracking",
             **dict(_REPORT, n_steps=40, inputs=("joints", "relative_scaled", "target_velocity"), n_train=256,
                    default_evals=60_000)),
    Protocol("beyond-moving-obstacles", "beyond both studies: report-obstacles-improved among 1-3 spheres placed between "
             "start and target, about half of them crossing the path at 5-10 cm/s; 40 steps, every one run; the "
             "network reads each sphere's position and displacement (joints, target - tool, 3 x (centre - tool, "
             "radius), 3 x velocity: 27-20-4)", objective="report-improved", mode="cartesian", residual=True,
             residual_base="cylindrical", safety_margin=0.01, max_cartesian=0.10, n_obstacles=3, run_full=True,
             world="moving-spheres",
             **dict(_REPORT, n_steps=40, inputs=("joints", "relative_scaled", "obstacle_relative", "obstacle_velocity"),
                    targets="report-obstacles", n_train=256, default_evals=25_000)),
    Protocol("beyond-noise", "beyond both studies: report-reach-improved (9-20-4, joint deltas) evolved with 1 cm "
             "sensor noise (target; joints 1 cm / reach) and 0.25 deg noise on every executed joint step",
             objective="report-improved", sensor_noise=0.01, actuation_noise=0.25 * DEG,
             **dict(_REPORT, inputs=("joints", "target_xyz", "relative_scaled"), n_train=256, default_evals=100_000)),
    Protocol("beyond-noise-free", "beyond both studies: beyond-noise's task, network and targets evolved without noise",
             objective="report-improved",
             **dict(_REPORT, inputs=("joints", "target_xyz", "relative_scaled"), n_train=256, default_evals=100_000)),
    Protocol("beyond-failures", "beyond both studies: thesis multi-step with one random joint locked per episode "
             "(none in one of seven) and the joints' health as input (joints, target x y, target - tool in 10 cm, "
             "health: 17-20-7), 30 steps, 200 stratified targets",
             inputs=("joints", "target_xy", "relative_scaled", "joint_health"), world="failures",
             **dict(_THESIS, n_steps=30, grid=(10, 20), n_train=200, default_evals=200_000)),
    Protocol("arm-reach", "beyond both studies: any arm (--arm; default ur5) from its start pose to targets of poses "
             "within +-60 deg of it on every active joint; joints, target xyz, target - tool in 10 cm in; joint "
             "deltas + stop out; 30 steps; improved cost", arm="ur5", n_steps=30,
             inputs=("joints", "target_xyz", "relative_scaled"), start=None, hidden=(20,), targets="arm-poses",
             n_train=256, n_test=1000, objective="report-improved", default_evals=150_000),
    Protocol("toy-reach", "two-link planar arm, 10 targets, 10 steps of up to 15 deg, 5-8-3 net (tests)",
             arm="planar2", n_steps=10, inputs=("joints", "relative"), start=(0.0, 90 * DEG), hidden=(8,),
             targets="toy", n_train=10, n_test=100, max_delta_deg=15.0),
)}


def get_protocol(name: str) -> Protocol:
    if name not in PROTOCOLS:
        raise UserError(f"unknown protocol {name!r}; available: {', '.join(sorted(PROTOCOLS))}")
    return PROTOCOLS[name]
