"""``neuroarm export ... --check``: the run's test episodes through the exported files and through
the simulator's rollout, compared (final distances within 1e-5 m, the same collision verdicts).

The episodes are the run's own test set as ``neuroarm evaluate`` draws it: targets, start poses,
spheres and changing worlds (moving targets and spheres, locked joints) of its protocol. A noisy
protocol's episodes are compared without the noise (on a robot, noise is the world's: the export
adds none), so the simulator runs that task with its noise levels at 0.

Rounding-limited episodes. The export runs the simulator's float32 operations in the simulator's
order, but XLA compiles the rollout's fused loops with fused multiply-adds, which NumPy does not
have; an episode near a singular Jacobian (damped least squares near a straight elbow) or on the
edge of a stop decision can amplify that last-bit difference past 1e-5 m. Such an episode is
one where the simulator itself moves by as much when its start pose moves by one float32 ulp: for
episodes outside 1e-5 m, the check reruns the simulator from the start poses one ulp up and one
ulp down and accepts a difference within ``ROUNDING_FACTOR`` times the simulator's own response
(a collision verdict only if a nudged run flips it too); it reports how many it accepted so.
The rule may carry at most ``MAX_ROUNDING_SHARE`` of the episodes that the simulator itself
reproduces under the nudge (its response within 1e-5 m): most of those must agree outright, so an
export that is wrong everywhere cannot hide behind it. Episodes where the simulator's own response
exceeds 1e-5 m (a chaotic controller: a random network over 40 steps among moving spheres moves its
final distance by a median 3e-5 m, up to 3.4 cm, for one ulp of the start pose) do not count
against that share, and must still agree within ``ROUNDING_FACTOR`` times their response; at least
``MIN_REPRODUCED_SHARE`` of all episodes must be ones the simulator reproduces, else the check
refuses to vouch for the export.
Measured: 5 of 1000 test episodes of a 60-evaluation ``report-obstacles-improved`` run, 8 of 100
for a random network on that protocol; none on the joint-delta protocols; for a random network on
``beyond-moving-obstacles`` 52 of 100, all within 5.8x the simulator's response, 4 of them among
the 39 episodes the simulator reproduces.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from neuroarm.errors import UserError
from neuroarm.evaluate import rollout
from neuroarm.evaluate.rollout import World
from neuroarm.experiments.evaluation import run_scenarios, with_obstacles
from neuroarm.experiments.protocols import TEST_SEED, get_protocol
from neuroarm.experiments.scene_setup import run_split
from neuroarm.export.layout import RunController, us_per_call

N_EPISODES = 1000
DISTANCE_TOLERANCE = 1e-5  # m
ROUNDING_FACTOR = 10.0  # a rounding-limited episode may differ by this many times the simulator's 1-ulp response
MAX_ROUNDING_SHARE = 0.5  # at most this share of the episodes the simulator reproduces may be rounding-limited
MIN_REPRODUCED_SHARE = 0.25  # and at least this share of all episodes must be ones it reproduces


@dataclasses.dataclass(frozen=True)
class Replay:
    """What ``--check`` compared: ``n`` episodes, the largest final-distance difference (m), the
    episodes whose collision verdicts differ, the exported controller's time per control step
    (observe + act + step, one episode, microseconds), whether noise was switched off."""

    n: int
    max_distance_error: float  # m, over the episodes within the tolerance
    collision_mismatches: int
    us_per_step: float
    noise_off: bool
    rounding_limited: int = 0  # episodes accepted by the one-ulp rule (module docstring)
    rounding_max_error: float = 0.0  # m, their largest difference
    sensitive: int = 0  # episodes the simulator itself moves by more than the tolerance (or flips) under a one-ulp
    # nudge; 0 also where no episode differed, so the nudge did not run


def replay_episodes(rc: RunController, n: int = N_EPISODES) -> dict:
    """The first ``n`` episodes of the run's test set: ``q0`` (E, J), ``target`` (E, 3), and where
    the protocol has them ``obstacles`` (E, K, 4), ``velocity`` (E, K, 3), ``path`` (E, M, 3), ``free`` (E, J),
    and in a scene run the test scenarios the run directory keeps: ``scene`` (the simulator's padded
    arrays) and ``scene_rows`` (each episode's primitives as the scenario file writes them, what the
    exported controller takes)."""
    task, meta = rc.task, rc.meta
    points, obstacles, world = run_scenarios(meta, task, None, rc.run_dir)
    protocol = get_protocol(meta["protocol"])
    starts = protocol.starts_for(points, TEST_SEED + 1, task.arm)
    n = min(n, len(points))
    q0 = np.broadcast_to(np.asarray(task.start_pose, np.float32), (len(points), task.arm.n_joints)) \
        if starts is None else np.asarray(starts, np.float32)
    out = {"q0": q0[:n], "target": np.asarray(points, np.float32)[:n],
           "obstacles": None if obstacles is None else np.asarray(obstacles, np.float32)[:n]}
    for key, field in (("velocity", "obstacle_vel"), ("path", "target_path"), ("free", "free")):
        value = None if world is None else getattr(world, field)
        out[key] = None if value is None else np.asarray(value)[:n]
    out["scene"] = out["scene_rows"] = None
    if task.scene_slots:
        split = run_split(rc.run_dir, "test", task.scene_slots)
        out["scene"] = {k: {name: a[:n] for name, a in v.items()} for k, v in split.world.scene.items()}
        out["scene_rows"] = [[o.model_dump() for o in s.obstacles] for s in split.scenarios[:n]]
    return out


def simulate(rc: RunController, episodes: dict):
    """Final distances (E,) and collision verdicts (E,) of the simulator's rollout (noise off)."""
    task = with_obstacles(dataclasses.replace(rc.task, sensor_noise=0.0, actuation_noise=0.0), episodes["obstacles"], "")
    world = None
    if any(episodes[k] is not None for k in ("velocity", "path", "free", "scene")):
        world = World(target_path=episodes["path"], obstacle_vel=episodes["velocity"], free=episodes["free"],
                      scene=episodes["scene"])
    ep = rollout(task, rc.network, rc.params, jnp.asarray(episodes["target"]), episodes["obstacles"],
                 jnp.asarray(episodes["q0"]), world)
    return np.asarray(ep.final_distance[0]), np.asarray(ep.collided[0])


