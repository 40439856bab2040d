"""``neuroarm bench``: speed of our code beside a baseline measured in the same process.

Workloads:
- ``report-reach``: oscar6 joints 1-3, tool at the wrist centre, 30 steps, 168 targets,
  population 200, MLP 9-20-4, float32. Metric ``episode_steps_per_s`` = the steps the P x E
  episodes ran before each stopped / rollout time (best of ``repeats``); ``step_slots_per_s`` =
  P x E x T / the same time, stopped episodes included (the fixed-length scan computes them all).
  Baseline: a straightforward NumPy float32 loop over time, vectorised over population x targets,
  with 4x4 DH matrices; every episode must stop after the same step in both and the final
  distances agree within ``REPORT_REACH_TOL_M``, or the workload raises.
- ``thesis-multistep-100k``: the whole 100k-evaluation CMA-ES run of ``thesis-multistep``
  (seed 0), metric ``wall_s`` (compile included). Baseline: pycma driving the same jitted
  rollout, same popsize, sigma0 and start.

- ``neat-report``: 150 grown NEAT genomes on report-reach, our compilation + batched rollout
  against neat-python's ``FeedForwardNetwork.activate`` loop on the NumPy simulator.
- ``vector-env``: ``gymnasium.make_vec("neuroarm/Reach-v0", num_envs=1000)`` (the native batched
  VectorEnv) stepping random actions, metric ``env_steps_per_s``. Baseline: Gymnasium's
  ``SyncVectorEnv`` over 1000 single ``neuroarm/Reach-v0`` envs (one Python step per env).

- ``scenes``: one 30-step controller episode (with the safety filter) against one OMPL
  RRT-Connect query on the same UR5 scenarios of the shipped scenes (:mod:`neuroarm.bench_scenes`).
- ``seeds-batched``: 5 seeds of thesis-multistep at 20k evaluations batched over the host devices
  against the same seeds one after the other, per-seed results checked bit-equal (:mod:`neuroarm.bench_seeds`).

``ratio`` is always "times faster than the baseline" (higher is better).
"""

from __future__ import annotations

import dataclasses
import json
import math
import platform
import subprocess
import sys
import tempfile
import time

import jax
import jax.numpy as jnp
import neat
import numpy as np

from neuroarm._platform import usable_cores
from neuroarm.bench_generation import best_time as _best_time
from neuroarm.bench_generation import generation_breakdown
from neuroarm.bench_scenes import bench_scenes
from neuroarm.bench_seeds import bench_seeds_batched
from neuroarm.controllers.neat_net import compile_genomes, neat_config, random_genomes
from neuroarm.errors import UserError
from neuroarm.evaluate.rollout import population_evaluator, rollout
from neuroarm.experiments.config import EvolveConfig
from neuroarm.experiments.protocols import get_protocol
from neuroarm.experiments.runner import run_evolution
from neuroarm.experiments.setup import build
from neuroarm.tasks.inputs import RELATIVE_CM, RELATIVE_SCALE

# Several workloads run one per fresh interpreter. XLA fixes its host devices when jax is first
# imported, and this module imports jax, so the worker exposes them before importing it.
WORKER = ("import sys; from neuroarm._platform import configure_host_devices; configure_host_devices(); "
          "from neuroarm.bench import worker; worker(sys.argv[1:])")


def machine() -> str:
    return f"{platform.machine()} {usable_cores()} cores, {jax.device_count()} {jax.devices()[0].platform} device(s)"


def _numpy_dh_tool(arm, q: np.ndarray, lowest: bool = False):
    """Tool point by chaining 4x4 DH matrices, q (B, J) -> (B, 3) in q's float dtype; the baseline's FK.
    ``lowest``: also the lowest z (B,) of the frame origins 1..tool_frame and the tool point (what a floor
    check of segment links sees: every link but the base's)."""
    batch, f = q.shape[0], q.dtype.type
    T = np.broadcast_to(np.eye(4, dtype=f), (batch, 4, 4)).copy()
    low = np.full(batch, np.inf, f)
    for i in range(arm.tool_frame):
        th = q[:, i] + f(arm.theta_offset[i])
        c, s = np.cos(th), np.sin(th)
        ca, sa = f(math.cos(arm.alpha[i])), f(math.sin(arm.alpha[i]))
        A = np.zeros((batch, 4, 4), f)
        A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = c, -s * ca, s * sa, arm.a[i] * c
        A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = s, c * ca, -c * sa, arm.a[i] * s
        A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = sa, ca, arm.d[i]
        A[:, 3, 3] = 1
        T = T @ A
        low = np.minimum(low, T[:, 2, 3])
    tool = T[:, :3, 3] + T[:, :3, :3] @ np.asarray(arm.tool_offset, f)
    return (tool, np.minimum(low, tool[:, 2])) if lowest else tool


