"""neuroarm.geometry against MuJoCo's mj_geomDistance and coal (issue 17 part 2).

The fast test takes 2000 random pairs per primitive kind; the slow one the issue's 100k
(``python -m neuroarm.geometry.reference --pairs 100000`` prints the same figures). Where the
references disagree with each other by more than 1e-5 m (MuJoCo's capsule-box collider returns
distmax for zero-length capsules), the dense-sampling bounds decide, and neuroarm must lie
within them.
"""

from __future__ import annotations

import numpy as np
import pytest

from neuroarm.geometry.dense import KINDS
from neuroarm.geometry.reference import TOL, dense_bounds, distances


def check(kind: str, n: int, seed: int) -> None:
    a, b, mine, refs = distances(kind, n, seed)
    agree = np.abs(refs["mujoco"] - refs["coal"]) <= TOL
    assert agree.mean() > 0.9, f"{kind}: the references agree on only {agree.mean():.1%} of pairs"
    ref = refs["coal"][agree]
    err = np.abs(mine[agree] - ref)
    assert err.max() <= TOL, f"{kind}: {int((err > TOL).sum())} distances off by more than 1e-5 m (max {err.max():.3g})"
    far = np.abs(ref) > TOL
    assert ((mine[agree] < 0) == (ref < 0))[far].all(), f"{kind}: collision verdicts disagree"
    assert 0.05 < (ref < 0).mean() < 0.95, f"{kind}: the sample should hold both separated and penetrating pairs"
    if not agree.all():
        sub = lambda x: {k: val[~agree] for k, val in x.items()}  # noqa: E731
        low, high = dense_bounds(kind, sub(a), sub(b))
        inside = (mine[~agree] >= low - TOL) & (mine[~agree] <= high + TOL)
        assert inside.all(), f"{kind}: {int((~inside).sum())} of the disputed pairs outside the dense bounds"


@pytest.mark.parametrize("kind", KINDS)
def test_agrees_with_mujoco_and_coal_on_2000_pairs(kind):
    check(kind, 2000, seed=1)


@pytest.mark.slow
@pytest.mark.parametrize("kind", KINDS)
def test_agrees_with_mujoco_and_coal_on_100k_pairs(kind):
    check(kind, 100_000, seed=0)
