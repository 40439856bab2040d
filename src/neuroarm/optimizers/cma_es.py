"""CMA-ES with active covariance update and a lazily refreshed Cholesky factor, all inside
``jit`` (Hansen 2016, "The CMA Evolution Strategy: A Tutorial", eqs. 49-53 for the weights and
the active update; names follow the paper and pycma).

Cheap generations. The only O(n^3) step is the factorisation ``C = A A^T``; it runs when
``lazy_gap_evals = 0.5 n lambda / ((c1 + c_mu) n^2)`` evaluations have passed since the last one
(pycma's rule for its eigendecomposition): about every 20 generations at n = 387, lambda = 19,
instead of every generation as in evosax's CMA_ES. In between, C itself is not needed, so each
generation only appends its rank-one and rank-mu terms to a buffer and the n x n update is done
once, as one matrix product, at factorisation time:

    C_T = S_T (C_0 + sum_t sum_k (c_tk / S_{t+1}) v_tk v_tk^T),   S_t = prod_{s<t} decay_s,

which is the usual ``C <- decay C + c1 pc pc^T + c_mu sum_i w_i y_i y_i^T`` unrolled. Sampling
``y = A z`` has exactly the distribution N(0, C) of ``y = B D z``; the conjugate path uses
``A^{-1} y_w`` in place of ``C^{-1/2} y_w``, which is N(0, I) under random selection just the
same (Cholesky-CMA-ES, Krause, Arbones & Igel 2016). A Cholesky factorisation and its inverse
cost about a fifth of an eigendecomposition here (n = 387).

Step size: cumulative step-size adaptation (CSA) or two-point adaptation (TPA; Hansen 2008,
"CMA-ES with Two-Point Step-Size Adaptation", as implemented in pycma): the first two
candidates are ``m +- sigma y_0`` along the last mean shift, ``y_0`` scaled to the Mahalanobis
length of a random N(0, I) sample, and sigma follows their rank difference. Like pycma, TPA is
the default from dimension 300 on, where CSA's slow path (c_sigma ~ 0.02 at n = 387) lags: on
thesis-multistep it roughly halves the final cost at 100k evaluations (docs/results.md).
Defaults follow the thesis: sigma0 0.1, mean 0, lambda 19; active CMA is on, as in pycma.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.optimizers.base import Optimizer


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class CMAParams:
    """Tunable numbers. ``sigma0``: initial step size; ``init_mean``: every coordinate of m0;
    ``restart_sigma``: restart (mean m0, step size sigma0, C = I, paths zero) once the largest
    coordinate step sigma * max_i sqrt(C_ii) falls below this (pycma's ``tolx`` measure), 0 = never.
    A search that has converged spends the rest of a time budget on new descents; the runner keeps
    the best candidate of all of them."""

    sigma0: float = 0.1
    init_mean: float = 0.0
    restart_sigma: float = 0.0


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class CMAState:
    mean: jax.Array  # (n,) xmean
    sigma: jax.Array  # () step size
    C: jax.Array  # (n, n) covariance at the last factorisation (C_0); see CMAES.covariance
    A: jax.Array  # (n, n) lower Cholesky factor of C_0
    A_inv: jax.Array  # (n, n) its inverse (a matvec per generation instead of a triangular solve)
    ps: jax.Array  # (n,) conjugate evolution path (CSA's step size; hsig in both modes)
    pc: jax.Array  # (n,) evolution path of C
    mean_shift: jax.Array  # (n,) m - m_old of the last generation (TPA's line direction)
    inject_x: jax.Array  # (n,) external solution injected as the last candidate while inject_on
    inject_on: jax.Array  # () bool: until a sampled candidate beats the injected one
    tpa_s: jax.Array  # () TPA's smoothed rank difference
    scale: jax.Array  # () S: product of the decays since the last factorisation
    vecs: jax.Array  # (G, lambda+1, n) pending update vectors [pc, y_1:lambda .. y_lambda:lambda] per generation
    coefs: jax.Array  # (G, lambda+1) their coefficients, already divided by S_{t+1}
    since: jax.Array  # () generations since the last factorisation (next buffer slot)
    gen: jax.Array  # () generations told
    evals: jax.Array  # () evaluations told
    eigen_evals: jax.Array  # () evals at the last factorisation


class CMAES(Optimizer):
    """(mu/mu_w, lambda)-CMA-ES; strategy constants depend on ``n_params``, ``popsize`` and ``active``."""

    name = "cmaes"

    TPA_DIMENSION = 300  # pycma's switch from CSA to TPA

    def __init__(self, n_params: int, popsize: int | None = 19, active: bool = True, step_size: str | None = None) -> None:
        super().__init__(n_params, popsize or 19)
        n, lam = n_params, self.popsize
        self.mu = lam // 2
        self.active = active
        self.step_size = step_size or ("tpa" if n >= self.TPA_DIMENSION else "csa")
        if self.step_size not in ("csa", "tpa"):
            raise ValueError(f"step_size must be 'csa' or 'tpa', got {step_size!r}")
        # TPA constants (pycma): smoothing c, damping 0.7 + 2 ln n (+ 2 ln(lambda - n) if lambda > n)
        self.tpa_c = 0.3
        self.tpa_damp = 0.7 + 2 * math.log(n) + 2 * math.log(max(1, lam - n))
        raw = np.log((lam + 1) / 2) - np.log(np.arange(1, lam + 1))  # w'_i, eq. 49
        pos, neg = raw[: self.mu], raw[self.mu:]
        self.mueff = float(pos.sum() ** 2 / (pos**2).sum())
        mueff = self.mueff
        self.cc = (4 + mueff / n) / (n + 4 + 2 * mueff / n)
        self.cs = (mueff + 2) / (n + mueff + 5)
        self.c1 = 2 / ((n + 1.3) ** 2 + mueff)
        self.cmu = min(1 - self.c1, 2 * (mueff - 2 + 1 / mueff) / ((n + 2) ** 2 + mueff))
        self.damps = 1 + 2 * max(0.0, math.sqrt((mueff - 1) / (n + 1)) - 1) + self.cs
        self.chi_n = math.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n**2))
        weights = np.zeros(lam)
        weights[: self.mu] = pos / pos.sum()
        if active and neg.size and neg.sum() < 0:
            mueff_neg = neg.sum() ** 2 / (neg**2).sum()
            alpha = min(1 + self.c1 / self.cmu, 1 + 2 * mueff_neg / (mueff + 2), (1 - self.c1 - self.cmu) / (n * self.cmu))
            weights[self.mu:] = np.where(neg < 0, neg * alpha / np.abs(neg[neg < 0]).sum(), 0.0)  # eq. 53
        self.weights = jnp.asarray(weights, jnp.float32)  # (lambda,), sorted best first
        self.weights_sum = float(weights.sum())
        self.lazy_gap_evals = 0.5 * n * lam / ((self.c1 + self.cmu) * n**2)
        self.buffer_gens = max(1, math.ceil(self.lazy_gap_evals / lam))

    def default_params(self) -> CMAParams:
        return CMAParams()

    def init(self, key: jax.Array, params: CMAParams, x0: jax.Array | None = None, inject: bool = False) -> CMAState:
        """``x0``: initial mean (default ``init_mean`` everywhere); ``inject``: also inject ``x0`` as a
        candidate every generation until a sampled candidate beats it (seeded CMA-ES, thesis §3.2.4)."""
        del key
        n, lam = self.n_params, self.popsize
        mean = jnp.full((n,), params.init_mean, jnp.float32) if x0 is None else jnp.asarray(x0, jnp.float32)
        zeros = jnp.zeros((n,), jnp.float32)
        eye = jnp.eye(n, dtype=jnp.float32)
        i0 = jnp.zeros((), jnp.int32)
        return CMAState(mean=mean, sigma=jnp.asarray(params.sigma0, jnp.float32), C=eye, A=eye, A_inv=eye,
                        ps=zeros, pc=zeros, mean_shift=zeros, tpa_s=jnp.zeros((), jnp.float32),
                        inject_x=mean, inject_on=jnp.asarray(bool(inject)),
                        scale=jnp.ones((), jnp.float32),
                        vecs=jnp.zeros((self.buffer_gens, lam + 1, n), jnp.float32),
                        coefs=jnp.zeros((self.buffer_gens, lam + 1), jnp.float32),
                        since=i0, gen=i0, evals=i0, eigen_evals=i0)

    def ask(self, key: jax.Array, state: CMAState, params: CMAParams) -> tuple[jax.Array, CMAState]:
        z = jax.random.normal(key, (self.popsize, self.n_params), state.mean.dtype)
        y = z @ state.A.T  # y = A z ~ N(0, C)
        if self.step_size == "tpa":
            # y_0 = dm |xi| / |C^{-1/2} dm|, y_1 = -y_0 (from the second generation on)
            dm = state.mean_shift
            y0 = dm * jnp.linalg.norm(z[0]) / jnp.maximum(jnp.linalg.norm(state.A_inv @ dm), 1e-30)
            line = jnp.stack([y0, -y0])
            y = jnp.where(state.gen > 0, y.at[:2].set(line), y)
        x = state.mean + state.sigma * y
        return jnp.where(state.inject_on, x.at[-1].set(state.inject_x), x), state

    def tell(self, state: CMAState, x: jax.Array, cost: jax.Array, params: CMAParams) -> tuple[CMAState, dict]:
        n = self.n_params
        y = (x - state.mean) / state.sigma  # (lambda, n) steps
        # injected solution (Hansen 2011): its step is limited to Mahalanobis length c_y
        c_y = math.sqrt(n) + 2 * n / (n + 2)
        y_inj = y[-1] * jnp.minimum(1.0, c_y / jnp.maximum(jnp.linalg.norm(state.A_inv @ y[-1]), 1e-30))
        y = jnp.where(state.inject_on, y.at[-1].set(y_inj), y)
        inject_on = state.inject_on & ~(jnp.min(cost[:-1]) < cost[-1])  # until a sampled one beats it
        y = y[jnp.argsort(cost)]  # best first
        yw = self.weights[: self.mu] @ y[: self.mu]
        mean = state.mean + state.sigma * yw  # c_m = 1
        # ps = (1 - cs) ps + sqrt(cs (2 - cs) mueff) A^{-1} yw
        ps = (1 - self.cs) * state.ps + math.sqrt(self.cs * (2 - self.cs) * self.mueff) * (state.A_inv @ yw)
        gen = state.gen + 1
        ps_norm = jnp.linalg.norm(ps)
        hsig = ps_norm / jnp.sqrt(1 - (1 - self.cs) ** (2 * gen)) / self.chi_n < 1.4 + 2 / (n + 1)
        pc = (1 - self.cc) * state.pc + hsig * math.sqrt(self.cc * (2 - self.cc) * self.mueff) * yw
        # active weights: w_i° = w_i n / |C^{-1/2} y_i|^2 where w_i < 0 (eq. 46)
        w = self.weights
        if self.active:
            norms2 = jnp.sum((y @ state.A_inv.T) ** 2, axis=1)
            w = jnp.where(w < 0, w * n / jnp.maximum(norms2, 1e-20), w)
        # C <- decay C + c1 pc pc^T + cmu sum_i w_i° y_i y_i^T, deferred into the buffer
        decay = 1 + self.c1 * (1 - hsig) * self.cc * (2 - self.cc) - self.c1 - self.cmu * self.weights_sum
        scale = state.scale * decay
        coefs = jnp.concatenate([jnp.asarray([self.c1], jnp.float32), self.cmu * w]) / scale
        if self.step_size == "tpa":
            # z = (#{f < f_1} - #{f < f_0}) / (lambda - 1); s <- (1 - c) s + c sign(z) |z|^(1/2)
            z_rank = (jnp.sum(cost < cost[1]) - jnp.sum(cost < cost[0])) / (self.popsize - 1)
            tpa_s = (1 - self.tpa_c) * state.tpa_s + self.tpa_c * jnp.sign(z_rank) * jnp.sqrt(jnp.abs(z_rank))
            tpa_s = jnp.where(state.gen > 0, tpa_s, state.tpa_s)  # no line samples in the first generation
            sigma = state.sigma * jnp.exp(tpa_s / self.tpa_damp)
        else:
            tpa_s = state.tpa_s
            sigma = state.sigma * jnp.exp((self.cs / self.damps) * (ps_norm / self.chi_n - 1))
        state = dataclasses.replace(
            state, mean=mean, sigma=sigma, mean_shift=mean - state.mean, tpa_s=tpa_s, inject_on=inject_on,
            ps=ps, pc=pc, scale=scale, gen=gen, evals=state.evals + x.shape[0], since=state.since + 1,
            vecs=jax.lax.dynamic_update_index_in_dim(state.vecs, jnp.concatenate([pc[None], y]), state.since, 0),
            coefs=jax.lax.dynamic_update_index_in_dim(state.coefs, coefs, state.since, 0),
        )
        due = (state.evals - state.eigen_evals >= self.lazy_gap_evals) | (state.since >= self.buffer_gens)
        state = jax.lax.cond(due, self._factorise, lambda s: s, state)
        step = state.sigma * jnp.sqrt(jnp.max(jnp.sum(state.A * state.A, axis=1)))  # sigma sqrt(max diag C_0)
        restart = step < params.restart_sigma
        state = jax.lax.cond(restart, lambda s: self._restart(s, params), lambda s: s, state)
        return state, {"sigma": state.sigma, "injecting": inject_on, "restarted": restart, "step": step}

    def _restart(self, state: CMAState, params: CMAParams) -> CMAState:
        """A fresh search from the initial mean (kept in ``inject_x``), no injection; evaluations
        keep counting."""
        fresh = self.init(None, params, x0=state.inject_x)
        return dataclasses.replace(fresh, evals=state.evals, eigen_evals=state.evals)

    def covariance(self, state: CMAState) -> jax.Array:
        """The current C (n, n): C_0 with the pending updates applied."""
        v = state.vecs.reshape(-1, self.n_params)
        return state.scale * (state.C + (v * state.coefs.reshape(-1, 1)).T @ v)

    def _factorise(self, state: CMAState) -> CMAState:
        """C = A A^T, refreshed lazily; C is symmetrised against round-off, and a factorisation that
        fails in float32 (C numerically indefinite) keeps the previous factor."""
        C = self.covariance(state)
        C = (C + C.T) / 2
        # C is exactly symmetric here, so C.T is C bit for bit (and needs no second symmetrisation);
        # handing LAPACK's column-major potrf the transpose lets XLA keep C row-major in the carry:
        # with C itself, every generation copied C to column-major and back around this cond
        # (two 387 x 387 transposes; opt-only CMA-ES generation 1.15 -> 0.86 ms CPU, bits unchanged)
        A = jax.lax.linalg.cholesky(C.T, symmetrize_input=False)
        A_inv = jax.scipy.linalg.solve_triangular(A, jnp.eye(A.shape[0], dtype=A.dtype), lower=True)
        ok = jnp.all(jnp.isfinite(A)) & jnp.all(jnp.isfinite(A_inv))
        return dataclasses.replace(
            state, C=C, A=jnp.where(ok, A, state.A), A_inv=jnp.where(ok, A_inv, state.A_inv),
            scale=jnp.ones_like(state.scale), coefs=jnp.zeros_like(state.coefs), since=jnp.zeros_like(state.since),
            eigen_evals=state.evals,
        )
