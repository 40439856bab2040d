"""Assemble task + controller + targets + optimizer from a config (the runner's inputs)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from neuroarm.arms import Arm, get_arm
from neuroarm.controllers import MLP
from neuroarm.errors import UserError
from neuroarm.experiments.config import EvolveConfig
from neuroarm.experiments.protocols import Protocol, get_protocol
from neuroarm.optimizers import Optimizer, get_optimizer
from neuroarm.tasks import ReachTask, read_targets_csv

THESIS_POPSIZE = {"cmaes": 19}


@dataclasses.dataclass(frozen=True)
class Setup:
    protocol: Protocol
    arm: Arm
    task: ReachTask
    mlp: MLP
    train_targets: np.ndarray
    test_targets: np.ndarray
    optimizer: Optimizer
    opt_params: object


def check_reachable(arm: Arm, targets: np.ndarray, source: str) -> None:
    """Reject targets farther from the base than the arm's total link length (row numbers 1-based, header excluded)."""
    reach = arm.reach()
    dist = np.linalg.norm(targets, axis=1)
    bad = np.nonzero(dist > reach)[0]
    if bad.size:
        i = int(bad[0])
        x, y, z = targets[i]
        raise UserError(f"{source}: row {i + 2}: target ({x:.3f}, {y:.3f}, {z:.3f}) m is {dist[i]:.3f} m from the base, "
                        f"outside the reach of arm {arm.name!r} ({reach:.3f} m)")


def load_targets(path: str | Path, arm: Arm) -> np.ndarray:
    targets = read_targets_csv(path)
    check_reachable(arm, targets, str(path))
    return targets


def build(config: EvolveConfig) -> Setup:
    protocol = get_protocol(config.protocol)
    arm = get_arm(config.arm) if config.arm else get_arm(protocol.arm)
    if config.arm and arm.n_joints != get_arm(protocol.arm).n_joints and protocol.start is not None:
        protocol = dataclasses.replace(protocol, start=arm.fixed)
    task = protocol.make_task(arm)
    mlp = protocol.make_mlp(task, config.hidden)
    train = load_targets(config.train_targets, arm) if config.train_targets else protocol.train_targets()
    test = load_targets(config.test_targets, arm) if config.test_targets else protocol.test_targets()
    cls = get_optimizer(config.algo)
    optimizer = cls(mlp.n_params, config.popsize or THESIS_POPSIZE.get(config.algo))
    params = optimizer.default_params()
    if hasattr(params, "sigma0"):
        params = dataclasses.replace(params, sigma0=config.sigma0)
    return Setup(protocol, arm, task, mlp, train, test, optimizer, params)
