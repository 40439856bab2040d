"""Envs for any arm (issue 18 part 4): a preset, a YAML arm file or a URDF; the protocol's time
limit; rgb_array frames that show the arm where an independent DH product puts it; clear refusals."""

import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from dh_reference import dh_tool_point
from gymnasium.utils.env_checker import check_env

import neuroarm.envs
from neuroarm.envs import render
from neuroarm.envs.core import resolve_arm
from neuroarm.experiments.protocols import get_protocol

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "arms"
ARMS = {"preset": "planar2", "yaml": str(EXAMPLES / "three-joint.yaml"), "urdf": str(EXAMPLES / "three_joint.urdf")}
ARM_GREY, TOOL_BLUE, TARGET_RED = (51, 51, 51), (31, 119, 180), (214, 39, 40)  # "0.2", tab:blue, tab:red


@pytest.mark.parametrize("kind", ARMS)
@pytest.mark.parametrize("env_id", neuroarm.envs.ENV_IDS)
def test_check_env_passes_for_every_env_and_arm_kind(env_id, kind):
    env = gym.make(env_id, arm=ARMS[kind])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert not [w for w in caught if "gymnasium" in w.filename], [str(w.message) for w in caught]
    task = env.unwrapped.task
    assert task.arm == resolve_arm(ARMS[kind]) and task.arm.n_joints == (2 if kind == "preset" else 3)
    assert env.spec.max_episode_steps == get_protocol(env.unwrapped.protocol).n_steps == 30
    env.close()


def test_targets_of_another_arm_lie_in_its_reach():
    env = gym.make("neuroarm/ReachGoal-v0", arm=ARMS["yaml"])
    arm = env.unwrapped.task.arm
    goals = np.array([env.reset(seed=s)[0]["desired_goal"] for s in range(20)])
    assert (np.linalg.norm(goals - np.asarray(arm.base_xyz), axis=1) <= arm.reach() + 1e-6).all()
    assert len(np.unique(goals[:, 0])) == 20


@pytest.mark.parametrize("kwargs, steps", [({"protocol": "report-reach"}, 30), ({"protocol": "toy-reach"}, 10),
                                           ({"protocol": "report-reach", "max_episode_steps": 4}, 4)])
def test_time_limit_is_the_protocols(kwargs, steps):
    env = gym.make("neuroarm/Reach-v0", **kwargs)
    assert env.spec.max_episode_steps == steps
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, np.float32)
    flags = [env.step(zero)[2:4] for _ in range(steps)]
    assert flags == [(False, False)] * (steps - 1) + [(False, True)]


def test_vector_env_takes_an_arm_and_the_protocols_limit():
    envs = gym.make_vec("neuroarm/Reach-v0", num_envs=3, arm="planar2")
    assert envs.unwrapped.max_episode_steps == 30 and envs.observation_space.shape == (3, 8)
    obs, _ = envs.reset(seed=0)
    assert envs.observation_space.contains(obs)


def _pixels(frame, colour, tol=40):
    return np.abs(frame.astype(int) - np.array(colour)).max(axis=-1) < tol


def test_rgb_array_frames_show_the_arm_where_it_is():
    env = gym.make("neuroarm/Reach-v0", arm=ARMS["yaml"], render_mode="rgb_array")
    arm = env.unwrapped.task.arm
    env.reset(seed=0, options={"target": [0.3, -0.3, 0.2]})
    first = env.render()
    for _ in range(4):
        env.step(np.ones(3, np.float32))
    second = env.render()
    for frame in (first, second):
        assert frame.shape == (render.SIZE_PX[1], render.SIZE_PX[0], 3) and frame.dtype == np.uint8
        assert _pixels(frame, ARM_GREY).sum() > 50 and _pixels(frame, TARGET_RED).sum() > 10
    assert (first != second).any(axis=-1).sum() > 100  # 4 x 5 deg on every joint moves the arm visibly
    # the blue tool marker of the top view sits where a plain NumPy DH product puts the tool
    renderer = env.unwrapped._renderer
    ax = renderer.fig.axes[0]
    rows, cols = np.nonzero(_pixels(second, TOOL_BLUE))
    top = cols < second.shape[1] / 2
    display = np.stack([cols[top], second.shape[0] - rows[top]], axis=1).mean(axis=0)
    xy = ax.transData.inverted().transform(display)
    tool = dh_tool_point(arm, np.asarray(env.unwrapped._state.q, np.float64))
    assert np.linalg.norm(xy - tool[:2]) < 0.02  # metres; one pixel is about 1 cm here
    env.close()


def test_obstacle_frames_draw_the_sphere():
    env = gym.make("neuroarm/ReachObstacles-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert _pixels(frame, (255, 191, 134), tol=25).sum() > 20  # tab:orange at alpha 0.5 over white


def test_human_mode_is_refused_without_a_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(render.sys, "platform", "linux")
    assert render.render_modes() == ["rgb_array"]
    with pytest.raises(ValueError, match="render_mode='human' needs a display window: no display"):
        gym.make("neuroarm/Reach-v0", arm="planar2", render_mode="human")


@pytest.mark.parametrize("kwargs, match", [
    ({"scene": "room.yaml"}, "scene files are not supported yet"),
    ({"arm": "no-such-arm"}, "unknown arm 'no-such-arm'"),
    ({"arm": "missing.urdf"}, "missing.urdf"),
    ({"render_mode": "rgb"}, "render_mode must be None, 'rgb_array' or 'human'"),
])
def test_bad_arguments_are_refused_in_one_line(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("neuroarm/Reach-v0", **kwargs)
