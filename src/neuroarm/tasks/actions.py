"""Action adapters: what a controller's output means, and the joint step it asks for.

Each adapter is one mode of :class:`~neuroarm.tasks.reach.ReachTask` (``ACTIONS[task.mode]``):

- ``delta`` (multi-step, thesis §3.2.3): one change per active joint, rad, within +-``max_delta``,
  then a stop value; the episode ends when stop > ``stop_threshold`` (that step is not applied).
- ``absolute`` (single-step, thesis §3.2.2): the active joint angles themselves, within the joint
  limits ("scaled to [minimum, maximum] joint angle", thesis §4); no stop value.
- ``cartesian`` (beyond both studies): a tool displacement (x, y, z, m, each within
  +-``max_cartesian``) and the stop value, turned into joint changes by damped least squares on
  the tool Jacobian (:func:`neuroarm.arms.jacobian.dls_step`), scaled down as a whole so no joint
  moves more than ``max_delta``. With ``residual`` the displacement corrects a base step
  (``RESIDUAL_BASES``): a network outputting zero (all outputs 0.5) already reaches every free target.

Network outputs are sigmoids in (0, 1); :meth:`ActionAdapter.from_unit` maps them to the action.
Adding a mode: one class here with ``name``, ``kind``, ``from_unit`` and (for
``kind = "delta"``) ``deltas``, an entry in ``ACTIONS``, and its size in
:data:`neuroarm.tasks.sizes.ACTION_SIZES`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from neuroarm.arms.jacobian import (column, dls_from_columns, dls_step, jacobian_columns, norm, resolved_ik,
                                    scaled_to_limit, tool_columns)
from neuroarm.arms.oscar_ik import check_oscar_wrist, delta_to_nearest
from neuroarm.arms.kinematics import chain_frames
from neuroarm.tasks.actions_numpy import APPROACH, RESOLVING_IK, STRAIGHT_CLEAR
from neuroarm.tasks import scene as scene_core
from neuroarm.tasks.params import TaskParams
from neuroarm.tasks.sizes import ACTION_SIZES


class ActionAdapter:
    """One action mode. ``kind``: ``"delta"`` (the action asks for joint changes, which the safety
    filter and the actuation noise then act on) or ``"pose"`` (the action is the new pose)."""

    name: str
    kind: str = "delta"
    has_stop: bool = True

    def size(self, task) -> int:
        """Outputs of a controller in this mode (:data:`neuroarm.tasks.sizes.ACTION_SIZES`, JAX-free)."""
        return ACTION_SIZES[self.name](task)

    def from_unit(self, task, params: TaskParams, y: jax.Array) -> jax.Array:
        """The action (size, ...) for network outputs ``y`` (size, ...) in (0, 1)."""
        raise NotImplementedError

    def deltas(self, task, params: TaskParams, seen, action: jax.Array) -> jax.Array:
        """The active-joint changes (n_active, ...) rad the action asks for, from the reading ``seen``."""
        raise NotImplementedError


class JointDeltas(ActionAdapter):
    name = "delta"

    def from_unit(self, task, params, y):
        return jnp.concatenate([(2.0 * y[:-1] - 1.0) * params.max_delta, y[-1:]])

    def deltas(self, task, params, seen, action):
        return action[:-1]


class JointAngles(ActionAdapter):
    name, kind, has_stop = "absolute", "pose", False

    def from_unit(self, task, params, y):
        idx = list(task.arm.active_indices)
        lo, hi = column([task.arm.lower[i] for i in idx], y), column([task.arm.upper[i] for i in idx], y)
        return lo + y * (hi - lo)

    def pose(self, task, state, action: jax.Array) -> jax.Array:
        """The new pose (J, ...): the action's angles on the active joints, the rest as they are."""
        full = task.expand(action)
        return jnp.where(column(task.arm.active, state.q.astype(jnp.int32)) > 0, full, state.q)


