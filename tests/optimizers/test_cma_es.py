"""Our CMA-ES against pycma (the reference implementation) on standard test functions."""

import cma
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.special import gammaln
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


def tutorial_constants(n, lam):
    """Strategy constants written out from Hansen's tutorial (2016, Table 1 and eqs. 49-58)."""
    w = np.log((lam + 1) / 2) - np.log(np.arange(1, lam + 1))  # w'_i, eq. 49
    mu = lam // 2
    mueff = w[:mu].sum() ** 2 / (w[:mu] ** 2).sum()
    mueff_neg = w[mu:].sum() ** 2 / (w[mu:] ** 2).sum()
    c1 = 2 / ((n + 1.3) ** 2 + mueff)  # eq. 57, alpha_cov = 2
    cmu = min(1 - c1, 2 * (mueff - 2 + 1 / mueff) / ((n + 2) ** 2 + 2 * mueff / 2))  # eq. 58
    alpha_neg = min(1 + c1 / cmu, 1 + 2 * mueff_neg / (mueff + 2), (1 - c1 - cmu) / (n * cmu))  # eqs. 50-52
    weights = np.where(w >= 0, w / w[w >= 0].sum(), alpha_neg * w / -w[w < 0].sum())  # eq. 53
    cs = (mueff + 2) / (n + mueff + 5)  # eq. 55
    damps = 1 + 2 * max(0.0, np.sqrt((mueff - 1) / (n + 1)) - 1) + cs
    cc = (4 + mueff / n) / (n + 4 + 2 * mueff / n)  # eq. 56
    chi_n = np.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n**2))  # the tutorial's approximation of E|N(0, I)|
    return dict(mu=mu, weights=weights, mueff=mueff, c1=c1, cmu=cmu, cs=cs, damps=damps, cc=cc, chi_n=chi_n)


def test_constants_are_the_tutorials():
    for n, lam in ((8, 12), (30, 14), (387, 19)):
        opt, ref = CMAES(n, lam), tutorial_constants(n, lam)
        np.testing.assert_allclose(np.asarray(opt.weights), ref["weights"], rtol=1e-6)
        for name in ("mu", "mueff", "c1", "cmu", "cs", "damps", "cc"):
            assert getattr(opt, name) == pytest.approx(ref[name], rel=1e-12), name
        assert opt.chi_n == pytest.approx(ref["chi_n"], rel=1e-12)
        exact = np.sqrt(2) * np.exp(gammaln((n + 1) / 2) - gammaln(n / 2))  # E|N(0, I)|
        assert opt.chi_n == pytest.approx(exact, rel=3e-4)


def test_one_generation_is_the_tutorials_update_recomputed_from_the_candidates():
    """Mean, sigma (CSA), p_sigma, p_c and C recomputed in float64 from the sampled candidates and
    their costs with the tutorial's equations (Hansen 2016, eqs. 39-47), never read from the state
    under test. With no factorisation (lazy gap huge), the factor used for C^{-1/2} stays that of
    C_0 = I, which is what the lazy update does between factorisations: C^{-1/2} y -> y there."""
    n, lam = 8, 12
    opt = CMAES(n, lam, step_size="csa")
    opt.lazy_gap_evals = 1e9
    opt.buffer_gens = 50
    k = tutorial_constants(n, lam)
    w, mu = k["weights"], k["mu"]
    params = CMAParams(sigma0=0.3)
    state = opt.init(None, params, jnp.zeros(n))
    ask, tell = jax.jit(opt.ask), jax.jit(opt.tell)
    rng = np.random.default_rng(0)
    mean, sigma, ps, pc, C = np.zeros(n), 0.3, np.zeros(n), np.zeros(n), np.eye(n)
    for g in range(1, 8):
        x, state = ask(jax.random.PRNGKey(g), state, params)
        cost = rng.normal(size=lam)  # random selection: the update must still follow the equations
        state, _ = tell(state, x, jnp.asarray(cost, jnp.float32), params)
        y = (np.asarray(x, np.float64)[np.argsort(cost)] - mean) / sigma  # y_i:lambda, eq. 38
        yw = w[:mu] @ y[:mu]  # eq. 41
        mean = mean + sigma * yw  # eq. 42, c_m = 1
        ps = (1 - k["cs"]) * ps + np.sqrt(k["cs"] * (2 - k["cs"]) * k["mueff"]) * yw  # eq. 43, C^{-1/2} = I
        hsig = np.linalg.norm(ps) / np.sqrt(1 - (1 - k["cs"]) ** (2 * g)) < (1.4 + 2 / (n + 1)) * k["chi_n"]
        pc = (1 - k["cc"]) * pc + hsig * np.sqrt(k["cc"] * (2 - k["cc"]) * k["mueff"]) * yw  # eq. 45
        w_circ = np.where(w < 0, w * n / (y**2).sum(1), w)  # eq. 46
        delta = (1 - hsig) * k["cc"] * (2 - k["cc"])
        C = ((1 + k["c1"] * delta - k["c1"] - k["cmu"] * w.sum()) * C + k["c1"] * np.outer(pc, pc)
             + k["cmu"] * (y.T * w_circ) @ y)  # eq. 47
        sigma = sigma * np.exp(k["cs"] / k["damps"] * (np.linalg.norm(ps) / k["chi_n"] - 1))  # eq. 44
        np.testing.assert_allclose(np.asarray(state.mean), mean, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(np.asarray(state.ps), ps, rtol=1e-4, atol=1e-5)
        np.testing.assert_allclose(np.asarray(state.pc), pc, rtol=1e-4, atol=1e-5)
        assert float(state.sigma) == pytest.approx(sigma, rel=1e-4)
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
