"""A general re-solving inverse-kinematics controller: damped least squares from the current pose.

Every step solves position IK for the current target anew, warm-started at the current pose, so
it follows a moving target and needs no analytical solution (any arm, any active joints; the
analytical :class:`~neuroarm.baselines.controllers.IKController` is OSCAR-6 only). Each of the
``iters`` iterations is a Levenberg-Marquardt (damped least squares) step on the tool error

    e = target - p(q),   dq = J^T (J J^T + lambda^2 I)^-1 e   (Wampler 1986; Nakamura & Hanafusa 1986),

J the 3 x n_active tool Jacobian, scaled as a whole so that no joint moves more than ``max_step``
(a trust region: far from the target an uncapped step overshoots to another branch or a joint
limit and the move toward that solution can point the wrong way; without the cap 74% of 200
report-reach test targets were reached, with it all), then clipped to the joint limits. The action is the move to the
solution (the task clips it to +-``max_delta`` per joint) and the stop value.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from neuroarm.arms.jacobian import norm, resolved_ik
from neuroarm.tasks.actions_numpy import RESOLVING_IK
from neuroarm.tasks.reach import ReachState, ReachTask


@dataclasses.dataclass(frozen=True)
class ResolvingIK:
    """Re-solve damped-least-squares position IK every step and move toward the solution.

    A policy ``(task, state) -> action`` for a delta-mode :class:`ReachTask`: ``state.q`` (J, ...)
    rad and ``state.target`` (3, ...) m with any trailing batch axes; the action (n_active + 1, ...)
    is the active joints' ``solution - q`` (rad) then the stop value. Locked joints take no part.
    """

    iters: int = RESOLVING_IK.iters
    """Damped-least-squares iterations per step (from the current pose)."""
    damping: float = RESOLVING_IK.damping
    """lambda, metres: keeps the step bounded near singular poses and unreachable targets."""
    max_step: float = RESOLVING_IK.max_step
    """Largest joint change of one iteration, radians (the trust region)."""
    tol: float = 1e-3
    """Stop once the tool is within this distance of the target, metres."""
    stop: bool = True
    """False: never stop (tracking a moving target to the step limit)."""

    def __call__(self, task: ReachTask, state: ReachState) -> jax.Array:
        if task.mode != "delta":
            raise ValueError(f"ResolvingIK acts on a delta-mode ReachTask, got mode {task.mode!r}")
        solution = self.solve(task, state.q, state.target)
        idx = jnp.asarray(task.arm.active_indices)
        delta = solution[idx] - state.q[idx]
        stop = (norm(state.target - state.tool) < self.tol) & self.stop
        return jnp.concatenate([delta, stop.astype(delta.dtype)[None]])

    def solve(self, task: ReachTask, q: jax.Array, target: jax.Array) -> jax.Array:
        """``iters`` damped-least-squares steps from ``q`` (J, ...) toward ``target`` (3, ...) m over
        the free active joints, within the joint limits; returns the joint angles (J, ...) rad."""
        free = [j for j in task.arm.active_indices if j not in task.locked]
        return resolved_ik(task.arm, q, target, free, self.iters, self.damping, self.max_step)
