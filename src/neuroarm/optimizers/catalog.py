"""What ``neuroarm algos`` lists, without building an optimizer: every registry entry's default
population size and tunable defaults as a function of the problem size ``n`` (no JAX, no evosax).

Building the live registry means importing evosax and constructing each of its strategies
(about 10 s); this table answers in milliseconds. ``tests/optimizers/test_catalog.py`` checks it
against :func:`neuroarm.optimizers.registry.all_optimizers` at several ``n``, so a new strategy
or a changed default fails there until the table follows.
"""

from __future__ import annotations

import math
from collections.abc import Callable

FIXED_POPSIZE = {"cmaes": 19, "de": 200, "neat": 150, "pso": 100}  # thesis / report / neat-python defaults
# antithetic (mirrored) sampling: the default size 4 + 3 ln n rounded up to an even number
EVEN_POPSIZE = {"ars", "asebo", "cr_fm_nes", "guided_es", "open_es", "pgpe"}


def cr_fm_nes_h_inv(n: int) -> float:
    """CR-FM-NES's h_inv (Nomura & Ono 2022): the root of ((1 + a^2) e^(a^2/2) / 0.24) - 10 - min(n, 2000),
    by evosax's damped Newton iteration from a = 1 (the same steps, so the same float)."""
    dim = min(n, 2000)
    f = lambda a: ((1.0 + a * a) * math.exp(a * a / 2.0) / 0.24) - 10.0 - dim  # noqa: E731
    f_prime = lambda a: (1.0 / 0.24) * a * math.exp(a * a / 2.0) * (3.0 + a * a)  # noqa: E731
    h_inv = 1.0
    while abs(f(h_inv)) > 1e-10:
        h_inv = h_inv - 0.5 * (f(h_inv) / f_prime(h_inv))
    return h_inv


_STD = {"std_min": 0.0, "std_max": 1e8, "c_mean": 1.0}
_GA_META = {"std_min": 0.0, "std_max": 10.0, "std_meta": 2.0}
_AMALGAM = {"eta_avs_inc": 1 / 0.9, "eta_avs_dec": 0.9, "nis_max_gens": 50, "delta_ams": 2.0, "theta_sdr": 1.0,
            "c_mult_init": 1.0}

# name -> defaults shown (bool, int, float), in the strategy's field order; a callable takes n
DEFAULTS: dict[str, dict[str, bool | int | float | Callable[[int], float]]] = {
    "ars": {}, "asebo": {"grad_decay": 0.99}, "cma_anchored_les": {},
    "cmaes": {"init_mean": 0.0, "restart_sigma": 0.0},
    "cr_fm_nes": {"h_inv": cr_fm_nes_h_inv, "lr_mean": 1.0, "lr_move_std": 1.0},
    "de": {"elitism": False, "crossover_rate": 0.9, "differential_weight": 0.2, "differential_weight_min": 0.2,
           "differential_weight_max": 0.2},
    "des": {"lr_std": 0.1}, "diffusion_evolution": {"std_m": 1.0, "scale_factor": 1.0}, "esmc": {},
    "evosax_cma_es": _STD, "evotf_es": {"lr_mean": 1.0, "lr_std": 1.0}, "gesmr_ga": _GA_META,
    "gradientless_descent": {"radius_min": 0.001, "radius_max": 0.2, "radius_decay": 5.0},
    "guided_es": {"alpha": 0.5, "beta": 1.0}, "hill_climbing": {},
    "iamalgam_full": _AMALGAM, "iamalgam_univariate": _AMALGAM, "les": {}, "lga": {"crossover_rate": 0.0},
    "lm_ma_es": _STD, "ma_es": _STD, "mr15_ga": {"std_min": 0.0, "std_max": math.inf, "std_ratio": 0.2},
    "neat": {"weight_init_stdev": 0.0, "conn_add_prob": 0.5, "node_add_prob": 0.2},
    "open_es": {}, "pgpe": {"std_lr": 0.1, "std_max_change": 0.2},
    "pso": {"inertia_coeff": 0.4, "cognitive_coeff": 1.5, "social_coeff": 2.0},
    "rm_es": {"std_min": 0.001, "std_max": 1e8, "c_mean": 1.0, "c_c": lambda n: 2 / (n + 7), "T": 20, "q_star": 0.3},
    "samr_ga": {**_GA_META, "std_best_limit": 0.0001}, "sep_cma_es": _STD, "simple_es": {"c_std": 0.1},
    "simple_ga": {"crossover_rate": 0.0},
    "simulated_annealing": {"temperature_init": 1.0, "temperature_limit": 0.1, "temperature_decay": 0.999,
                            "boltzmann_constant": 5.0},
    "snes": {}, "xnes": {},
}
GENOME = {"neat"}  # family "genome": no sigma0 (its network grows; neuroarm.optimizers.base)


def default_popsize(name: str, n: int) -> int:
    """The population an optimizer gets at ``n`` weights when a run gives none."""
    if name in FIXED_POPSIZE:
        return FIXED_POPSIZE[name]
    size = 4 + int(3 * math.log(n))  # Optimizer.default_popsize (Hansen's 4 + 3 ln n)
    return size + size % 2 if name in EVEN_POPSIZE else size


def defaults(name: str, n: int) -> tuple[int, dict[str, bool | int | float]]:
    """``(popsize, {param: value})`` of ``name`` at ``n`` weights, as ``neuroarm algos`` shows them."""
    shown = {} if name in GENOME else {"sigma0": 0.1}
    shown.update({k: v(n) if callable(v) else v for k, v in DEFAULTS[name].items()})
    return default_popsize(name, n), shown


def algo_line(name: str, n: int) -> str:
    """One line of ``neuroarm algos``: name, default popsize, defaults (floats to 4 significant digits)."""
    popsize, shown = defaults(name, n)
    text = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in shown.items())
    return f"{name:22s} popsize={popsize:<4d} {text}"
