"""Compiled, batched NEAT phenotypes against neat-python's own FeedForwardNetwork."""

import jax.numpy as jnp
import numpy as np
import pytest

import neat  # noqa: E402  (a core dependency: a missing install must fail, not skip)

from neuroarm.controllers.neat_net import compile_genomes, neat_config, random_genomes  # noqa: E402


@pytest.mark.parametrize("mutations", [0, 5, 25])
def test_compiled_outputs_match_neat_python(mutations):
    config = neat_config(9, 4, weight_init_stdev=1.0, conn_add_prob=0.6, node_add_prob=0.4)
    genomes = random_genomes(config, 12, mutations, seed=mutations)
    net, params = compile_genomes(genomes, config)
    rng = np.random.default_rng(0)
    x = rng.normal(size=(9, len(genomes), 7)).astype(np.float32)
    ours = np.asarray(net.apply({k: jnp.asarray(v) for k, v in params.items()}, jnp.asarray(x)))
    for p, g in enumerate(genomes):
        ref_net = neat.nn.FeedForwardNetwork.create(g, config)
        for e in range(7):
            ref = ref_net.activate(list(map(float, x[:, p, e])))
            np.testing.assert_allclose(ours[:, p, e], ref, rtol=1e-4, atol=1e-5)
    if mutations == 25:
        assert net.max_nodes > 4  # hidden nodes were added and compiled
