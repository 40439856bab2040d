"""``neuroarm.load_policy(RUN)``: a trained controller for Python users (issue 18 part 3).

A :class:`Policy` is a run's controller (MLP or NEAT, rebuilt from ``controller.json`` /
``controller.npz`` by :func:`neuroarm.experiments.evaluation.controller_from_run`) with three
methods, all NumPy in and out, metres and radians:

- ``act(obs)``: the network's action for one observation (F,) or a batch (N, F), in the task's
  action units (:meth:`neuroarm.tasks.ReachTask.action_from_unit`; joint deltas: radians per
  active joint, then the stop value in (0, 1), stop above ``task.stop_threshold``);
- ``observation(q, target, scene=None)``: what the controller reads at pose ``q`` (J,) with
  ``target`` (3,), built by :func:`neuroarm.tasks.inputs.observation`, the task's own reset and
  observe;
- ``episode(q0, target, scene=None)``: one episode through the simulator's own rollout
  (:func:`neuroarm.evaluate.rollout_paths`, the same task step ``neuroarm evaluate`` runs):
  joint path, tool path, final distance, collision.

``scene``: ``None`` (the protocol's own obstacles, e.g. ``report-obstacles``' sphere between the
start tool and the target; none for a reach protocol) or spheres (K, 4) x, y, z, radius in
metres. Scene files (issue 17) are not read yet.

>>> policy = load_policy("runs/toy")  # doctest: +SKIP
>>> ep = policy.episode(None, [0.5, 0.3, 0.0])  # doctest: +SKIP
>>> ep.final_distance, ep.tools.shape  # doctest: +SKIP
(0.0123, (11, 3))
"""

from __future__ import annotations

import dataclasses
from functools import partial
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.evaluate import rollout_paths
from neuroarm.experiments.evaluation import controller_from_run, with_obstacles
from neuroarm.experiments.protocols import TEST_SEED, get_protocol
from neuroarm.tasks import inputs


@dataclasses.dataclass(frozen=True)
class Episode:
    """One episode of a policy: ``joints`` (T+1, J) rad and ``tools`` (T+1, 3) m at steps 0..T
    (T = ``steps``, the steps the episode ran), ``final_distance`` tool-target (m), ``collided``
    (ended by touching an obstacle), ``stopped`` (ended by the stop signal)."""

    joints: np.ndarray
    tools: np.ndarray
    final_distance: float
    collided: bool
    stopped: bool
    steps: int


@partial(jax.jit, static_argnums=(0, 1))
def _act(task, network, params, x: jax.Array) -> jax.Array:
    """Actions (A, N) for observations x (F, N): the rollout's forward pass (population of one)."""
    return task.action_from_unit(network.apply(params, x[:, None, :]))[:, 0, :]