class Cartesian(ActionAdapter):
    name = "cartesian"

    def from_unit(self, task, params, y):
        return jnp.concatenate([(2.0 * y[:-1] - 1.0) * params.max_cartesian, y[-1:]])

    def deltas(self, task, params, seen, action):
        dx, dq_base, away = action[:-1], None, None
        if task.residual:
            e = seen.target - seen.tool
            # the residual fades within max_cartesian of the target, where the base step finishes exactly
            fade = jnp.minimum(1.0, norm(e) / params.max_cartesian) if task.residual_fade else 1.0
            base = RESIDUAL_BASES[task.residual_base]
            dx = dx * fade
            dx_base, dq_base = base.displacement(task, params, seen), base.joint_step(task, params, seen)
            away = base.null_motion(task, params, seen)
            if dx_base is not None:
                dx = dx + dx_base
        if away is None:
            dq = dls_step(task.arm, seen.q, dx, seen.free)
        else:  # the tool's step, and the links' motion with the tool's part taken out (its null-space part)
            cols = tool_columns(task.arm, seen.q, seen.free)
            dq = dls_from_columns(cols, dx) + away - dls_from_columns(cols, sum(c * a for c, a in zip(cols, away)))
        if dq_base is not None:
            dq = dq + dq_base
        return scaled_to_limit(dq, params.max_delta)


class ResidualBase:
    """The step a ``cartesian`` residual corrects: a tool displacement (3, ...) m or active-joint
    changes (n_active, ...) rad; the other is ``None``. ``needs_filter``: it works from the safety
    filter's margin (the task must have 0 < ``safety_margin`` < ``reach``)."""

    name: str
    needs_filter = False
    reach = float("inf")  # m of clearance within which a base that needs the filter acts

    def check(self, arm) -> None:
        """ValueError if the base cannot be used with ``arm``."""

    def displacement(self, task, params: TaskParams, state) -> jax.Array | None:
        return None

    def joint_step(self, task, params: TaskParams, state) -> jax.Array | None:
        return None

    def null_motion(self, task, params: TaskParams, state) -> jax.Array | None:
        """Active-joint changes (n_active, ...) rad whose part in the tool Jacobian's null space is
        added to the step (the arm's redundancy)."""
        return None


class Straight(ResidualBase):
    """Along the line to the target, at most ``max_cartesian`` long."""

    name = "straight"

    def displacement(self, task, params, state):
        e = state.target - state.tool
        return e * jnp.minimum(1.0, params.max_cartesian / jnp.maximum(norm(e), 1e-12))


class StraightClear(Straight):
    """The straight step, with the arm's redundancy turned to clearance: the links also move up a
    clearance field v = sum_i w_i grad d_i over the balls of each link's radius at
    :data:`~neuroarm.tasks.scene.FIELD_POINTS` along it (:func:`~neuroarm.tasks.scene.link_point_gaps`:
    every sphere, primitive and the floor), each weighted w_i = 1 at the safety margin falling linearly
    to 0 at a gap of ``reach``; the motion's largest joint is ``gain`` x ``max_delta`` x max_i w_i (less
    where v is below ``v_floor`` m/rad, so it fades to nothing instead of jumping). It is added in the
    null space of the tool Jacobian (damped least squares), so to first order the tool's step is the
    straight one (redundancy resolution for obstacle avoidance, Maciejewski and Klein 1985); the sum is
    then scaled to ``max_delta`` as every step. A sum of smooth terms, not the gradient of the least
    clearance, which jumps where two pairs tie: the same motion compiled, eager and in NumPy. Needs the
    safety filter (its margin)."""

    name = "straight-clear"
    needs_filter = True
    reach, gain, v_floor = STRAIGHT_CLEAR  # m of gap where a ball begins to push; the motion's scale; m/rad

    def null_motion(self, task, params, state):
        clear = self.clearance_motion(task, params, state)
        if task.approach is None:
            return clear
        turn = approach_motion(task, params, state.q, state.free)
        return turn if clear is None else clear + turn

    def clearance_motion(self, task, params, state):
        gaps = lambda x: scene_core.link_point_gaps(task, params, x, state.obstacles, state.scene)  # noqa: E731
        d = gaps(state.q)
        if d is None:
            return None
        w = jnp.clip((self.reach - d) / (self.reach - params.safety_margin), 0.0, 1.0)
        idx = task.arm.active_indices
        v = jnp.stack([jnp.sum(jnp.where(w > 0.0, w * t, 0.0), axis=0) for t in jacobian_columns(gaps, state.q, idx)])
        v = v * state.free[jnp.asarray(idx)]
        scale = self.gain * params.max_delta * jnp.max(w, axis=0) / jnp.maximum(jnp.max(jnp.abs(v), axis=0), self.v_floor)
        return v * scale


def approach_alignment(task, q: jax.Array) -> jax.Array:
    """c = z . a (...): the cosine between the tool frame's z axis (its approach axis) at joint-first
    ``q`` (J, ...) and the task's ``approach`` direction (arm base frame, unit)."""
    _, r = chain_frames(task.arm, q, task.arm.tool_frame)
    return sum(r[k][2] * a for k, a in enumerate(task.approach))


