"""Conformance tests over the optimizer registry: every algorithm gets them."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from opt_functions import rosenbrock, scan_runner, sphere

from neuroarm.errors import UserError
from neuroarm.experiments.checkpoint import load_checkpoint, save_checkpoint
from neuroarm.experiments.setup import apply_overrides
from neuroarm.optimizers import all_optimizers, get_optimizer

# the thesis trio and the evosax strategies we document; all registered names get the smoke test
CONFORMANCE = ["cmaes", "de", "pso", "sep_cma_es", "snes", "pgpe", "xnes"]


def make(name, n, popsize=20):
    opt = get_optimizer(name)(n, popsize)
    return opt, dataclasses.replace(opt.default_params(), sigma0=0.5)


@pytest.mark.parametrize("name", CONFORMANCE)
@pytest.mark.parametrize("f, n, x0", [(sphere, 10, 1.0), (rosenbrock, 5, 0.0)])
def test_makes_progress_and_is_deterministic(name, f, n, x0):
    opt, params = make(name, n)
    run = scan_runner(opt, params, f, 400)
    carry = (jax.random.PRNGKey(0), opt.init(jax.random.PRNGKey(1), params, jnp.full(n, x0)))
    _, best = run(carry)
    best = np.asarray(best)
    assert np.isfinite(best).all()
    assert best.min() < 0.5 * best[0], (best[0], best.min())  # measured: 0.3x (DE, PSO) to 1e-30x (CMA-ES)
    np.testing.assert_array_equal(best, np.asarray(run(carry)[1]))


@pytest.mark.parametrize("name", CONFORMANCE)
def test_checkpoint_round_trip_resumes_exactly(name, tmp_path):
    opt, params = make(name, 6, 12)
    run = scan_runner(opt, params, sphere, 30)
    carry0 = (jax.random.PRNGKey(0), opt.init(jax.random.PRNGKey(1), params, jnp.ones(6)))
    straight, best_straight = run(run(carry0)[0])
    half, _ = run(carry0)
    save_checkpoint(tmp_path / "c.pkl", generation=30, carry=half, wall_s=0.0, config={})
    loaded = load_checkpoint(tmp_path / "c.pkl")["carry"]
    restored = jax.tree.unflatten(jax.tree.structure(half), [jnp.asarray(x) for x in jax.tree.leaves(loaded)])
    resumed, best_resumed = run(restored)
    np.testing.assert_array_equal(np.asarray(best_straight), np.asarray(best_resumed))
    np.testing.assert_array_equal(np.asarray(opt.mean(straight[1])), np.asarray(opt.mean(resumed[1])))


@pytest.mark.parametrize("name", CONFORMANCE)
def test_nan_and_inf_costs_are_the_worst_and_never_crash(name):
    opt, params = make(name, 4, 10)
    state = opt.init(jax.random.PRNGKey(0), params, jnp.ones(4))
    ask, tell = jax.jit(opt.ask), jax.jit(opt.tell)
    key = jax.random.PRNGKey(1)
    for _ in range(15):
        key, k = jax.random.split(key)
        x, state = ask(k, state, params)
        cost = sphere(x).at[0].set(jnp.nan).at[1].set(jnp.inf)
        cost = jnp.where(jnp.isfinite(cost), cost, jnp.inf)  # the runner's rule: non-finite -> worst
        state, _ = tell(state, x, cost, params)
    assert np.isfinite(np.asarray(opt.mean(state))).all()


@pytest.mark.parametrize("name", CONFORMANCE)
def test_bad_sizes_and_parameters_are_clear_errors(name):
    with pytest.raises(ValueError, match="popsize"):
        get_optimizer(name)(5, 1)
    opt = get_optimizer(name)(5, 12)
    params = opt.default_params()
    with pytest.raises(UserError, match="unknown parameter"):
        apply_overrides(opt, params, {"no_such_thing": 1.0})
    with pytest.raises(UserError, match="finite"):
        apply_overrides(opt, params, {"sigma0": float("nan")})


def test_thesis_defaults_for_de_and_pso():
    de = get_optimizer("de")(387)
    p = de.default_params().es
    assert de.popsize == 200 and not p.elitism and p.crossover_rate == 0.9 and p.differential_weight == 0.2
    pso = get_optimizer("pso")(387)
    q = pso.default_params().es
    assert pso.popsize == 100 and (q.inertia_coeff, q.cognitive_coeff, q.social_coeff) == (0.4, 1.5, 2.0)
    with pytest.raises(UserError, match=r"outside the allowed range \[0.0, 1.0\]"):
        apply_overrides(de, de.default_params(), {"crossover_rate": 1.5})
    assert apply_overrides(de, de.default_params(), {"crossover_rate": 0.5}).es.crossover_rate == 0.5


VECTOR = sorted(name for name, cls in all_optimizers().items() if cls.family == "vector")


@pytest.mark.parametrize("name", VECTOR)
def test_every_registered_optimizer_runs_by_name(name):
    opt, params = make(name, 6, None)
    _, best = scan_runner(opt, params, sphere, 3)((jax.random.PRNGKey(0), opt.init(jax.random.PRNGKey(1), params)))
    assert np.asarray(best).shape == (3,)


@pytest.mark.parametrize("name", sorted(all_optimizers()))
def test_every_registered_algorithm_states_its_family_and_defaults(name):
    cls = get_optimizer(name)
    assert cls.name == name and cls.family in ("vector", "genome")
    popsize, params = cls.defaults(6)
    assert popsize >= 2 and dataclasses.is_dataclass(params)