def _numpy_observation(task, q: np.ndarray, targets: np.ndarray, tool: np.ndarray) -> np.ndarray:
    """The baselines' observation (B, F) in the order of ``task.inputs`` (the non-obstacle blocks)."""
    rel, f = targets - tool, q.dtype.type
    blocks = {"joints": lambda: q[:, np.asarray(task.arm.active_indices)], "target_xy": lambda: targets[:, :2],
              "target_xyz": lambda: targets, "relative": lambda: rel,
              "relative_scaled": lambda: rel / f(RELATIVE_SCALE), "relative_cm": lambda: rel / f(RELATIVE_CM)}
    return np.concatenate([blocks[k]() for k in task.inputs], axis=1)


def numpy_rollout(task, mlp, theta: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Baseline rollout in NumPy float32; returns final distances (P, E)."""
    return numpy_episodes(task, mlp, theta, targets)[0]


def numpy_episodes(task, mlp, theta: np.ndarray, targets: np.ndarray, dtype=np.float32) -> tuple[np.ndarray, np.ndarray]:
    """Baseline rollout in NumPy ``dtype``; returns final distances (P, E), m, and the steps each
    episode ran before it stopped (P, E), counted as the task counts them (the step that sets the
    stop value included)."""
    P, E = theta.shape[0], targets.shape[0]
    arm, idx, f = task.arm, np.asarray(task.arm.active_indices), np.dtype(dtype).type
    layers = [(np.asarray(w, f), np.asarray(b, f)) for w, b in mlp.unflatten(theta.astype(f))]
    q = np.broadcast_to(np.asarray(task.start_pose, f), (P * E, arm.n_joints)).copy()
    tgt = np.broadcast_to(targets.astype(f), (P, E, 3)).reshape(P * E, 3)
    tool = _numpy_dh_tool(arm, q)
    done, steps = np.zeros(P * E, bool), np.zeros(P * E, np.int64)
    lo, hi = np.asarray(arm.lower, f), np.asarray(arm.upper, f)
    for _ in range(task.n_steps):
        steps += ~done
        h = _numpy_observation(task, q, tgt, tool).reshape(P, E, -1)
        for k, (w, b) in enumerate(layers):
            h = np.matmul(h, w) + b[:, None, :]
            h = np.maximum(h, 0) if k < len(layers) - 1 else 1 / (1 + np.exp(-h))
        y = h.reshape(P * E, -1)
        stop = y[:, -1] > task.stop_threshold
        move = ~done & ~stop
        q_new = q.copy()
        q_new[:, idx] += (2 * y[:, :-1] - 1) * f(task.max_delta)
        q_new = np.clip(q_new, lo, hi)
        if task.floor_z is not None:  # a move taking a link below the floor (at any checked pose) is not taken
            hit = np.zeros(P * E, bool)
            for k in range(1, task.collision_substeps + 1):
                low = _numpy_dh_tool(arm, q + (q_new - q) * f(k / task.collision_substeps), lowest=True)[1]
                hit |= low - f(task.floor_z) - f(task.link_radius if task.floor_link_radius is None else task.floor_link_radius) < 0
            stop = stop | (move & hit)
            move = move & ~hit
        q = np.where(move[:, None], q_new, q)
        tool = _numpy_dh_tool(arm, q)
        done |= stop
    return np.linalg.norm(tool - tgt, axis=1).reshape(P, E), steps.reshape(P, E)


# Largest final-distance difference the bench accepts between our float32 rollout and its float32
# baseline. Measured on report-reach (x86_64 CPU): 3.9e-6 m, both within 2.9e-6 / 1.9e-6 m of a
# float64 NumPy run; the margin covers rounding that differs between CPUs (FMA, vector width).
REPORT_REACH_TOL_M = 1e-5
NEAT_REPORT_TOL_M = 5e-5  # measured 1.8e-5 m: neat-python activates in float64, our compiled genomes in float32


def check_agreement(workload: str, d_ours, steps_ours, d_base, steps_base, tol_m: float) -> float:
    """Max |d_ours - d_base| (m) of two rollouts' final distances (P, E); RuntimeError when an
    episode ran a different number of steps or the distances differ by more than ``tol_m``."""
    differ = int((np.asarray(steps_ours) != np.asarray(steps_base)).sum())
    if differ:
        raise RuntimeError(f"{workload}: {differ} episodes stopped after a different number of steps than in the baseline")
    err = float(np.abs(np.asarray(d_ours) - np.asarray(d_base)).max())
    if not err <= tol_m:
        raise RuntimeError(f"{workload}: final distances differ from the baseline's by {err:.2e} m (tolerance {tol_m:.0e} m)")
    return err


def _step_rates(episode_steps: int, step_slots: int, t_ours: float, t_base: float) -> dict:
    """Rates of a rollout workload. ``episode_steps``: steps the episodes ran before they stopped
    (the metric); ``step_slots``: P x E x T, what the fixed-length scan computes, stopped episodes
    included (what commits before the fix reported as ``episode_steps_per_s``)."""
    return {"value": episode_steps / t_ours, "baseline_value": episode_steps / t_base, "ratio": t_base / t_ours,
            "episode_steps": episode_steps, "step_slots": step_slots, "step_slots_per_s": step_slots / t_ours,
            "baseline_step_slots_per_s": step_slots / t_base}


def bench_report_reach(repeats: int = 5) -> dict:
    proto = get_protocol("report-reach")
    # The workload is fixed (oscar6 joints 1-3, 30 steps, 168 targets, MLP 9-20-4) so that figures
    # stay comparable across commits: the protocol itself now feeds 6 inputs (joints + target - tool in 10 cm).
    task = dataclasses.replace(proto.make_task(), inputs=("joints", "target_xyz", "relative"))
    mlp = proto.make_mlp(task)
    assert mlp.sizes == (9, 20, 4), mlp.sizes
    P = 200
    targets = proto.train_targets()
    theta = np.asarray(jax.random.normal(jax.random.PRNGKey(0), (P, mlp.n_params)) * 0.5, np.float32)
    ev = population_evaluator(task, mlp, jnp.asarray(targets, jnp.float32), P)
    # timed: the program earlier commits timed (final distances only); the step counts come from a second one
    evaluate = jax.jit(lambda th: ev(th).final_distance)
    theta_j = jnp.asarray(theta)
    ep = jax.jit(ev)(theta_j)
    ours, steps_ours = np.asarray(ep.final_distance), np.asarray(ep.steps)
    base, steps_base = numpy_episodes(task, mlp, theta, targets)
    ref = numpy_episodes(task, mlp, theta, targets, np.float64)[0]
    err = check_agreement("report-reach", ours, steps_ours, base, steps_base, REPORT_REACH_TOL_M)
    t_ours = _best_time(lambda: evaluate(theta_j).block_until_ready(), repeats)
    t_base = _best_time(lambda: numpy_episodes(task, mlp, theta, targets), max(1, repeats // 2))
    return {"workload": "report-reach", "metric": "episode_steps_per_s", "baseline": "numpy-float32-loop",
            **_step_rates(int(steps_ours.sum()), steps_ours.size * task.n_steps, t_ours, t_base),
            "max_abs_diff_m": err, "tolerance_m": REPORT_REACH_TOL_M,
            "max_abs_diff_float64_m": float(np.abs(ours - ref).max()),
            "baseline_max_abs_diff_float64_m": float(np.abs(base - ref).max()), "machine": machine()}


def pycma_run(evals: int, seed: int = 0) -> tuple[float, float]:
    """pycma on the thesis-multistep rollout; returns (wall_s, best train cost)."""
    import cma  # pycma: a test extra (pip install -e '.[test]')

    setup = build(EvolveConfig(protocol="thesis-multistep", evals=evals, seed=seed))
    targets = jnp.asarray(setup.train_targets, jnp.float32)
    cost_fn = jax.jit(lambda th: rollout(setup.task, setup.mlp, th, targets).final_distance.mean(axis=1))
    t0 = time.perf_counter()
    es = cma.CMAEvolutionStrategy(np.zeros(setup.mlp.n_params), 0.1,
                                  {"popsize": 19, "seed": seed + 1, "verbose": -9, "maxfevals": evals,
                                   "tolfun": 0, "tolx": 0, "tolfunhist": 0, "tolstagnation": 10**9})
    best = math.inf
    while es.countevals < evals:
        X = es.ask()
        f = np.asarray(cost_fn(jnp.asarray(np.asarray(X), jnp.float32)), np.float64)
        best = min(best, float(f.min()))
        es.tell(X, f.tolist())
    return time.perf_counter() - t0, best


def bench_thesis_100k(repeats: int = 1) -> dict:
    del repeats  # one run each: the workload is a whole experiment
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        summary = run_evolution(EvolveConfig(protocol="thesis-multistep", evals=100_000, seed=0), tmp, progress=False)
        ours = time.perf_counter() - t0
    base, base_best = pycma_run(100_000)
    return {"workload": "thesis-multistep-100k", "metric": "wall_s", "value": ours,
            "baseline": "pycma-loop-same-simulator", "baseline_value": base, "ratio": base / ours,
            "best_train_cost_m": summary["best_train_cost"], "test_mean_distance_m": summary["test_mean_distance_m"],
            "baseline_best_train_cost_m": base_best, "machine": machine()}


def neat_genomes(n: int, n_in: int, n_out: int, mutations: int = 15, seed: int = 0):
    """``n`` neat-python genomes grown by ``mutations`` random mutations each (hidden nodes included)."""
    config = neat_config(n_in, n_out, pop_size=n, weight_init_stdev=1.0, conn_add_prob=0.6, node_add_prob=0.4)
    return config, random_genomes(config, n, mutations, seed)


def neat_python_rollout(task, genomes, config, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Baseline: neat-python's FeedForwardNetwork.activate per genome, target and step, on the
    NumPy simulator; returns final distances (P, E), m, and the steps each episode ran (P, E)."""
    arm, idx = task.arm, np.asarray(task.arm.active_indices)
    lo, hi = np.asarray(arm.lower, np.float32), np.asarray(arm.upper, np.float32)
    out, steps = np.zeros((len(genomes), len(targets))), np.zeros((len(genomes), len(targets)), np.int64)
    for p, g in enumerate(genomes):
        net = neat.nn.FeedForwardNetwork.create(g, config)
        q = np.broadcast_to(np.asarray(task.start_pose, np.float32), (len(targets), arm.n_joints)).copy()
        tool = _numpy_dh_tool(arm, q)
        done = np.zeros(len(targets), bool)
        for _ in range(task.n_steps):
            steps[p] += ~done
            obs = _numpy_observation(task, q, targets, tool)
            y = np.asarray([net.activate(list(map(float, o))) for o in obs], np.float32)
            stop = y[:, -1] > task.stop_threshold
            move = ~done & ~stop
            q_new = q.copy()
            q_new[:, idx] += np.clip((2 * y[:, :-1] - 1) * np.float32(task.max_delta), -task.max_delta, task.max_delta)
            q = np.where(move[:, None], np.clip(q_new, lo, hi), q)
            tool = _numpy_dh_tool(arm, q)
            done |= stop
        out[p] = np.linalg.norm(tool - targets, axis=1)
    return out, steps


def bench_neat_report(repeats: int = 3) -> dict:
    """Population 150 of grown NEAT genomes on the report reach task (168 targets, 30 steps):
    compile + batched rollout against neat-python's activate loop on the same genomes."""
    proto = get_protocol("report-reach")
    # fixed inputs (metres, as when the workload was introduced), so figures compare across commits.
    # With the protocol's 10 cm inputs, 2 of 6000 episodes of these grown random genomes end 1.5 cm
    # apart between the two implementations (float32 round-off flipping a bang-bang output); the
    # rest agree exactly, so the agreement check would fail on chaos, not on a bug
    task = dataclasses.replace(proto.make_task(), inputs=("joints", "relative"))
    targets = proto.train_targets().astype(np.float32)
    config, genomes = neat_genomes(150, task.obs_size, task.action_size)
    evaluators = {}

    def ours():  # genome compilation (Python) + batched rollout, as one NEAT generation needs
        net, params = compile_genomes(genomes, config)
        if net not in evaluators:
            ev = population_evaluator(task, net, jnp.asarray(targets), len(genomes))
            evaluators[net] = jax.jit(ev)
        ep = evaluators[net]({k: jnp.asarray(v) for k, v in params.items()})
        return np.asarray(ep.final_distance), np.asarray(ep.steps)

    d_ours, steps_ours = ours()
    t_ours = _best_time(ours, repeats)
    t0 = time.perf_counter()
    d_base, steps_base = neat_python_rollout(task, genomes, config, targets)
    t_base = time.perf_counter() - t0
    err = check_agreement("neat-report", d_ours, steps_ours, d_base, steps_base, NEAT_REPORT_TOL_M)
    return {"workload": "neat-report", "metric": "episode_steps_per_s", "baseline": "neat-python-activate-loop",
            **_step_rates(int(steps_ours.sum()), steps_ours.size * task.n_steps, t_ours, t_base),
            "max_abs_diff_m": err, "tolerance_m": NEAT_REPORT_TOL_M, "machine": machine()}


def _env_steps_per_s(envs, steps: int, repeats: int) -> float:
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps,) + envs.action_space.shape).astype(np.float32) * envs.single_action_space.high
    envs.reset(seed=0)

    def run():
        for a in actions:
            envs.step(a)

    return steps * envs.num_envs / _best_time(run, repeats)


