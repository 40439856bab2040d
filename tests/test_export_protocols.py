"""``neuroarm export --check`` for a run of every protocol family (issue 18): the exported files replay the
run's test episodes to the simulator's final distances (1e-5 m, or within the rounding rule of
:mod:`neuroarm.export.replay`) with the same collision verdicts. The controllers are built directly
(a random network on each protocol's task: ``tests/test_protocol_support.py``'s run directory), which
exercises every input block, action adapter and the safety filter as a trained one would; 100 episodes each."""

from types import SimpleNamespace

import dataclasses

import numpy as np
import pytest

from neuroarm.errors import UserError
from neuroarm.experiments.controller_io import save_controller
from neuroarm.experiments.protocols import PROTOCOLS
from neuroarm.export import export_run
from random_runs import random_run_dir

FAMILIES = [  # (protocol, format): thesis single/multi-step, report reach and obstacles faithful and improved, beyond
    ("thesis-singlestep", "numpy"), ("thesis-multistep", "numpy"), ("report-reach", "numpy"),
    ("report-reach-improved", "onnx"), ("report-obstacles", "numpy"), ("report-obstacles-improved", "onnx"),
    ("beyond-tracking", "numpy"), ("beyond-failures", "numpy"), ("beyond-moving-obstacles", "numpy"),
]


@pytest.mark.parametrize("name, fmt", FAMILIES)
def test_check_passes_for_every_protocol_family(tmp_path, name, fmt):
    task = random_run_dir(tmp_path / "run", name)
    result = export_run(tmp_path / "run", fmt, tmp_path / "out", check=True, n_check=100)
    replay = result.replay
    assert replay.n == 100 and replay.max_distance_error <= 1e-5 and replay.us_per_step > 0
    # the rounding rule's shares (replay.MAX_ROUNDING_SHARE, MIN_REPRODUCED_SHARE) raise inside export_run;
    # a random network over 40 steps among moving spheres is chaotic: 61 of its 100 episodes are sensitive
    if task.mode != "cartesian":  # joint-delta and single-step episodes are well conditioned: all agree outright
        assert replay.rounding_limited == 0


def test_a_task_field_without_a_twin_is_refused_in_one_line(tmp_path, monkeypatch):
    """The extension point (neuroarm.export.kit): a task field without a NumPy twin is refused by name
    (self_collision has one now; taken out of TWIN_FIELDS, it stands for a field without)."""
    from neuroarm.export import layout

    monkeypatch.setattr(layout, "TWIN_FIELDS", layout.TWIN_FIELDS - {"self_collision"})
    task = PROTOCOLS["thesis-multistep"].make_task()
    if not hasattr(task, "self_collision"):
        pytest.skip("this checkout's ReachTask has no self_collision field")
    task = dataclasses.replace(task, self_collision=True)
    protocol = PROTOCOLS["thesis-multistep"]
    mlp = protocol.make_mlp(task)
    save_controller(tmp_path / "run", SimpleNamespace(mlp=mlp, task=task, protocol=protocol, arm=task.arm),
                    np.zeros(mlp.n_params, np.float32))
    with pytest.raises(UserError, match="a task with self_collision set") as err:
        export_run(tmp_path / "run", "numpy", tmp_path / "out")
    assert "\n" not in str(err.value) and not (tmp_path / "out").exists()


def test_a_residual_base_without_a_twin_is_refused_in_one_line(tmp_path):
    """The analytical-IK base ``ik`` has no NumPy twin: exporting a controller on it is one UserError
    naming the bases the export has."""
    protocol = PROTOCOLS["report-obstacles-improved"]
    task = dataclasses.replace(protocol.make_task(), residual_base="ik")
    mlp = protocol.make_mlp(task)
    save_controller(tmp_path / "run", SimpleNamespace(mlp=mlp, task=task, protocol=protocol, arm=task.arm),
                    np.zeros(mlp.n_params, np.float32))
    with pytest.raises(UserError, match="'ik'") as err:
        export_run(tmp_path / "run", "numpy", tmp_path / "out")
    assert "\n" not in str(err.value) and "straight-clear" in str(err.value) and not (tmp_path / "out").exists()


