"""Link capsules and self-clearance (neuroarm.arms.links) against an independent reference: the
plain NumPy DH chain of tests/dh_reference.py, the capsules built from it here, and coal's
capsule-capsule distance (float64), over random poses of arms with per-link radii, extensions,
extra capsules and excluded pairs."""

import dataclasses
import json

import coal
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from dh_reference import dh_frame_origins, dh_tool_point, dh_transforms
from neuroarm.arms import get_arm
from neuroarm.arms import links
from neuroarm.arms.links import checked_pairs
from neuroarm.arms.spec import arm_from_dict, arm_to_dict
from neuroarm.errors import UserError


# jitted (the arm static): eager dispatch of the unrolled chain's many small ops is the slow part
link_capsules = jax.jit(links.link_capsules, static_argnums=0)
pair_distances = jax.jit(links.pair_distances, static_argnums=0)
self_clearance = jax.jit(links.self_clearance, static_argnums=0)


def chain(arm, q):
    return np.vstack([dh_frame_origins(arm, q)[:arm.tool_frame + 1], dh_tool_point(arm, q)])


def ref_capsules(arm, q, default):
    """(start, end, radius) per link: shifted by its offset turned by the rotation of the frame it
    is rigid in (frame k+1, the tool frame for the last link), extensions along each segment."""
    pts = chain(arm, q)
    frames = dh_transforms(arm, q)
    out = []
    for k, (a, b) in enumerate(zip(pts[:-1], pts[1:])):
        if arm.link_offsets:
            shift = frames[min(k + 1, arm.tool_frame)][:3, :3] @ np.asarray(arm.link_offsets[k])
            a, b = a + shift, b + shift
        e0, e1 = arm.link_extensions[k] if arm.link_extensions else (0.0, 0.0)
        length = np.linalg.norm(b - a)
        u = (b - a) / length if length > 1e-9 else np.zeros(3)
        out.append((a - e0 * u, b + e1 * u, arm.link_radii[k] if arm.link_radii else default))
    for f, a, b, r in arm.extra_capsules:  # in the coordinates of frame f
        rot, origin = frames[f][:3, :3], frames[f][:3, 3]
        out.append((origin + rot @ np.asarray(a), origin + rot @ np.asarray(b), r))
    return out


def ref_pairs(arm, exclude):
    """Links: every non-adjacent pair (adjacent links share a joint); an extra capsule: every other
    capsule not rigid in the same frame (frame k+1 for link k, the tool frame for the last link)."""
    n = arm.n_links
    frame = [min(k + 1, arm.tool_frame) for k in range(n)] + [c[0] for c in arm.extra_capsules]
    pairs = [(i, j) for i in range(n) for j in range(i + 2, n)]
    pairs += [(i, j) for j in range(n, len(frame)) for i in range(j) if frame[i] != frame[j]]
    return [p for p in pairs if p not in exclude]


def coal_capsule(a, b, r):
    d = b - a
    length = np.linalg.norm(d)
    z = d / length if length > 1e-12 else np.array([0.0, 0.0, 1.0])
    x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
    x /= np.linalg.norm(x)
    rot = np.column_stack([x, np.cross(z, x), z])
    return coal.Capsule(r, max(length, 2e-9)), coal.Transform3s(rot, 0.5 * (a + b))


def coal_pair_distances(arm, q, default, exclude):
    """{(i, j): signed distance} of every non-adjacent pair not in ``exclude``, by coal."""
    caps = ref_capsules(arm, q, default)
    out = {}
    for i, j in ref_pairs(arm, exclude):
        (sa, ta), (sb, tb) = coal_capsule(*caps[i]), coal_capsule(*caps[j])
        out[i, j] = coal.distance(sa, ta, sb, tb, coal.DistanceRequest(), coal.DistanceResult())
    return out


def coal_self_clearance(arm, q, default, exclude):
    return min(coal_pair_distances(arm, q, default, exclude).values(), default=np.inf)


