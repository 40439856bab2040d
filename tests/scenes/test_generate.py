"""Scenario generation: seeded and reproducible, and every rejection rule holds, checked against
an independent NumPy float64 reference (the DH chain of tests/dh_reference.py and the dense
signed distance functions of neuroarm.geometry.dense)."""

from pathlib import Path

import numpy as np
import pytest

from dh_reference import dh_tool_point
from neuroarm.arms import get_arm
from neuroarm.errors import UserError
from neuroarm.scenes.generate import admit, chunk_size, generate_scenarios
from neuroarm.scenes.scenarios import write_scenarios
from neuroarm.scenes.schema import parse_scene, read_scene
from scene_reference import chain as _chain, link_clearance as _link_clearance, sdf as _sdf

EXAMPLES = Path(__file__).parents[2] / "examples" / "scenes"
N = 6  # every test here uses at most N scenarios of table-boxes on ur5: one compiled shape (chunk_size 8)


@pytest.fixture(scope="module")
def table():
    scene, arm = read_scene(EXAMPLES / "table-boxes.yaml"), get_arm("ur5")
    scenarios, draws = generate_scenarios(scene, arm, N, 0)
    return scene, arm, scenarios, draws


def test_same_seed_same_bytes_other_seed_other_scenarios(table, tmp_path):
    scene, arm, scenarios, _ = table
    again, _ = generate_scenarios(scene, arm, N, 0)
    head = {"scene": scene.name, "arm": arm.name, "seed": 0, "link_radius": scene.link_radius}
    write_scenarios(tmp_path / "a.jsonl", head, scenarios)
    write_scenarios(tmp_path / "b.jsonl", head, again)
    assert (tmp_path / "a.jsonl").read_bytes() == (tmp_path / "b.jsonl").read_bytes()
    other, _ = generate_scenarios(scene, arm, N, 1)
    assert [s.target for s in other] != [s.target for s in scenarios]


def test_scenario_i_does_not_depend_on_n(table):
    scene, arm, scenarios, _ = table
    fewer, _ = generate_scenarios(scene, arm, 3, 0)
    assert fewer == scenarios[:3]


def test_scenarios_follow_the_scene(table):
    scene, _, scenarios, draws = table
    assert len(scenarios) == N and draws >= N
    region = scene.target.regions[0]
    for s in scenarios:
        assert np.all(np.abs(np.asarray(s.target) - region.centre) <= np.asarray(region.halves()) + 1e-12)
        extra = s.obstacles[len(scene.static):]
        assert 1 <= len(extra) <= 3 and all(o.kind == "box" for o in extra)
        assert all(0.02 - 1e-12 <= h <= 0.05 + 1e-12 for o in extra for h in o.half_extents)


def test_no_target_inside_a_primitive(table):
    scene, _, scenarios, _ = table
    for s in scenarios:
        gaps = [_sdf(o.model_dump(), np.asarray([s.target]))[0] for o in s.obstacles]
        assert min(gaps) >= scene.target_clearance - 1e-6, gaps


def test_ik_pose_reaches_the_target_without_collision(table):
    scene, arm, scenarios, _ = table
    for s in scenarios:
        q = np.asarray(s.ik_pose_rad)
        assert np.linalg.norm(dh_tool_point(arm, q) - s.target) < 2e-4
        assert np.all(q >= np.asarray(arm.lower) - 1e-6) and np.all(q <= np.asarray(arm.upper) + 1e-6)
        assert _link_clearance(arm, q, [o.model_dump() for o in s.obstacles], scene.link_radius) >= -1e-5


def test_start_pose_is_clear(table):
    scene, arm, scenarios, _ = table
    for s in scenarios:
        gap = _link_clearance(arm, np.asarray(arm.start_pose), [o.model_dump() for o in s.obstacles], scene.link_radius)
        assert gap >= scene.start_clearance - 1e-5


