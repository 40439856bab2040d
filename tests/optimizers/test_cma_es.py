"""Our CMA-ES against pycma (the reference implementation) on standard test functions."""

import cma
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from opt_functions import rosenbrock, scan_runner, sphere

from neuroarm.optimizers import CMAES, CMAParams

N, LAM = 10, 10


def ellipsoid(x):
    return ((1e3 ** (np.arange(N) / (N - 1))) * x**2).sum(-1)


def ours_evals_to(f, target, seed, x0, sigma0, step_size, max_gens=3000):
    opt = CMAES(N, LAM, step_size=step_size)
    params = CMAParams(sigma0=sigma0)

    chunk = scan_runner(opt, params, f, 50)

    carry = (jax.random.PRNGKey(seed), opt.init(None, params, jnp.full(N, x0, jnp.float32)))
    for g in range(0, max_gens, 50):
        carry, best = chunk(carry)
        hit = np.nonzero(np.asarray(best) < target)[0]
        if hit.size:
            return (g + hit[0] + 1) * LAM
    return np.inf


def pycma_evals_to(f, target, seed, x0, sigma0, step_size):
    opts = {"popsize": LAM, "seed": seed + 1, "verbose": -9, "ftarget": target, "maxfevals": 30000}  # active CMA: default
    opts["AdaptSigma"] = cma.sigma_adaptation.CMAAdaptSigmaTPA if step_size == "tpa" else cma.sigma_adaptation.CMAAdaptSigmaCSA
    es = cma.CMAEvolutionStrategy(np.full(N, x0), sigma0, opts)
    while not es.stop():
        X = es.ask()
        es.tell(X, [float(f(np.asarray(x))) for x in X])
    return es.countevals if es.result.fbest < target else np.inf


@pytest.mark.parametrize("step_size", ["csa", "tpa"])
@pytest.mark.parametrize("f, target, x0", [(sphere, 1e-8, 1.0), (ellipsoid, 1e-6, 1.0), (rosenbrock, 1e-6, 0.0)])
def test_same_convergence_as_pycma(f, target, x0, step_size):
    seeds = range(5)
    ours = np.median([ours_evals_to(f, target, s, x0, 0.5, step_size) for s in seeds])
    ref = np.median([pycma_evals_to(f, target, s, x0, 0.5, step_size) for s in seeds])
    assert np.isfinite(ours) and np.isfinite(ref)
    assert 0.7 < ours / ref < 1.4, (ours, ref)


def test_deferred_covariance_update_equals_explicit_update():
    """The buffered update reproduces C <- decay C + c1 pc pc^T + cmu sum w_i° y_i y_i^T step by step."""
    n, lam = 8, 12
    opt = CMAES(n, lam, step_size="csa")
    opt.lazy_gap_evals = 1e9  # no factorisation: A = I, so |C^{-1/2} y|^2 = |y|^2 in the active weights
    opt.buffer_gens = 50
    params = CMAParams(sigma0=0.3)
    state = opt.init(None, params, jnp.zeros(n))
    tell = jax.jit(opt.tell)
    rng = np.random.default_rng(0)
    C = np.eye(n)
    for g in range(1, 8):
        x = jnp.asarray(rng.normal(size=(lam, n)), jnp.float32)
        cost = jnp.asarray(rng.normal(size=lam), jnp.float32)
        mean, sigma = np.asarray(state.mean), float(state.sigma)
        state, _ = tell(state, x, cost, params)
        y = (np.asarray(x)[np.argsort(np.asarray(cost))] - mean) / sigma
        ps_norm = np.linalg.norm(np.asarray(state.ps))
        hsig = ps_norm / np.sqrt(1 - (1 - opt.cs) ** (2 * g)) / opt.chi_n < 1.4 + 2 / (n + 1)
        w = np.asarray(opt.weights, np.float64)
        w = np.where(w < 0, w * n / (y**2).sum(1), w)
        decay = 1 + opt.c1 * (1 - hsig) * opt.cc * (2 - opt.cc) - opt.c1 - opt.cmu * np.asarray(opt.weights).sum()
        pc = np.asarray(state.pc, np.float64)
        C = decay * C + opt.c1 * np.outer(pc, pc) + opt.cmu * (y.T * w) @ y
        np.testing.assert_allclose(np.asarray(opt.covariance(state)), C, rtol=2e-4, atol=2e-5)


