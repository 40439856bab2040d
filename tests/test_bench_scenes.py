"""The scenes bench workload's pieces: the scene task it times and the shipped scene lookup."""

import pytest

from neuroarm.arms import get_arm
from neuroarm.baselines.ompl_planner import uniform_links
from neuroarm.bench_scenes import SCENES, scene_task
from neuroarm.experiments.scene_setup import shipped_scene as scene_path
from neuroarm.errors import UserError
from neuroarm.scenes.scenarios import Scenario, as_arrays
from neuroarm.tasks.scene import from_obstacle_set
from neuroarm.scenes.schema import read_scene


def test_scene_task_has_the_scenarios_slots_self_collision_and_the_filter():
    table = {"kind": "box", "centre": [-0.6, 0.0, -0.4], "half_extents": [0.25, 0.45, 0.4], "quat_wxyz": [1, 0, 0, 0]}
    small = {"kind": "box", "centre": [-0.5, 0.1, 0.3], "half_extents": [0.02, 0.03, 0.04], "quat_wxyz": [1, 0, 0, 0]}
    floor = {"kind": "halfspace", "point": [0, 0, -0.8], "normal": [0, 0, 1]}
    sc = [Scenario.model_validate({"target": [-0.5, 0.0, 0.1], "obstacles": [floor, table, small]}),
          Scenario.model_validate({"target": [-0.5, 0.0, 0.1], "obstacles": [floor, table]})]
    scene = from_obstacle_set(as_arrays(sc)[1])
    task = scene_task(uniform_links(get_arm("ur5")), scene, 0.03)
    assert dict(task.scene_slots) == {"halfspace": 1, "box": 2} and task.self_collision
    assert task.safety_margin == 0.01 and task.n_steps == 30 and task.link_radius == 0.03
    # the controller scene-reach trains, not a stand-in
    assert (task.residual_base, task.filter_retries, task.filter_slide) == ("straight-clear", 3, 3.0)
    assert scene["box"]["mask"].tolist() == [[True, True], [True, False]]


def test_shipped_scenes_are_found_and_read():
    for name in SCENES:
        assert read_scene(scene_path(name)).name == name
    with pytest.raises(UserError, match="not found"):
        scene_path("no-such-scene")
