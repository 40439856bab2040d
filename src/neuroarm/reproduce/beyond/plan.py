"""``neuroarm reproduce beyond``: the claims both studies make for neurocontrollers and never test.

Both studies say evolved networks are worth it because they cope with changing environments, noise
and other arms. Runs under ``DIR/runs`` (``<setting>-<k>``): ``track`` (beyond-tracking), ``mobs``
(beyond-moving-obstacles), ``noisy`` / ``clean`` (beyond-noise / beyond-noise-free), ``fail``
(beyond-failures) beside ``thesis`` (thesis-multistep: the thesis-style network of its
disabled-joints experiment), ``puma`` / ``ur5`` (arm-reach on those arms). Every measurement runs
the networks and the baselines on the same scenarios through the same task step; each part's
figures are cached in ``DIR/evals/<part>.json``, so a killed reproduction redoes nothing finished.
"""

from __future__ import annotations

from neuroarm.experiments.protocols import get_protocol
from neuroarm.reproduce.spec import RunSpec, check_budget

BUDGETS = {"paper": 1.0, "quick": 0.05}
MIN_EVALS = 600
SETTINGS = {"track": ("beyond-tracking", None), "mobs": ("beyond-moving-obstacles", None),
            "noisy": ("beyond-noise", None), "clean": ("beyond-noise-free", None),
            "fail": ("beyond-failures", None), "thesis": ("thesis-multistep", None),
            "puma": ("arm-reach", "puma560"), "ur5": ("arm-reach", "ur5")}
GOAL_SCENARIO_SEED = 4040  # the two-moving-spheres scenarios of the goal (not the protocol's test set)
SENSOR_LEVELS_CM = (0.0, 0.25, 0.5, 1.0, 2.0)
ACTUATION_LEVELS_DEG = (0.0, 0.25, 0.5, 1.0, 2.0)
REACHED_M = 0.02  # "reach within 2 cm"


def plan(budget: str, runs: int = 5, scale: float = 1.0) -> list[RunSpec]:
    check_budget(BUDGETS, budget)
    f = BUDGETS[budget] * scale
    specs = []
    for k in range(runs):
        for name, (protocol, arm) in SETTINGS.items():
            evals = max(MIN_EVALS, int(get_protocol(protocol).default_evals * f))
            config = {"protocol": protocol, "algo": "cmaes", "evals": evals, "seed": k, **({"arm": arm} if arm else {})}
            specs.append(RunSpec(f"{name}-{k}", f"{protocol} {arm or ''}".strip(), config))
    return specs


def names(setting: str, runs: int) -> list[str]:
    """Run names of ``setting``: ``<setting>-<k>`` for k < ``runs``."""
    return [f"{setting}-{k}" for k in range(runs)]
