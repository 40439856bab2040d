import math

import jax.numpy as jnp
import numpy as np
from scipy.optimize import least_squares

from neuroarm.arms import get_arm, tool_position
from neuroarm.experiments.protocols import PROTOCOLS, THESIS_SECTOR, THESIS_START, get_protocol


def test_every_thesis_target_is_reachable_within_the_step_budget():
    """From the start pose, 20 steps of 5 deg allow +-100 deg per joint: the whole region is reachable."""
    arm = get_arm("thesis6")
    start = np.asarray(THESIS_START)
    budget = 20 * math.radians(5)
    lo = np.maximum(np.asarray(arm.lower), start - budget)
    hi = np.minimum(np.asarray(arm.upper), start + budget)
    def fk(q):  # float64 DH chain, so the finite-difference Jacobian is accurate
        T = np.eye(4)
        for i in range(arm.n_joints):
            th, ca, sa = q[i] + arm.theta_offset[i], math.cos(arm.alpha[i]), math.sin(arm.alpha[i])
            c, s = math.cos(th), math.sin(th)
            T = T @ np.array([[c, -s * ca, s * sa, arm.a[i] * c], [s, c * ca, -c * sa, arm.a[i] * s],
                              [0, sa, ca, arm.d[i]], [0, 0, 0, 1]])
        return T[:3, 3]

    np.testing.assert_allclose(fk(start), np.asarray(tool_position(arm, jnp.asarray(start, jnp.float32))), atol=1e-6)
    rng = np.random.default_rng(0)
    worst = 0.0
    for r in np.linspace(THESIS_SECTOR.r_min, THESIS_SECTOR.r_max, 4):
        for phi in np.linspace(THESIS_SECTOR.phi_min, THESIS_SECTOR.phi_max, 5):
            target = np.array([r * math.cos(phi), r * math.sin(phi), 0.0])
            best = min(
                np.linalg.norm(least_squares(lambda q: fk(q) - target, np.clip(start + dq, lo + 1e-6, hi - 1e-6),
                                             bounds=(lo, hi)).fun)
                for dq in [np.zeros(6)] + [rng.normal(0, 0.5, 6) for _ in range(4)]
            )
            worst = max(worst, best)
    assert worst < 1e-4


def test_protocol_shapes():
    p = get_protocol("thesis-multistep")
    task = p.make_task()
    assert p.make_mlp(task).sizes == (11, 20, 7) and task.n_steps == 20
    assert get_protocol("thesis-multistep-norel").make_mlp(task.__class__(task.arm, inputs=("joints", "target_xy"))).sizes == (8, 20, 7)
    train, test = p.train_targets(), p.test_targets()
    assert train.shape == (50, 3) and test.shape == (1000, 3)
    assert THESIS_SECTOR.contains(train).all() and THESIS_SECTOR.contains(test).all()
    assert not np.isin(train[:, 0], test[:, 0]).any()  # different draws
    for proto in PROTOCOLS.values():
        assert proto.make_task().obs_size == proto.make_mlp(proto.make_task()).n_in


def test_thesis_multistep_fine_is_the_thesis_task_with_cm_inputs():
    base, fine = get_protocol("thesis-multistep"), get_protocol("thesis-multistep-fine")
    assert fine.inputs == ("joints", "target_xy", "relative_cm") and base.inputs[-1] == "relative"
    for field in ("arm", "n_steps", "start", "hidden", "max_delta_deg", "mode", "objective", "default_evals"):
        assert getattr(fine, field) == getattr(base, field), field
    np.testing.assert_array_equal(fine.train_targets(), base.train_targets())
    np.testing.assert_array_equal(fine.test_targets(), base.test_targets())
