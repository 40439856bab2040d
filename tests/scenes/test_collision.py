"""Links against every primitive kind, padded and masked: neuroarm.scenes.collision against the
NumPy DH chain and dense float64 signed distance sampling (tests/scene_reference.py)."""

import numpy as np

from neuroarm.arms import get_arm
from neuroarm.scenes.collision import link_clearances, point_clearance
from neuroarm.scenes.scenarios import KINDS, obstacle_set
from scene_reference import chain as _chain, sdf as _sdf

E = 8


def _scenarios(rng):
    """E scenarios, each with 0-2 primitives of every kind near the arm (so slots are padded)."""
    out = []
    for _ in range(E):
        obs = []
        for kind in KINDS:
            for _ in range(rng.integers(0, 3)):
                c = list(rng.uniform(-0.6, 0.6, 3))
                if kind == "halfspace":
                    n = rng.normal(size=3)
                    obs.append({"kind": kind, "point": list(rng.uniform(-0.8, 0.8, 3) * [1, 1, 0] - [0, 0, 0.5]),
                                "normal": list(n / np.linalg.norm(n))})
                elif kind == "sphere":
                    obs.append({"kind": kind, "centre": c, "radius": float(rng.uniform(0.02, 0.1))})
                elif kind == "capsule":
                    obs.append({"kind": kind, "p0": c, "p1": list(np.add(c, rng.uniform(-0.2, 0.2, 3))),
                                "radius": float(rng.uniform(0.02, 0.1))})
                elif kind == "box":
                    q = rng.normal(size=4)
                    obs.append({"kind": kind, "centre": c, "half_extents": list(rng.uniform(0.02, 0.1, 3)),
                                "quat_wxyz": list(q / np.linalg.norm(q))})
                else:
                    a = rng.normal(size=3)
                    obs.append({"kind": kind, "centre": c, "axis": list(a / np.linalg.norm(a)),
                                "radius": float(rng.uniform(0.02, 0.1)), "half_length": float(rng.uniform(0.02, 0.15))})
        out.append(obs)
    return out


def test_link_clearances_match_dense_sampling_per_kind_and_ignore_padding():
    rng = np.random.default_rng(7)
    arm, radius = get_arm("ur5"), 0.03
    rows = _scenarios(rng)
    q = rng.uniform(-np.pi, np.pi, (E, arm.n_joints))
    mine = link_clearances(arm, q, obstacle_set(rows), radius)
    t = np.linspace(0.0, 1.0, 4097)[:, None]
    for e in range(E):
        pts = _chain(arm, q[e])
        for kind in KINDS:
            objs = [o for o in rows[e] if o["kind"] == kind]
            for link, (p0, p1) in enumerate(zip(pts[:-1], pts[1:])):
                samples = p0 + t * (p1 - p0)
                want = min((_sdf(o, samples).min() for o in objs), default=np.inf) - radius
                got = mine[kind][link, e]
                if not np.isfinite(want):
                    assert got == np.inf
                elif want > 0 or kind in ("halfspace", "sphere", "capsule"):
                    # exact to the sampling (0.1 mm steps on links under 0.5 m) and float32
                    assert abs(got - want) < 2e-4, (e, kind, link, got, want)
                else:  # a penetrating box or cylinder: sampling the sdf only bounds the depth from above
                    assert got <= want + 2e-4, (e, kind, link, got, want)
    assert sum(np.isfinite(v).any() for v in mine.values()) == len(KINDS)


def test_point_clearance_is_the_signed_distance_to_the_nearest_primitive():
    rng = np.random.default_rng(8)
    rows = _scenarios(rng)
    points = rng.uniform(-0.6, 0.6, (E, 3))
    got = point_clearance(points, obstacle_set(rows))
    for e in range(E):
        want = min((_sdf(o, points[e:e + 1])[0] for o in rows[e]), default=np.inf)
        assert (got[e] == want == np.inf) or abs(got[e] - want) < 1e-5, (e, got[e], want)
