"""Batched numerical inverse kinematics: damped least squares (Levenberg–Marquardt) in JAX.

Residual of one problem: tool position error (3, metres) and, when an approach direction is
asked for, ``w_dir`` times the error of the tool frame's z axis (3, unit vector). Each iteration
solves (JᵀJ + λI) δ = −Jᵀr, projects onto the joint limits and keeps the step only if the
residual falls (λ /= 3), else raises λ (λ *= 4): the classic LM schedule (Nocedal & Wright §10.3).
Inactive and ``locked`` joints have their Jacobian columns zeroed, so they keep their start value.
Many problems (targets x approach directions x restarts) are solved at once with ``vmap``.

``expert_demonstrations`` builds the thesis's imitation data set (§3.2.4): the gripper approaches
each target from directly above; where that has no solution within the joint limits, the pitch of
the approach is changed step by step until one does.
"""

from __future__ import annotations

import math
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.arms import Arm
from neuroarm.arms.kinematics import tool_pose, tool_position

POS_TOL = 1e-4  # m: a solution places the tool within 0.1 mm
DIR_TOL = 1e-3  # |z_tool - approach|: about 0.06 degrees


def _residual(arm: Arm, q, target, approach, w_dir):
    p, rot = tool_pose(arm, q)
    return jnp.concatenate([p - target, w_dir * (rot[:, 2] - approach)])


def _position_residual(arm: Arm, q, target, approach, w_dir):
    del approach, w_dir
    return tool_position(arm, q) - target


@partial(jax.jit, static_argnums=(0, 5, 6, 7))
def _lm(arm: Arm, q0, target, approach, w_dir, free: tuple[bool, ...], iters: int, position_only: bool = False):
    lower, upper = jnp.asarray(arm.lower), jnp.asarray(arm.upper)
    mask = jnp.asarray(free, q0.dtype)
    residual = _position_residual if position_only else _residual

    def one(q0, target, approach, w_dir):
        res = lambda q: residual(arm, q, target, approach, w_dir)  # noqa: E731

        def body(_, carry):
            q, r, lam = carry
            jac = jax.jacfwd(res)(q) * mask
            g = jac.T @ r
            h = jac.T @ jac + lam * jnp.eye(q.shape[0])
            q_new = jnp.clip(q - jnp.linalg.solve(h, g), lower, upper)
            r_new = res(q_new)
            better = (r_new @ r_new) < (r @ r)
            return (jnp.where(better, q_new, q), jnp.where(better, r_new, r),
                    jnp.where(better, lam / 3.0, lam * 4.0))

        q, r, _ = jax.lax.fori_loop(0, iters, body, (q0, res(q0), jnp.asarray(1e-2, q0.dtype)))
        return q, jnp.linalg.norm(r[:3]), jnp.linalg.norm(r[3:]) / jnp.maximum(w_dir, 1e-12)  # 0 with position_only

    return jax.vmap(one)(q0, target, approach, w_dir)


def solve_ik(arm: Arm, targets, approach=None, q0=None, locked: tuple[int, ...] = (), iters: int = 100,
             restarts: int = 16, seed: int = 0, w_dir: float = 0.3):
    """Best-of-restarts IK for each target.

    Args:
        targets: (E, 3) tool positions, metres.
        approach: (E, 3) unit directions for the tool frame's z axis, or ``None`` (position only).
        q0: (J,) first initial guess (default: the arm's fixed pose); the other ``restarts - 1``
            are uniform within the joint limits (``seed``). Inactive and locked joints keep q0.
        locked: 0-based joints that may not move.

    Returns:
        ``(q (E, J) rad, position error (E,) m, direction error (E,))``; among the restarts, the
        solution with the smallest combined error (ties: nearest to q0).
    """
    targets = np.asarray(targets, np.float64)
    n = len(targets)
    q0 = np.asarray(arm.start_pose if q0 is None else q0, np.float64)
    qs, pe, de = ik_restarts(arm, targets, approach, q0, locked, iters, restarts, seed, w_dir)
    score = pe + (de * 0.01 if approach is not None else 0.0)
    ok = (pe < POS_TOL) & ((de < DIR_TOL) if approach is not None else True)
    near = np.linalg.norm(qs - q0, axis=-1)
    pick = np.where(ok.any(axis=1), np.argmin(np.where(ok, near, np.inf), axis=1), np.argmin(score, axis=1))
    idx = np.arange(n)
    return qs[idx, pick], pe[idx, pick], de[idx, pick]


