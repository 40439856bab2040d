import dataclasses
import math

import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from neuroarm.arms import frame_positions, get_arm
from neuroarm.arms.mjcf import Dynamics, arm_to_mjcf, servo_gains
from neuroarm.baselines.controllers import IKController
from neuroarm.beyond.dynamics import replay_policy
from neuroarm.experiments.protocols import get_protocol


@dataclasses.dataclass(frozen=True)
class Hold:
    """Zero joint deltas, never stop."""

    def __call__(self, task, state):
        return jnp.zeros((task.action_size,) + state.done.shape)


@pytest.fixture(scope="module")
def report():
    protocol = get_protocol("report-reach")
    return protocol.make_task(), protocol.test_targets()[:20]


def _model(arm, dyn):
    model = mujoco.MjModel.from_xml_string(arm_to_mjcf(arm, dyn))
    return model, mujoco.MjData(model)


@pytest.mark.parametrize("name", ["oscar6-wrist", "thesis6"])
def test_dynamic_model_keeps_the_kinematics(name):
    arm = get_arm(name)
    model, data = _model(arm, Dynamics())
    assert model.nu == arm.n_joints and model.opt.timestep == 0.002 and model.opt.gravity[2] == -9.81
    np.testing.assert_allclose(model.actuator_ctrlrange, np.stack([arm.lower, arm.upper], 1))
    q = np.random.default_rng(0).uniform(arm.lower, arm.upper, size=(32, arm.n_joints))
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"frame{k}") for k in range(1, arm.n_joints + 1)]
    theirs = np.zeros((len(q), arm.n_joints, 3))
    for n, qn in enumerate(q):
        data.qpos[:] = qn
        mujoco.mj_kinematics(model, data)
        theirs[n] = data.xpos[ids]
    np.testing.assert_allclose(np.asarray(frame_positions(arm, q))[:, 1:], theirs, atol=1e-5)


def test_default_model_is_unchanged():
    text = arm_to_mjcf(get_arm("oscar6"))
    assert "actuator" not in text and text.count('mass="0.1"') == 6


def test_a_five_degree_step_settles_mostly_within_a_tenth_of_a_second(report):
    task, _ = report
    model, data = _model(task.arm, Dynamics())
    data.qpos[:] = data.ctrl[:] = task.start_pose
    data.ctrl[1] += math.radians(5.0)  # shoulder
    mujoco.mj_step(model, data, nstep=50)
    done = (data.qpos[1] - task.start_pose[1]) / math.radians(5.0)
    assert 0.75 < done < 0.99  # critically damped at wn = 40 rad/s: 91 % at the heaviest pose


def test_holding_controller_stays_put_under_gravity(report):
    task, targets = report
    q0 = np.asarray(task.start_pose)
    out = replay_policy(task, Hold(), targets)
    # exact gravity feed-forward: at rest no net torque, the pose cannot move (float noise only)
    assert np.abs(out["q_final"] - q0).max() < 1e-6
    # a bare PD servo sags by s = tau_gravity / kp per step, and the holding controller re-commands
    # the sagged pose each step, so over n steps the drift is about n s (tau from MuJoCo at q0)
    dyn = Dynamics(gravity_compensation=0.0)
    model, data = _model(task.arm, dyn)
    data.qpos[:] = q0
    mujoco.mj_forward(model, data)
    sag = np.abs(data.qfrc_bias) / servo_gains(task.arm, dyn)[0]  # rad per step, (J,)
    assert 0.005 < sag[2] < 0.02  # elbow: 14.6 kg of aluminium on kp = wn^2 M ~ 1900 N m/rad
    drift = np.abs(replay_policy(task, Hold(), targets, dynamics=dyn)["q_final"] - q0).max(axis=0)
    active = np.asarray(task.arm.active)
    assert np.all(drift[active] <= 1.5 * task.n_steps * sag[active] + 1e-6)
    assert np.all(drift[active] >= 0.5 * task.n_steps * sag[active])
    assert np.all(drift[~active] <= 1.5 * sag[~active] + 1e-6)  # held at the start pose: one sag


def test_ik_baseline_reaches_as_in_the_kinematic_simulator_but_later(report):
    task, targets = report
    out = replay_policy(task, IKController(), targets)
    assert out["final_distance"].shape == (20,) and not out["collided"].any()
    assert out["final_distance"].max() < 1e-3
    assert abs(out["mean_final_distance"] - out["mean_final_distance_kinematic"]) < 1e-4
    # the servos lag: the arm needs more steps to settle and trails the command
    assert out["steps"].mean() > out["steps_kinematic"].mean() + 1
    assert math.radians(0.2) < out["max_tracking_error"] < task.max_delta


def test_replay_rejects_a_step_off_the_timestep_grid(report):
    task, targets = report
    with pytest.raises(ValueError, match="multiple of the timestep"):
        replay_policy(task, Hold(), targets, step_s=0.0503)


def test_replay_of_a_scene_run_is_refused_in_one_line(tmp_path):
    """The MuJoCo model holds spheres only: a scene run's controller is not replayed without its scene."""
    from random_runs import random_run_dir

    from neuroarm.beyond.dynamics import replay_run
    from neuroarm.errors import UserError

    random_run_dir(tmp_path / "run", "scene-reach")
    with pytest.raises(UserError) as err:
        replay_run(tmp_path / "run")
    assert "MuJoCo replay models spheres only" in str(err.value) and "\n" not in str(err.value)
