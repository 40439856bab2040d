"""A NumPy twin of a task's scene (:mod:`neuroarm.tasks.scene`, :mod:`neuroarm.tasks.scene_sensing`)
for exported controllers: the arm's link capsules (radii, extensions, offsets), clearances by kind
(spheres and primitives, the floor, self-collision), the hit kind, the collision check along a move,
the obstacle inputs' nearest surface point and range sensors, and the safety filter's barrier.

The same float32 operations in the same order as the simulator's (the geometry of
:mod:`neuroarm.geometry.numpy_primitives`); the barrier's gradient by forward-mode Duals.

The scene of an episode, as an export takes it (io.json ``scene``): a list of primitives, each a dict
``{"kind": ..., parameters}`` exactly as a row of a scenario file (``neuroarm targets --scene``)
writes its ``obstacles``: ``halfspace`` point, normal; ``sphere`` centre, radius; ``capsule`` p0,
p1, radius; ``box`` centre, half_extents, quat_wxyz; ``cylinder`` centre, axis, radius, half_length
(metres, the arm's base frame). :func:`scene_arrays` pads a batch of them to the task's
``scene_slots``: kind -> {parameter: (..., K, feature...)} and ``mask`` (..., K), a box with its
``rotation`` (..., K, 3, 3). NumPy only (copied into exports).
"""

from __future__ import annotations

import numpy as np

from neuroarm.arms.dh_chain import chain_frames
from neuroarm.arms.numpy_dual import Dual, least, maximum, minimum, seeded, sincos, sqrt, value, where
from neuroarm.arms.numpy_fk import chain_points
from neuroarm.arms.numpy_fk import sincos as sincos_f32
from neuroarm.arms.numpy_jacobian import chain_point_duals, tangents
from neuroarm.geometry.numpy_primitives import capsule_capsule, capsule_sphere, kind_distance, point_distance, surface_point
from neuroarm.tasks.spheres_numpy import nearest, sphere_surfaces

KIND_CODES = {"obstacle": 1, "floor": 2, "self": 3}  # neuroarm.tasks.scene.KIND_CODES
PRIMITIVE_KINDS = ("halfspace", "sphere", "capsule", "box", "cylinder")
PARAMETERS = {"halfspace": ("point", "normal"), "sphere": ("centre", "radius"), "capsule": ("p0", "p1", "radius"),
              "box": ("centre", "half_extents", "quat_wxyz"), "cylinder": ("centre", "axis", "radius", "half_length")}
VECTORS = {"point", "normal", "centre", "p0", "p1", "half_extents", "axis"}
PAD = {"point": (0.0, 0.0, -1e3), "normal": (0.0, 0.0, 1.0), "centre": (0.0, 0.0, 1e3), "radius": 1.0,
       "p0": (0.0, 0.0, 1e3), "p1": (0.0, 0.0, 1e3 + 1.0), "half_extents": (1.0, 1.0, 1.0),
       "axis": (0.0, 0.0, 1.0), "half_length": 1.0}  # neuroarm.tasks.scene._PAD: a harmless unit primitive
FAR = 1.0  # m: scene_sensing.FAR, what obstacle_relative reads with no primitive and no floor
TINY, SHORT = 1e-30, 1e-9  # neuroarm.arms.links


def active(task) -> bool:
    return bool(getattr(task, "scene_slots", ())) or getattr(task, "floor_z", None) is not None \
        or bool(getattr(task, "self_collision", False))


def has_surfaces(task) -> bool:
    return bool(getattr(task, "scene_slots", ())) or getattr(task, "floor_z", None) is not None


