"""Every protocol either exports and runs in the Gymnasium envs, or is refused in one line (issue 16).

The rules live in one place each: :func:`neuroarm.tasks.inputs.unexportable` and the export's
checks of the task (:func:`neuroarm.export.layout.load_run`), and :func:`neuroarm.envs.core.env_task`.
"""


import gymnasium as gym
import numpy as np
import pytest

import neuroarm.envs  # noqa: F401  (registers the environments)
from neuroarm.errors import UserError
from neuroarm.experiments.protocols import PROTOCOLS
from neuroarm.export import export_run
from random_runs import random_run_dir

# what the rules give today; a change to them must change this table on purpose
# every protocol exports (issue 18 part 1), scenes included (tasks/scene_numpy.py twins their primitives,
# floor and self-collision); a task field without a NumPy twin would be refused (neuroarm.export.kit)
NOT_EXPORTABLE: set[str] = set()
NOT_IN_REACH_ENV = {"thesis-singlestep", "thesis-imitation", "thesis-singlestep-improved", "report-obstacles",
                    "report-obstacles-short",
                    "report-obstacles-improved", "beyond-tracking", "beyond-moving-obstacles", "beyond-noise", "scene-reach",
                    "scene-reach-ik"}


def _scene_test_set(run, name, task, n: int = 2) -> None:
    """A scene run keeps its test scenarios (the export's README example is the first): ``n`` of them."""
    from neuroarm.experiments.scene_setup import load_scene
    from neuroarm.scenes.generate import generate_scenarios
    from neuroarm.scenes.scenarios import write_scenarios

    scene = load_scene(PROTOCOLS[name])
    scenarios, _ = generate_scenarios(scene, task.arm, n, 1)
    write_scenarios(run / "scenarios-test.jsonl", {"scene": scene.name, "arm": task.arm.name, "seed": 1,
                                                   "link_radius": scene.link_radius}, scenarios)


@pytest.mark.parametrize("name", sorted(PROTOCOLS))
def test_export_works_or_refuses_in_one_line(tmp_path, name):
    task = random_run_dir(tmp_path / "run", name)
    if getattr(PROTOCOLS[name], "scene", None):
        _scene_test_set(tmp_path / "run", name, task)
    if name in NOT_EXPORTABLE:
        with pytest.raises(UserError) as err:
            export_run(tmp_path / "run", "numpy", tmp_path / "out")
        assert "\n" not in str(err.value) and "cannot be exported" in str(err.value)
        return
    result = export_run(tmp_path / "run", "numpy", tmp_path / "out")
    assert result.max_abs_error <= 1e-5 and (tmp_path / "out" / "io.json").is_file()


@pytest.mark.parametrize("name", sorted(PROTOCOLS))
def test_reach_envs_work_or_refuse_in_one_line(name):
    obstacle_env = PROTOCOLS[name].n_obstacles == 1 and PROTOCOLS[name].mode == "delta"
    for env_id, takes in (("neuroarm/Reach-v0", name not in NOT_IN_REACH_ENV), ("neuroarm/ReachObstacles-v0", obstacle_env)):
        if not takes:
            with pytest.raises(ValueError) as err:
                gym.make(env_id, protocol=name)
            assert "\n" not in str(err.value) and name in str(err.value)
            continue
        env = gym.make(env_id, protocol=name)
        obs, _ = env.reset(seed=0)
        assert env.observation_space.contains(obs)
        obs, reward, *_ = env.step(env.action_space.sample())
        assert obs.shape == env.observation_space.shape and np.isfinite(reward)
        env.close()
