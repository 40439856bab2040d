"""Analytical controllers of the report (§3.1, §3.2), acting through the same task step as networks.

Each is a frozen dataclass ``policy(task, state) -> action`` for a delta-mode :class:`ReachTask`
(``n_active`` joint changes, then the stop value), so it runs batched with
:func:`neuroarm.evaluate.rollout.rollout_policy` and is scored by the same metrics.

- :class:`IKController`: moves each joint toward the analytical IK solution nearest to the
  current pose (:mod:`neuroarm.baselines.oscar_ik`), at most ``max_delta`` per step (the task
  clips), and stops once every joint is within ``tol``.
- :class:`PotentialField`: the attractive potential U = 1/2 |p(q) - target|^2 descended in joint
  space through the Jacobian transpose, dq = alpha J^T e with the step alpha = (e.JJ^T e)/|JJ^T e|^2
  that minimises the linearised error along J^T e (Wolovich & Elliott 1984); then clipped by the
  task to +-5 deg. Stops when the tool is within ``tol`` of the target.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from neuroarm.arms.kinematics import tool_position
from neuroarm.baselines.oscar_ik import _wrap, nearest_solution
from neuroarm.tasks import ReachTask
from neuroarm.tasks.reach import ReachState


def _with_stop(delta: jax.Array, stop: jax.Array) -> jax.Array:
    return jnp.concatenate([delta, stop.astype(delta.dtype)[None]])


@dataclasses.dataclass(frozen=True)
class IKController:
    """Step toward the analytical IK solution (OSCAR-6 joints 1-3, wrist centre)."""

    tol: float = 1e-4  # rad: stop when every joint is this close to the solution

    def __call__(self, task: ReachTask, state: ReachState) -> jax.Array:
        if task.arm.active_indices != (0, 1, 2) or task.arm.tool_frame != 4:
            raise ValueError("IKController solves OSCAR-6 joints 1-3 with the tool at the wrist centre (oscar6-wrist)")
        q = state.q[:3]
        delta = _wrap(nearest_solution(task.arm, state.target, q) - q)
        return _with_stop(delta, jnp.all(jnp.abs(delta) < self.tol, axis=0))


def _flat(x: jax.Array) -> jax.Array:
    """(F, ...) -> (N, F)."""
    return x.reshape(x.shape[0], -1).T


@dataclasses.dataclass(frozen=True)
class PotentialField:
    """Jacobian-transpose descent of the attractive potential (report eq. 2.13)."""

    tol: float = 1e-3  # m: stop when the tool is this close to the target

    def __call__(self, task: ReachTask, state: ReachState) -> jax.Array:
        idx = jnp.asarray(task.arm.active_indices)
        q, target = _flat(state.q), _flat(state.target)

        def step(qi, ti):
            tool = lambda qa: tool_position(task.arm, qi.at[idx].set(qa))  # noqa: E731
            e = ti - tool(qi[idx])
            jac = jax.jacfwd(tool)(qi[idx])  # (3, n_active)
            g = jac.T @ e  # J^T e: minus the gradient of 1/2 |e|^2
            jg = jac @ g
            alpha = (e @ jg) / jnp.maximum(jg @ jg, 1e-12)
            return alpha * g, jnp.linalg.norm(e) < self.tol

        delta, stop = jax.vmap(step)(q, target)
        batch = state.q.shape[1:]
        return _with_stop(delta.T.reshape((-1,) + batch), stop.reshape(batch))
