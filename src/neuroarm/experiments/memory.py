"""Will a run fit in memory? An estimate made before anything is allocated or compiled.

A generation of a vector search holds the optimizer's state (CMA-ES: three n x n matrices, its
pending update vectors), the population's candidates (P, n) and the rollout's batch of P x E
episodes stepped through time (the task state and the network's activations of each episode;
``lax.scan`` keeps one step alive, not the T of them). The estimate, in bytes, is

    3.5 * B_opt + 3 * 4 * P * n + P * E * (2 * B_state + 8 * A)

with ``B_opt`` the exact size of the optimizer's state (``jax.eval_shape`` of ``init``), ``n`` the
network's weights, ``B_state`` the bytes of one episode's task state (``eval_shape`` of the reset)
and ``A`` the network's activations per step (inputs + hidden + outputs, float32). Calibration:
XLA's own memory analysis of the compiled generation chunk (arguments + temporaries) and one peak
RSS. thesis-multistep with 1000 hidden units (19,007 weights, CMA-ES state 5.75 GB) peaked at
17.6 GB RSS (``/usr/bin/time -f %M neuroarm evolve --protocol thesis-multistep --hidden 1000``, stopped
after 426 s by ``timeout``: a later peak is possible);
the estimate says 20.6 GB. tests/experiments/test_memory.py checks that the estimate is at least
XLA's figure and at most 4x of it on small cases. A run whose estimate exceeds
the memory of the device it runs on (an accelerator's memory limit, else the host's physical
memory or its cgroup limit, whichever is smaller) is refused up front, naming the estimate.
"""

from __future__ import annotations

import os
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.errors import UserError
from neuroarm.evaluate.rollout import World, initial_states
from neuroarm.tasks.scene import empty_scene

OPT_FACTOR = 3.5  # the optimizer's state, its copy in the carry, tell's temporaries, the checkpoint's host copy
POP_COPIES = 3  # candidates, their transform, the sorted ones
STATE_COPIES = 2  # the step's input and output state
ACT_BYTES = 8  # float32 activations, forward value and its pre-activation


def host_memory_bytes() -> int:
    """Physical memory of this machine, or the cgroup's limit where a container has a smaller one."""
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    for limit in (Path("/sys/fs/cgroup/memory.max"), Path("/sys/fs/cgroup/memory/memory.limit_in_bytes")):
        try:
            text = limit.read_text().strip()
        except OSError:
            continue
        if text.isdigit():
            total = min(total, int(text))
    return total


def device_memory_bytes() -> tuple[int, str]:
    """(bytes, name) of the memory a run's arrays live in: the first accelerator's limit, or the host's."""
    device = jax.devices()[0]
    if device.platform != "cpu":
        stats = device.memory_stats() or {}
        if stats.get("bytes_limit"):
            return int(stats["bytes_limit"]), f"{device.device_kind} memory"
    return host_memory_bytes(), "memory of this machine"


def _nbytes(tree) -> int:
    return int(sum(np.prod(leaf.shape, dtype=np.int64) * leaf.dtype.itemsize for leaf in jax.tree.leaves(tree)))


def episode_state_bytes(task, n_obstacles_array: np.ndarray | None) -> int:
    """Bytes of one episode's :class:`ReachState` (abstract evaluation: nothing allocated)."""
    target = jax.ShapeDtypeStruct((1, 3), jnp.float32)
    obstacles = None if n_obstacles_array is None else jax.ShapeDtypeStruct((1,) + n_obstacles_array.shape[1:], jnp.float32)
    world = World(scene=empty_scene(task.scene_slots)) if task.scene_slots else None  # one episode's padded primitives
    return _nbytes(jax.eval_shape(lambda t, o: initial_states(task, t, 1, o, world=world), target, obstacles))


def estimate_bytes(task, mlp, pop: int, episodes: int, obstacles: np.ndarray | None = None,
                   optimizer=None, params=None) -> int:
    """The estimate of the module docstring, bytes: ``pop`` networks of ``mlp`` on ``episodes``
    episodes of ``task`` (``obstacles`` (E, K, 4) or None), plus a vector ``optimizer``'s state."""
    per_episode = STATE_COPIES * episode_state_bytes(task, obstacles) + ACT_BYTES * sum(mlp.sizes)
    total = POP_COPIES * 4 * pop * mlp.n_params + pop * episodes * per_episode
    if optimizer is not None and getattr(optimizer, "family", "vector") == "vector":
        total += OPT_FACTOR * _nbytes(jax.eval_shape(optimizer.init, jax.random.PRNGKey(0), params))
    return int(total)


def check_fits(task, mlp, pop: int, episodes: int, obstacles: np.ndarray | None = None,
               optimizer=None, params=None) -> int:
    """Refuse (UserError) a run whose :func:`estimate_bytes` exceeds the device's memory; returns the estimate."""
    need = estimate_bytes(task, mlp, pop, episodes, obstacles, optimizer, params)
    have, where = device_memory_bytes()
    if need > have:
        raise UserError(f"population {pop} x {episodes} targets x {task.n_steps} steps of a {mlp.n_params}-weight "
                        f"network ({'-'.join(map(str, mlp.sizes))}) needs about {need / 2**30:.1f} GiB (estimate), "
                        f"more than the {have / 2**30:.1f} GiB {where}; lower --popsize or --hidden")
    return need
