"""Signed distances between a link capsule and the scene primitives (issue 17 part 2), in JAX.

Every function takes feature-first arrays (points (3, ...), rotations (3, 3, ...), radii and
lengths (...)) that broadcast together, works under ``jit``/``vmap``/``grad``, keeps the input
dtype (float32 by default, as the simulator) and returns a :class:`Contact` (signed distance,
witness points, normal). ``collides(contact)`` is the verdict (penetration; touching is not).

- :func:`capsule_halfspace` floors, table tops, walls; :func:`capsule_sphere`;
  :func:`capsule_capsule` links against links (self-collision) and capsule obstacles
  (:mod:`neuroarm.geometry.simple`);
- :func:`capsule_box` oriented boxes (:mod:`neuroarm.geometry.box`);
- :func:`capsule_cylinder` (:mod:`neuroarm.geometry.cylinder`).

A point query (a range sensor) is a capsule of zero length and zero radius.
:mod:`neuroarm.geometry.reference` compares all of them with MuJoCo and coal.
"""

from neuroarm.geometry.box import capsule_box
from neuroarm.geometry.cylinder import capsule_cylinder
from neuroarm.geometry.simple import capsule_capsule, capsule_halfspace, capsule_sphere
from neuroarm.geometry.vec import Contact, collides, quat_to_matrix

__all__ = ["Contact", "collides", "quat_to_matrix", "capsule_halfspace", "capsule_sphere",
           "capsule_capsule", "capsule_box", "capsule_cylinder"]
