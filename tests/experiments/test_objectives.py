"""Single-step and imitation protocols: network shape, the imitation MSE against NumPy."""

import numpy as np
import pytest

from neuroarm.errors import UserError
from neuroarm.experiments.config import make_config
from neuroarm.experiments.objectives import expert_angles, make_objective
from neuroarm.experiments.setup import build


def test_singlestep_network_is_the_thesis_2_20_6():
    s = build(make_config({"protocol": "thesis-singlestep"}))
    assert s.mlp.sizes == (2, 20, 6) and s.mlp.n_params == 186
    assert s.task.n_steps == 1 and s.task.mode == "absolute"


def test_imitation_cost_is_mse_to_ik_expert_angles():
    s = build(make_config({"protocol": "thesis-imitation"}))
    cost, extras = make_objective(s, 4)
    theta = np.random.default_rng(0).normal(0, 0.3, (4, s.mlp.n_params)).astype(np.float32)
    expert = expert_angles(s.task, s.train_targets)  # (E, 6)
    lo, hi = np.array(s.arm.lower), np.array(s.arm.upper)
    for p in range(4):  # the network by hand: relu hidden, sigmoid out, scaled to the joint limits
        (w0, b0), (w1, b1) = s.mlp.unflatten(theta[p])
        h = np.maximum(s.train_targets[:, :2] @ np.asarray(w0) + np.asarray(b0), 0)
        q = lo + (1 / (1 + np.exp(-(h @ np.asarray(w1) + np.asarray(b1))))) * (hi - lo)
        assert float(cost(theta)[p]) == pytest.approx(((q - expert) ** 2).mean(), rel=1e-4)
    ex = extras(theta[0])
    assert set(ex) == {"task_cost", "imitation_test"} and float(ex["task_cost"]) > 0


def test_disabled_joints_remove_outputs_and_inputs():
    s = build(make_config({"protocol": "thesis-multistep", "disabled_joints": [6]}))
    assert s.mlp.sizes == (10, 20, 6) and s.arm.active == (True,) * 5 + (False,)
    assert build(make_config({"protocol": "thesis-singlestep", "disabled_joints": [6]})).mlp.sizes == (2, 20, 5)
    with pytest.raises(UserError, match="joint 7 does not exist"):
        build(make_config({"protocol": "thesis-singlestep", "disabled_joints": [7]}))
    with pytest.raises(UserError, match="disabled_joints"):
        make_config({"disabled_joints": [0]})


def test_protocol_default_budget_applies_only_without_evals():
    assert make_config({"protocol": "thesis-multistep-improved"}).evals > 100_000
    assert make_config({"protocol": "thesis-multistep-improved", "evals": 500}).evals == 500
    assert make_config({"protocol": "thesis-multistep"}).evals == 100_000


def test_seed_with_fewer_inputs_pads_zero_weights(tmp_path):
    """A report-reach network seeds report-obstacles (its inputs plus the sensors): same outputs whatever the sensors read."""
    import jax.numpy as jnp

    from neuroarm.experiments.controller_io import save_controller
    from neuroarm.experiments.setup import seed_parameters

    reach = build(make_config({"protocol": "report-reach"}))
    theta = np.random.default_rng(1).normal(0, 0.5, reach.mlp.n_params).astype(np.float32)
    save_controller(tmp_path, reach, theta)
    obst = build(make_config({"protocol": "report-obstacles"}))
    seeded = seed_parameters(str(tmp_path), obst.mlp, obst.task.inputs)
    x = np.random.default_rng(2).normal(0, 1, (reach.mlp.n_in, 1, 5)).astype(np.float32)
    extra = np.random.default_rng(3).uniform(0, 1, (obst.mlp.n_in - reach.mlp.n_in, 1, 5)).astype(np.float32)
    y_reach = reach.mlp.apply(jnp.asarray(theta)[None], jnp.asarray(x))
    y_obst = obst.mlp.apply(jnp.asarray(seeded)[None], jnp.asarray(np.concatenate([x, extra])))
    np.testing.assert_allclose(np.asarray(y_obst), np.asarray(y_reach), atol=1e-6)
    with pytest.raises(UserError, match="its network is"):
        seed_parameters(str(tmp_path), build(make_config({"protocol": "thesis-multistep"})).mlp, ("joints",))


def test_scene_cost_counts_misses_detours_and_collisions():
    """scene-reach-ik's cost: distance + 0.1 m per episode beyond 1 cm + 0.03 x the detour + 1 m per hit."""
    from neuroarm.evaluate import Episodes
    from neuroarm.experiments.objectives import episode_cost

    z = np.zeros((1, 3), np.float32)
    ep = Episodes(final_distance=np.array([[0.005, 0.02, 0.3]], np.float32), path_length=np.array([[0.5, 1.4, 0.2]], np.float32),
                  steps=z, stopped=z.astype(bool), d_start=np.array([[0.4, 0.4, 0.4]], np.float32),
                  collided=np.array([[False, False, True]]), held=z, tracking_error=z)
    expected = ((0.005 + 0.03 * 0.1) + (0.02 + 0.1 + 0.03 * 1.0) + (0.3 + 0.1 + 0.0 + 1.0)) / 3
    assert float(episode_cost("scene", ep)[0]) == pytest.approx(expected, rel=1e-6)
    from neuroarm.experiments.protocols import get_protocol

    assert get_protocol("scene-reach-ik").objective == "scene"
