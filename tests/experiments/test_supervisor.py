"""Supervisor: data set, costs against MLP.apply, training to full accuracy, episode evaluation, pipeline."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.arms import get_arm
from neuroarm.baselines.controllers import PotentialField
from neuroarm.experiments.minimize import minimize
from neuroarm.experiments.protocols import THESIS_SECTOR, THESIS_START
from neuroarm.experiments.supervisor import _episodes, decision_tree, tree_outcomes
from neuroarm.experiments.supervisor import (MIN_SEPARATION, SUPERVISOR, PolicyMover, accuracy, evaluate_supervisor,
                                             label_cost, sample_episodes, scripted_dataset, success_cost,
                                             supervisor_probs)
from neuroarm.tasks import ReachTask
from neuroarm.tasks.pick_place import OUTCOMES, PickPlace

ARM = get_arm("thesis6")


@pytest.fixture(scope="module")
def world():
    """Moves by the potential-field controller (60 steps): an accurate routine without training."""
    mover = PolicyMover(ReachTask(ARM, 60, np.radians(5.0), start=THESIS_START), PotentialField())
    return PickPlace(ARM, THESIS_START, mover)


@pytest.fixture(scope="module")
def train(world):
    """150 scripted training episodes (the slow test below draws its 50 test episodes itself: a second
    compiled shape that make test's tests do not use)."""
    return scripted_dataset(world, 150, seed=1)


def test_episodes_lie_on_the_floor_sector_apart():
    obj, target = sample_episodes(np.random.default_rng(0), 500)
    for xy in (obj, target):
        assert THESIS_SECTOR.contains(np.column_stack([xy, np.zeros(len(xy))])).all()
    assert np.linalg.norm(obj - target, axis=1).min() >= MIN_SEPARATION


def test_probabilities_equal_the_mlp():
    theta = jax.random.normal(jax.random.PRNGKey(3), (3, SUPERVISOR.n_params))
    x = jax.random.normal(jax.random.PRNGKey(4), (12, 40))
    ours = supervisor_probs(SUPERVISOR, theta, x)
    ref = SUPERVISOR.apply(theta, jnp.broadcast_to(x[:, None], (12, 3, 40)))  # (4, P, N)
    np.testing.assert_allclose(np.asarray(ours), np.asarray(ref), atol=1e-5)
    np.testing.assert_allclose(np.asarray(ours.sum(axis=0)), 1.0, atol=1e-6)


def test_scripted_data_set_has_four_ordered_pairs_per_episode(train):
    assert train["x"].shape == (600, 12) and train["y"].tolist()[:8] == [0, 1, 2, 3, 0, 1, 2, 3]
    assert (train["outcome"] == 0).all()  # an accurate mover completes every scripted episode
    # fingers (last two inputs) open before the grasp, closed on the object after it
    assert (train["x"][train["y"] <= 1, 10:] == 0).all() and (train["x"][train["y"] >= 2, 10:] > 1.0).all()


def test_label_cost_is_the_mse_to_one_hot(train):
    theta = jnp.zeros((1, SUPERVISOR.n_params))  # uniform softmax: (3 * 0.25^2 + 0.75^2) / 4
    assert float(label_cost(SUPERVISOR, train["x"], train["y"])(theta)[0]) == pytest.approx(0.1875, rel=1e-6)


@pytest.mark.slow  # trains to a threshold (6000 evaluations, ~60 s); the pipeline test below runs every stage
def test_cma_es_learns_the_supervisor_and_episodes_add_up(world, train):
    test = scripted_dataset(world, 50, seed=2)
    res = minimize(label_cost(SUPERVISOR, train["x"], train["y"]), SUPERVISOR.n_params, 6000, seed=0, progress=False)
    assert res.best_cost < 0.01 and res.history[-1]["best_so_far"] == pytest.approx(res.best_cost)
    assert accuracy(SUPERVISOR, res.best_x, test["x"], test["y"]) >= 0.98
    ev = evaluate_supervisor(world, res.best_x, 60, seed=5)
    assert sum(ev[k] for k in OUTCOMES) == 60 and ev["success"] >= 57
    assert ev["episodes"]["choices"].shape == (60, 4)
    obj, target = sample_episodes(np.random.default_rng(6), 40)
    cost = success_cost(world, SUPERVISOR, obj, target)
    assert float(cost(jnp.asarray(res.best_x)[None])[0]) <= 0.05
    assert float(cost(jnp.zeros((1, SUPERVISOR.n_params)))[0]) == 1.0  # uniform outputs: always sub-task 0
    # the decision tree scores supervisors exactly as simulating their episodes does
    noisy = jnp.asarray(res.best_x)[None] + 0.5 * jax.random.normal(jax.random.PRNGKey(7), (12, SUPERVISOR.n_params))
    tree = decision_tree(world, jnp.asarray(obj, jnp.float32), jnp.asarray(target, jnp.float32))
    walked = tree_outcomes(tree, lambda k, x: SUPERVISOR.apply(noisy, jnp.broadcast_to(x, (12, 12, 40))).argmax(0))
    simulated = _episodes(world, SUPERVISOR, noisy, jnp.asarray(obj, jnp.float32), jnp.asarray(target, jnp.float32))[0]
    np.testing.assert_array_equal(np.asarray(walked), np.asarray(simulated))
    assert len(np.unique(np.asarray(simulated))) >= 2  # the noisy supervisors do not all fail the same way


def test_pipeline_writes_stages_and_resumes(tmp_path, monkeypatch):
    from neuroarm.experiments.pickplace import PickPlaceConfig, run_pick_place

    cfg = PickPlaceConfig.for_pipeline("thesis-pickplace", movement_evals=40, supervisor_evals=400,
                                       n_dataset_episodes=20, n_test_episodes=10, n_eval_episodes=30)
    s = run_pick_place(cfg, tmp_path / "pp", progress=False)
    ev = s["evaluation"]
    assert sum(ev[k] for k in OUTCOMES) == 30
    for f in ("movement/summary.json", "dataset.npz", "supervisor/supervisor.npz", "summary.json", "episodes.npz"):
        assert (tmp_path / "pp" / f).exists()
    assert s["supervisor"]["n_train_pairs"] == 80 and s["supervisor"]["n_test_pairs"] == 40
    stamp = (tmp_path / "pp" / "supervisor" / "summary.json").stat().st_mtime_ns
    import neuroarm.experiments.minimize as mz

    monkeypatch.setattr(mz, "minimize", lambda *a, **k: pytest.fail("a finished stage ran again"))
    with pytest.raises(Exception, match="pass --resume"):
        run_pick_place(cfg, tmp_path / "pp", progress=False)
    again = run_pick_place(cfg, tmp_path / "pp", progress=False, resume=True)
    assert (tmp_path / "pp" / "supervisor" / "summary.json").stat().st_mtime_ns == stamp
    assert again["evaluation"]["success"] == ev["success"]
    other = cfg.model_copy(update={"seed": 1})
    with pytest.raises(Exception, match="another config"):
        run_pick_place(other, tmp_path / "pp", progress=False, resume=True)
    assert json.loads((tmp_path / "pp" / "config.json").read_text())["seed"] == 0
