"""The re-solving damped-least-squares IK controller on the literature arms and the report arm."""

import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.arms import frame_positions, get_arm
from neuroarm.baselines import ResolvingIK
from neuroarm.baselines.controllers import IKController
from neuroarm.evaluate import rollout_policy
from neuroarm.experiments.protocols import get_protocol
from neuroarm.tasks import ReachTask


def targets_near_start(arm, n: int, spread_deg: float, seed: int = 0) -> jnp.ndarray:
    """Tool points (n, 3) of random poses within +-spread_deg of the start pose: reachable by construction."""
    rng = np.random.default_rng(seed)
    q = np.clip(np.asarray(arm.start_pose) + np.radians(rng.uniform(-spread_deg, spread_deg, (n, arm.n_joints))),
                arm.lower, arm.upper)
    return jnp.asarray(np.asarray(frame_positions(arm, q))[:, arm.tool_frame], jnp.float32)


@pytest.mark.parametrize("name", ["ur5", "puma560"])
def test_reaches_poses_near_the_start_within_a_millimetre(name):
    arm = get_arm(name)
    task = ReachTask(arm, n_steps=60, inputs=("joints", "relative"))
    ep, _, qs = rollout_policy(task, ResolvingIK(), targets_near_start(arm, 100, 60.0))
    d = np.asarray(ep.final_distance[0])
    assert np.mean(d < 1e-3) >= 0.95
    assert np.all(np.abs(np.diff(np.asarray(qs[:, 0]), axis=0)) <= task.max_delta + 1e-5)
    assert bool(np.asarray(ep.stopped)[0][d < 1e-3].all())


def test_agrees_with_the_analytical_ik_on_the_report_arm():
    proto = get_protocol("report-reach")
    task, targets = proto.make_task(), jnp.asarray(proto.test_targets()[:50], jnp.float32)
    for policy in (IKController(), ResolvingIK()):
        ep, _, _ = rollout_policy(task, policy, targets)
        assert float(ep.final_distance.max()) < 1e-3, type(policy).__name__


def test_without_stop_it_holds_the_target_to_the_step_limit():
    arm = get_arm("ur5")
    task = ReachTask(arm, n_steps=40, inputs=("joints", "relative"))
    ep, _, _ = rollout_policy(task, ResolvingIK(stop=False), targets_near_start(arm, 20, 30.0, seed=1))
    assert not bool(np.asarray(ep.stopped).any())
    assert float(ep.final_distance.max()) < 1e-3


def test_any_batch_axes_locked_joints_and_mode():
    arm = get_arm("ur5")
    task = ReachTask(arm, locked=(0,), inputs=("joints", "relative"))
    target = targets_near_start(arm, 8, 30.0).T.reshape(3, 2, 4)
    action = ResolvingIK()(task, task.reset(None, target))
    assert action.shape == (arm.n_active + 1, 2, 4)
    assert bool(jnp.all(action[0] == 0)) and bool(jnp.any(action[1:-1] != 0))  # the locked base joint stays
    with pytest.raises(ValueError, match="delta-mode"):
        ResolvingIK()(ReachTask(arm, n_steps=1, inputs=("joints",), mode="absolute"), task.reset(None, target))
