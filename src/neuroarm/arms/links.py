"""Link capsules and self-collision of an arm (issue 17 part 3), in JAX.

Link k is the capsule around the segment from chain point k to chain point k+1 of
:func:`neuroarm.arms.kinematics.chain_points_jf` (frame origins 0..``tool_frame``, then the tool
point), of radius ``arm.link_radii[k]`` (or the task's single ``link_radius``), reaching
``arm.link_extensions[k]`` metres beyond its start and end point along the segment, and shifted by
``arm.link_offsets[k]`` (metres, in the coordinates of the DH frame the link is rigid in,
:meth:`~neuroarm.arms.spec.Arm.link_frame`). A link of zero length is a ball: its extensions have
no direction and are dropped. After the L link capsules come the arm's ``extra_capsules`` (capsule
L + e: a segment given in the coordinates of the DH frame it is rigid in), so every function here
returns ``arm.n_capsules`` capsules; an arm without extras gives the same program as before.

Self-collision is checked between every pair of links (i, j), i < j, that are not adjacent
(j = i + 1 share a joint and always touch) and not listed in ``arm.self_exclude`` (pairs that
always touch over the joint range, found by the URDF import as MoveIt's setup assistant does);
an extra capsule against every other capsule, unless both are rigid in the same frame (they never
move against each other) or the pair is excluded.
Touching is not a collision: only a negative signed distance is (:func:`neuroarm.geometry.collides`).

All pairs go to :func:`neuroarm.geometry.capsule_capsule` in one call, feature-first
(3, P, ...), as :mod:`neuroarm.scenes.collision` does for obstacles.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm import geometry
from neuroarm.arms.kinematics import chain_frames, chain_points_jf
from neuroarm.arms.spec import Arm

TINY = 1e-30  # floor under a squared length: sqrt keeps a finite gradient at zero length
SHORT = 1e-9  # metres: a link shorter than this is a ball (no direction for its extensions)


def checked_pairs(arm: Arm) -> tuple[tuple[int, int], ...]:
    """The capsule pairs (i, j), i < j, that self-collision checks: links not adjacent, an extra
    capsule and one not rigid in its frame, neither excluded.

    >>> from neuroarm.arms import get_arm
    >>> checked_pairs(get_arm("planar2"))  # 3 links: (0, 2) is the only non-adjacent pair
    ((0, 2),)
    """
    skip = set(arm.self_exclude)
    n = arm.n_links
    links = tuple((i, j) for i in range(n) for j in range(i + 2, n) if (i, j) not in skip)
    return links + tuple((i, j) for j in range(n, arm.n_capsules) for i in range(j)
                         if (i, j) not in skip and arm.capsule_frame(i) != arm.capsule_frame(j))


def radii(arm: Arm, default_radius, dtype=jnp.float32) -> jax.Array:
    """Each capsule's radius (C,) metres: ``arm.link_radii`` (else ``default_radius`` for every
    link), then the extra capsules' own."""
    r = (jnp.full((arm.n_links,), default_radius, dtype) if arm.link_radii is None
         else jnp.asarray(arm.link_radii, dtype))
    if arm.extra_capsules:
        r = jnp.concatenate([r, jnp.asarray([c[3] for c in arm.extra_capsules], dtype)])
    return r


def link_capsules(arm: Arm, q: jax.Array, default_radius) -> tuple[jax.Array, jax.Array, jax.Array]:
    """The link capsules of joint-first poses ``q`` (J, ...) rad.

    Returns (p0, p1, radius): segment starts and ends (3, C, ...) metres with the extensions
    applied, and the radii (C,) metres (``default_radius`` where the arm has no ``link_radii``):
    the L links' capsules, then the extra ones (C = ``arm.n_capsules``).

    >>> from neuroarm.arms import get_arm
    >>> p0, p1, r = link_capsules(get_arm("planar2"), jnp.zeros((2, 4)), 0.05)
    >>> p0.shape, p1.shape, r.shape
    ((3, 3, 4), (3, 3, 4), (3,))
    """
    q = jnp.asarray(q)
    pts = chain_points_jf(arm, q)  # (L+1, 3, ...)
    p0, p1 = jnp.moveaxis(pts[:-1], 1, 0), jnp.moveaxis(pts[1:], 1, 0)  # (3, L, ...)
    r = radii(arm, default_radius, q.dtype)
    rotations: dict = {}  # frame -> rows of its rotation, computed once for the offsets and the extras
    if arm.link_offsets is not None:
        shift = _offsets(arm, q, rotations)  # (3, L, ...)
        p0, p1 = p0 + shift, p1 + shift
    if arm.link_extensions is not None:
        ext = np.asarray(arm.link_extensions, np.float64)  # (L, 2)
        shape = (arm.n_links,) + (1,) * (q.ndim - 1)
        e0, e1 = (jnp.asarray(ext[:, k].reshape(shape), q.dtype) for k in range(2))
        d = p1 - p0
        length = jnp.sqrt(jnp.maximum(jnp.sum(d * d, axis=0), TINY))
        u = jnp.where(length > SHORT, d / length, 0.0)  # unit direction; 0 for a ball
        p0, p1 = p0 - e0 * u, p1 + e1 * u
    if arm.extra_capsules:
        x0, x1 = _extras(arm, q, pts, rotations)  # (3, E, ...)
        p0, p1 = jnp.concatenate([p0, x0], axis=1), jnp.concatenate([p1, x1], axis=1)
    return p0, p1, r


def _turned(rot, v) -> list:
    """R v, three components, for the rows ``rot`` of R and a constant ``v``: zero terms fold."""
    return [sum((rot[i][j] * v[j] for j in range(3) if v[j] != 0.0), 0.0) for i in range(3)]