def test_admit_rejects_each_rule(table):
    """Candidates built by hand, one per rule (the code of the first rule failed), beside one that passes."""
    scene, arm, scenarios, _ = table
    static = [o.model_dump() for o in scenarios[0].obstacles[:len(scene.static)]]
    good = np.asarray(scenarios[0].target)
    tool0 = _chain(arm, np.asarray(arm.start_pose))[-1]
    box = lambda c, h: {"kind": "box", "centre": list(c), "half_extents": [h] * 3, "quat_wxyz": [1, 0, 0, 0]}  # noqa: E731
    cases = [
        (good, static + [o.model_dump() for o in scenarios[0].obstacles[len(scene.static):]], 0),
        (good, static + [box(good, 0.03)], 2),  # the target inside a box
        (good, static + [box(tool0, 0.05)], 1),  # a box swallowing the start pose's tool
        (np.array([-2.0, 0.0, 0.2]), static, 3),  # out of reach: no IK pose
        (np.array([-0.6, 0.0, 0.02]), static, 3),  # on the table: the tool's link would enter it
    ]
    targets = np.array([c[0] for c in cases] + [good])
    starts = np.random.default_rng(0).uniform(arm.lower, arm.upper, (len(targets), scene.ik_restarts, arm.n_joints))
    why, poses = admit(scene, arm, targets, [c[1] for c in cases] + [cases[0][1]], starts, chunk_size(N))
    assert why.tolist() == [c[2] for c in cases] + [0]
    assert np.linalg.norm(dh_tool_point(arm, poses[0]) - good) < 2e-4


def test_a_static_primitive_swallowing_the_start_pose_is_refused():
    scene = read_scene(EXAMPLES / "table-boxes.yaml")
    data = scene.model_dump(exclude_none=True)
    data["static"].append({"kind": "sphere", "centre": [-0.49, -0.11, 0.43], "radius": 0.05})
    with pytest.raises(UserError, match=r"static\[2\] \(sphere\) is -0\.\d+ m from the start pose of arm 'ur5'.*swallows"):
        generate_scenarios(parse_scene(data, "x.yaml"), get_arm("ur5"), N, 0)


def test_giving_up_says_which_rule_rejected_the_draws():
    data = read_scene(EXAMPLES / "table-boxes.yaml").model_dump(exclude_none=True)
    data.update(max_tries=2, target={"regions": [{"centre": [-0.6, 0.0, -0.4], "size": [0.1, 0.1, 0.1]}]})  # in the table
    with pytest.raises(UserError, match=r"2 of 2 scenarios found no kept draw for arm 'ur5' in max_tries = 2; of 4 "
                                        r"rejected draws 0 hit the start pose, 4 had the target inside a primitive"):
        generate_scenarios(parse_scene(data, "x.yaml"), get_arm("ur5"), 2, 0)


def test_each_draw_brings_its_own_ik_restarts(table, monkeypatch):
    """Rule 3 must not depend on the seed: every candidate and every redraw gets its own restart poses
    from its own stream (one set shared by all candidates made the admitted mix move with the seed:
    54 % against 44 % single-box UR5 table-boxes scenarios for seeds 2000 and 7919)."""
    import neuroarm.scenes.generate as gen

    scene, arm, scenarios, draws = table
    seen = []
    real = gen.admit

    def spy(scene, arm, targets, obstacles, ik_starts, chunk):
        seen.append(np.array(ik_starts))
        return real(scene, arm, targets, obstacles, ik_starts, chunk)

    monkeypatch.setattr(gen, "admit", spy)
    again, draws_again = generate_scenarios(scene, arm, N, 0)
    assert [s.model_dump() for s in again] == [s.model_dump() for s in scenarios] and draws_again == draws
    starts = np.concatenate(seen)
    assert starts.shape == (draws, scene.ik_restarts, arm.n_joints)
    assert len(np.unique(starts.reshape(draws, -1), axis=0)) == draws  # no two draws share their restarts
    assert ((starts >= np.asarray(arm.lower)) & (starts <= np.asarray(arm.upper))).all()
