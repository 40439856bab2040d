"""Pick-and-place (thesis §3.3, §5.6): gripper, object and the four sub-task routines, batched.

The world is the thesis arm with its two-finger gripper (``thesis6``). An object, a cube of
``OBJECT_SIZE`` on the floor, and a target point lie on the floor in front of the arm. The object's
grasp point is the centre of its footprint, (x, y, 0): the floor point the thesis's movement
networks aim at. The model is kinematic (no contact forces): docs/protocols.md gives the choices.

Sub-tasks (``SUBTASKS``, in the correct order), each a routine:

0. ``move_to_object``: a movement controller runs from the current pose toward the object's
   floor point; a held object moves with the tool.
1. ``grasp``: the fingers close until they touch the object. With the tool within
   ``GRASP_TOLERANCE`` of the grasp point (half the cube's width: the cube sits between the
   fingers) the fingers stop at ``CONTACT_ANGLE`` and the object is held; otherwise they close
   fully on nothing (a failed grasp). The thesis's movement networks only work from the start
   pose, so with ``return_to_start`` the arm then goes back to it, object in hand (§3.3).
2. ``move_to_target``: as 0, toward the target.
3. ``release``: the fingers open to 0; a held object drops to the floor below the tool.

An episode succeeds when, after the four decisions, the object lies on the floor within
``RELEASE_TOLERANCE`` of the target. State leaves put their feature axis first (like the reach
task), then any batch axes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import jax
import jax.numpy as jnp

from neuroarm.arms import Arm
from neuroarm.arms.kinematics import tool_position_jf

SUBTASKS = ("move_to_object", "grasp", "move_to_target", "release")
N_DECISIONS = 4
OBJECT_SIZE = 0.04  # m, side of the cube
GRASP_TOLERANCE = OBJECT_SIZE / 2  # m, tool to grasp point: the cube must lie between the fingers
RELEASE_TOLERANCE = OBJECT_SIZE / 2  # m, dropped object to target: the cube covers the target point
N_SUPERVISOR_INPUTS = 12  # object x, y, target x, y, six arm joints, two finger joints


def contact_angle(finger_length: float, size: float = OBJECT_SIZE) -> float:
    """Finger angle (rad) at which the tips touch a cube of ``size`` centred between them: a finger
    hinged on the gripper axis at angle phi from open has its tip ``L cos(phi)`` off the axis."""
    return math.acos(size / 2 / finger_length)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class PickPlaceState:
    """Episode state; shapes for one episode, batch axes after the feature axis."""

    q: jax.Array  # (J, ...) arm joints, rad
    fingers: jax.Array  # (2, ...) finger joints, rad (0 open)
    obj: jax.Array  # (2, ...) object's floor position x, y, m
    target: jax.Array  # (2, ...) m
    held: jax.Array  # (...) bool, the object is between the closed fingers
    grasp_failed: jax.Array  # (...) bool, a grasp closed on nothing


def _floor(xy: jax.Array) -> jax.Array:
    return jnp.concatenate([xy, jnp.zeros_like(xy[:1])])


@dataclasses.dataclass(frozen=True)
class PickPlace:
    """The pick-and-place world (hashable: a static argument of jitted code).

    Attributes:
        arm: the arm; needs a gripper.
        start: start pose, rad (length J).
        move: ``move(q0 (J, N), goal (3, N)) -> q (J, N)``: the movement routine (a multi-step
            network, or any controller), batched over N episodes.
        return_to_start: after a grasp the arm returns to ``start`` (thesis §3.3).
    """

    arm: Arm
    start: tuple[float, ...]
    move: Callable[[jax.Array, jax.Array], jax.Array]
    return_to_start: bool = True

    def __post_init__(self) -> None:
        if self.arm.gripper is None:
            raise ValueError(f"arm {self.arm.name!r} has no gripper")
        if len(self.start) != self.arm.n_joints:
            raise ValueError(f"start pose has {len(self.start)} angles, arm has {self.arm.n_joints} joints")

    @property
    def contact(self) -> float:
        return contact_angle(self.arm.gripper.finger_length)

    def reset(self, obj: jax.Array, target: jax.Array) -> PickPlaceState:
        """Arm at the start pose, fingers open; ``obj``, ``target`` (2, ...) floor x, y, m."""
        batch = obj.shape[1:]
        q = jnp.broadcast_to(jnp.asarray(self.start, obj.dtype).reshape((-1,) + (1,) * len(batch)),
                             (self.arm.n_joints,) + batch)
        false = jnp.zeros(batch, bool)
        return PickPlaceState(q=q, fingers=jnp.zeros((2,) + batch, obj.dtype), obj=obj, target=target,
                              held=false, grasp_failed=false)

    def observe(self, state: PickPlaceState) -> jax.Array:
        """Supervisor input (12, ...): object x, y, target x, y (m), arm joints, fingers (rad) (thesis §3.3)."""
        return jnp.concatenate([state.obj, state.target, state.q, state.fingers])

    def tool(self, q: jax.Array) -> jax.Array:
        return tool_position_jf(self.arm, q)

    def apply(self, state: PickPlaceState, subtask: jax.Array) -> PickPlaceState:
        """Run the routine ``subtask`` (...) int (index into ``SUBTASKS``) of every episode."""
        moving = (subtask == 0) | (subtask == 2)
        goal = jnp.where(subtask == 0, state.obj, state.target)
        flat = (-1,)
        moved = self.move(state.q.reshape(state.q.shape[:1] + flat), _floor(goal).reshape((3,) + flat))
        q = jnp.where(moving, moved.reshape(state.q.shape), state.q)
        tool = self.tool(q)

        grasp = subtask == 1
        near = jnp.linalg.norm(tool - _floor(state.obj), axis=0) <= GRASP_TOLERANCE
        caught = grasp & (state.held | near)
        fingers = jnp.where(grasp, jnp.where(caught, self.contact, self.arm.gripper.upper), state.fingers)
        held = state.held | caught
        if self.return_to_start:
            q = jnp.where(grasp, jnp.asarray(self.start, q.dtype).reshape((-1,) + (1,) * (q.ndim - 1)), q)
            tool = self.tool(q)

        release = subtask == 3
        fingers = jnp.where(release, 0.0, fingers)
        obj = jnp.where(held, tool[:2], state.obj)  # a held object moves with the tool; released, it drops below it
        return PickPlaceState(q=q, fingers=fingers, obj=obj, target=state.target, held=held & ~release,
                              grasp_failed=state.grasp_failed | (grasp & ~caught))

    def success(self, state: PickPlaceState) -> jax.Array:
        """(...) bool: the object lies on the floor within ``RELEASE_TOLERANCE`` of the target."""
        return ~state.held & (jnp.linalg.norm(state.obj - state.target, axis=0) <= RELEASE_TOLERANCE)

    def run(self, obj: jax.Array, target: jax.Array,
            choose: Callable[[int, jax.Array], jax.Array]) -> tuple[PickPlaceState, jax.Array, jax.Array]:
        """One episode per (obj, target) column: four decisions, each ``choose(k, observation (12, ...))
        -> subtask (...)`` followed by its routine.

        Returns:
            The final state, the observations (4, 12, ...) and the choices (4, ...) at the decisions.
        """
        state = self.reset(obj, target)
        observations, choices = [], []
        for k in range(N_DECISIONS):
            x = self.observe(state)
            c = choose(k, x)
            state = self.apply(state, c)
            observations.append(x)
            choices.append(c)
        return state, jnp.stack(observations), jnp.stack(choices)


def scripted(k: int, x: jax.Array) -> jax.Array:
    """The correct sub-task at decision ``k`` (the order of ``SUBTASKS``), for every episode."""
    return jnp.full(x.shape[1:], k, jnp.int32)


OUTCOMES = ("success", "wrong_subtask", "failed_grasp", "inaccurate_release")


def outcomes(pp: PickPlace, state: PickPlaceState, choices: jax.Array) -> jax.Array:
    """Each episode's outcome (...) int, an index into ``OUTCOMES``, counted once: success; else a
    wrong sub-task at any decision; else a grasp that closed on nothing; else the object was
    released too far from the target."""
    ok = pp.success(state)
    wrong = jnp.any(choices != jnp.arange(N_DECISIONS).reshape((-1,) + (1,) * (choices.ndim - 1)), axis=0)
    return jnp.where(ok, 0, jnp.where(wrong, 1, jnp.where(state.grasp_failed, 2, 3)))
