"""The up-front memory estimate (neuroarm.experiments.memory) against XLA's own figure, and the refusal."""

import jax
import jax.numpy as jnp
import pytest

from neuroarm.errors import UserError
from neuroarm.experiments import memory
from neuroarm.experiments.config import make_config
from neuroarm.experiments.setup import build
from neuroarm.experiments.vector_search import initial_carry, make_chunk


@pytest.mark.parametrize("protocol, hidden, popsize", [  # each compiles a chunk: 8-45 s on 2 busy cores
    ("toy-reach", (8,), 200),
    pytest.param("thesis-multistep", (20,), 100, marks=pytest.mark.slow),
    pytest.param("report-obstacles", (32,), 50, marks=pytest.mark.slow)])
def test_estimate_bounds_what_xla_compiles(protocol, hidden, popsize):
    """XLA's memory analysis of the compiled generation chunk (arguments + temporaries) is at most the
    estimate, and the estimate at most 4x of it (the factors of the module docstring)."""
    s = build(make_config({"protocol": protocol, "hidden": hidden, "popsize": popsize}))
    carry = jax.tree.map(lambda x: jax.ShapeDtypeStruct(x.shape, x.dtype), initial_carry(s, 0))
    m = jax.jit(make_chunk(s, 4), static_argnums=2).lower(carry, jnp.int32(0), 2).compile().memory_analysis()
    xla = m.argument_size_in_bytes + m.temp_size_in_bytes
    est = memory.estimate_bytes(s.task, s.mlp, s.optimizer.popsize, len(s.train_targets), s.train_obstacles,
                                s.optimizer, s.opt_params)
    assert xla <= est <= 4 * xla, (xla, est)


def test_a_run_beyond_the_memory_is_refused_with_its_estimate(monkeypatch):
    monkeypatch.setattr(memory, "device_memory_bytes", lambda: (2**20, "memory of this machine"))
    with pytest.raises(UserError, match=r"population 30 x 100 targets x 10 steps of a 75-weight network \(5-8-3\) "
                                        r"needs about 0\.0 GiB \(estimate\), more than the 0\.0 GiB"):
        build(make_config({"protocol": "toy-reach", "popsize": 30}))


def test_host_memory_is_the_physical_memory_or_less():
    import os

    assert 0 < memory.host_memory_bytes() <= os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
