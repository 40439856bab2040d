"""The range of seeds a run accepts: 0 .. 2**32 - 1, so that no two seeds give the same run.

``jax.random.PRNGKey(seed)`` keeps only the low 32 bits of a seed while 64-bit mode is off (the
default): ``PRNGKey(2**32)`` is ``PRNGKey(0)``, and seeds beyond 2**63 - 1 overflow. NumPy's
legacy ``np.random.seed`` (Stable-Baselines3 seeds through it) refuses seeds >= 2**32. Larger
seeds are therefore refused where they enter (option or config field), never folded.
"""

from __future__ import annotations

from neuroarm.errors import UserError

MAX_SEED = 2**32 - 1


def check_seed(seed: int | None, name: str = "--seed") -> None:
    """Refuse a seed outside 0 .. :data:`MAX_SEED` in one line naming ``name`` (the option or field)."""
    if seed is not None and not 0 <= seed <= MAX_SEED:
        raise UserError(f"{name}: {seed} is outside the seed range 0..{MAX_SEED} (2**32 - 1; larger seeds would "
                        f"repeat the runs of smaller ones)")