def _rotation(q: np.ndarray) -> np.ndarray:
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def scene_arrays(task, scenes) -> dict:
    """The padded scene (module docstring) of ``scenes``: one episode's list of primitives (batch ()),
    or a list of such lists (batch (E,)). A ValueError for an unknown kind, a kind without slots or
    more primitives of a kind than the task has slots."""
    one = len(scenes) == 0 or isinstance(scenes[0], dict)
    episodes = [scenes] if one else list(scenes)
    slots = dict(task.scene_slots)
    for obs in episodes:
        for o in obs:
            if o.get("kind") not in slots:
                raise ValueError(f"a scene primitive of kind {o.get('kind')!r}: this controller has slots for "
                                 f"{', '.join(slots) or 'none'}")
    out = {}
    for kind, k in task.scene_slots:
        rows = [[o for o in obs if o["kind"] == kind] for obs in episodes]
        if any(len(r) > k for r in rows):
            raise ValueError(f"a scene has more than {k} {kind} primitives (this controller's slots)")
        mask = np.array([[j < len(r) for j in range(k)] for r in rows], bool).reshape(len(rows), k)
        arrays = {}
        for name in PARAMETERS[kind]:
            pad = [1.0, 0.0, 0.0, 0.0] if name == "quat_wxyz" else PAD[name]
            a = np.array([[r[j][name] if j < len(r) else pad for j in range(k)] for r in rows], np.float64)
            a = a.reshape((len(rows), k) + np.shape(pad))
            if name == "quat_wxyz":  # as neuroarm.scenes.scenarios.as_arrays, then scene.padded
                a = np.where(mask[..., None], a / np.linalg.norm(a, axis=-1, keepdims=True), pad)
                arrays["rotation"] = _rotation(a).astype(np.float32)
            else:
                arrays[name] = a.astype(np.float32)
        arrays["mask"] = mask
        out[kind] = {n: v[0] for n, v in arrays.items()} if one else arrays
    return out


def _slot(x, k: int):
    """Slot ``k`` (the last batch axis) of a value or Dual."""
    return Dual(x.v[..., k], x.d[..., k, :]) if isinstance(x, Dual) else x[..., k]


def _widen(x):
    """A value or Dual with a trailing slot axis (..., 1)."""
    if isinstance(x, Dual):
        return Dual(x.v[..., None], x.d[..., None, :])
    return np.asarray(x)[..., None]


def _slot_params(o: dict, k) -> dict:
    """A kind's parameters at slot ``k`` (an index, or ``slice(None)``: every slot) as the geometry
    takes them: vectors as triples, the rotation as three rows."""
    g = {}
    for name, a in o.items():
        if name == "mask":
            continue
        a = a[..., k, :, :] if name == "rotation" else a[..., k, :] if name in VECTORS else a[..., k]
        if name == "rotation":
            g[name] = tuple(tuple(a[..., i, j] for j in range(3)) for i in range(3))
        elif name in VECTORS:
            g[name] = tuple(a[..., i] for i in range(3))
        else:
            g[name] = a
    return g


def _slots(x, n: int) -> list:
    return [_slot(x, k) for k in range(n)]


def link_capsules(task, points, rotations_of):
    """(ends0, ends1, radii) of the capsules: C end point triples each, the radii (C,) float32
    (:func:`neuroarm.arms.links.link_capsules`: the L links', then the extra ones). ``points``: the
    chain points (triples, values or Duals); ``rotations_of(f)``: the rows of frame f's rotation."""
    arm = task.arm
    n = len(points) - 1
    radii = getattr(arm, "link_radii", None)
    r = np.full((n,), task.link_radius, np.float32) if radii is None else np.asarray(radii, np.float32)
    p0, p1 = list(points[:-1]), list(points[1:])
    offsets = getattr(arm, "link_offsets", None)
    rotations: dict = {}
    if offsets is not None:
        for k, o in enumerate(offsets):
            f = min(k + 1, arm.tool_frame)
            if f not in rotations and any(o):
                rotations[f] = rotations_of(f)
            rot = rotations.get(f)
            w = [sum((rot[i][j] * o[j] for j in range(3) if o[j] != 0.0), 0.0) if rot is not None else 0.0
                 for i in range(3)]
            p0[k] = tuple(p0[k][i] + w[i] for i in range(3))
            p1[k] = tuple(p1[k][i] + w[i] for i in range(3))
    ext = getattr(arm, "link_extensions", None)
    for k in range(n if ext is not None else 0):
        e0, e1 = np.float32(ext[k][0]), np.float32(ext[k][1])
        d = [p1[k][i] - p0[k][i] for i in range(3)]
        length = sqrt(maximum(d[0] * d[0] + d[1] * d[1] + d[2] * d[2], TINY))
        big = np.asarray(value(length)) > SHORT
        u = [where(big, di / length, 0.0) for di in d]
        p0[k] = tuple(p0[k][i] - e0 * u[i] for i in range(3))
        p1[k] = tuple(p1[k][i] + e1 * u[i] for i in range(3))
    extras = getattr(arm, "extra_capsules", None) or ()
    for f, a, b, _ in extras:  # o_f + R_f p, as neuroarm.arms.links._extras
        if f not in rotations:
            rotations[f] = rotations_of(f)
        rot = rotations[f]
        for out, end in ((p0, a), (p1, b)):
            out.append(tuple(points[f][i] + sum((rot[i][j] * np.float32(end[j]) for j in range(3) if end[j] != 0.0),
                                                0.0) for i in range(3)))
    if extras:
        r = np.concatenate([r, np.asarray([c[3] for c in extras], np.float32)])
    return p0, p1, r


