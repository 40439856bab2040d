"""Analytical OSCAR-6 IK against forward kinematics, and the IK / potential-field controllers."""

import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.arms import frame_positions, get_arm
from neuroarm.baselines.controllers import IKController, PotentialField
from neuroarm.arms.oscar_ik import oscar_ik, oscar_lengths
from neuroarm.evaluate import rollout_policy
from neuroarm.experiments.protocols import get_protocol


def test_all_four_ik_solutions_reproduce_the_wrist_position():
    arm = get_arm("oscar6-wrist")
    rng = np.random.default_rng(1)
    q = np.zeros((300, 6))
    q[:, :3] = rng.uniform(-np.pi, np.pi, (300, 3))
    p = np.asarray(frame_positions(arm, q))[:, 4]
    sols = np.asarray(oscar_ik(jnp.asarray(p.T), *oscar_lengths(arm)))  # (4, 3, N)
    for k in range(4):
        qk = np.zeros_like(q)
        qk[:, :3] = sols[k].T
        np.testing.assert_allclose(np.asarray(frame_positions(arm, qk))[:, 4], p, atol=5e-6)
    # one of the four is the configuration the point came from (angles modulo 2 pi), except
    # close to the singular poses (wrist on the joint-1 axis, arm stretched) where float32 rounds
    diff = np.abs(np.angle(np.exp(1j * (sols - q[:, :3].T[None])))).max(axis=1)
    assert np.mean(diff.min(axis=0) < 1e-3) > 0.97


@pytest.fixture(scope="module")
def report_task():
    proto = get_protocol("report-reach")
    return proto.make_task(), jnp.asarray(proto.train_targets(), jnp.float32)


def test_ik_controller_reaches_every_report_target_within_the_step_limit(report_task):
    task, targets = report_task
    ep, tools, qs = rollout_policy(task, IKController(), targets)
    assert float(ep.final_distance.max()) < 1e-3
    assert np.all(np.abs(np.diff(np.asarray(qs[:, 0, :, :3]), axis=0)) <= np.radians(5) + 1e-5)
    assert bool(np.asarray(ep.stopped).all())


def test_potential_field_descends_to_the_targets(report_task):
    task, targets = report_task
    ep, _, _ = rollout_policy(task, PotentialField(), targets)
    d = np.asarray(ep.final_distance[0])
    assert np.median(d) < 0.02 and d.mean() < 0.05
    assert np.all(d < np.asarray(ep.d_start[0]))


def test_the_oscar_ik_reads_its_lengths_from_the_arm_and_refuses_other_dh_rows():
    import dataclasses

    from neuroarm.arms.oscar_ik import nearest_solution

    arm = get_arm("oscar6-wrist")
    longer = dataclasses.replace(arm, name="oscar-long", d=(0.50,) + arm.d[1:3] + (0.62,) + arm.d[4:],
                                 a=(0.0, 0.58) + arm.a[2:])
    assert oscar_lengths(longer) == (0.50, 0.58, 0.62)
    q = np.zeros((1, 6))
    q[0, :3] = (0.4, -0.3, -1.2)
    p = np.asarray(frame_positions(longer, q))[:, 4]
    sol = np.asarray(nearest_solution(longer, jnp.asarray(p.T), jnp.asarray(q[:, :3].T)))
    np.testing.assert_allclose(sol[:, 0], q[0, :3], atol=1e-4)  # the arm's own lengths, not OSCAR-6's
    for bad, field in ((dataclasses.replace(arm, alpha=(0.0,) + arm.alpha[1:]), "row 1"),
                       (dataclasses.replace(arm, a=(0.1,) + arm.a[1:]), "a1"),
                       (get_arm("thesis6"), "joints 1-3")):
        with pytest.raises(ValueError, match=field):
            oscar_lengths(bad)