def dressed(arm, rng, exclude, offsets=True, extras=False):
    n = arm.n_links
    # extras: a "hand" across the tool frame and a capsule beside a middle link, each rigid in its frame
    extra = tuple((f, tuple(rng.uniform(-0.1, 0.1, 3)), tuple(rng.uniform(-0.1, 0.1, 3)), float(rng.uniform(0.02, 0.05)))
                  for f in (arm.tool_frame, max(1, arm.tool_frame // 2))) if extras else ()
    return dataclasses.replace(arm, link_radii=tuple(rng.uniform(0.02, 0.08, n)),
                               link_extensions=tuple(map(tuple, rng.uniform(-0.02, 0.05, (n, 2)))),  # < 0: shorter
                               self_exclude=exclude,
                               link_offsets=tuple(map(tuple, rng.uniform(-0.05, 0.05, (n, 3)))) if offsets else None,
                               extra_capsules=extra)


@pytest.mark.parametrize("name, exclude, extras", [("ur5", ((0, 2), (1, 4), (0, 7)), True), ("thesis6", (), False),
                                                   ("puma560", ((2, 5),), False)])
def test_pair_distances_and_self_clearance_match_coal(name, exclude, extras):
    rng = np.random.default_rng(7)
    arm = dressed(get_arm(name), rng, exclude, extras=extras)
    q = rng.uniform(arm.lower, arm.upper, (300, arm.n_joints))
    qj = jnp.asarray(q.T, jnp.float32)
    pairs = checked_pairs(arm)
    ours = np.asarray(pair_distances(arm, qj, 0.05), np.float64)  # (P, 300)
    refs = [coal_pair_distances(arm, qi, 0.05, set(exclude)) for qi in q]
    assert set(refs[0]) == set(pairs)
    ref = np.array([[r[p] for r in refs] for p in pairs])
    assert (ref < -1e-3).sum() > 100 and (ref > 1e-3).sum() > 100  # both verdicts occur
    np.testing.assert_allclose(ours, ref, atol=2e-5)
    assert not np.any(((ours < 0) != (ref < 0)) & (np.abs(ref) > 2e-5))
    np.testing.assert_allclose(np.asarray(self_clearance(arm, qj, 0.05), np.float64), ref.min(axis=0), atol=2e-5)


def test_default_radius_and_batch_shape():
    arm = dataclasses.replace(get_arm("ur5"), link_radii=None, link_extensions=None, self_exclude=())  # the default
    rng = np.random.default_rng(3)
    q = rng.uniform(arm.lower, arm.upper, (4, 5, arm.n_joints))
    ours = np.asarray(self_clearance(arm, jnp.asarray(np.moveaxis(q, -1, 0), jnp.float32), 0.03), np.float64)
    assert ours.shape == (4, 5)
    ref = np.array([[coal_self_clearance(arm, qi, 0.03, set()) for qi in row] for row in q])
    np.testing.assert_allclose(ours, ref, atol=2e-5)


def test_link_capsules_apply_the_extensions():
    rng = np.random.default_rng(5)
    arm = dressed(get_arm("ur5"), rng, ())
    q = rng.uniform(arm.lower, arm.upper, (20, arm.n_joints))
    p0, p1, r = (np.asarray(x, np.float64) for x in link_capsules(arm, jnp.asarray(q.T, jnp.float32), 0.05))
    assert p0.shape == p1.shape == (3, arm.n_links, 20)
    np.testing.assert_allclose(r, arm.link_radii, atol=1e-7)
    for e, qi in enumerate(q):
        for k, (a, b, _) in enumerate(ref_capsules(arm, qi, 0.05)):
            np.testing.assert_allclose(p0[:, k, e], a, atol=5e-6)
            np.testing.assert_allclose(p1[:, k, e], b, atol=5e-6)


def test_pairs_and_no_pairs():
    arm = dataclasses.replace(get_arm("ur5"), self_exclude=())
    assert checked_pairs(arm) == tuple((i, j) for i in range(7) for j in range(i + 2, 7))
    excl = dataclasses.replace(arm, self_exclude=((0, 2), (3, 6)))
    assert (0, 2) not in checked_pairs(excl) and (3, 6) not in checked_pairs(excl) and len(checked_pairs(excl)) == 13
    two = dataclasses.replace(get_arm("planar2"), tool_frame=1)  # links 0 and 1 only, adjacent
    assert checked_pairs(two) == ()
    assert np.isinf(np.asarray(self_clearance(two, jnp.zeros((2, 3)), 0.05))).all()


def test_extensions_reach_into_the_other_link():
    """planar2 stretched along x: link 0 spans x in [0, 0.5], link 2 is the tool ball at x = 0.9;
    extending link 0 by 0.1 m at its end closes the gap by 0.1 m."""
    arm = dataclasses.replace(get_arm("planar2"), link_radii=(0.01, 0.01, 0.01))
    straight = float(self_clearance(arm, jnp.zeros(2), 0.05))  # link 0 [0, 0.5] vs the tool ball at 0.9
    assert straight == pytest.approx(0.4 - 0.02, abs=1e-6)
    longer = dataclasses.replace(arm, link_extensions=((0.0, 0.1), (0.0, 0.0), (0.0, 0.0)))
    assert float(self_clearance(longer, jnp.zeros(2), 0.05)) == pytest.approx(0.3 - 0.02, abs=1e-6)


@pytest.mark.parametrize("field, value, match", [
    ("link_radii", (0.1,) * 6, "'link_radii' has 6 entries, expected 7"),
    ("link_radii", (0.1,) * 6 + (float("nan"),), "link 6 radius nan"),
    ("link_extensions", ((0.0, 0.0),) * 6, "'link_extensions' has 6 entries, expected 7"),
    ("link_extensions", ((0.0, 0.0),) * 6 + ((0.0, float("nan")),), r"link 6 extension \[0.0, nan\]"),
    ("link_extensions", ((0.0, 0.0),) * 3 + ((-0.06, -0.06),) + ((0.0, 0.0),) * 3,
     r"link 3 extension \[-0.06, -0.06\] shortens the link \(0.10915 m\) past its other end"),
    ("self_exclude", ((1, 1),), r"self_exclude pair \[1, 1\] needs 0 <= i < j <= 6"),
    ("self_exclude", ((0, 3), (0, 3)), "listed twice"),
    ("link_offsets", ((0.0, 0.0, 0.0),) * 6, "'link_offsets' has 6 entries, expected 7"),
    ("link_offsets", ((0.0, 0.0, 0.0),) * 6 + ((0.0, float("inf"), 0.0),), r"link 6 offset \[0.0, inf, 0.0\]"),
    ("extra_capsules", ((0, (0.0,) * 3, (0.0,) * 3, 0.05),), "extra capsule 0 frame 0 must be a DH frame 1..6"),
    ("extra_capsules", ((6, (0.0,) * 3, (0.0, float("nan"), 0.0), 0.05),), "extra capsule 0 end points"),
    ("extra_capsules", ((6, (0.0,) * 3, (0.0,) * 3, -0.01),), "extra capsule 0 radius -0.01"),
])
def test_arm_refuses_bad_link_fields(field, value, match):
    with pytest.raises(UserError, match=match):
        dataclasses.replace(get_arm("ur5"), **{field: value})


def test_collision_fields_survive_the_arm_file_and_controller_json():
    from neuroarm.experiments.controller_io import arm_dict, arm_from_meta
    from neuroarm.experiments.controller_schema import check_arm_keys

    arm = dressed(get_arm("ur5"), np.random.default_rng(1), ((0, 2), (3, 8)), extras=True)
    data = arm_to_dict(arm, exclude_reasons={(0, 2): "always in contact"})
    assert data["collision"]["self_exclude"] == [{"links": [0, 2], "reason": "always in contact"}, [3, 8]]
    assert [c["frame"] for c in data["collision"]["extra_capsules"]] == [6, 3]
    assert arm_from_dict(data) == arm
    meta = json.loads(json.dumps(arm_dict(arm)))
    check_arm_keys(meta, "controller.json")
    assert arm_from_meta(meta) == arm
    old = json.loads(json.dumps(arm_dict(get_arm("planar2"))))  # an arm without them writes none of the keys
    assert not {"link_radii", "link_extensions", "self_exclude", "link_offsets", "extra_capsules"} & set(old)
    check_arm_keys(old, "controller.json")
    assert arm_from_meta(old) == get_arm("planar2")
    with pytest.raises(UserError, match="arm.self_exclude"):
        check_arm_keys({**meta, "self_exclude": [[0, "2"]]}, "controller.json")
    with pytest.raises(UserError, match="arm.extra_capsules"):
        check_arm_keys({**meta, "extra_capsules": [[6, [0, 0, 0], [0, 0], 0.1]]}, "controller.json")


def test_extra_capsules_are_plain_hashable_numbers_and_refused_in_one_line():
    arm = dataclasses.replace(get_arm("ur5"), extra_capsules=((np.int64(6), [0, 0, 0.02], np.array([0.0, 0.1, 0.02]), 1),))
    assert arm.extra_capsules == ((6, (0.0, 0.0, 0.02), (0.0, 0.1, 0.02), 1.0),) and hash(arm)  # a jit static argument
    assert arm.n_capsules == arm.n_links + 1 and arm.capsule_frame(arm.n_links) == 6
    with pytest.raises(UserError, match=r"extra capsule 0 must be \(frame, \[x, y, z\], \[x, y, z\], radius\)"):
        dataclasses.replace(get_arm("ur5"), extra_capsules=((6, 0.1, 0.2),))
    with pytest.raises(UserError, match="extra capsule 0 frame True must be a DH frame 1..6"):
        dataclasses.replace(get_arm("ur5"), extra_capsules=((True, (0,) * 3, (0,) * 3, 0.1),))