def test_thesis_defaults_and_lazy_gap():
    opt = CMAES(387)
    assert opt.step_size == "tpa" and CMAES(100).step_size == "csa"  # pycma's switch at n = 300
    assert opt.popsize == 19 and opt.default_params().sigma0 == 0.1 and opt.default_params().init_mean == 0.0
    gens_between = opt.lazy_gap_evals / opt.popsize
    assert 10 < gens_between < 30  # pycma's rule: a factorisation every ~20 generations here


def test_seeded_cmaes_injects_until_beaten():
    """Hansen 2011: the seed is a candidate each generation until a sampled one is better."""
    n = 6
    opt = CMAES(n, 8)
    params = CMAParams(sigma0=0.3)
    seed = jnp.full(n, 0.05)
    state = opt.init(None, params, x0=seed, inject=True)
    ask, tell = jax.jit(opt.ask), jax.jit(opt.tell)
    key = jax.random.PRNGKey(0)
    seen_injected, gens_on = 0, 0
    for _ in range(40):
        key, k = jax.random.split(key)
        on = bool(state.inject_on)
        x, state = ask(k, state, params)
        if on:
            np.testing.assert_allclose(np.asarray(x[-1]), np.asarray(seed))
            seen_injected += 1
        cost = sphere(x)
        state, metrics = tell(state, x, cost, params)
        gens_on += int(on)
        if on and float(cost[:-1].min()) < float(cost[-1]):
            assert not bool(state.inject_on)
    assert seen_injected >= 1 and not bool(state.inject_on)  # a near-optimal seed is eventually beaten


def test_restart_once_sigma_collapses_starts_again_from_the_initial_mean():
    n = 6
    opt = CMAES(n, 8)
    params = CMAParams(sigma0=0.3, restart_sigma=1e-3)
    x0 = jnp.full(n, 0.7)
    state = opt.init(None, params, x0=x0)
    ask, tell = jax.jit(opt.ask), jax.jit(opt.tell)
    key = jax.random.PRNGKey(1)
    restarts = 0
    for _ in range(400):
        key, k = jax.random.split(key)
        x, state = ask(k, state, params)
        state, metrics = tell(state, x, sphere(x), params)
        # the restart fires exactly when the largest coordinate step sigma sqrt(max diag C) is below the threshold
        assert bool(metrics["restarted"]) == (float(metrics["step"]) < 1e-3)
        if bool(metrics["restarted"]):
            restarts += 1
            assert float(state.sigma) == pytest.approx(0.3) and int(state.gen) == 0
            np.testing.assert_allclose(np.asarray(state.mean), np.asarray(x0))
            np.testing.assert_allclose(np.asarray(opt.covariance(state)), np.eye(n), atol=1e-6)
    assert restarts >= 2  # sphere converges in well under 200 generations
    assert int(state.evals) == 400 * 8  # evaluations keep counting across restarts


def test_restart_of_a_seeded_run_goes_back_to_the_seed_without_injecting_it():
    n = 6
    opt = CMAES(n, 8)
    params = CMAParams(sigma0=0.3, restart_sigma=1e-3)
    seed = jnp.full(n, 0.4)
    state = opt.init(None, params, x0=seed, inject=True)
    ask, tell = jax.jit(opt.ask), jax.jit(opt.tell)
    key = jax.random.PRNGKey(2)
    for _ in range(300):
        key, k = jax.random.split(key)
        x, state = ask(k, state, params)
        state, metrics = tell(state, x, sphere(x), params)
        if bool(metrics["restarted"]):
            np.testing.assert_allclose(np.asarray(state.mean), np.asarray(seed))
            assert not bool(state.inject_on)
            return
    pytest.fail("no restart in 300 generations")


def test_no_restart_by_default():
    opt = CMAES(4, 8)
    params = CMAParams(sigma0=0.3)
    state = opt.init(None, params)
    x, state = opt.ask(jax.random.PRNGKey(0), state, params)
    _, metrics = opt.tell(state, x, sphere(x), params)
    assert not bool(metrics["restarted"])
