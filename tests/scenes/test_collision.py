"""Links against every primitive kind, padded and masked: neuroarm.scenes.collision against the
NumPy DH chain and dense float64 signed distance sampling (tests/scene_reference.py)."""

import dataclasses

import numpy as np
import pytest

from neuroarm.arms import get_arm
from neuroarm.arms.links import checked_pairs
from neuroarm.baselines.ompl_planner import uniform_links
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


def _capsules(arm, q, radius):
    """Each link's capsule (p0, p1, radius) from the NumPy DH chain, with the arm's extensions
    along the segment and its radii (an arm without them: the segment and ``radius``)."""
    pts = _chain(arm, q)
    out = []
    for link, (p0, p1) in enumerate(zip(pts[:-1], pts[1:])):
        if arm.link_extensions is not None:
            d = p1 - p0
            u = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-9 else 0.0 * d
            e0, e1 = arm.link_extensions[link]
            p0, p1 = p0 - e0 * u, p1 + e1 * u
        out.append((p0, p1, radius if arm.link_radii is None else arm.link_radii[link]))
    return out


@pytest.mark.parametrize("capsules", [False, True])
def test_link_clearances_match_dense_sampling_per_kind_and_ignore_padding(capsules):
    """Uniform links of one radius, and the arm's own capsules (radii and extensions; offsets dropped)."""
    rng = np.random.default_rng(7)
    ur5 = get_arm("ur5")
    arm = dataclasses.replace(ur5, link_offsets=None) if capsules else uniform_links(ur5)
    radius = 0.03
    rows = _scenarios(rng)
    q = rng.uniform(-np.pi, np.pi, (E, arm.n_joints))
    mine = link_clearances(arm, q, obstacle_set(rows), radius)
    t = np.linspace(0.0, 1.0, 4097)[:, None]
    for e in range(E):
        links = _capsules(arm, q[e], radius)
        for kind in KINDS:
            objs = [o for o in rows[e] if o["kind"] == kind]
            for link, (p0, p1, r) in enumerate(links):
                samples = p0 + t * (p1 - p0)
                want = min((_sdf(o, samples).min() for o in objs), default=np.inf) - r
                got = mine[kind][link, e]
                if not np.isfinite(want):
                    assert got == np.inf
                elif want > 0 or kind in ("halfspace", "sphere", "capsule"):
                    # exact to the sampling (0.1 mm steps on links under 0.5 m) and float32
                    assert abs(got - want) < 2e-4, (e, kind, link, got, want)
                else:  # a penetrating box or cylinder: sampling the sdf only bounds the depth from above
                    assert got <= want + 2e-4, (e, kind, link, got, want)
        # self: the closest checked pair of links, sampled densely
        u = np.linspace(0.0, 1.0, 257)[:, None]
        want = min(np.linalg.norm((links[i][0] + u * (links[i][1] - links[i][0]))[:, None]
                                  - (links[j][0] + u * (links[j][1] - links[j][0]))[None], axis=-1).min()
                   - links[i][2] - links[j][2] for i, j in checked_pairs(arm))
        # 257 samples on links under 0.6 m: the sampled distance is at most 2.5 mm above the true one
        assert mine["self"].shape == (1, E) and want - 2.5e-3 <= mine["self"][0, e] <= want + 1e-4, (e, mine["self"], want)
    assert sum(np.isfinite(mine[k]).any() for k in KINDS) == len(KINDS)


def test_point_clearance_is_the_signed_distance_to_the_nearest_primitive():
    rng = np.random.default_rng(8)
    rows = _scenarios(rng)
    points = rng.uniform(-0.6, 0.6, (E, 3))
    got = point_clearance(points, obstacle_set(rows))
    for e in range(E):
        want = min((_sdf(o, points[e:e + 1])[0] for o in rows[e]), default=np.inf)
        assert (got[e] == want == np.inf) or abs(got[e] - want) < 1e-5, (e, got[e], want)
