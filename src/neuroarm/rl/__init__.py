"""Deep-RL baselines (issue 8 part 2): Stable-Baselines3 agents trained for a wall-clock budget on
the Gymnasium environments (:mod:`neuroarm.envs`) and tested on a protocol's targets with the
metrics of ``neuroarm evaluate``.

Stable-Baselines3 and PyTorch are optional (``pip install torch==2.13.0 && pip install -e '.[rl]'``);
this package imports them only in :mod:`neuroarm.rl.sb3`, which :func:`run_rl_baseline` loads
after :func:`require_sb3` has checked they are installed.
"""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path

from neuroarm.errors import UserError
from neuroarm.experiments.claim import claim
from neuroarm.rl.config import ALGOS, RLConfig, make_rl_config
from neuroarm.rl.episodes import rl_protocol

__all__ = ["ALGOS", "INSTALL_HINT", "RLConfig", "make_rl_config", "require_sb3", "run_rl_baseline"]

# the CPU build first: a plain `pip install torch` pulls a multi-GB CUDA build
INSTALL_HINT = "pip install torch==2.13.0 && pip install -e '.[rl]'"


def require_sb3() -> None:
    """Raise a :class:`UserError` naming the install command when SB3 or PyTorch is missing.
    Looks them up without importing them (importing torch takes seconds)."""
    for name in ("stable_baselines3", "torch"):
        if importlib.util.find_spec(name) is None:
            raise UserError(f"rl-baseline needs Stable-Baselines3 and PyTorch ({name} is not installed): {INSTALL_HINT}")


def run_rl_baseline(config: RLConfig, out: str | Path, overwrite: bool = False, progress: bool = True) -> dict:
    """Train, save and test one agent (:func:`neuroarm.rl.sb3.train_and_test`). A missing install, an
    unknown protocol or an unusable ``out`` is refused before PyTorch is imported."""
    require_sb3()
    rl_protocol(config.protocol)
    with claim(out, "rl-baseline", resume=False, overwrite=overwrite) as run:  # --overwrite: swapped in once trained
        try:
            from neuroarm.rl.sb3 import train_and_test
        except ImportError as exc:  # found by require_sb3 but broken
            raise UserError(f"rl-baseline: importing Stable-Baselines3 / PyTorch failed ({exc}): {INSTALL_HINT}") from None
        return train_and_test(config, run, time.perf_counter(), progress)  # the budget starts once torch is loaded, as before