def bench_vector_env(repeats: int = 3, num_envs: int = 1000, steps: int = 200, baseline_steps: int = 3) -> dict:
    """The native 1000-env VectorEnv against Gymnasium's SyncVectorEnv over single envs."""
    import gymnasium as gym

    import neuroarm.envs  # noqa: F401  (registers the environments)

    ours = _env_steps_per_s(gym.make_vec("neuroarm/Reach-v0", num_envs=num_envs), steps, repeats)
    sync = gym.vector.SyncVectorEnv([lambda: gym.make("neuroarm/Reach-v0") for _ in range(num_envs)])
    base = _env_steps_per_s(sync, baseline_steps, 1)
    return {"workload": "vector-env", "metric": "env_steps_per_s", "value": ours, "baseline": "gymnasium-SyncVectorEnv",
            "baseline_value": base, "ratio": ours / base, "num_envs": num_envs, "machine": machine()}


WORKLOADS = {"report-reach": bench_report_reach, "thesis-multistep-100k": bench_thesis_100k,
             "neat-report": bench_neat_report, "vector-env": bench_vector_env,
             "generation-breakdown": lambda repeats=3: {**generation_breakdown(min(repeats, 3)), "machine": machine()},
             "scenes": lambda repeats=3: {**bench_scenes(repeats), "machine": machine()},
             "seeds-batched": lambda repeats=1: {**bench_seeds_batched(repeats), "machine": machine()}}


def run_workloads(names: list[str], repeats: int = 5) -> list[dict]:
    """Run each workload; with several, each in a fresh process so one cannot slow the next
    (measured: the 100k run took 19.6 s after report-reach in the same process, 16 s alone)."""
    unknown = [n for n in names if n not in WORKLOADS]
    if unknown:
        raise UserError(f"--workload: unknown {unknown[0]!r}; choose from {', '.join(WORKLOADS)}")
    if len(names) == 1:
        return [WORKLOADS[names[0]](repeats)]
    results = []
    for name in names:
        proc = subprocess.run([sys.executable, "-c", WORKER, name, str(repeats)],
                              capture_output=True, text=True, check=True)
        results.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    return results


def worker(argv: list[str]) -> None:
    """One workload in this process (``WORKER``): ``argv`` = [name, repeats]; prints its result as JSON."""
    print(json.dumps(WORKLOADS[argv[0]](int(argv[1]))))
