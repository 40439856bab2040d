"""A run directory holding a random network, for tests that export or replay a protocol's controller."""

from types import SimpleNamespace

import numpy as np

from neuroarm.experiments.controller_io import save_controller
from neuroarm.experiments.protocols import PROTOCOLS


def random_run_dir(path, name, arm=None, scene=None):
    """A run directory at ``path`` holding a random network (N(0, 0.5^2) weights) on protocol
    ``name``'s task (on ``arm``, in ``scene`` where given: a scene protocol's); returns the task."""
    protocol = PROTOCOLS[name]
    task = protocol.make_task(arm, scene=scene)
    mlp = protocol.make_mlp(task)
    theta = np.random.default_rng(0).normal(0.0, 0.5, mlp.n_params).astype(np.float32)
    save_controller(path, SimpleNamespace(mlp=mlp, task=task, protocol=protocol, arm=task.arm), theta)
    return task
