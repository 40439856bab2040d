"""A neuroarm controller that needs nothing but NumPy (and onnxruntime for ``controller.onnx``).

Written by ``neuroarm export``. Files beside this one: ``io.json`` (observation blocks and actions
with their units, the arm's DH table, the task's settings), the network (``weights.npz``: MLP
layers ``W0, b0, ...`` or a compiled NEAT genome ``W, bias, response, act, out_onehot``; or
``controller.onnx``), and ``neuroarm_kit/``: neuroarm's own NumPy forward kinematics, Jacobian,
action adapters, sphere checks, safety filter and task step, copied from the package.

Units: metres and radians, in the arm's base frame. ``q`` is the full joint vector (J,); spheres
are (K, 4) rows x, y, z, radius. Every method also takes a batch (leading axes). A controller of a
task with a scene (io.json ``scene``) also takes ``scene=``: the episode's primitives, a list of
``{"kind": ..., parameters}`` dicts as a scenario file row's ``obstacles`` (a batch: a list of such
lists), e.g. ``[{"kind": "box", "centre": [x, y, z], "half_extents": [hx, hy, hz], "quat_wxyz": [1, 0, 0, 0]}]``.

    import controller
    policy = controller.load("path/to/export")
    obs = policy.observe(q, target, obstacles)       # what the network reads
    action = policy.act(obs)                          # in the task's units (io.json "action")
    q = policy.step(q, action, target, obstacles)     # adapter, clip, safety filter, joint limits
    result = policy.episode(q0, target, obstacles)    # a whole episode: final q, tool, distance, ...
"""

from __future__ import annotations

import importlib.util
import json
import sys
import zlib
from pathlib import Path

import numpy as np

KIT = "neuroarm_kit"


def _import_kit(directory: Path):
    """This export's ``neuroarm_kit`` package, under a name of its own (two exports can be loaded at once)."""
    init = directory / KIT / "__init__.py"
    name = f"_neuroarm_kit_{zlib.crc32(str(init.resolve()).encode()):08x}"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, init, submodule_search_locations=[str(init.parent)])
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


class Controller:
    """The exported controller: ``observe``, ``act``, ``step``, ``episode`` (module docstring)."""

    def __init__(self, directory: str | Path = ".") -> None:
        directory = Path(directory)
        self.layout = json.loads((directory / "io.json").read_text())
        self.kit = _import_kit(directory)
        self.task = self.kit.settings(self.layout)
        self.observation_size = int(self.layout["observation_size"])
        self.action_size = int(self.layout["action_size"])
        self.stop_threshold = self.layout["stop_threshold"]
        self.n_steps = int(self.layout["n_steps"])
        self.start_pose = np.asarray(self.task.start_pose, np.float32)
        self._map = [np.asarray(self.layout["action_map"][k], np.float32) for k in "abcd"]
        self._outputs = self._onnx(directory) if self.layout["format"] == "onnx" else self._numpy(directory)

    def _numpy(self, directory: Path):
        nets = self.kit.numpy_nets
        with np.load(directory / "weights.npz", allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        if self.layout["kind"] == "neat":
            return lambda x: nets.neat_outputs(arrays, x)
        layers = [(arrays[f"W{k}"], arrays[f"b{k}"]) for k in range(len(self.layout["network"]["sizes"]) - 1)]
        return lambda x: nets.mlp_outputs(layers, x)

    def _onnx(self, directory: Path):
        import onnxruntime  # the ONNX export's one dependency besides NumPy

        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = 1  # one control loop on one core: threads only add latency
        session = onnxruntime.InferenceSession(str(directory / "controller.onnx"), options,
                                               providers=["CPUExecutionProvider"])
        return lambda x: session.run(["action"], {"observation": x})[0]

    def act(self, observation) -> np.ndarray:
        """The action (..., action_size) for observations (..., observation_size), in the task's units."""
        x = np.asarray(observation, np.float32)
        if x.shape[-1:] != (self.observation_size,):
            raise ValueError(f"observation must end in {self.observation_size} values, got shape {x.shape}")
        flat = np.ascontiguousarray(x.reshape(-1, self.observation_size))
        out = self._outputs(flat)
        if self.layout["format"] != "onnx":  # the action map of io.json (the ONNX graph ends with it)
            a, b, c, d = self._map
            out = ((out * a) - b) * c + d
        return np.asarray(out, np.float32).reshape(x.shape[:-1] + (self.action_size,))

    def reset(self, q0, target, obstacles=None, velocity=None, path=None, free=None, scene=None):
        """Episodes at pose ``q0`` (..., J) (``None``: the start pose) for ``target`` (..., 3); moving
        worlds: sphere ``velocity`` (..., K, 3) m per step, a target ``path`` (..., M, 3), joints ``free``;
        ``scene``: the primitives (module docstring)."""
        q0 = self.start_pose if q0 is None else q0
        return self.kit.reach_numpy.reset(self.task, q0, target, obstacles, velocity, path, free, scene)

    def observe(self, q, target, obstacles=None, velocity=None, target_motion=None, free=None, scene=None) -> np.ndarray:
        """The observation (..., observation_size) at pose ``q`` for ``target`` among ``obstacles``
        (``target_motion``: the target's displacement over the last step, m; default 0)."""
        state = self.reset(q, target, obstacles, velocity, free=free, scene=scene)
        if target_motion is not None:
            state.path = np.stack([state.target - np.asarray(target_motion, np.float32), state.target], axis=-2)
            state.t = state.t + 1
        return self.kit.reach_numpy.observe(self.task, state, self.layout["observation"])

    def step(self, q, action, target=None, obstacles=None, scene=None) -> np.ndarray:
        """The pose after ``action`` from ``q``: the action adapter, the clip to +-max_delta, the
        safety filter, the joint limits and the collision check, as the simulator's task step
        (``target``: needed by a residual Cartesian action; a step that stops holds the pose)."""
        if target is None:
            if self.task.mode == "cartesian" and self.task.residual:
                raise ValueError("a residual Cartesian action needs the target: step(q, action, target, obstacles)")
            target = np.zeros(np.shape(q)[:-1] + (3,), np.float32)
        return self.kit.reach_numpy.step(self.task, self.reset(q, target, obstacles, scene=scene), action).q

    def step_state(self, state, action):
        """The episode state after ``action`` (moving targets and spheres, counters included)."""
        return self.kit.reach_numpy.step(self.task, state, action)

    def episode(self, q0, target, obstacles=None, velocity=None, path=None, free=None, scene=None) -> dict:
        """One episode (or a batch) of ``n_steps`` from ``q0`` (``None``: the start pose): final
        ``q`` (..., J) rad, ``tool`` (..., 3) m, ``distance`` tool-target m, ``steps``, ``collided``,
        ``stopped``, ``held`` (steps the safety filter held), ``path_length`` m; with a scene ``hit_kind``
        (io.json ``scene.collision_kinds``; 0: none)."""
        state = self.reset(q0, target, obstacles, velocity, path, free, scene)
        for _ in range(self.n_steps):
            obs = self.kit.reach_numpy.observe(self.task, state, self.layout["observation"])
            state = self.step_state(state, self.act(obs))
        return {"q": state.q, "tool": state.tool, "distance": self.kit.reach_numpy.norm(state.tool - state.target),
                "steps": state.t, "collided": state.collided, "stopped": state.stopped, "held": state.held,
                "path_length": state.path_length, **({} if state.hit_kind is None else {"hit_kind": state.hit_kind})}


def load(directory: str | Path = ".") -> Controller:
    """The controller exported to ``directory``."""
    return Controller(directory)