class Policy:
    """A run's controller; see the module docstring. Attributes: ``task`` (the
    :class:`~neuroarm.tasks.ReachTask` it was trained on), ``network`` (an
    :class:`~neuroarm.controllers.MLP` or compiled NEAT net), ``kind`` ("mlp" or "neat"),
    ``protocol`` (its :class:`~neuroarm.experiments.protocols.Protocol`), ``meta`` (controller.json)."""

    def __init__(self, run_dir: str | Path) -> None:
        self.run_dir = Path(run_dir)
        self.meta, self.task, self.network, self.params = controller_from_run(self.run_dir)
        self.kind = self.meta.get("kind", "mlp")
        self.protocol = get_protocol(self.meta["protocol"])

    @property
    def obs_size(self) -> int:
        return self.task.obs_size

    @property
    def action_size(self) -> int:
        return self.task.action_size

    def act(self, obs) -> np.ndarray:
        """The action (A,) for one observation (F,), or (N, A) for a batch (N, F), float32."""
        x = np.asarray(obs, np.float32)
        if x.ndim not in (1, 2) or x.shape[-1] != self.obs_size:
            raise ValueError(f"obs must be ({self.obs_size},) or (N, {self.obs_size}), got {x.shape}")
        out = np.asarray(_act(self.task, self.network, self.params, jnp.asarray(np.atleast_2d(x).T)))
        return out[:, 0] if x.ndim == 1 else np.ascontiguousarray(out.T)

    def observation(self, q, target, scene=None) -> np.ndarray:
        """The observation (F,) float32 at pose ``q`` (J,) rad for ``target`` (3,) m among ``scene``'s spheres."""
        q = self._vector(q, self.task.arm.n_joints, "q")
        target = self._vector(target, 3, "target")
        spheres = self._spheres(scene, target, q)
        task = with_obstacles(self.task, None if spheres is None else spheres[None], "scene")
        obstacles = None if spheres is None else jnp.asarray(spheres)
        return np.asarray(inputs.observation(task, q, target, obstacles), np.float32)

    def episode(self, q0, target, scene=None) -> Episode:
        """Run one episode from ``q0`` (J,) rad (``None``: the task's start pose) to ``target`` (3,) m
        among ``scene``'s spheres, for the task's ``n_steps`` or until it stops, reaches a collision.
        A changing-world protocol's world is drawn for this target as its test set's are; a noisy
        one uses the test set's noise key."""
        target = self._vector(target, 3, "target")
        q = None if q0 is None else self._vector(q0, self.task.arm.n_joints, "q0")
        start = self.task.start_pose if q is None else tuple(q)
        points = target[None].astype(np.float32)
        obstacles, world = self.protocol.world_for(points, TEST_SEED + 2, self.task.arm, start)
        spheres = self._spheres(scene, target, np.asarray(start))
        if spheres is not None and world is not None and world.obstacle_vel is not None:
            raise ValueError(f"scene: protocol {self.protocol.name!r} moves its own spheres; pass scene=None")
        if spheres is not None:
            obstacles = spheres[None]
        task = with_obstacles(self.task, obstacles, "scene")
        starts = None if q is None else q[None].astype(np.float32)
        ep, tools, qs = rollout_paths(task, self.network, self.params, jnp.asarray(points), obstacles, starts, world,
                                      self.protocol.noise_key("test"))
        steps = int(np.asarray(ep.steps)[0, 0])
        return Episode(joints=np.asarray(qs)[: steps + 1, 0, 0], tools=np.asarray(tools)[: steps + 1, 0, 0],
                       final_distance=float(np.asarray(ep.final_distance)[0, 0]),
                       collided=bool(np.asarray(ep.collided)[0, 0]), stopped=bool(np.asarray(ep.stopped)[0, 0]),
                       steps=steps)

    def _spheres(self, scene, target: np.ndarray, start: np.ndarray) -> np.ndarray | None:
        """``scene`` as spheres (K, 4) m, or the protocol's own for this target (``None``: none)."""
        if scene is None:
            if not self.task.n_obstacles:
                return None
            return np.asarray(self.protocol.obstacles_for(target[None], self.task.arm, tuple(start))[0], np.float32)
        if isinstance(scene, (str, Path)):
            raise ValueError(f"scene {str(scene)!r}: scene files are not read yet; pass spheres (K, 4) x, y, z, "
                             "radius in metres, or None")
        spheres = np.asarray(scene, np.float64)
        if spheres.ndim != 2 or spheres.shape[1] != 4 or not np.isfinite(spheres).all() or (spheres[:, 3] <= 0).any():
            raise ValueError(f"scene must be spheres (K, 4): finite x, y, z and radius > 0, metres; got shape "
                             f"{spheres.shape}")
        return spheres.astype(np.float32)

    @staticmethod
    def _vector(value, n: int, name: str) -> np.ndarray:
        arr = np.asarray(value, np.float64)
        if arr.shape != (n,) or not np.isfinite(arr).all():
            raise ValueError(f"{name} must be {n} finite numbers, got shape {arr.shape}")
        return arr


def load_policy(run_dir: str | Path) -> Policy:
    """The controller of a finished run directory (``controller.json`` + ``controller.npz``) as a
    :class:`Policy`; a missing or malformed file is a :class:`~neuroarm.errors.UserError` naming it."""
    return Policy(run_dir)
