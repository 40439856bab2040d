"""The protocols as data: names, descriptions, arms, input blocks, network and budget of every
study's protocol (docs/protocols.md), importable without JAX.

``neuroarm protocols`` lists this table; :mod:`neuroarm.experiments.protocols` turns each entry
into a :class:`~neuroarm.experiments.protocols.Protocol` that builds the task, the network and
the target sets (JAX). Adding a protocol: one ``ProtocolSpec(...)`` in ``PROTOCOL_SPECS``.
"""

from __future__ import annotations

import dataclasses
import math

from neuroarm.arms import Arm, get_arm
from neuroarm.tasks.sizes import TaskShape

DEG = math.pi / 180.0
THESIS_START = tuple(v * DEG for v in (0, 20, 70, 0, 60, 0))
REPORT_START = tuple(v * DEG for v in (0, -30, -90, 0, 0, 0))
TRAIN_SEED, TEST_SEED = 1000, 2000  # fixed data sets, shared by every run (as in the thesis)


@dataclasses.dataclass(frozen=True)
class ProtocolSpec:
    """A protocol's numbers and names: what :class:`neuroarm.experiments.protocols.Protocol` builds a run from."""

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
    residual_base: str = "straight"  # that step: "straight", "straight-clear", "cylindrical", "ik" or "resolving-ik" (ReachTask.residual_base)
    safety_margin: float = 0.0  # m, > 0: the task's safety filter between controller and arm (ReachTask)
    mode: str = "delta"  # ReachTask mode: "delta" (multi-step) or "absolute" (single-step)
    objective: str = "distance"  # "distance", "imitation", "report", "report-improved", "tracking", "scene" (objectives.py)
    n_obstacles: int = 0  # spheres per episode, at the midpoint between start tool and target
    starts: str | None = None  # start-pose family (START_FAMILIES) per episode; None: every episode at ``start``
    world: str | None = None  # changing world (WORLDS): "tracking", "moving-spheres", "failures"; None: fixed
    residual_fade: bool = True  # cartesian residual fades near the target (ReachTask.residual_fade)
    run_full: bool = False  # the stop value is ignored; every episode runs n_steps
    sensor_noise: float = 0.0  # m, training's sensor noise (ReachTask.sensor_noise)
    actuation_noise: float = 0.0  # rad, training's executed-delta noise (ReachTask.actuation_noise)
    floor_z: float | None = None  # m, the floor no link may go below (ReachTask.floor_z); None: no floor
    floor_link_radius: float | None = None  # m, the links' radius against the floor (None: their capsules')
    scene: str | None = None  # a scene protocol: its default scene (examples/scenes/NAME.yaml; --scene replaces it)
    self_collision: bool = False  # the arm's links collide with each other (ReachTask.self_collision)
    filter_retries: int = 0  # the safety filter halves a flagged step up to this many times (ReachTask.filter_retries)
    filter_slide: float = 0.0  # a step the barrier cuts keeps its pace along the surface, up to this factor (ReachTask.filter_slide)
    filter_links: int = 0  # sweeps with which the filter keeps every link's barrier condition (ReachTask.filter_links)

    def start_for(self, arm: Arm) -> tuple[float, ...]:
        return tuple(arm.start_pose) if self.start is None else self.start

    def shape(self, arm: Arm | None = None) -> TaskShape:
        """What fixes the task's observation and action sizes (``arm``: default the protocol's)."""
        # sizes depend on whether a task has primitives, not on their kinds (obstacle_relative: the nearest one)
        return TaskShape(arm or get_arm(self.arm), self.inputs, self.mode, self.n_obstacles,
                         scene_slots=(("any", 1),) if self.scene else (), floor_z=self.floor_z)

    def net_sizes(self, arm: Arm | None = None) -> tuple[int, ...]:
        """Layer sizes (inputs, hidden..., outputs) of the protocol's network, as ``make_mlp`` builds it."""
        shape = self.shape(arm)
        return (shape.obs_size, *self.hidden, shape.action_size)