def ik_restarts(arm: Arm, targets, approach=None, q0=None, locked: tuple[int, ...] = (), iters: int = 100,
                restarts: int = 16, seed: int = 0, w_dir: float = 0.3, position_only: bool = False, starts=None):
    """Every restart's solution, for callers that choose among them (a collision-free one):
    ``(q (E, R, J) rad, position error (E, R) m, direction error (E, R))``, arguments as
    :func:`solve_ik` (restart 0 starts at q0).

    ``position_only`` (no ``approach``): the residual is the tool position alone, without the
    tool frame's rotation that a zero ``w_dir`` multiplies away: the same iteration, 15x faster on
    the Panda (measured, 4096 problems x 100 iterations: 0.68 s against 10.95 s), but not the same
    float32 program, so 26 % of those solutions take another path (88.1 % against 88.3 % end within
    0.1 mm). Off by default: the IK baselines' recorded figures stay bit-for-bit.

    ``starts`` (E, R, J) rad: each target's own restart poses (restart 0 and locked joints are still
    set to q0) instead of one set of ``restarts`` poses drawn from ``seed`` and shared by every target.
    A caller that admits or rejects targets by whether IK succeeds needs them: with a shared set, what
    is admitted depends on that one set, that is on the seed."""
    if position_only and approach is not None:
        raise ValueError("position_only IK takes no approach direction")
    targets = np.asarray(targets, np.float64)
    n = len(targets)
    q0 = np.asarray(arm.start_pose if q0 is None else q0, np.float64)
    free = tuple(bool(on) and j not in locked for j, on in enumerate(arm.active))
    if starts is None:
        starts = np.tile(np.random.default_rng(seed).uniform(arm.lower, arm.upper, (restarts, arm.n_joints)), (n, 1, 1))
    starts = np.array(starts, np.float64)
    if starts.shape != (n, restarts, arm.n_joints):
        raise ValueError(f"starts: shape {starts.shape}, expected {(n, restarts, arm.n_joints)}")
    starts[:, 0] = q0
    starts[:, :, ~np.asarray(free)] = q0[~np.asarray(free)]
    w = 0.0 if approach is None else w_dir
    a = np.zeros((n, 3)) if approach is None else np.asarray(approach, np.float64)
    rep = lambda x: np.repeat(x[:, None], restarts, axis=1).reshape(n * restarts, -1)  # noqa: E731
    qs, pe, de = _lm(arm, jnp.asarray(starts.reshape(n * restarts, -1), jnp.float32), jnp.asarray(rep(targets), jnp.float32),
                     jnp.asarray(rep(a), jnp.float32), jnp.full(n * restarts, w, jnp.float32), free, iters, position_only)
    return tuple(np.asarray(x, np.float64).reshape((n, restarts) + x.shape[1:]) for x in (qs, pe, de))


def approach_from_above(targets, pitch: float) -> np.ndarray:
    """Approach directions (E, 3) tilted ``pitch`` rad from straight down, in each target's
    vertical plane through the base (positive: the gripper tip points away from the base)."""
    targets = np.asarray(targets, np.float64)
    psi = np.arctan2(targets[:, 1], targets[:, 0])
    return np.stack([math.sin(pitch) * np.cos(psi), math.sin(pitch) * np.sin(psi),
                     -math.cos(pitch) * np.ones(len(targets))], axis=1)


def expert_demonstrations(arm: Arm, targets, start, pitch_step_deg: float = 5.0, max_pitch_deg: float = 90.0,
                          restarts: int = 16, seed: int = 0) -> dict[str, np.ndarray]:
    """The thesis's expert joint angles for each target (§3.2.4).

    Pitches are tried in the order 0, +s, -s, +2s, -2s, ... (s = ``pitch_step_deg``) up to
    ``max_pitch_deg``; each target keeps the first pitch with an exact solution within the joint
    limits, and among that pitch's solutions the one nearest to ``start``.

    Returns:
        ``q`` (E, J) rad, ``pitch`` (E,) rad (NaN where no pitch worked), ``position_error`` (E,) m.
    """
    targets = np.asarray(targets, np.float64)
    k = int(max_pitch_deg // pitch_step_deg)
    pitches = [0.0] + [s * i * pitch_step_deg for i in range(1, k + 1) for s in (1, -1)]
    n = len(targets)
    q = np.zeros((n, arm.n_joints))
    pitch = np.full(n, np.nan)
    err = np.full(n, np.inf)
    todo = np.arange(n)
    for p in pitches:
        if todo.size == 0:
            break
        qs, pe, de = solve_ik(arm, targets[todo], approach_from_above(targets[todo], math.radians(p)), q0=start,
                              restarts=restarts, seed=seed)
        ok = (pe < POS_TOL) & (de < DIR_TOL)
        q[todo[ok]], pitch[todo[ok]], err[todo[ok]] = qs[ok], math.radians(p), pe[ok]
        todo = todo[~ok]
    if todo.size:  # no pitch worked: keep the position-only solution, flagged by pitch = NaN
        qs, pe, _ = solve_ik(arm, targets[todo], None, q0=start, restarts=restarts, seed=seed)
        q[todo], err[todo] = qs, pe
    return {"q": q, "pitch": pitch, "position_error": err}
