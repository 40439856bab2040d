"""TaskParams: the task's numbers as a traced argument give the same episodes and one compilation."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.controllers import MLP
from neuroarm.evaluate.rollout import rollout
from neuroarm.experiments.protocols import get_protocol
from neuroarm.tasks.params import SWITCH_ON, SWITCHES, TUNABLE


def test_split_keeps_the_structure_and_the_switches():
    task = get_protocol("report-obstacles-improved").make_task()
    structure, params = task.split()
    assert params == task.params and set(TUNABLE) == {f.name for f in dataclasses.fields(params)}
    assert structure.safety_margin == SWITCH_ON["safety_margin"] and structure.inputs == task.inputs
    assert structure.arm == task.arm
    other = dataclasses.replace(task, safety_margin=0.02, max_delta=0.05, stop_threshold=0.7)
    assert other.split()[0] == structure  # only the numbers differ: one structure
    off = dataclasses.replace(get_protocol("report-reach").make_task())
    assert {k: getattr(off.split()[0], k) for k in SWITCHES} == {k: 0.0 for k in SWITCHES}
    scene = get_protocol("scene-reach").make_task()  # straight-clear: 0 < margin < 8 cm, the placeholder too
    assert scene.split()[0].safety_margin == SWITCH_ON["safety_margin"] and scene.split()[1] == scene.params


def _setup(name):
    task = get_protocol(name).make_task()
    mlp = MLP(task.obs_size, (8,), task.action_size)
    theta = jax.random.normal(jax.random.PRNGKey(0), (3, mlp.n_params)) * 0.5
    targets = jnp.asarray(get_protocol(name).train_targets()[:12], jnp.float32)
    obstacles = get_protocol(name).obstacles_for(np.asarray(targets))
    return task, mlp, theta, targets, obstacles


# XLA folds Python constants differently from traced scalars: float32 round-off, which 30 steps of
# damped least squares behind the barrier grow to about 0.1 mm (measured 1.5e-4 m at most)
@pytest.mark.parametrize("name, atol", [("report-reach", 1e-6), ("report-obstacles-improved", 1e-3)])
def test_traced_params_give_the_episodes_of_the_static_task(name, atol):
    task, mlp, theta, targets, obstacles = _setup(name)
    structure, params = task.split()
    want = rollout(task, mlp, theta, targets, obstacles)
    got = rollout(structure, mlp, theta, targets, obstacles, task_params=params)
    np.testing.assert_allclose(np.asarray(got.final_distance), np.asarray(want.final_distance), rtol=1e-5, atol=atol)
    np.testing.assert_array_equal(np.asarray(got.steps), np.asarray(want.steps))
    np.testing.assert_array_equal(np.asarray(got.collided), np.asarray(want.collided))


def test_new_numbers_reuse_the_compiled_rollout_and_change_the_episodes():
    task, mlp, theta, targets, obstacles = _setup("report-reach")
    structure, params = task.split()
    rollout(structure, mlp, theta, targets, obstacles, task_params=params)
    size = rollout._cache_size()
    slow = dataclasses.replace(params, max_delta=params.max_delta / 2, stop_threshold=2.0)  # never stops
    a = rollout(structure, mlp, theta, targets, obstacles, task_params=params)
    b = rollout(structure, mlp, theta, targets, obstacles, task_params=slow)
    assert rollout._cache_size() == size  # no recompilation for other numbers
    assert not np.allclose(np.asarray(a.path_length), np.asarray(b.path_length))
    assert (np.asarray(b.steps) == task.n_steps).all()  # a threshold above every sigmoid output: no stop
    # and the static task with those numbers agrees
    want = rollout(dataclasses.replace(task, max_delta=slow.max_delta, stop_threshold=2.0), mlp, theta, targets, obstacles)
    np.testing.assert_allclose(np.asarray(b.final_distance), np.asarray(want.final_distance), rtol=1e-5, atol=1e-6)
