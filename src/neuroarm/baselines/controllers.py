"""Analytical controllers of the report (§3.1, §3.2), acting through the same task step as networks.

Each is a frozen dataclass ``policy(task, state) -> action`` for a delta-mode :class:`ReachTask`
(``n_active`` joint changes, then the stop value), so it runs batched with
:func:`neuroarm.evaluate.rollout.rollout_policy` and is scored by the same metrics.

- :class:`IKController`: moves each joint toward the analytical IK solution nearest to the
  current pose (:mod:`neuroarm.arms.oscar_ik`), at most ``max_delta`` per step (the task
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

from neuroarm.arms.jacobian import scaled_to_limit
from neuroarm.arms.kinematics import chain_points_jf, tool_position
from neuroarm.arms.oscar_ik import check_oscar_wrist, delta_to_nearest
from neuroarm.tasks import ReachTask
from neuroarm.tasks.obstacles import link_distances
from neuroarm.tasks.reach import ReachState


def _with_stop(delta: jax.Array, stop: jax.Array) -> jax.Array:
    return jnp.concatenate([delta, stop.astype(delta.dtype)[None]])


@dataclasses.dataclass(frozen=True)
class IKController:
    """Step toward the analytical IK solution (OSCAR-6 joints 1-3, wrist centre)."""

    tol: float = 1e-4  # rad: stop when every joint is this close to the solution

    def __call__(self, task: ReachTask, state: ReachState) -> jax.Array:
        check_oscar_wrist(task.arm)
        delta = delta_to_nearest(task.arm, state.target, state.q[:3])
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


def _clearances(task: ReachTask, q_full: jax.Array, obstacles: jax.Array) -> jax.Array:
    """Clearance (links, K) m between every link capsule and every sphere, for one pose (J,)."""
    pts = chain_points_jf(task.arm, q_full[:, None])  # (M, 3, 1)
    return link_distances(pts, obstacles[..., None])[..., 0] - task.link_radius - obstacles[None, :, 3]


def _repulsive_potential(task: ReachTask, q_full: jax.Array, obstacles: jax.Array, eta: float, rho0: float) -> jax.Array:
    """Khatib's FIRAS potential summed over links: eta/2 (1/rho - 1/rho0)^2 within rho0 of an obstacle,
    rho = clearance between the link capsule and the sphere (report eq. 2.14: repulsion within 10 cm)."""
    rho = jnp.maximum(_clearances(task, q_full, obstacles), 1e-3)
    return jnp.sum(jnp.where(rho < rho0, 0.5 * eta * (1.0 / rho - 1.0 / rho0) ** 2, 0.0))


@dataclasses.dataclass(frozen=True)
class PathPlanner:
    """Potential-field path planning (report §2.3).

    Each step: the attractive Jacobian-transpose step (as :class:`PotentialField`) plus the
    repulsive gradient of every obstacle within ``rho0`` of a link (Khatib's FIRAS potential), scaled
    to at most ``max_step`` per joint. Where that step would bring a link within ``margin`` of an
    obstacle, or the joint step falls below ``stuck`` while the tool is far from the target (a local
    minimum: the forces cancel), it takes the best of ``n_random`` random joint moves of
    ``max_step`` instead: the one ending nearest the target among those keeping the margin (the
    report's "random movement away from the obstacle"). The randomness is a hash of the step
    number and the target, so episodes are reproducible and the controller keeps no state.
    """

    eta: float = 1e-3
    rho0: float = 0.10
    margin: float = 0.01  # m
    stuck: float = 2e-3  # rad
    max_step: float = 0.0873  # rad (5 deg)
    n_random: int = 16
    tol: float = 1e-3
    seed: int = 0

    def _keys(self, state: ReachState, target: jax.Array) -> jax.Array:
        base = jax.random.PRNGKey(self.seed)
        ids = jnp.sum(jnp.abs(target) * 1e4, axis=1).astype(jnp.int32)
        return jax.vmap(lambda t, i: jax.random.fold_in(jax.random.fold_in(base, t), i))(state.t.reshape(-1), ids)

    def __call__(self, task: ReachTask, state: ReachState) -> jax.Array:
        idx = jnp.asarray(task.arm.active_indices)
        q, target = _flat(state.q), _flat(state.target)
        obs = jnp.moveaxis(state.obstacles.reshape(state.obstacles.shape[:2] + (-1,)), -1, 0)  # (N, K, 4)

        def step(qi, ti, oi, key):
            full = lambda qa: qi.at[idx].set(qa)  # noqa: E731
            tool = lambda qa: tool_position(task.arm, full(qa))  # noqa: E731
            clear = lambda qa: jnp.min(_clearances(task, full(qa), oi))  # noqa: E731
            qa = qi[idx]
            e = ti - tool(qa)
            jac = jax.jacfwd(tool)(qa)
            g = jac.T @ e
            jg = jac @ g
            attract = scaled_to_limit((e @ jg) / jnp.maximum(jg @ jg, 1e-12) * g, self.max_step)
            push = -jax.grad(lambda x: _repulsive_potential(task, full(x), oi, self.eta, self.rho0))(qa)
            dq = scaled_to_limit(attract + scaled_to_limit(push, self.max_step), self.max_step)
            cand = jax.random.normal(key, (self.n_random, idx.shape[0]))
            cand = jax.vmap(lambda c: scaled_to_limit(c, self.max_step))(cand)
            dist = jax.vmap(lambda c: jnp.linalg.norm(ti - tool(qa + c)))(cand)
            clearance = jax.vmap(lambda c: clear(qa + c))(cand)
            safe = clearance > self.margin
            # nearest the target among the safe moves; with none safe, the move with the most clearance
            best = cand[jnp.where(safe.any(), jnp.argmin(jnp.where(safe, dist, jnp.inf)), jnp.argmax(clearance))]
            far = jnp.linalg.norm(e) > 0.02
            blocked = (clear(qa + dq) < self.margin) | (far & (jnp.max(jnp.abs(dq)) < self.stuck))
            return jnp.where(blocked, best, dq), jnp.linalg.norm(e) < self.tol

        delta, stop = jax.vmap(step)(q, target, obs, self._keys(state, target))
        batch = state.q.shape[1:]
        return _with_stop(delta.T.reshape((-1,) + batch), stop.reshape(batch))
