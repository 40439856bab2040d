"""Links against every primitive of a scenario: signed distances by :mod:`neuroarm.geometry`.

A link is the arm's own capsule (:func:`neuroarm.arms.links.link_capsules`: its radius,
extensions and offset from the arm file) or, for an arm without collision capsules, the capsule of
the scene's ``link_radius`` around the segment between consecutive chain points: the same link
model as the task's collision check (:mod:`neuroarm.tasks.scene`), so a scenario admitted here is
one the task can solve. A link collides with a primitive when their signed distance is negative
(touching is not a collision, as :func:`neuroarm.geometry.collides`); a pose collides with itself
when two of its checked link pairs interpenetrate (:func:`neuroarm.arms.links.self_clearance`). A
point (a target) is a capsule of zero length and radius.

Arrays go to the geometry feature-first: segments (3, L, E, 1) against obstacles (3, 1, E, K),
so one call per kind covers every link, episode and slot; padding slots count as +inf.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm import geometry
from neuroarm.arms import Arm
from neuroarm.arms.links import link_capsules, self_clearance
from neuroarm.geometry.kinds import kind_distance
from neuroarm.scenes.scenarios import ObstacleSet


def device_obstacles(obstacles: ObstacleSet, dtype=jnp.float32) -> dict:
    """Feature-first JAX arrays per kind: vectors (3, 1, E, K), scalars (1, E, K), a box's
    ``rotation`` (3, 3, 1, E, K) from its quaternion, ``mask`` (1, E, K)."""
    out = {}
    for kind, prim in obstacles.kinds.items():
        arrays = {}
        for name, a in prim.params.items():
            a = jnp.asarray(a, dtype)
            arrays[name] = jnp.moveaxis(a, -1, 0)[:, None] if a.ndim == 3 else a[None]
        if kind == "box":
            arrays["rotation"] = geometry.quat_to_matrix(arrays.pop("quat_wxyz"))
        arrays["mask"] = jnp.asarray(prim.mask)[None]
        out[kind] = arrays
    return out


def segment_clearances(p0: jax.Array, p1: jax.Array, radius, obstacles: dict) -> dict[str, jax.Array]:
    """Per kind, the smallest signed distance (C, E) m of capsules ``p0``-``p1`` (3, C, E) of
    ``radius`` to that kind's obstacles (``device_obstacles``); +inf where a kind has none."""
    a, b = p0[..., None], p1[..., None]
    out = {}
    for kind, o in obstacles.items():
        if o["mask"].shape[-1] == 0:
            out[kind] = jnp.full(p0.shape[1:], jnp.inf, p0.dtype)
            continue
        d = kind_distance(kind, a, b, radius, o)
        out[kind] = jnp.min(jnp.where(o["mask"], d, jnp.inf), axis=-1)
    return out


@partial(jax.jit, static_argnums=0)
def link_clearance_arrays(arm: Arm, q: jax.Array, link_radius, obstacles: dict) -> dict[str, jax.Array]:
    """Jitted :func:`link_clearances` on joint-first poses ``q`` (J, E) and ``device_obstacles``."""
    p0, p1, radii = link_capsules(arm, q, link_radius)  # (3, L, E), (L,)
    out = segment_clearances(p0, p1, radii[:, None, None], obstacles)
    out["self"] = self_clearance(arm, q, link_radius)[None]  # (1, E)
    return out


def link_clearances(arm: Arm, q, obstacles: ObstacleSet, link_radius: float) -> dict[str, np.ndarray]:
    """Per kind, each capsule's smallest signed distance (C, E) m to the obstacles of its episode,
    for poses ``q`` (E, J) rad (C = chain points - 1 links, then the arm's extra capsules; +inf where the kind has none), and under
    ``self`` the pose's self-clearance (1, E) m (+inf for an arm without checked pairs).
    ``link_radius``: the links' radius where the arm has no capsules of its own."""
    q = jnp.asarray(np.asarray(q).T, jnp.float32)
    out = link_clearance_arrays(arm, q, jnp.float32(link_radius), device_obstacles(obstacles))
    return {k: np.asarray(v, np.float64) for k, v in out.items()}


def pose_clearance(arm: Arm, q, obstacles: ObstacleSet, link_radius: float, with_self: bool = True) -> np.ndarray:
    """The smallest signed distance (E,) m between any link of pose ``q`` (E, J) and any
    obstacle of its episode or (``with_self``) another link of the pose; negative: a collision."""
    per_kind = link_clearances(arm, q, obstacles, link_radius)
    return np.min(np.stack([v.min(axis=0) for k, v in per_kind.items() if with_self or k != "self"]), axis=0)


@jax.jit
def _point_clearance(points: jax.Array, obstacles: dict) -> jax.Array:
    d = segment_clearances(points, points, 0.0, obstacles)
    return jnp.min(jnp.stack(list(d.values())), axis=0)[0]


def point_clearance(points, obstacles: ObstacleSet) -> np.ndarray:
    """Signed distance (E,) m of each episode's point ``points`` (E, 3) to its nearest obstacle
    (negative: inside one)."""
    p = jnp.asarray(np.asarray(points).T[:, None], jnp.float32)  # (3, 1, E)
    return np.asarray(_point_clearance(p, device_obstacles(obstacles)), np.float64)