def _column(w, q: jax.Array) -> jax.Array:
    """Three components (values or constants) as a (3, ...) array of ``q``'s batch and dtype."""
    return jnp.stack([jnp.broadcast_to(jnp.asarray(x, q.dtype), q.shape[1:]) for x in w])


def _rotation(arm: Arm, q: jax.Array, f: int, rotations: dict):
    """The rows of frame ``f``'s rotation, r[i][j] = (R_f)_ij, computed once per ``rotations`` cache."""
    if f not in rotations:
        rotations[f] = chain_frames(arm, q, f)[1]
    return rotations[f]


def _extras(arm: Arm, q: jax.Array, pts: jax.Array, rotations: dict) -> tuple[jax.Array, jax.Array]:
    """The extra capsules' segment ends in world coordinates, (3, E, ...) each: o_f + R_f p for the
    origin o_f (chain point f) and rotation R_f of each capsule's frame f."""
    ends: tuple[list, list] = ([], [])
    for f, a, b, _ in arm.extra_capsules:
        rot = _rotation(arm, q, f, rotations)
        for out, p in zip(ends, (a, b)):
            out.append(_column([pts[f, i] + t for i, t in enumerate(_turned(rot, p))], q))
    return jnp.stack(ends[0], axis=1), jnp.stack(ends[1], axis=1)


def _offsets(arm: Arm, q: jax.Array, rotations: dict) -> jax.Array:
    """Each link's offset in world coordinates, (3, L, ...): R_f o for the rotation R_f of the
    link's frame f (``link_frame``); a frame's rotation is computed once, constants fold."""
    return jnp.stack([_column(_turned(_rotation(arm, q, arm.link_frame(k), rotations), o) if any(o) else (0.0,) * 3, q)
                      for k, o in enumerate(arm.link_offsets)], axis=1)  # type: ignore[arg-type]


def pair_distances(arm: Arm, q: jax.Array, default_radius) -> jax.Array:
    """Signed distance (P, ...) metres of every :func:`checked_pairs` pair, in that order
    (negative: the links interpenetrate); (0, ...) for an arm without such pairs."""
    q = jnp.asarray(q)
    pairs = checked_pairs(arm)
    if not pairs:
        return jnp.zeros((0,) + q.shape[1:], q.dtype)
    p0, p1, r = link_capsules(arm, q, default_radius)
    i = np.array([p[0] for p in pairs])
    j = np.array([p[1] for p in pairs])
    shape = (len(pairs),) + (1,) * (q.ndim - 1)
    c = geometry.capsule_capsule(p0[:, i], p1[:, i], r[i].reshape(shape), p0[:, j], p1[:, j], r[j].reshape(shape))
    return c.distance


def self_clearance(arm: Arm, q: jax.Array, default_radius) -> jax.Array:
    """The smallest signed capsule-capsule distance (...) metres over the checked link pairs of
    joint-first poses ``q`` (J, ...) (negative: self-collision); +inf where no pair is checked.

    >>> from neuroarm.arms import get_arm
    >>> round(float(self_clearance(get_arm("planar2"), jnp.zeros((2,)), 0.05)), 6)  # straight: link 0 to tool end
    0.3
    """
    d = pair_distances(arm, q, default_radius)
    if d.shape[0] == 0:
        return jnp.full(jnp.shape(q)[1:], jnp.inf, jnp.asarray(q).dtype)
    return jnp.min(d, axis=0)


ALWAYS_FRACTION = 0.95  # "always in collision": MoveIt setup assistant's min_collision_fraction default


def find_exclusions(arm: Arm, default_radius: float, n_poses: int = 1000, seed: int = 0,
                    names: tuple[str, ...] = ()) -> dict[tuple[int, int], str]:
    """The link pairs to exclude from self-collision, as MoveIt's setup assistant finds them:
    pairs in contact (signed distance < 0) in at least ``ALWAYS_FRACTION`` of ``n_poses`` poses
    drawn uniformly within the limits of the active joints (inactive joints at ``fixed``), and
    pairs in contact in the start pose. Adjacent links are always excluded and not listed;
    ``arm.self_exclude`` is ignored (every non-adjacent pair is tested). Returns
    {(i, j): reason}, the reason naming the capsules (``names``, one per capsule, if given).
    """
    free = dataclasses.replace(arm, self_exclude=())
    pairs = checked_pairs(free)
    if not pairs:
        return {}
    rng = np.random.default_rng(seed)
    q = np.tile(np.asarray(arm.start_pose, np.float64), (n_poses, 1))
    for j in arm.active_indices:
        q[:, j] = rng.uniform(arm.lower[j], arm.upper[j], n_poses)
    q = np.vstack([np.asarray(arm.start_pose, np.float64)[None], q])  # pose 0: the start pose
    d = np.asarray(_pair_distances_jit(free, jnp.asarray(q.T, jnp.float32), jnp.float32(default_radius)))
    def label(k: int) -> str:
        what = f"link {k}" if k < arm.n_links else f"capsule {k} (extra {k - arm.n_links})"
        return f"{what} ({names[k]})" if k < len(names) else what

    out = {}
    for p, (i, j) in enumerate(pairs):
        hits = int((d[p, 1:] < 0.0).sum())
        where = f"{label(i)} and {label(j)}"
        if hits >= ALWAYS_FRACTION * n_poses:
            out[i, j] = f"{where} in contact in {hits} of {n_poses} random poses"
        elif d[p, 0] < 0.0:
            out[i, j] = f"{where} in contact in the start pose ({hits} of {n_poses} random poses)"
    return out


_pair_distances_jit = jax.jit(pair_distances, static_argnums=0)