def capsules_of(task, q: np.ndarray, duals: bool = False):
    """The link capsules of pose ``q`` (..., J); with ``duals`` carrying d/dq of the active joints."""
    arm = task.arm
    if duals:
        idx = list(arm.active_indices)
        pts = chain_point_duals(arm, q, idx)
        seeds = seeded(np.asarray(q, np.float32), idx)
        return link_capsules(task, pts, lambda f: chain_frames(arm, seeds, f, sincos)[1])
    pts = chain_points(arm, q)
    joints = [np.asarray(q, np.float32)[..., i] for i in range(q.shape[-1])]
    return link_capsules(task, [tuple(pts[..., m, i] for i in range(3)) for m in range(pts.shape[-2])],
                         lambda f: chain_frames(arm, joints, f, sincos_f32)[1])


def _checked_pairs(arm) -> list[tuple[int, int]]:
    """neuroarm.arms.links.checked_pairs (on an arm or an exported kit's arm)."""
    skip = {tuple(p) for p in (getattr(arm, "self_exclude", None) or ())}
    n = arm.tool_frame + 1
    extras = getattr(arm, "extra_capsules", None) or ()
    frame = [min(k + 1, arm.tool_frame) for k in range(n)] + [c[0] for c in extras]
    return [(i, j) for i in range(n) for j in range(i + 2, n) if (i, j) not in skip] + \
        [(i, j) for j in range(n, n + len(extras)) for i in range(j) if (i, j) not in skip and frame[i] != frame[j]]


def _min(a, b):
    return b if a is None else minimum(a, b)


def clearances(task, caps, spheres: np.ndarray, scene: dict) -> dict:
    """Per kind of :data:`KIND_CODES` the task has, the least signed distance (...) m of the link
    capsules ``caps`` (:func:`capsules_of`) to it (:func:`neuroarm.tasks.scene.clearances`)."""
    p0s, p1s, radii = caps
    out, obstacle = {}, None
    if task.n_obstacles:
        centre, rad = tuple(spheres[..., i] for i in range(3)), spheres[..., 3]  # (..., K)
        ds = [capsule_sphere(tuple(_widen(x) for x in a), tuple(_widen(x) for x in b), r, centre, rad)[0]
              for a, b, r in zip(p0s, p1s, radii)]
        obstacle = least([s for d in ds for s in _slots(d, spheres.shape[-2])])
    for kind, n in task.scene_slots:
        o = scene[kind]
        g = _slot_params(o, slice(None))
        ds = [where(o["mask"], kind_distance(kind, tuple(_widen(x) for x in a), tuple(_widen(x) for x in b), r, g),
                    np.inf) for a, b, r in zip(p0s, p1s, radii)]
        obstacle = _min(obstacle, least([s for d in ds for s in _slots(d, n)]))
    if obstacle is not None:
        out["obstacle"] = obstacle
    if getattr(task, "floor_z", None) is not None:
        out["floor"] = _floor(task, p0s, p1s)
    if getattr(task, "self_collision", False):
        out["self"] = _self(task, caps, spheres)
    return out


def _self(task, caps, spheres: np.ndarray):
    """The least clearance (...) m between the arm's checked link pairs (+inf where it has none)."""
    p0s, p1s, radii = caps
    pairs = _checked_pairs(task.arm)
    return least([capsule_capsule(p0s[i], p1s[i], radii[i], p0s[j], p1s[j], radii[j])[0] for i, j in pairs]) \
        if pairs else np.full(spheres.shape[:-2], np.inf, np.float32)