def test_exported_step_is_the_simulators_step_on_a_safety_filtered_controller(tmp_path):
    """One step from many poses near the sphere, where the safety filter acts: the exported ``step``
    and ``ReachTask.step`` give the same joint angles."""
    import jax
    import jax.numpy as jnp

    from neuroarm.export.layout import load_run
    from neuroarm.export.numpy_export import load_exported
    from neuroarm.export.replay import replay_episodes

    task = random_run_dir(tmp_path / "run", "report-obstacles-improved")
    export_run(tmp_path / "run", "numpy", tmp_path / "out")
    policy, rc = load_exported(tmp_path / "out"), load_run(tmp_path / "run")
    ep = replay_episodes(rc, 200)
    rng = np.random.default_rng(0)
    q = ep["q0"] + rng.uniform(-0.6, 0.6, ep["q0"].shape).astype(np.float32) * np.asarray(task.arm.active)
    q = np.clip(q, task.arm.lower, task.arm.upper).astype(np.float32)
    action = ((rng.uniform(0, 1, (200, task.action_size)) - 0.5) * [0.2, 0.2, 0.2, 0.0]).astype(np.float32)
    state = task.reset(None, jnp.asarray(ep["target"].T), jnp.asarray(np.moveaxis(ep["obstacles"], 0, -1)), jnp.asarray(q.T))
    after = jax.jit(lambda s, a: task.step(s, a))(state, jnp.asarray(action.T))  # the rollout's compiled step
    ours = np.asarray(after.q).T
    theirs = policy.step(q, action, ep["target"], ep["obstacles"])
    moved = np.abs(ours - q).max(axis=1) > 0
    assert moved.mean() > 0.5
    # near a straight elbow damped least squares amplifies XLA's and NumPy's last-bit cos/sin differences
    # (cylindrical base): a few joints differ by more than float32 rounding, none by a visible angle
    close = np.abs(theirs - ours) <= 2e-6
    assert close.mean() >= 0.99, close.mean()
    np.testing.assert_allclose(theirs, ours, atol=1e-4, rtol=0)
    held = policy.step_state(policy.reset(q, ep["target"], ep["obstacles"]), action).held
    assert held.sum() == int(np.asarray(after.held).sum())
    bare = dataclasses.replace(task, safety_margin=0.0)
    unfiltered = np.asarray(jax.jit(lambda s, a: bare.step(s, a))(state, jnp.asarray(action.T)).q).T
    assert (np.abs(unfiltered - ours).max(axis=1) > 1e-4).sum() >= 5  # the filter changed some of these steps


def test_exported_step_is_the_simulators_step_with_the_floor(tmp_path):
    """thesis-multistep stands on the floor z = 0: from random poses and random joint steps the exported
    ``step_state`` and the rollout's compiled step give the same poses and floor-collision verdicts."""
    import jax
    import jax.numpy as jnp

    from neuroarm.export.numpy_export import load_exported

    task = random_run_dir(tmp_path / "run", "thesis-multistep")
    if getattr(task, "floor_z", None) is None:
        pytest.skip("thesis-multistep has no floor in this checkout")
    export_run(tmp_path / "run", "numpy", tmp_path / "out")
    policy = load_exported(tmp_path / "out")
    rng = np.random.default_rng(1)
    q = rng.uniform(task.arm.lower, task.arm.upper, (400, task.arm.n_joints)).astype(np.float32)
    target = rng.uniform(-0.5, 0.5, (400, 3)).astype(np.float32)
    action = np.concatenate([rng.uniform(-task.max_delta, task.max_delta, (400, task.arm.n_active)),
                             np.zeros((400, 1))], -1).astype(np.float32)
    state = task.reset(None, jnp.asarray(target.T), q0=jnp.asarray(q.T))
    after = jax.jit(lambda s, a: task.step(s, a))(state, jnp.asarray(action.T))
    ours = policy.step_state(policy.reset(q, target), action)
    started, hit = np.asarray(state.collided), np.asarray(after.collided)
    assert started.any() and (hit & ~started).sum() >= 5  # some start below the floor, some steps go below it
    np.testing.assert_array_equal(ours.collided, hit)
    np.testing.assert_allclose(ours.q, np.asarray(after.q).T, atol=1e-6, rtol=0)


def test_exported_step_is_the_simulators_step_on_the_resolving_ik_base():
    """The ``resolving-ik`` residual base (scene-reach-ik's) has a NumPy twin: from random poses and random
    tool displacements the exported step and the simulator's compiled step give the same poses."""
    import jax
    import jax.numpy as jnp

    from neuroarm.arms import get_arm
    from neuroarm.tasks import ReachTask, reach_numpy

    task = ReachTask(get_arm("thesis6"), 30, np.radians(5), ("joints", "relative_scaled"), mode="cartesian",
                     residual=True, max_cartesian=0.10, residual_base="resolving-ik", locked=(5,))
    rng = np.random.default_rng(3)
    q = rng.uniform(task.arm.lower, task.arm.upper, (300, task.arm.n_joints)).astype(np.float32)
    target = rng.uniform([0.2, -0.4, 0.05], [0.6, 0.4, 0.5], (300, 3)).astype(np.float32)
    action = np.concatenate([rng.uniform(-0.1, 0.1, (300, 3)), np.zeros((300, 1))], -1).astype(np.float32)
    free = rng.uniform(size=(300, task.arm.n_joints)) > 0.2  # a failed joint in some episodes, on top of the lock
    state = task.reset(None, jnp.asarray(target.T), q0=jnp.asarray(q.T), free=jnp.asarray(free.T))
    after = np.asarray(jax.jit(lambda s, a: task.step(s, a))(state, jnp.asarray(action.T)).q).T
    ours = reach_numpy.step(task, reach_numpy.reset(task, q, target, free=free), action).q
    assert np.array_equal(ours[:, 5], q[:, 5]) and np.array_equal(ours[~free], q[~free])  # locked and failed joints stay
    assert (np.abs(after - q).max(axis=1) > 1e-3).mean() > 0.9  # the steps move
    close = np.abs(ours - after).max(axis=1) <= 2e-6
    # measured: 296 of 300 within 2e-6 rad; the largest, 1.4e-5 rad, where 2-3 failed joints leave a nearly
    # singular arm and the ten float32 iterations amplify rounding (all joints free: every one within 5.7e-7 rad)
    assert close.mean() >= 0.98, close.mean()
    np.testing.assert_allclose(ours, after, atol=5e-5, rtol=0)
