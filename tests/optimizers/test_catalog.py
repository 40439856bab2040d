"""The static optimizer table ``neuroarm algos`` prints equals the live registry (so it cannot drift)."""

from __future__ import annotations

import dataclasses

import pytest

from neuroarm.optimizers import all_optimizers
from neuroarm.optimizers.catalog import DEFAULTS, GENOME, cr_fm_nes_h_inv, defaults


def live_defaults(cls, n: int) -> tuple[int, dict]:
    """Popsize and the bool/int/float defaults of the built optimizer (its params, then evosax's, less std_init)."""
    popsize, params = cls.defaults(n)
    flat = {f.name: getattr(params, f.name) for f in dataclasses.fields(params) if f.name != "es"}
    if hasattr(params, "es"):
        flat.update({f.name: getattr(params.es, f.name) for f in dataclasses.fields(params.es) if f.name != "std_init"})
    return popsize, {k: v for k, v in flat.items() if isinstance(v, (bool, int, float))}


def test_the_table_names_the_registry():
    live = all_optimizers()
    assert sorted(DEFAULTS) == sorted(live)
    assert GENOME == {name for name, cls in live.items() if cls.family == "genome"}


# n = 1 and 3: the smallest sizes (popsize 4, odd 7 rounded up); 387: thesis-multistep; 2500: past h_inv's cap at 2000.
# Building every evosax strategy is the cost (~10 s the first n, ~2.5 s each further n on 2 cores).
@pytest.mark.parametrize("n", [1, 3, 387, 2500])
def test_table_equals_the_built_optimizers(n):
    for name, cls in sorted(all_optimizers().items()):
        popsize, shown = live_defaults(cls, n)
        assert defaults(name, n) == (popsize, shown), name
        assert [type(v) for v in defaults(name, n)[1].values()] == [type(v) for v in shown.values()], name


def test_h_inv_is_the_root_evosax_solves():
    for n in (1, 10, 387, 2000, 5000):
        a, dim = cr_fm_nes_h_inv(n), min(n, 2000)
        assert abs((1 + a * a) * 2.718281828459045 ** (a * a / 2) / 0.24 - 10 - dim) < 1e-8