ROW_FAR = 10.0  # neuroarm.tasks.scene.ROW_FAR


def link_rows(task, caps, spheres: np.ndarray, scene: dict) -> list:
    """The filter's per-link constraints (:func:`neuroarm.tasks.scene.link_rows`): each link's least
    signed distance to every sphere and primitive slot, then the floor's and self-collision's least
    clearance, each (...) m (values or Duals), capped at :data:`ROW_FAR`."""
    p0s, p1s, radii = caps
    per_link = [None] * len(p0s)
    if task.n_obstacles:
        centre, rad = tuple(spheres[..., i] for i in range(3)), spheres[..., 3]  # (..., K)
        for i, (a, b, r) in enumerate(zip(p0s, p1s, radii)):
            d = capsule_sphere(tuple(_widen(x) for x in a), tuple(_widen(x) for x in b), r, centre, rad)[0]
            per_link[i] = least(_slots(d, spheres.shape[-2]))
    for kind, n in task.scene_slots:
        o = scene[kind]
        g = _slot_params(o, slice(None))
        for i, (a, b, r) in enumerate(zip(p0s, p1s, radii)):
            d = where(o["mask"], kind_distance(kind, tuple(_widen(x) for x in a), tuple(_widen(x) for x in b), r, g), np.inf)
            per_link[i] = _min(per_link[i], least(_slots(d, n)))
    rows = [r for r in per_link if r is not None]
    if getattr(task, "floor_z", None) is not None:
        rows.append(_floor(task, p0s, p1s))
    if getattr(task, "self_collision", False):
        rows.append(_self(task, caps, spheres))
    return [minimum(r, np.float32(ROW_FAR)) for r in rows]


def link_barrier_rows(task, q, spheres, scene):
    """``(c, g)``: :func:`link_rows` of pose ``q`` (..., J), c (..., M), and their gradients g (..., M,
    n_active) (what :func:`neuroarm.tasks.safety.link_barrier` takes by JVPs)."""
    c = [np.broadcast_to(np.asarray(value(r), np.float32), q.shape[:-1])
         for r in link_rows(task, capsules_of(task, q), spheres, scene)]
    duals = link_rows(task, capsules_of(task, q, duals=True), spheres, scene)
    g = [tangents(d, c[m], task.arm.n_active) for m, d in enumerate(duals)]
    return np.stack(c, -1), np.stack(g, -2).astype(np.float32)


def _floor(task, p0s, p1s):
    """neuroarm.tasks.scene._floor on the capsule ends (chain points where there are no extensions or
    offsets: the same numbers)."""
    arm, floor = task.arm, None
    radii = getattr(arm, "link_radii", None)
    extras, n = getattr(arm, "extra_capsules", None) or (), arm.tool_frame + 1
    for i in range(1, len(p0s)):
        r = task.floor_link_radius if task.floor_link_radius is not None else \
            extras[i - n][3] if i >= n else radii[i] if radii is not None else task.link_radius
        floor = _min(floor, minimum(p0s[i][2], p1s[i][2]) - task.floor_z - r)
    return floor


def clearance(task, caps, spheres: np.ndarray, scene: dict):
    """The least clearance (...) over every kind; +inf with nothing to hit."""
    gap = None
    for v in clearances(task, caps, spheres, scene).values():
        gap = _min(gap, v)
    return np.full(spheres.shape[:-2], np.inf, np.float32) if gap is None else gap


FIELD_POINTS = (0.0, 0.25, 0.5, 0.75, 1.0)  # neuroarm.tasks.scene.FIELD_POINTS


