"""NEAT phenotypes compiled to padded arrays and evaluated batched (report §2.1; Stanley &
Miikkulainen 2002). Genomes are neat-python 2.x genomes; their networks are *not* run with
neat-python's per-node Python loop.

Compilation: neat-python's own ``FeedForwardNetwork.create`` gives each genome's nodes in
topological order with their incoming links. Node ``e`` of that order gets value slot
``n_in + e`` (slots ``0..n_in-1`` are the inputs, the last slot is a constant 0 for unused
links and unreachable outputs). Per genome we store, padded to ``max_nodes`` x ``max_links``:
each node's incoming weights as a dense row over all value slots (zero where there is no link),
its bias, response and activation, and the slot of each output. Evaluation runs the nodes in
order, unrolled, each as fused multiply-adds over (population, episodes) arrays of the slots
before it, so it sits in the same jitted rollout as the MLP. Measured on 150 genomes x 168
targets x 30 steps: gathering link sources took 0.8 s, a dense row over a value buffer updated
in place 0.13 s (the buffer is copied per node), the unrolled form below ~0.03 s.
"""

from __future__ import annotations

import dataclasses
import random
import tempfile
from pathlib import Path

import jax
import jax.numpy as jnp
import neat
import numpy as np
from neat.innovation import InnovationTracker

# neat-python's activations (neat/activations.py), with its clamping and gains
ACTIVATIONS = ("identity", "sigmoid", "tanh", "relu")

_CONFIG_TEMPLATE = """
[NEAT]
fitness_criterion     = max
fitness_threshold     = 1e9
pop_size              = {pop_size}
reset_on_extinction   = True
no_fitness_termination = True

[DefaultGenome]
num_inputs            = {n_in}
num_outputs           = {n_out}
num_hidden            = 0
feed_forward          = True
initial_connection    = full_direct
activation_default    = sigmoid
activation_mutate_rate = 0.0
activation_options    = sigmoid
aggregation_default   = sum
aggregation_mutate_rate = 0.0
aggregation_options   = sum
bias_init_mean        = 0.0
bias_init_stdev       = 0.0
bias_init_type        = gaussian
bias_max_value        = 30.0
bias_min_value        = -30.0
bias_mutate_power     = 0.5
bias_mutate_rate      = 0.7
bias_replace_rate     = 0.1
response_init_mean    = 1.0
response_init_stdev   = 0.0
response_init_type    = gaussian
response_max_value    = 30.0
response_min_value    = -30.0
response_mutate_power = 0.0
response_mutate_rate  = 0.0
response_replace_rate = 0.0
weight_init_mean      = 0.0
weight_init_stdev     = {weight_init_stdev}
weight_init_type      = gaussian
weight_max_value      = 30
weight_min_value      = -30
weight_mutate_power   = 0.5
weight_mutate_rate    = 0.8
weight_replace_rate   = 0.1
enabled_default       = True
enabled_mutate_rate   = 0.01
enabled_rate_to_true_add = 0.0
enabled_rate_to_false_add = 0.0
conn_add_prob         = {conn_add_prob}
conn_delete_prob      = 0.2
node_add_prob         = {node_add_prob}
node_delete_prob      = 0.1
single_structural_mutation = False
structural_mutation_surer = default
compatibility_disjoint_coefficient = 1.0
compatibility_weight_coefficient   = 0.5

[DefaultSpeciesSet]
compatibility_threshold = 3.0

[DefaultStagnation]
species_fitness_func = max
max_stagnation       = 20
species_elitism      = 2

[DefaultReproduction]
elitism            = 2
survival_threshold = 0.2
min_species_size   = 2
"""


def neat_config(n_in: int, n_out: int, pop_size: int = 150, weight_init_stdev: float = 0.0,
                conn_add_prob: float = 0.5, node_add_prob: float = 0.2):
    """A neat-python ``Config`` for a feed-forward net with a minimal start (inputs wired to
    outputs, weights N(0, weight_init_stdev^2); the report starts from zero weights).

    neat-python reads its settings from an INI file only; this writes one from typed arguments.
    """
    text = _CONFIG_TEMPLATE.format(n_in=n_in, n_out=n_out, pop_size=pop_size, weight_init_stdev=weight_init_stdev,
                                   conn_add_prob=conn_add_prob, node_add_prob=node_add_prob)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "neat.ini"
        path.write_text(text)
        config = neat.Config(neat.DefaultGenome, neat.DefaultReproduction, neat.DefaultSpeciesSet,
                             neat.DefaultStagnation, str(path))
    # innovation numbers: neat-python's reproduction installs its tracker; genomes made outside
    # a Population (tests, benchmarks) need one too
    config.genome_config.innovation_tracker = InnovationTracker()
    return config


def random_genomes(config, n: int, mutations: int, seed: int) -> list:
    """``n`` genomes from the minimal start, each grown by ``mutations`` random mutations
    (hidden nodes and connections included): test and benchmark populations."""
    random.seed(seed)  # neat-python draws from the global random module
    genomes = []
    for key in range(n):
        g = config.genome_type(key)
        g.configure_new(config.genome_config)
        for _ in range(mutations):
            g.mutate(config.genome_config)
        genomes.append(g)
    return genomes