def n_weights(sizes: tuple[int, ...]) -> int:
    """Weights and biases of a fully connected network with layer ``sizes`` (:class:`~neuroarm.controllers.MLP`)."""
    return sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:]))


_THESIS = dict(arm="thesis6", n_steps=20, start=THESIS_START, hidden=(20,), targets="thesis",
               n_train=50, n_test=1000, stratified_train=True)
# the thesis arm stands on the floor of its CoppeliaSim scene; its links are segments against it, so a
# tool on a floor target touches the floor without penetrating it (docs/protocols.md, "The floor")
THESIS_FLOOR = dict(floor_z=0.0, floor_link_radius=0.0)

_REPORT = dict(arm="oscar6-wrist", n_steps=30, inputs=("joints", "relative_scaled"), start=REPORT_START, hidden=(20,),
               targets="report", n_train=168, n_test=1000)
_SINGLE = dict(_THESIS, n_steps=1, inputs=("target_xy",), mode="absolute", **THESIS_FLOOR)

_SCENE_REACH = ProtocolSpec("scene-reach", "beyond both studies: any arm (--arm; default ur5, its own collision capsules) in a "
         "scene file (--scene; default examples/scenes/table-boxes.yaml): floor, table, shelf, boxes, self-collision; "
         "a residual Cartesian controller behind the safety filter (every link 1 cm clear of every primitive and "
         "of the other links; a step it cuts keeps up to 3x its pace along the surface; a step its check flags is "
         "halved up to 3 times, then held): the network (joints, target - tool in 10 cm, nearest primitive point - tool and "
         "its distance) corrects a 10 cm straight step toward the target, to which the links add, in the tool's "
         "null space, a motion up their clearance field and, where the scene names an approach direction, a turn of the "
         "tool toward it (straight-clear); 64 training scenarios, 1000 test "
         "scenarios of the scene drawn with another seed", arm="ur5", n_steps=30,
         inputs=("joints", "relative_scaled", "obstacle_relative"), start=None, hidden=(20,), targets="scene",
         n_train=64, n_test=1000, objective="report-improved", mode="cartesian", residual=True,
         residual_base="straight-clear", safety_margin=0.01, max_cartesian=0.10, default_evals=3_000,
         scene="table-boxes", self_collision=True, filter_retries=3, filter_slide=3.0)


