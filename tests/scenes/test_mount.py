"""Where the arm stands (the scene's ``bases`` key): the scene moved into the arm's base frame.

Checked against the geometry itself: every primitive's signed distance at a point seen from the
base equals the original primitive's at the same point in the scene's frame (tests/scene_reference.py,
NumPy float64), and a target region's points move with the region."""

import math
from pathlib import Path

import numpy as np
import pytest

from neuroarm.arms import get_arm
from neuroarm.errors import UserError
from neuroarm.scenes.generate import generate_scenarios
from neuroarm.scenes.mount import in_arm_frame
from neuroarm.scenes.schema import canonical, parse_scene, read_scene
from scene_reference import quat_matrix, sdf

EXAMPLES = Path(__file__).parents[2] / "examples" / "scenes"

SCENE = {
    "static": [
        {"kind": "halfspace", "point": [0.0, 0.0, -0.04], "normal": [0.1, 0.0, 1.0]},
        {"kind": "box", "centre": [-0.7, 0.1, 0.3], "size": [0.3, 0.2, 0.1], "rpy_deg": [10.0, 0.0, 30.0]},
        {"kind": "capsule", "p0": [-0.5, 0.2, 0.1], "p1": [-0.6, -0.2, 0.4], "radius": 0.05},
        {"kind": "cylinder", "centre": [0.3, -0.5, 0.2], "axis": [0.0, 1.0, 1.0], "radius": 0.04, "length": 0.3},
        {"kind": "sphere", "centre": [-0.4, 0.4, 0.5], "radius": 0.06},
    ],
    "target": {"regions": [{"centre": [-0.6, 0.0, 0.2], "size": [0.2, 0.3, 0.1], "rpy_deg": [25.0, -10.0, 20.0]}]},
    "random": [{"kind": "box", "count": [1, 1], "size_min": [0.04, 0.04, 0.04], "size_max": [0.05, 0.05, 0.05],
                "yaw_deg": [-45, 45]},
               {"kind": "cylinder", "count": [0, 1], "radius": [0.02, 0.03], "length": [0.1, 0.2], "axis": [1, 0, 0]}],
    "bases": {"panda": {"xyz": [0.1, -0.2, 0.05], "yaw_deg": 160.0}},
}


def _rz(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])


def test_every_primitive_keeps_its_distances_seen_from_the_base():
    scene = parse_scene(SCENE, "test")
    moved = in_arm_frame(scene, "panda")
    rot, origin = _rz(160.0), np.array([0.1, -0.2, 0.05])
    base_points = np.random.default_rng(0).uniform(-1.0, 1.0, (500, 3))
    scene_points = base_points @ rot.T + origin
    for before, after in zip(scene.static, moved.static):
        np.testing.assert_allclose(sdf(canonical(after), base_points), sdf(canonical(before), scene_points), atol=1e-12)
    region, region_b = scene.target.regions[0], moved.target.regions[0]
    corners = np.array(region.halves()) * np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    at = np.asarray(region.centre) + corners @ quat_matrix(region.quaternion()).T  # the region's corners, each frame
    at_b = np.asarray(region_b.centre) + corners @ quat_matrix(region_b.quaternion()).T
    np.testing.assert_allclose(at_b, (at - origin) @ rot, atol=1e-12)
    assert moved.random[0].yaw_deg == pytest.approx((-205.0, -115.0))
    np.testing.assert_allclose(moved.random[1].axis, rot.T @ [1.0, 0.0, 0.0], atol=1e-12)
    assert moved.bases == {} and in_arm_frame(moved, "panda") is moved


def test_an_arm_the_scene_does_not_place_stands_at_the_origin():
    scene = parse_scene(SCENE, "test")
    assert in_arm_frame(scene, "ur5") is scene


def test_a_turned_panda_gets_its_targets_in_front():
    scene = parse_scene({"target": {"regions": [{"centre": [-0.55, 0.0, 0.3], "size": [0.1, 0.1, 0.1]}]},
                         "bases": {"panda": {"yaw_deg": 180}}}, "test")
    scenarios, _ = generate_scenarios(scene, get_arm("panda"), 4, 0)
    targets = np.array([s.target for s in scenarios])
    assert (targets[:, 0] > 0.49).all() and (targets[:, 0] < 0.61).all()


@pytest.mark.parametrize("name", ["shelf", "table-boxes"])
def test_the_shipped_scenes_stand_the_panda_facing_them(name):
    scene = read_scene(EXAMPLES / f"{name}.yaml")
    for region in in_arm_frame(scene, "panda").target.regions:  # in front of the Panda's start tool (+x)
        assert region.centre[0] > 0.3
    assert in_arm_frame(scene, "ur5") is scene  # the UR5 stands where the scene was written for it
    assert all(r.centre[0] < -0.3 for r in scene.target.regions)


def test_a_base_named_in_another_case_is_refused():
    with pytest.raises(UserError, match="'Panda', not the arm 'panda'"):
        in_arm_frame(parse_scene({**SCENE, "bases": {"Panda": {"yaw_deg": 90}}}, "test"), "panda")


def test_a_bad_base_is_refused_with_its_field():
    bad = {**SCENE, "bases": {"panda": {"yaw": 90}}}
    with pytest.raises(UserError, match="bases.panda.yaw"):
        parse_scene(bad, "test")
