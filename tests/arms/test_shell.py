"""Reach shells (neuroarm.arms.shell) against closed forms and an independent NumPy FK."""

import math

import numpy as np
import pytest

from dh_reference import dh_tool_point
from neuroarm.arms import get_arm
from neuroarm.arms.shell import reach_shells, tool_point


def test_planar_two_link_shell_is_the_annulus():
    arm = get_arm("planar2")
    l1, l2 = arm.a[0], arm.a[1]
    (shell,) = reach_shells(arm)
    assert shell.centre == (0.0, 0.0, 0.0)
    assert shell.inner == pytest.approx(abs(l1 - l2), abs=1e-12) and shell.outer == pytest.approx(l1 + l2, abs=1e-12)


def test_oscar_wrist_shell_is_about_the_shoulder():
    """OSCAR-6's shoulder (d1 = 0.46 m up the joint-1 axis) is fixed: upper arm 0.51 m, forearm
    to the wrist centre 0.50 m, so the wrist centre is 0.01..1.01 m from it."""
    shells = reach_shells(get_arm("oscar6-wrist"))
    shoulder = [s for s in shells if s.centre[2] > 0]
    assert len(shoulder) == 1 and np.allclose(shoulder[0].centre, (0, 0, 0.46))
    assert shoulder[0].inner == pytest.approx(0.01, abs=1e-9) and shoulder[0].outer == pytest.approx(1.01, abs=1e-9)


@pytest.mark.parametrize("name", ["planar2", "thesis6", "oscar6", "oscar6-wrist", "ur5", "puma560"])
def test_every_pose_lies_in_every_shell(name):
    arm = get_arm(name)
    rng = np.random.default_rng(3)
    q = rng.uniform(arm.lower, arm.upper, (300, arm.n_joints))
    q = np.where(arm.active, q, arm.fixed)
    tools = np.array([dh_tool_point(arm, qi) for qi in q])
    np.testing.assert_allclose(tool_point(arm, q[0]), tools[0], atol=1e-12)
    for s in reach_shells(arm):
        d = np.linalg.norm(tools - np.asarray(s.centre), axis=1)
        assert (d <= s.outer + 1e-9).all() and (d >= s.inner - 1e-9).all(), (name, s)
