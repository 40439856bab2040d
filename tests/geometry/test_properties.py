"""Hypothesis: random capsules and primitives in random poses against the dense-sampling
reference (neuroarm.geometry.dense, NumPy float64), and the witness points' contract."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from neuroarm import geometry
from neuroarm.geometry import dense
from neuroarm.geometry.reference import TOL, dense_bounds, ours, sample
from neuroarm.tasks.obstacles import link_distances

coord = st.floats(-0.4, 0.4, allow_nan=False)
point = st.tuples(coord, coord, coord).map(np.array)
small = st.floats(0.005, 0.1)
size = st.floats(0.02, 0.3)
direction = st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda u: np.linalg.norm(u) > 0.1).map(
    lambda u: np.array(u) / np.linalg.norm(u))
rotation = st.tuples(*[st.floats(-1, 1)] * 4).filter(lambda q: np.linalg.norm(q) > 0.1).map(
    lambda q: Rotation.from_quat(q).as_matrix())


@st.composite
def segment(draw, centre=point):
    c, u = draw(centre), draw(direction)
    half = draw(st.one_of(st.just(0.0), st.floats(0.0, 0.3)))
    return c - half * u, c + half * u


@st.composite
def pair(draw, kind):
    p0, p1 = draw(segment())
    a = {"p0": p0, "p1": p1, "radius": draw(small)}
    if kind == "halfspace":
        b = {"point": draw(point) / 4, "normal": draw(direction)}
    elif kind == "sphere":
        b = {"centre": draw(point) / 4, "radius_b": draw(size)}
    elif kind == "capsule":
        q0, q1 = draw(segment(point.map(lambda x: x / 4)))
        b = {"q0": q0, "q1": q1, "radius_b": draw(small)}
    elif kind == "box":
        b = {"centre": draw(point) / 4, "rotation": draw(rotation), "half": np.array(draw(st.tuples(size, size, size)))}
    else:
        b = {"centre": draw(point) / 4, "axis": draw(direction), "radius_b": draw(size), "half": draw(size)}
    batch = lambda d: {k: np.asarray(x, np.float64)[None] for k, x in d.items()}  # noqa: E731
    return batch(a), batch(b)


def _segment_distance(x, p0, p1):
    d = p1 - p0
    t = np.clip((x - p0) @ d / max(d @ d, 1e-300), 0.0, 1.0)
    return np.linalg.norm(x - p0 - t * d)


@pytest.mark.parametrize("kind", dense.KINDS)
def test_distance_and_witnesses_against_dense_sampling(kind):
    @settings(max_examples=60, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
    @given(pair(kind))
    def run(ab):
        a, b = ab
        c = ours(kind, a, b)
        low, high = dense_bounds(kind, a, b)
        dist = c.distance[0]
        assert low[0] - TOL <= dist <= high[0] + TOL, (dist, low[0], high[0])
        pa, pb, n = c.point_a[:, 0], c.point_b[:, 0], c.normal[:, 0]
        assert abs(np.linalg.norm(n) - 1.0) < 1e-5
        assert np.linalg.norm(pa - (pb + dist * n)) < TOL  # point_a = point_b + distance * normal
        core = _segment_distance(pa, a["p0"][0], a["p1"][0])
        assert core <= a["radius"][0] + TOL  # point_a lies in A ...
        on_b = dense.sdf(kind, b, pb[None, None])[0, 0]
        exact_witness = dist > 0 or kind in ("halfspace", "sphere", "capsule")
        if exact_witness:  # ... on its surface, and point_b on B's
            assert abs(core - a["radius"][0]) < TOL and abs(on_b) < TOL, (core, on_b)
        else:  # penetrating a box or cylinder: point_b on B's supporting plane along the normal
            assert on_b > -TOL
        assert bool(np.asarray(geometry.collides(c))[0]) == (dist < 0)

    run()


def test_a_point_capsule_on_another_capsule_s_axis_has_surface_witnesses():
    """Hypothesis's find: a zero-length capsule (a link with coincident ends) centred on B's axis.
    The cores meet, so the normal is the fallback; it must be perpendicular to B's axis, or point_b
    runs along the axis, inside B. The NumPy twin (export) picks the same normal."""
    from neuroarm.geometry import numpy_primitives as npp

    a = {"p0": np.zeros((1, 3)), "p1": np.zeros((1, 3)), "radius": np.array([0.0625])}
    b = {"q0": np.array([[-0.25, 0.0, 0.0]]), "q1": np.array([[0.25, 0.0, 0.0]]), "radius_b": np.array([0.0625])}
    c = ours("capsule", a, b)
    n, pb = c.normal[:, 0], c.point_b[:, 0]
    assert c.distance[0] == pytest.approx(-0.125, abs=TOL) and abs(n[0]) < 1e-6
    assert abs(dense.sdf("capsule", b, pb[None, None])[0, 0]) < TOL
    unpack = lambda x: tuple(np.float32(c) for c in x)  # noqa: E731
    dist, pb_np = npp.capsule_capsule(unpack(a["p0"][0]), unpack(a["p1"][0]), np.float32(0.0625),
                                      unpack(b["q0"][0]), unpack(b["q1"][0]), np.float32(0.0625))
    np.testing.assert_allclose(np.asarray(pb_np, np.float64).ravel(), pb, atol=1e-6)
    assert float(np.asarray(dist)) == pytest.approx(-0.125, abs=1e-6)


def test_capsule_sphere_is_the_simulators_check():
    """The reach task's capsule-sphere distance (tasks/obstacles.py) is capsule_sphere's."""
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.5, 0.5, (4, 3, 7)).astype(np.float32)  # 4 chain points, batch 7
    spheres = np.concatenate([rng.uniform(-0.5, 0.5, (2, 3, 7)), rng.uniform(0.05, 0.2, (2, 1, 7))], axis=1).astype(np.float32)
    sim = np.asarray(link_distances(jnp.asarray(points), jnp.asarray(spheres))) - 0.03 - spheres[None, :, 3]
    check = jax.jit(geometry.capsule_sphere)
    for i in range(3):
        for k in range(2):
            c = check(points[i], points[i + 1], 0.03, spheres[k, :3], spheres[k, 3])
            np.testing.assert_allclose(np.asarray(c.distance), sim[i, k], atol=2e-6)


@pytest.mark.parametrize("kind", dense.KINDS)
def test_float32_jit_vmap_and_gradient(kind):
    """Batched arguments broadcast (a (3, 5, 4) batch against one primitive), the dtype stays
    float32, vmap over pairs gives the same numbers, and the distance's derivative in p0 (forward
    mode, along a random direction) matches central differences on separated pairs."""
    a, b = sample(kind, 20, np.random.default_rng(3))
    keep = (ours(kind, a, b).distance > 0.01) & (np.linalg.norm(a["p1"] - a["p0"], axis=1) > 0.05)
    a, b = ({k: x[keep][:4] for k, x in d.items()} for d in (a, b))
    fn, names = {"halfspace": (geometry.capsule_halfspace, ("point", "normal")),
                 "sphere": (geometry.capsule_sphere, ("centre", "radius_b")),
                 "capsule": (geometry.capsule_capsule, ("q0", "q1", "radius_b")),
                 "box": (geometry.capsule_box, ("centre", "rotation", "half")),
                 "cylinder": (geometry.capsule_cylinder, ("centre", "axis", "radius_b", "half"))}[kind]
    prim = [jnp.asarray(b[k][0], jnp.float32) for k in names]
    p0, p1 = (jnp.asarray(a[k].T, jnp.float32) for k in ("p0", "p1"))  # (3, 4)
    r = jnp.asarray(a["radius"], jnp.float32)
    c = jax.jit(fn)(jnp.broadcast_to(p0[:, None], (3, 5, p0.shape[1])), p1, r, *prim)
    assert c.distance.shape == (5, p0.shape[1]) and c.point_a.shape == (3, 5, p0.shape[1])
    assert c.distance.dtype == jnp.float32
    tangent = jnp.asarray(np.random.default_rng(4).normal(size=p0.shape), jnp.float32)

    @jax.jit
    @jax.vmap
    def value_slope(x, y, z, t):  # one pair: distance and its derivative along t (forward mode)
        return jax.jvp(lambda x: fn(x, y, z, *prim).distance, (x,), (t,))

    value, slope = value_slope(p0.T, p1.T, r, tangent.T)
    np.testing.assert_allclose(np.asarray(value), np.asarray(c.distance[0]), atol=1e-6)
    h = 1e-3
    fd = (value_slope((p0 + h * tangent).T, p1.T, r, tangent.T)[0]
          - value_slope((p0 - h * tangent).T, p1.T, r, tangent.T)[0]) / (2 * h)
    assert np.all(np.isfinite(np.asarray(slope)))
    np.testing.assert_allclose(np.asarray(slope), np.asarray(fd), atol=1e-3)


def _point_primitive(kind: str, rng) -> dict:
    """One primitive of ``kind`` near the origin, sized so that a fair share of points in the
    cube [-0.25, 0.25]^3 lie inside it (JAX layout: vectors (3,), the box's rotation (3, 3))."""
    if kind == "box":
        q = rng.normal(size=4)
        return {"centre": rng.uniform(-0.05, 0.05, 3), "half_extents": np.array([0.15, 0.12, 0.1]),
                "rotation": np.asarray(geometry.vec.quat_to_matrix(jnp.asarray(q / np.linalg.norm(q))))}
    if kind == "cylinder":
        return {"centre": rng.uniform(-0.05, 0.05, 3), "axis": rng.normal(size=3), "radius": np.float32(0.12),
                "half_length": np.float32(0.15)}
    if kind == "sphere":
        return {"centre": rng.uniform(-0.05, 0.05, 3), "radius": np.float32(0.15)}
    if kind == "capsule":
        return {"p0": rng.uniform(-0.2, 0.0, 3), "p1": rng.uniform(0.0, 0.2, 3), "radius": np.float32(0.1)}
    return {"point": rng.uniform(-0.05, 0.05, 3), "normal": rng.normal(size=3)}


@pytest.mark.parametrize("kind", ["box", "cylinder", "sphere", "capsule", "halfspace"])
def test_point_distance_is_a_zero_length_capsules_and_the_twin_follows_it(kind):
    """``point_distance`` (the clearance field's balls, tasks/scene.py:link_point_gaps) gives what
    ``kind_distance`` gives a zero-length capsule on points inside (a fair share) and outside the
    primitive: values bit for bit, forward-mode slopes bit for bit on the box (to 1 ulp on the
    cylinder); the NumPy twin, on arrays and on Duals, follows it to float32 rounding."""
    from neuroarm.arms.numpy_dual import Dual
    from neuroarm.geometry import numpy_primitives as npp
    from neuroarm.geometry.kinds import kind_distance, point_distance

    rng = np.random.default_rng(5)
    g = {k: np.asarray(a, np.float32) for k, a in _point_primitive(kind, rng).items()}
    x = rng.uniform(-0.25, 0.25, (3, 2000)).astype(np.float32)
    t = rng.normal(size=x.shape).astype(np.float32)
    radius = np.float32(0.03)
    jg = {k: jnp.asarray(a) for k, a in g.items()}

    def slope(f):
        return [np.asarray(a) for a in jax.jit(lambda y, u: jax.jvp(lambda z: f(z), (y,), (u,)))(x, t)]

    closed = slope(lambda z: point_distance(kind, z, radius, jg))
    segment = slope(lambda z: kind_distance(kind, z, z, radius, jg, exact_depth=False))
    assert (closed[0] < -radius).sum() >= 100 and (closed[0] > 0).sum() >= 100  # centres inside and balls apart
    np.testing.assert_array_equal(closed[0], segment[0])
    # the cylinder's slopes: the same formula, fused by XLA into another program (1 ulp in a few)
    np.testing.assert_allclose(closed[1], segment[1], rtol=0, atol=0 if kind == "box" else 1e-6)
    tg = {k: (tuple(tuple(a[i, j] for j in range(3)) for i in range(3)) if k == "rotation"
              else tuple(a) if a.ndim == 1 else a) for k, a in g.items()}
    twin = npp.point_distance(kind, tuple(x), radius, tg)
    np.testing.assert_allclose(np.asarray(twin), closed[0], rtol=0, atol=1e-6)
    dual = npp.point_distance(kind, tuple(Dual(x[i], t[i][:, None]) for i in range(3)), radius, tg)
    np.testing.assert_allclose(dual.v, closed[0], rtol=0, atol=1e-6)
    np.testing.assert_allclose(dual.d[:, 0], closed[1], rtol=1e-4, atol=1e-5)  # a ball grazing the surface amplifies rounding


@pytest.mark.parametrize("kind", ["box", "cube", "cylinder", "sphere", "capsule", "halfspace"])
def test_point_contact_is_a_zero_length_capsules_contact(kind):
    """``point_contact`` (what the ``obstacle_relative`` input and the range sensors read,
    tasks/scene_sensing.py) gives a zero-length capsule's distance and nearest surface point, on
    points inside (a fair share) and outside the primitive. Op by op (eager) bit for bit; compiled,
    with the points as an argument as in the task, distances bit for bit and points within an ulp
    (XLA fuses the two programs differently). The cylinder's closed form against its capsule search
    to float32 rounding. ``cube``: an unrotated cube with points where two or three faces tie (the
    first axis wins, as in the capsule's separating-axis search). The NumPy twin's surface point
    (exported controllers) follows the eager values (the box to 1e-7 m, the others to 1e-6 m)."""
    from neuroarm.geometry import numpy_primitives as npp
    from neuroarm.geometry.kinds import point_contact

    rng = np.random.default_rng(11)
    if kind == "cube":
        kind, raw = "box", {"centre": np.zeros(3), "half_extents": np.full(3, 0.12), "rotation": np.eye(3)}
        grid = np.linspace(-0.2, 0.2, 9)
        ties = np.stack(np.meshgrid(grid, grid, grid, indexing="ij")).reshape(3, -1)  # |x| = |y| and the like
        x = np.concatenate([ties, rng.uniform(-0.25, 0.25, (3, 2000 - ties.shape[1]))], axis=1)
    else:
        raw = _point_primitive(kind, rng)
        x = rng.uniform(-0.25, 0.25, (3, 2000))
        x[:, :3] = np.asarray([[0.0, 0.05, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.05]]).T + raw.get("centre", np.zeros(3))[:, None]
    g = {k: jnp.asarray(np.asarray(a, np.float32)) for k, a in raw.items()}
    x = jnp.asarray(x.astype(np.float32))
    fn = {"box": lambda y: geometry.capsule_box(y, y, 0.0, g["centre"], g["rotation"], g["half_extents"]),
          "cylinder": lambda y: geometry.capsule_cylinder(y, y, 0.0, g["centre"], g["axis"], g["radius"], g["half_length"]),
          "sphere": lambda y: geometry.capsule_sphere(y, y, 0.0, g["centre"], g["radius"]),
          "capsule": lambda y: geometry.capsule_capsule(y, y, 0.0, g["p0"], g["p1"], g["radius"]),
          "halfspace": lambda y: geometry.capsule_halfspace(y, y, 0.0, g["point"], g["normal"])}[kind]
    exact = kind != "cylinder"
    for mode, run in (("eager", lambda f: f(x)), ("compiled", lambda f: jax.jit(f)(x))):
        ref = run(fn)
        dist, near = run(lambda y: point_contact(kind, y, g))
        assert (np.asarray(dist) < 0).sum() >= 100 and (np.asarray(dist) > 0).sum() >= 100
        np.testing.assert_allclose(np.asarray(dist), np.asarray(ref.distance), rtol=0, atol=0 if exact else 1e-6)
        point_tol = 1e-6 if not exact else 0 if mode == "eager" else 1e-7  # an ulp is 3e-8 at 0.25 m
        np.testing.assert_allclose(np.asarray(near), np.asarray(ref.point_b), rtol=0, atol=point_tol)
    eager_dist, eager_near = point_contact(kind, x, g)
    tg = {k: (tuple(tuple(a[i, j] for j in range(3)) for i in range(3)) if k == "rotation"
              else tuple(a) if a.ndim == 1 else a) for k, a in ((k, np.asarray(a)) for k, a in g.items())}
    twin_dist, twin_near = npp.surface_point(kind, tuple(np.asarray(x)), tg)
    twin_tol = 1e-7 if kind == "box" else 1e-6  # the export tests' tolerance; the box's closed form is tighter
    np.testing.assert_allclose(np.asarray(twin_dist), np.asarray(eager_dist), rtol=0, atol=twin_tol)
    np.testing.assert_allclose(np.stack(np.broadcast_arrays(*twin_near)), np.asarray(eager_near), rtol=0, atol=twin_tol)
