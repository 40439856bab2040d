"""A neuroarm controller that needs nothing but NumPy (written by ``neuroarm export --format numpy``).

Files beside this one: ``weights.npz`` (W0, b0, W1, b1, ...: layer k maps its input row vector
``h`` to ``h @ Wk + bk``) and ``io.json`` (the observation and action layout, units, limits).
The network is an MLP with ReLU hidden layers and sigmoid outputs ``y`` in (0, 1); the action is
``offset + scale * y`` in the task's physical units:

- ``delta`` mode (multi-step reaching): one joint change per active joint in radians, within
  +-max_delta (add it to the joint angle, then clip to the joint limits), then the stop value in
  (0, 1): the episode ends when it exceeds ``stop_threshold`` (that step's changes are not applied).
- ``absolute`` mode (single-step): one joint angle per active joint in radians, within its limits.

Usage::

    import controller
    policy = controller.load("path/to/export")
    action = policy.act(policy.observe(joints=q, target=(0.35, 0.1, 0.0), tool=tool_xyz))
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


class Controller:
    """``act(observation (..., observation_size)) -> action (..., action_size)``, float32."""

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray]], layout: dict) -> None:
        self.layers = layers
        self.layout = layout
        self.observation_size = int(layout["observation_size"])
        self.action_size = int(layout["action_size"])
        self.stop_threshold = layout.get("stop_threshold")
        self._scale = np.asarray(layout["action_scale"], np.float32)
        self._offset = np.asarray(layout["action_offset"], np.float32)

    def act(self, observation) -> np.ndarray:
        """Action for one observation (observation_size,) or a batch (B, observation_size)."""
        h = np.asarray(observation, np.float32)
        if h.shape[-1:] != (self.observation_size,):
            raise ValueError(f"observation must end in {self.observation_size} values, got shape {h.shape}")
        last = len(self.layers) - 1
        for k, (w, b) in enumerate(self.layers):
            h = h @ w + b
            # sigmoid as 0.5 * (1 + tanh(z / 2)): the same function without exp overflow
            h = np.maximum(h, 0.0) if k < last else 0.5 * (1.0 + np.tanh(0.5 * h))
        return self._offset + self._scale * h

    def observe(self, joints=None, target=None, tool=None, target_motion=None, health=None) -> np.ndarray:
        """Assemble the observation from its blocks (``io.json`` "observation": each block is its
        ``source`` divided by ``divide_by``): ``joints`` = active joint angles (rad), ``target`` =
        (x, y, z) m, ``tool`` = tool point (x, y, z) m, ``target_motion`` = the target's displacement
        over the last step (m, default none), ``health`` = 1 per working active joint, 0 per locked
        one (default all working)."""
        sources = {
            "joints": lambda: joints,
            "target": lambda: target,
            "target_xy": lambda: np.asarray(target, np.float32)[:2],
            "target_polar": lambda: np.array([np.hypot(target[0], target[1]), np.arctan2(target[1], target[0])]),
            "tool": lambda: tool,
            "relative": lambda: np.asarray(target, np.float32) - np.asarray(tool, np.float32),
            "target_motion": lambda: np.zeros(3) if target_motion is None else np.asarray(target_motion),
            "health": lambda: np.ones(len(joints)) if health is None else health,
        }
        blocks = []
        for b in self.layout["observation"]:
            value = np.asarray(sources[b["source"]](), np.float32).reshape(-1)
            blocks.append(value if b["divide_by"] == 1.0 else value / np.float32(b["divide_by"]))
        return np.concatenate(blocks)


def load(directory: str | Path = ".") -> Controller:
    """Read ``weights.npz`` and ``io.json`` from ``directory``."""
    directory = Path(directory)
    layout = json.loads((directory / "io.json").read_text())
    with np.load(directory / "weights.npz") as data:
        n = len(layout["network"]["sizes"]) - 1
        layers = [(data[f"W{k}"].astype(np.float32), data[f"b{k}"].astype(np.float32)) for k in range(n)]
    return Controller(layers, layout)
