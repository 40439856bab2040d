"""The NumPy forward kinematics equals the JAX simulator's bit for bit (float32), on every arm."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.arms import get_arm, kinematics, list_arms, numpy_fk
from neuroarm.arms.urdf import import_urdf

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "arms"


def arms():
    out = list_arms() + [get_arm(str(EXAMPLES / "three-joint.yaml")), import_urdf(EXAMPLES / "three_joint.urdf").arm]
    # a tilted, shifted base and a tool offset: every term of the chain's algebra in play
    out.append(dataclasses.replace(get_arm("ur5"), name="ur5-tilted", base_xyz=(0.1, -0.2, 0.3),
                                   base_rpy=(0.3, -0.2, 0.5), tool_offset=(0.0, 0.05, 0.1)))
    return out


def test_sincos_is_the_simulators_to_the_bit():
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-20, 20, 100_000), rng.uniform(-1e-6, 1e-6, 1000),
                        [0.0, -0.0, math.pi / 4, math.pi / 2, -math.pi, 3 * math.pi / 4]]).astype(np.float32)
    s, c = numpy_fk.sincos(x)
    sj, cj = kinematics.sincos(jnp.asarray(x))
    assert s.dtype == np.float32 and np.array_equal(s, np.asarray(sj)) and np.array_equal(c, np.asarray(cj))
    assert np.abs(s - np.sin(x.astype(np.float64))).max() < 2e-7  # and it is sin


@pytest.mark.parametrize("arm", arms(), ids=lambda a: a.name)
def test_frames_tool_and_chain_points_equal_the_simulators(arm):
    rng = np.random.default_rng(1)
    lo, hi = np.asarray(arm.lower) - 0.5, np.asarray(arm.upper) + 0.5
    q = rng.uniform(lo, hi, (4000, arm.n_joints)).astype(np.float32)
    for name in ("frames", "tool_position", "chain_points"):
        ours, theirs = getattr(numpy_fk, name)(arm, q), np.asarray(getattr(kinematics, name)(arm, jnp.asarray(q)))
        assert ours.dtype == np.float32 and ours.shape == theirs.shape
        assert np.array_equal(ours, theirs), (name, np.abs(ours - theirs).max())
    upto = min(3, arm.n_joints)
    assert np.array_equal(numpy_fk.frames(arm, q, upto), np.asarray(kinematics.frames(arm, jnp.asarray(q), upto)))


def test_float64_against_an_independent_dh_product():
    # the textbook 4x4 product A_1 ... A_J, float64, no shared code: the chain walk is DH
    arm = get_arm("puma560")
    q = np.random.default_rng(2).uniform(arm.lower, arm.upper, (50, arm.n_joints))
    for qi, tool in zip(q, numpy_fk.tool_position(arm, q)):
        t = np.eye(4)
        for i in range(arm.n_joints):
            th, al = qi[i] + arm.theta_offset[i], arm.alpha[i]
            t = t @ np.array([[math.cos(th), -math.sin(th) * math.cos(al), math.sin(th) * math.sin(al), arm.a[i] * math.cos(th)],
                              [math.sin(th), math.cos(th) * math.cos(al), -math.cos(th) * math.sin(al), arm.a[i] * math.sin(th)],
                              [0.0, math.sin(al), math.cos(al), arm.d[i]], [0.0, 0.0, 0.0, 1.0]])
            if i + 1 == arm.tool_frame:
                break
        expected = (t @ np.array([*arm.tool_offset, 1.0]))[:3]
        assert tool.dtype == np.float64 and np.abs(tool - expected).max() < 1e-12