@dataclasses.dataclass(frozen=True)
class NeatNet:
    """Shape of a compiled population: a static argument of the jitted rollout."""

    n_in: int
    n_out: int
    max_nodes: int
    activations: tuple[str, ...] = ("sigmoid",)  # those present in the population (static)

    @property
    def zero_slot(self) -> int:
        """Number of real value slots (inputs + nodes); also the index meaning "no slot"."""
        return self.n_in + self.max_nodes

    def apply(self, params: dict, x: jax.Array) -> jax.Array:
        """Outputs of every genome: x (n_in, P, E) features first -> (n_out, P, E)."""
        funcs = {
            "identity": lambda z: z,
            "sigmoid": lambda z: jax.nn.sigmoid(jnp.clip(5.0 * z, -60.0, 60.0)),
            "tanh": lambda z: jnp.tanh(jnp.clip(2.5 * z, -60.0, 60.0)),
            "relu": lambda z: jnp.maximum(z, 0.0),
        }
        W = params["W"]
        vals = [x[i] for i in range(self.n_in)]  # one (P, E) array per value slot
        for e in range(self.max_nodes):  # topological order: node e reads only slots < n_in + e
            s = sum(W[:, e, j, None] * v for j, v in enumerate(vals))
            z = params["bias"][:, e, None] + params["response"][:, e, None] * s
            if len(self.activations) == 1:
                out = funcs[self.activations[0]](z)
            else:
                act = params["act"][:, e, None]
                out = jnp.select([act == ACTIVATIONS.index(a) for a in self.activations],
                                 [funcs[a](z) for a in self.activations])
            # materialise each node once: left to itself XLA fuses (recomputes) a node into every
            # later node that reads it
            vals.append(jax.lax.optimization_barrier(out))
        onehot = params["out_onehot"]  # (P, n_out, S): which slot each output reads (none: zeros)
        return jnp.stack([sum(onehot[:, o, j, None] * v for j, v in enumerate(vals)) for o in range(self.n_out)])


def compile_genomes(genomes: list, config, max_nodes: int | None = None) -> tuple[NeatNet, dict[str, np.ndarray]]:
    """Padded arrays for ``genomes`` (neat-python genomes sharing ``config``).

    ``max_nodes`` defaults to the largest genome's; pass a larger fixed size to keep one
    compiled rollout across generations (rounded up to a multiple of 8).
    """
    gc = config.genome_config
    n_in, n_out = len(gc.input_keys), len(gc.output_keys)
    nets = [neat.nn.FeedForwardNetwork.create(g, config) for g in genomes]
    need_nodes = max((len(net.node_evals) for net in nets), default=1)
    max_nodes = _round_up(max(need_nodes, max_nodes or 0))
    used = sorted({fn.__name__.replace("_activation", "") for net in nets for _, fn, *_ in net.node_evals} or {"sigmoid"},
                  key=ACTIVATIONS.index)
    unknown = [a for a in used if a not in ACTIVATIONS]
    if unknown:
        raise ValueError(f"activation(s) {unknown} not supported by the compiled phenotype; use {ACTIVATIONS}")
    net_shape = NeatNet(n_in, n_out, max_nodes, tuple(used))
    P = len(genomes)
    W = np.zeros((P, max_nodes, net_shape.zero_slot + 1), np.float32)
    bias = np.zeros((P, max_nodes), np.float32)
    response = np.ones((P, max_nodes), np.float32)
    act = np.zeros((P, max_nodes), np.int32)
    out_slot = np.full((P, n_out), net_shape.zero_slot, np.int32)
    for p, net in enumerate(nets):
        slot = {k: i for i, k in enumerate(gc.input_keys)}
        for e, (key, act_fn, agg_fn, b, resp, links) in enumerate(net.node_evals):
            if agg_fn.__name__ not in ("sum_aggregation", "sum"):
                raise ValueError(f"aggregation {agg_fn.__name__!r} not supported by the compiled phenotype; use sum")
            slot[key] = n_in + e
            bias[p, e], response[p, e] = b, resp
            act[p, e] = ACTIVATIONS.index(act_fn.__name__.replace("_activation", ""))
            for i, w in links:
                W[p, e, slot[i]] += w
        for o, key in enumerate(gc.output_keys):
            out_slot[p, o] = slot.get(key, net_shape.zero_slot)
    out_onehot = np.zeros((P, n_out, net_shape.zero_slot), np.float32)
    for p in range(P):
        for o in range(n_out):
            if out_slot[p, o] < net_shape.zero_slot:
                out_onehot[p, o, out_slot[p, o]] = 1.0
    return net_shape, {"W": W[:, :, : net_shape.zero_slot], "bias": bias, "response": response, "act": act,
                       "out_onehot": out_onehot}


def _round_up(n: int, k: int = 8) -> int:
    return max(k, -(-n // k) * k)
