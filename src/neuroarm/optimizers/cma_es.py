"""CMA-ES with a lazily refreshed Cholesky factor, all inside ``jit`` (Hansen 2016, "The CMA
Evolution Strategy: A Tutorial"; names follow the paper and pycma).

The only O(n^3) step is the factorisation ``C = A A^T``. It runs when ``lazy_gap_evals = 0.5 n
lambda / ((c1 + c_mu) n^2)`` evaluations have passed since the last one (pycma's rule for its
eigendecomposition): about every 20 generations at n = 387, lambda = 19, instead of every
generation as in evosax's CMA_ES. Sampling ``y = A z`` has exactly the distribution N(0, C) of
``y = B D z``; the conjugate path uses ``A^{-1} y_w`` in place of ``C^{-1/2} y_w``, which is
N(0, I) under random selection just the same (Cholesky-CMA-ES, Krause, Arbones & Igel 2016,
"CMA-ES with Optimal Covariance Update and Storage Complexity"). A Cholesky factorisation costs
about a seventh of an eigendecomposition here (2 ms against 14 ms at n = 387 on this CPU).
Recombination weights are positive only (no active CMA); defaults follow the thesis: sigma0 0.1,
mean 0, lambda 19.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp

from neuroarm.optimizers.base import Optimizer


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class CMAParams:
    """Tunable numbers. ``sigma0``: initial step size; ``init_mean``: every coordinate of m0."""

    sigma0: float = 0.1
    init_mean: float = 0.0


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class CMAState:
    mean: jax.Array  # (n,) xmean
    sigma: jax.Array  # () step size
    C: jax.Array  # (n, n) covariance
    A: jax.Array  # (n, n) lower Cholesky factor of C from the last factorisation
    ps: jax.Array  # (n,) conjugate evolution path
    pc: jax.Array  # (n,) evolution path of C
    gen: jax.Array  # () generations told
    evals: jax.Array  # () evaluations told
    eigen_evals: jax.Array  # () evals at the last decomposition


class CMAES(Optimizer):
    """(mu/mu_w, lambda)-CMA-ES; strategy constants depend on ``n_params`` and ``popsize`` only."""

    name = "cmaes"

    def __init__(self, n_params: int, popsize: int | None = 19) -> None:
        super().__init__(n_params, popsize)
        n, lam = n_params, self.popsize
        self.mu = lam // 2
        w = jnp.log((lam + 1) / 2) - jnp.log(jnp.arange(1, self.mu + 1))
        self.weights = w / w.sum()
        mueff = float(1.0 / (self.weights**2).sum())
        self.mueff = mueff
        self.cc = (4 + mueff / n) / (n + 4 + 2 * mueff / n)
        self.cs = (mueff + 2) / (n + mueff + 5)
        self.c1 = 2 / ((n + 1.3) ** 2 + mueff)
        self.cmu = min(1 - self.c1, 2 * (mueff - 2 + 1 / mueff) / ((n + 2) ** 2 + mueff))
        self.damps = 1 + 2 * max(0.0, math.sqrt((mueff - 1) / (n + 1)) - 1) + self.cs
        self.chi_n = math.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n**2))
        self.lazy_gap_evals = 0.5 * n * lam / ((self.c1 + self.cmu) * n**2)

    def default_params(self) -> CMAParams:
        return CMAParams()

    def init(self, key: jax.Array, params: CMAParams, x0: jax.Array | None = None) -> CMAState:
        del key
        n = self.n_params
        mean = jnp.full((n,), params.init_mean, jnp.float32) if x0 is None else jnp.asarray(x0, jnp.float32)
        zeros = jnp.zeros((n,), jnp.float32)
        eye = jnp.eye(n, dtype=jnp.float32)
        i0 = jnp.zeros((), jnp.int32)
        return CMAState(mean=mean, sigma=jnp.asarray(params.sigma0, jnp.float32), C=eye, A=eye,
                        ps=zeros, pc=zeros, gen=i0, evals=i0, eigen_evals=i0)

    def ask(self, key: jax.Array, state: CMAState, params: CMAParams) -> tuple[jax.Array, CMAState]:
        z = jax.random.normal(key, (self.popsize, self.n_params), state.mean.dtype)
        y = z @ state.A.T  # y = A z ~ N(0, C)
        return state.mean + state.sigma * y, state

    def tell(self, state: CMAState, x: jax.Array, cost: jax.Array, params: CMAParams) -> tuple[CMAState, dict]:
        n = self.n_params
        order = jnp.argsort(cost)[: self.mu]
        y = (x[order] - state.mean) / state.sigma  # (mu, n) selected steps
        yw = self.weights @ y
        mean = state.mean + state.sigma * yw  # c_m = 1
        # ps = (1 - cs) ps + sqrt(cs (2 - cs) mueff) A^{-1} yw
        c_inv_sqrt_yw = jax.scipy.linalg.solve_triangular(state.A, yw, lower=True)
        ps = (1 - self.cs) * state.ps + math.sqrt(self.cs * (2 - self.cs) * self.mueff) * c_inv_sqrt_yw
        gen = state.gen + 1
        ps_norm = jnp.linalg.norm(ps)
        hsig = ps_norm / jnp.sqrt(1 - (1 - self.cs) ** (2 * gen)) / self.chi_n < 1.4 + 2 / (n + 1)
        pc = (1 - self.cc) * state.pc + hsig * math.sqrt(self.cc * (2 - self.cc) * self.mueff) * yw
        # C = (1 - c1 - cmu + (1 - hsig) c1 cc (2 - cc)) C + c1 pc pc^T + cmu sum_i w_i y_i y_i^T
        decay = 1 - self.c1 - self.cmu + (1 - hsig) * self.c1 * self.cc * (2 - self.cc)
        rank_mu = (y * self.weights[:, None]).T @ y
        C = decay * state.C + self.c1 * jnp.outer(pc, pc) + self.cmu * rank_mu
        sigma = state.sigma * jnp.exp((self.cs / self.damps) * (ps_norm / self.chi_n - 1))
        evals = state.evals + x.shape[0]
        state = dataclasses.replace(state, mean=mean, sigma=sigma, C=C, ps=ps, pc=pc, gen=gen, evals=evals)
        state = jax.lax.cond(evals - state.eigen_evals >= self.lazy_gap_evals, self._decompose, lambda s: s, state)
        return state, {"sigma": sigma}

    @staticmethod
    def _decompose(state: CMAState) -> CMAState:
        """C = A A^T, refreshed lazily; C is symmetrised against round-off, and a factorisation
        that fails in float32 (C numerically indefinite) keeps the previous factor."""
        C = (state.C + state.C.T) / 2
        A = jnp.linalg.cholesky(C)
        A = jnp.where(jnp.all(jnp.isfinite(A)), A, state.A)
        return dataclasses.replace(state, C=C, A=A, eigen_evals=state.evals)