PROTOCOL_SPECS: dict[str, ProtocolSpec] = {p.name: p for p in (
    ProtocolSpec("thesis-singlestep", "thesis §3.2.2: 2-20-6 net outputs the six joint angles (sigmoid scaled to the limits), one step",
             **_SINGLE),
    ProtocolSpec("thesis-imitation", "thesis §3.2.4: the 2-20-6 single-step net fitted (MSE, rad²) to IK expert joint angles",
             objective="imitation", **_SINGLE),
    ProtocolSpec("thesis-multistep", "thesis §3.2.3: 11-20-7 net, relative target input, 20 steps",
             inputs=("joints", "target_xy", "relative"), **_THESIS, **THESIS_FLOOR),
    ProtocolSpec("thesis-multistep-norel", "thesis §5.2: multi-step without the relative target input (8-20-7)",
             inputs=("joints", "target_xy"), **_THESIS, **THESIS_FLOOR),
    ProtocolSpec("thesis-multistep-fine", "thesis-multistep (same arm, start, targets, 11-20-7 net) with target - tool "
             "read in centimetres instead of metres", inputs=("joints", "target_xy", "relative_cm"), **_THESIS, **THESIS_FLOOR),
    ProtocolSpec("thesis-singlestep-improved",
             "beyond the thesis: single-step 2-20-6 on 200 stratified targets, 300k evaluations by default",
             **dict(_SINGLE, grid=(10, 20), n_train=200, default_evals=300_000)),
    ProtocolSpec("thesis-multistep-improved",
             "beyond the thesis: multi-step 11-20-7 on 100 stratified targets, 300k evaluations by default",
             inputs=("joints", "target_xy", "relative"),
             **dict(_THESIS, grid=(10, 10), n_train=100, default_evals=300_000, **THESIS_FLOOR)),
    ProtocolSpec("thesis-multistep-anystart",
             "beyond the thesis: multi-step from random start poses (over the floor or the start pose), "
             "tool position in, target - tool in 10 cm units (14-20-7), 30 steps, 200 stratified targets, "
             "300k evaluations by default",
             inputs=("joints", "tool_xyz", "target_xy", "relative_scaled"),
             **dict(_THESIS, n_steps=30, grid=(10, 20), n_train=200, default_evals=300_000, starts="floor-poses",
                    **THESIS_FLOOR)),
    ProtocolSpec("report-reach", "report §3.1: oscar6 joints 1-3, wrist centre, joints + relative target (10 cm units) in (6), "
             "3 deltas + stop out, 30 steps, fitness 0.6 TDR + 0.4 PLR", objective="report", **_REPORT),
    ProtocolSpec("report-obstacles", "report §3.2: report-reach plus a sphere between start and target, "
             "collisions along the arm, 3 obstacle sensors (15 inputs)", objective="report", n_obstacles=1,
             **dict(_REPORT, inputs=("joints", "relative_scaled", "obstacle_sensors"), targets="report-obstacles", n_train=96)),
    ProtocolSpec("report-reach-short", "report-reach (same arm, inputs, outputs, 30 steps, fitness) on short scenarios: "
             "targets 10-25 cm from the start tool position, calibrated so that the potential field's path matches "
             "report Table 3.2", objective="report", **dict(_REPORT, targets="report-short")),
    ProtocolSpec("report-obstacles-short", "report-obstacles (same sphere at the midpoint, sensors, fitness) on short "
             "scenarios: targets 30-45 cm from the start tool position, the shortest that leave room for the sphere",
             objective="report", n_obstacles=1, **dict(_REPORT, inputs=("joints", "relative_scaled", "obstacle_sensors"),
                                                        targets="report-obstacles-short", n_train=96)),
    ProtocolSpec("report-reach-improved", "beyond the report: report-reach with the cost distance + path beyond the "
             "straight line, target xyz and the relative target in 10 cm units as inputs (9-20-4), CMA-ES",
             objective="report-improved",
             **dict(_REPORT, inputs=("joints", "target_xyz", "relative_scaled"), default_evals=150_000)),
    ProtocolSpec("report-obstacles-improved", "beyond the report: report-obstacles with a residual Cartesian controller "
             "behind a safety filter: the network (joints, target - tool in 10 cm, the sphere's centre - tool and radius: "
             "10-20-4) corrects a 10 cm step toward the target along the cylindrical path around the base, turned into "
             "joint deltas by damped least squares; a control barrier function keeps every link 1 cm clear of the "
             "sphere; improved cost; 512 training scenarios", objective="report-improved", mode="cartesian",
             residual=True, residual_base="cylindrical", safety_margin=0.01, max_cartesian=0.10, n_obstacles=1,
             **dict(_REPORT, inputs=("joints", "relative_scaled", "obstacle_relative"), targets="report-obstacles",
                    n_train=512, default_evals=60_000)),
    ProtocolSpec("beyond-tracking", "beyond both studies: the report arm follows a target moving at 10 cm/s on a random "
             "smooth path (40 steps of 0.1 s; cost: mean distance over the second half); a residual Cartesian "
             "controller reading the target's last displacement (joints, target - tool in 10 cm, target velocity "
             "in cm per step: 9-20-4)", objective="tracking", mode="cartesian", residual=True,
             residual_base="cylindrical", residual_fade=False, max_cartesian=0.10, run_full=True, world="tracking",
             **dict(_REPORT, n_steps=40, inputs=("joints", "relative_scaled", "target_velocity"), n_train=256,
                    default_evals=60_000)),
    ProtocolSpec("beyond-moving-obstacles", "beyond both studies: report-obstacles-improved among 1-3 spheres placed between "
             "start and target, about half of them crossing the path at 5-10 cm/s; 40 steps, every one run; the "
             "network reads each sphere's position and displacement (joints, target - tool, 3 x (centre - tool, "
             "radius), 3 x velocity: 27-20-4)", objective="report-improved", mode="cartesian", residual=True,
             residual_base="cylindrical", safety_margin=0.01, max_cartesian=0.10, n_obstacles=3, run_full=True,
             world="moving-spheres",
             **dict(_REPORT, n_steps=40, inputs=("joints", "relative_scaled", "obstacle_relative", "obstacle_velocity"),
                    targets="report-obstacles", n_train=256, default_evals=25_000)),
    ProtocolSpec("beyond-noise", "beyond both studies: report-reach-improved (9-20-4, joint deltas) evolved with 1 cm "
             "sensor noise (target; joints 1 cm / reach) and 0.25 deg noise on every executed joint step",
             objective="report-improved", sensor_noise=0.01, actuation_noise=0.25 * DEG,
             **dict(_REPORT, inputs=("joints", "target_xyz", "relative_scaled"), n_train=256, default_evals=100_000)),
    ProtocolSpec("beyond-noise-free", "beyond both studies: beyond-noise's task, network and targets evolved without noise",
             objective="report-improved",
             **dict(_REPORT, inputs=("joints", "target_xyz", "relative_scaled"), n_train=256, default_evals=100_000)),
    ProtocolSpec("beyond-failures", "beyond both studies: thesis multi-step with one random joint locked per episode "
             "(none in one of seven) and the joints' health as input (joints, target x y, target - tool in 10 cm, "
             "health: 17-20-7), 30 steps, 200 stratified targets",
             inputs=("joints", "target_xy", "relative_scaled", "joint_health"), world="failures",
             **dict(_THESIS, n_steps=30, grid=(10, 20), n_train=200, default_evals=200_000)),
    ProtocolSpec("arm-reach", "beyond both studies: any arm (--arm; default ur5) from its start pose to targets of poses "
             "within +-60 deg of it on every active joint; joints, target xyz, target - tool in 10 cm in; joint "
             "deltas + stop out; 30 steps; improved cost", arm="ur5", n_steps=30,
             inputs=("joints", "target_xyz", "relative_scaled"), start=None, hidden=(20,), targets="arm-poses",
             n_train=256, n_test=1000, objective="report-improved", default_evals=150_000),
    _SCENE_REACH,
    dataclasses.replace(
        _SCENE_REACH, name="scene-reach-ik", residual_base="resolving-ik", objective="scene", filter_slide=0.0,
        description="scene-reach with the re-solving IK's joint step as the base the network corrects (10 "
                    "damped-least-squares iterations from the current pose each step, the move to that solution "
                    "within +-5 deg a joint) instead of the straight tool step, and a cost that counts misses "
                    "(distance + 10 cm per episode beyond 1 cm + 0.03 x the detour + 1 m per collision); the "
                    "same inputs, scenarios and budget, and the filter without scene-reach's slide"),
    ProtocolSpec("toy-reach", "two-link planar arm, 10 targets, 10 steps of up to 15 deg, 5-8-3 net (tests)",
             arm="planar2", n_steps=10, inputs=("joints", "relative"), start=(0.0, 90 * DEG), hidden=(8,),
             targets="toy", n_train=10, n_test=100, max_delta_deg=15.0),
)}


PIPELINES = {  # pick-and-place pipelines (neuroarm.experiments.pickplace): movement protocol + supervisor
    "thesis-pickplace": dict(movement_protocol="thesis-multistep", return_to_start=True,
                             description="thesis §3.3/§5.6: multi-step movement network (500k evaluations), "
                                         "supervisor 12-20-4 fitted to 20,000 scripted pairs (400k), 1000 episodes"),
    "thesis-pickplace-anystart": dict(movement_protocol="thesis-multistep-anystart", return_to_start=False,
                                      movement_evals=None,
                                      description="beyond the thesis: a movement network from random start poses, "
                                                  "no return to the start pose after grasping"),
}