def link_point_gaps(task, caps, spheres: np.ndarray, scene: dict) -> list:
    """The signed distances (values or Duals, each (...)) of balls of each link's radius at
    :data:`FIELD_POINTS` along the capsules ``caps`` to every sphere, primitive slot (padding +inf)
    and the floor (links but the first): :func:`neuroarm.tasks.scene.link_point_gaps`, as a list."""
    p0s, p1s, radii = caps
    points = [(tuple(a[i] + np.float32(t) * (b[i] - a[i]) for i in range(3)), r, link)
              for t in FIELD_POINTS for link, (a, b, r) in enumerate(zip(p0s, p1s, radii))]
    gaps = []
    for x, r, link in points:
        w = tuple(_widen(c) for c in x)
        if task.n_obstacles:
            centre, rad = tuple(spheres[..., i] for i in range(3)), spheres[..., 3]
            gaps += _slots(capsule_sphere(w, w, r, centre, rad)[0], spheres.shape[-2])
        for kind, n in task.scene_slots:
            o = scene[kind]
            gaps += _slots(where(o["mask"], point_distance(kind, w, r, _slot_params(o, slice(None))), np.inf), n)
        if getattr(task, "floor_z", None) is not None and link > 0:
            r_floor = task.floor_link_radius if task.floor_link_radius is not None else r
            gaps.append(x[2] - task.floor_z - np.float32(r_floor))
    return gaps


def hit_kind(task, q: np.ndarray, spheres: np.ndarray, scene: dict) -> np.ndarray:
    """The kind code (...) int32 of a collision at pose ``q``: 0 none (:func:`neuroarm.tasks.scene.hit_kind`)."""
    kind = np.zeros(q.shape[:-1], np.int32)
    for name, gap in reversed(list(clearances(task, capsules_of(task, q), spheres, scene).items())):
        kind = np.where(gap < 0.0, np.int32(KIND_CODES[name]), kind)
    return kind


def move_hit(task, q_from, q_to, obs_from, obs_to, scene: dict):
    """``(hit, kind)`` of the move, checked at ``collision_substeps`` poses (scene.move_hit)."""
    n = task.collision_substeps
    kind = np.zeros(q_to.shape[:-1], np.int32)
    for k in range(1, n + 1):
        s = np.float32(k) / np.float32(n)
        spheres = obs_to if obs_to is obs_from or k == n else obs_from + (obs_to - obs_from) * s
        kind = np.where(kind > 0, kind, hit_kind(task, q_from + (q_to - q_from) * s, spheres, scene))
    return kind > 0, kind


def barrier(task, q, spheres, after, scene, moving: bool):
    """``(c, c', g)`` of :func:`neuroarm.tasks.safety.barrier` in a task with a scene (g (..., n_active))."""
    caps = capsules_of(task, q)
    c = clearance(task, caps, spheres, scene)
    c_after = clearance(task, caps, after, scene) if moving else c
    g = tangents(clearance(task, capsules_of(task, q, duals=True), after, scene), np.asarray(c),
                 task.arm.n_active)
    return c, c_after, g


def _surfaces(task, x, scene: dict):
    for kind, n in task.scene_slots:
        o = scene[kind]
        for k in range(n):
            dist, pb = surface_point(kind, x, _slot_params(o, k))
            yield np.where(o["mask"][..., k], dist, np.inf), [pb[i] - x[i] for i in range(3)]
    if getattr(task, "floor_z", None) is not None:
        zero = np.zeros_like(x[2])
        yield x[2] - task.floor_z, [zero, zero, task.floor_z - x[2]]


def nearest_surface(task, tool: np.ndarray, scene: dict) -> np.ndarray:
    """The extra ``obstacle_relative`` entry (..., 4) m: nearest primitive or floor point - tool, its
    signed distance; 0, 0, 0, FAR where there is none (scene_sensing.nearest_surface)."""
    x = tuple(tool[..., i] for i in range(3))
    best, best_v = nearest(_surfaces(task, x, scene))
    some = np.isfinite(best)
    return np.stack([np.where(some, o, 0.0) for o in best_v] + [np.where(some, best, FAR)], -1).astype(np.float32)


def sensor_readings(task, points: np.ndarray, spheres: np.ndarray, scene: dict) -> np.ndarray:
    """Readings (..., 3 S) of the sensors at chain ``points`` (..., M, 3) (scene_sensing.sensor_readings)."""
    rows = []
    for s in task.sensor_points:
        p = tuple(points[..., s, i] for i in range(3))
        best, best_v = nearest(list(sphere_surfaces(spheres, p, task.n_obstacles)) + list(_surfaces(task, p, scene)))
        inside = best <= task.sensor_range
        rows += [np.where(inside, 0.5 + 0.5 * o / np.float32(task.sensor_range), 1.0).astype(np.float32) for o in best_v]
    return np.stack(rows, axis=-1)
