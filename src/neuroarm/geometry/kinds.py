"""One signed distance for every primitive kind, by name: what the task core
(:mod:`neuroarm.tasks.scene`) and the scenario tools (:mod:`neuroarm.scenes.collision`) both call.

``params`` holds a kind's feature-first arrays under the scenario file's parameter names
(:data:`neuroarm.scenes.scenarios.KINDS`), with a box's quaternion already turned into its
``rotation`` matrix.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from neuroarm.geometry import vec as v
from neuroarm.geometry.box import capsule_box, point_box, point_box_contact
from neuroarm.geometry.cylinder import capsule_cylinder, capsule_cylinder_clearance, point_cylinder
from neuroarm.geometry.simple import capsule_capsule, capsule_halfspace, capsule_sphere


def kind_distance(kind: str, p0: jax.Array, p1: jax.Array, radius, params: dict, exact_depth: bool = True) -> jax.Array:
    """Signed distance (...) of the capsules ``p0``-``p1`` of ``radius`` to the primitives of ``kind``.
    ``exact_depth=False`` lets a cylinder skip its penetration-depth search (about a tenth of the
    cost): the verdict, and the distance where apart, are the same; an overlap's depth is not."""
    g = params
    if kind == "halfspace":
        return capsule_halfspace(p0, p1, radius, g["point"], g["normal"]).distance
    if kind == "sphere":
        return capsule_sphere(p0, p1, radius, g["centre"], g["radius"]).distance
    if kind == "capsule":
        return capsule_capsule(p0, p1, radius, g["p0"], g["p1"], g["radius"]).distance
    if kind == "box":
        return capsule_box(p0, p1, radius, g["centre"], g["rotation"], g["half_extents"]).distance
    if kind == "cylinder":
        if not exact_depth:
            return capsule_cylinder_clearance(p0, p1, radius, g["centre"], g["axis"], g["radius"], g["half_length"])
        return capsule_cylinder(p0, p1, radius, g["centre"], g["axis"], g["radius"], g["half_length"]).distance
    raise ValueError(f"unknown primitive kind {kind!r}")


def point_distance(kind: str, x: jax.Array, radius, params: dict) -> jax.Array:
    """Signed distance (...) of balls (centres ``x`` (3, ...), ``radius``) to the primitives of
    ``kind``: :func:`kind_distance` of a zero-length capsule (``exact_depth=False``), with the box
    and the cylinder in closed form instead of their searches along a segment (a box's piece search
    and a cylinder's 40-step golden section on a single point; same values)."""
    if kind == "box":
        return point_box(x, radius, params["centre"], params["rotation"], params["half_extents"])
    if kind == "cylinder":  # its closed form, as point_contact takes it
        return point_contact(kind, x, params)[0] - radius
    return kind_distance(kind, x, x, radius, params, exact_depth=False)


def point_contact(kind: str, x: jax.Array, params: dict) -> tuple[jax.Array, jax.Array]:
    """(signed distance (...), the primitive's nearest surface point (3, ...)) of points ``x``
    (3, ...): a zero-length capsule of radius 0, the box and the cylinder in closed form. The box
    takes :func:`capsule_box`'s operations: bit for bit op by op; compiled, the point within an ulp."""
    g = params
    if kind == "box":
        return point_box_contact(x, g["centre"], g["rotation"], g["half_extents"])
    if kind == "cylinder":
        w = v.unit_or(v.unpack(g["axis"]), (0.0, 0.0, 1.0))
        dist, near, _ = point_cylinder(v.unpack(x), v.unpack(g["centre"]), w, g["radius"], g["half_length"])
        parts = jnp.broadcast_arrays(dist, *near)
        return parts[0], jnp.stack(parts[1:])
    if kind == "halfspace":
        c = capsule_halfspace(x, x, 0.0, g["point"], g["normal"])
    elif kind == "sphere":
        c = capsule_sphere(x, x, 0.0, g["centre"], g["radius"])
    elif kind == "capsule":
        c = capsule_capsule(x, x, 0.0, g["p0"], g["p1"], g["radius"])
    else:
        raise ValueError(f"unknown primitive kind {kind!r}")
    return c.distance, c.point_b