def exported(policy, episodes: dict) -> dict:
    """The exported controller's episodes (its ``episode``, batched)."""
    return policy.episode(episodes["q0"], episodes["target"], episodes["obstacles"], episodes["velocity"],
                          episodes["path"], episodes["free"], **_scene_arg(episodes))


def _scene_arg(episodes: dict) -> dict:
    return {} if episodes.get("scene_rows") is None else {"scene": episodes["scene_rows"]}


def us_per_step(policy, episodes: dict) -> float:
    """Microseconds per control step of one episode: observe, act, step (:func:`~neuroarm.export.layout.us_per_call`)."""
    one = {k: None if v is None or isinstance(v, dict) else v[:1] for k, v in episodes.items()}
    state = policy.reset(one["q0"], one["target"], one["obstacles"], one["velocity"], one["path"], one["free"],
                         **_scene_arg(one))

    def control_step():
        obs = policy.kit.reach_numpy.observe(policy.task, state, policy.layout["observation"])
        return policy.step_state(state, policy.act(obs))

    return us_per_call(control_step, seconds=0.3, repeats=3)


def _nudged(rc: RunController, episodes: dict, d0: np.ndarray, hit0: np.ndarray):
    """The simulator's response to start poses one float32 ulp up and one down (the whole batch: the
    compiled rollout is reused): (response (E,) m, whether a nudge flips the collision verdict (E,))."""
    response, flips = np.zeros(len(d0)), np.zeros(len(d0), bool)
    for direction in (np.inf, -np.inf):
        d, hit = simulate(rc, {**episodes, "q0": np.nextafter(episodes["q0"], np.float32(direction))})
        response, flips = np.maximum(response, np.abs(d - d0)), flips | (hit != hit0)
    return response, flips


def replay_check(rc: RunController, policy, n: int = N_EPISODES) -> Replay:
    """Compare ``n`` test episodes; a one-line :class:`UserError` (exit 2) if they disagree."""
    episodes = replay_episodes(rc, n)
    d_sim, hit_sim = simulate(rc, episodes)
    ours = exported(policy, episodes)
    err = np.abs(np.asarray(ours["distance"], np.float64) - d_sim)
    differ = np.asarray(ours["collided"]) != hit_sim
    out = np.flatnonzero((err > DISTANCE_TOLERANCE) | differ)
    accepted, sensitive = np.zeros(len(out), bool), 0
    if len(out):
        response, flips = _nudged(rc, episodes, d_sim, hit_sim)
        accepted = (err[out] <= ROUNDING_FACTOR * response[out]) & (~differ[out] | flips[out])
        reproduced = (response <= DISTANCE_TOLERANCE) & ~flips
        sensitive = int((~reproduced).sum())
        if reproduced.sum() < MIN_REPRODUCED_SHARE * len(err):
            raise UserError(f"--check: the simulator itself reproduces only {int(reproduced.sum())} of {len(err)} test "
                            f"episodes to {DISTANCE_TOLERANCE:g} m under a one-ulp nudge of the start pose (at least "
                            f"{MIN_REPRODUCED_SHARE:.0%} needed): this controller is too chaotic for the check to vouch for "
                            f"the export")
        if (accepted & reproduced[out]).sum() > MAX_ROUNDING_SHARE * reproduced.sum():
            raise UserError(f"--check: the export disagrees with the simulator beyond {DISTANCE_TOLERANCE:g} m on "
                            f"{int(reproduced[out].sum())} of the {int(reproduced.sum())} test episodes the simulator "
                            f"reproduces under a one-ulp nudge of the start pose (at most {MAX_ROUNDING_SHARE:.0%} may)")
    bad = out[~accepted]
    if len(bad):
        raise UserError(f"--check: the export disagrees with the simulator on {len(bad)} of {len(err)} test episodes "
                        f"(final distances differ by up to {err[bad].max():.3g} m, {int(differ[bad].sum())} collision "
                        f"verdicts differ; first: episode {bad[0]})")
    within = np.delete(err, out)
    noise = bool(rc.task.sensor_noise or rc.task.actuation_noise)
    return Replay(len(err), float(within.max(initial=0.0)), int(differ.sum()), us_per_step(policy, episodes), noise,
                  len(out), float(err[out].max(initial=0.0)), sensitive)


def example_episode(rc: RunController) -> dict:
    """The worked example of an export's README: the run's first test episode."""
    return replay_episodes(rc, 1)