def approach_motion(task, params, q: jax.Array, free: jax.Array) -> jax.Array:
    """The joint motion (n_active, ...) rad that turns the tool's approach axis toward ``task.approach``:
    up the gradient g of :func:`approach_alignment` c (one JVP per joint), its largest joint ``gain`` x
    ``max_delta`` x min(1, 1 - c) (:data:`~neuroarm.tasks.actions_numpy.APPROACH`; less where g is below
    ``g_floor``, as at the aligned pose, where the motion is 0). The straight-clear base adds it to its
    clearance field, in the null space of the tool Jacobian, so to first order the tool's step keeps the
    straight one's direction (the whole step is then scaled to ``max_delta``, so the turn can shorten it): a
    secondary task, as the clearance is (Siciliano and Slotine 1991)."""
    gain, g_floor = APPROACH
    idx = task.arm.active_indices
    g = jnp.stack(jacobian_columns(lambda x: approach_alignment(task, x), q, idx)) * free[jnp.asarray(idx)]
    c = approach_alignment(task, q)
    scale = gain * params.max_delta * jnp.clip(1.0 - c, 0.0, 1.0) / jnp.maximum(jnp.max(jnp.abs(g), axis=0), g_floor)
    return g * scale


class Cylindrical(ResidualBase):
    """Along the line in cylindrical coordinates about the z axis: azimuth, horizontal distance and
    height change in proportion, so the tool swings around the base instead of cutting the chord
    (and the elbow folds only once)."""

    name = "cylindrical"

    def displacement(self, task, params, state):
        return cylindrical_step(state.tool, state.target, params.max_cartesian)


class AnalyticalIK(ResidualBase):
    """The joint step toward the analytical IK solution nearest to the current pose, at most
    ``max_delta`` per joint (OSCAR-6 joints 1-3, tool at the wrist centre)."""

    name = "ik"

    def check(self, arm) -> None:
        check_oscar_wrist(arm)

    def joint_step(self, task, params, state):
        return jnp.clip(delta_to_nearest(task.arm, state.target, state.q[:3]), -params.max_delta, params.max_delta)


class ResolvedIK(ResidualBase):
    """The re-solving IK baseline's step (:class:`neuroarm.baselines.resolving_ik.ResolvingIK`): 10
    damped-least-squares iterations from the current pose toward the target (a 0.2 rad trust region,
    within the joint limits), the move to that solution clipped to +-``max_delta`` per joint. Any arm;
    failed joints (``free``) take no part."""

    name = "resolving-ik"
    iters, damping, max_step = RESOLVING_IK  # ResolvingIK's defaults

    def joint_step(self, task, params, state):
        free = [j for j in task.arm.active_indices if j not in task.locked]
        solution = resolved_ik(task.arm, state.q, state.target, free, self.iters, self.damping, self.max_step,
                               state.free)
        idx = jnp.asarray(task.arm.active_indices)
        return jnp.clip(solution[idx] - state.q[idx], -params.max_delta, params.max_delta)


def cylindrical_step(tool: jax.Array, target: jax.Array, max_cartesian) -> jax.Array:
    """The displacement (3, ...) to the point ``max_cartesian`` along the path from ``tool`` to
    ``target`` that is straight in (azimuth, horizontal distance, height), its length measured
    with the mean horizontal distance; the whole way (= target - tool) when the target is closer."""
    rho, rho_t = norm(tool[:2]), norm(target[:2])
    phi = jnp.arctan2(tool[1], tool[0])
    dphi = jnp.mod(jnp.arctan2(target[1], target[0]) - phi + jnp.pi, 2 * jnp.pi) - jnp.pi
    drho, dz = rho_t - rho, target[2] - tool[2]
    length = jnp.sqrt((0.5 * (rho + rho_t) * dphi) ** 2 + drho ** 2 + dz ** 2)
    s = jnp.minimum(1.0, max_cartesian / jnp.maximum(length, 1e-12))
    r, a = rho + s * drho, phi + s * dphi
    way = jnp.stack([r * jnp.cos(a), r * jnp.sin(a), tool[2] + s * dz])
    return jnp.where(s >= 1.0, target - tool, way - tool)


ACTIONS: dict[str, ActionAdapter] = {a.name: a for a in (JointDeltas(), JointAngles(), Cartesian())}
RESIDUAL_BASES: dict[str, ResidualBase] = {b.name: b for b in (Straight(), StraightClear(), Cylindrical(), AnalyticalIK(), ResolvedIK())}
