"""Deep-RL baselines (issue 8 part 2): Stable-Baselines3 agents trained for a wall-clock budget on
the Gymnasium environments (:mod:`neuroarm.envs`) and tested on a protocol's targets with the
metrics of ``neuroarm evaluate``.

Stable-Baselines3 and PyTorch are optional (``pip install torch==2.13.0 && pip install -e '.[rl]'``);
this package imports them only in :mod:`neuroarm.rl.sb3`, which :func:`run_rl_baseline` loads
after :func:`require_sb3` has checked they are installed.
"""

from __future__ import annotations

from pathlib import Path

from neuroarm.errors import UserError
from neuroarm.rl.config import ALGOS, RLConfig, make_rl_config

__all__ = ["ALGOS", "INSTALL_HINT", "RLConfig", "make_rl_config", "require_sb3", "run_rl_baseline"]

# the CPU build first: a plain `pip install torch` pulls a multi-GB CUDA build
INSTALL_HINT = "pip install torch==2.13.0 && pip install -e '.[rl]'"


def require_sb3() -> None:
    """Raise a :class:`UserError` naming the install command when SB3 or PyTorch is missing."""
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError as exc:
        raise UserError(f"rl-baseline needs Stable-Baselines3 and PyTorch ({exc.name or exc} is not installed): "
                        f"{INSTALL_HINT}") from None


def run_rl_baseline(config: RLConfig, out: str | Path, overwrite: bool = False, progress: bool = True) -> dict:
    """Train, save and test one agent (:func:`neuroarm.rl.sb3.run_rl_baseline`)."""
    require_sb3()
    from neuroarm.rl.sb3 import run_rl_baseline as run

    return run(config, out, overwrite=overwrite, progress=progress)
