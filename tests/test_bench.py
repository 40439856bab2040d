"""The benchmark workloads run and check themselves (JAX against the NumPy / neat-python baselines)."""

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.bench import (
    NEAT_REPORT_TOL_M,
    REPORT_REACH_TOL_M,
    bench_neat_report,
    bench_report_reach,
    bench_vector_env,
    check_agreement,
    numpy_episodes,
)
from neuroarm.evaluate.rollout import rollout
from neuroarm.experiments.protocols import get_protocol


def test_report_reach_workload_counts_episode_steps_and_agrees_with_numpy():
    r = bench_report_reach(repeats=1)
    assert r["max_abs_diff_m"] <= r["tolerance_m"] == REPORT_REACH_TOL_M
    assert r["step_slots"] == 200 * 168 * 30
    # random networks stop early: the metric counts only the steps run before each episode stopped
    assert 0 < r["episode_steps"] < r["step_slots"]
    assert r["value"] == pytest.approx(r["step_slots_per_s"] * r["episode_steps"] / r["step_slots"])
    assert r["ratio"] == pytest.approx(r["value"] / r["baseline_value"])
    # the disagreement is float32 round-off: each float32 rollout is that close to a float64 one
    assert r["max_abs_diff_float64_m"] < REPORT_REACH_TOL_M and r["baseline_max_abs_diff_float64_m"] < REPORT_REACH_TOL_M


def _stop_bias_networks():
    """report-reach's task and MLP, and three networks with zero weights but the stop output's bias:
    +10 (stop at once), -10 (never stop), 0 (sigmoid 0.5, not above the threshold: never stop)."""
    proto = get_protocol("report-reach")
    task = dataclasses.replace(proto.make_task(), inputs=("joints", "target_xyz", "relative"))
    mlp = proto.make_mlp(task)
    theta = np.zeros((3, mlp.n_params), np.float32)
    theta[:, -1] = (10.0, -10.0, 0.0)  # the last parameter is the last output's (the stop value's) bias
    return task, mlp, theta, proto.train_targets()[:4]


def test_episode_steps_count_the_step_that_stops_and_none_after():
    task, mlp, theta, targets = _stop_bias_networks()
    expected = np.repeat([[1], [task.n_steps], [task.n_steps]], len(targets), axis=1)
    _, steps_np = numpy_episodes(task, mlp, theta, targets)
    ep = rollout(task, mlp, jnp.asarray(theta), jnp.asarray(targets, jnp.float32))
    np.testing.assert_array_equal(steps_np, expected)
    np.testing.assert_array_equal(np.asarray(ep.steps), expected)


def test_agreement_check_fails_loudly_beyond_its_tolerance_or_on_a_different_stop():
    d, s = np.full((2, 3), 0.5), np.full((2, 3), 7)
    assert check_agreement("w", d, s, d + 0.9 * REPORT_REACH_TOL_M, s, REPORT_REACH_TOL_M) == pytest.approx(0.9e-5)
    with pytest.raises(RuntimeError, match="differ from the baseline's by 1.10e-05 m"):
        check_agreement("w", d, s, d + 1.1 * REPORT_REACH_TOL_M, s, REPORT_REACH_TOL_M)
    later = s.copy()
    later[1, 2] = 8
    with pytest.raises(RuntimeError, match="1 episodes stopped"):
        check_agreement("w", d, s, d, later, REPORT_REACH_TOL_M)
    with pytest.raises(RuntimeError):
        check_agreement("w", d, s, np.full((2, 3), np.nan), s, REPORT_REACH_TOL_M)


def test_neat_report_workload_counts_episode_steps_and_agrees(monkeypatch):
    """The workload on the first 30 of the 150 genomes it grows: its baseline, neat-python's activate
    loop, is Python per genome, target and step (~10 s for all 150); counting the episode steps and
    the agreement check are the same code for any number of genomes."""
    import neuroarm.bench as bench

    grown, asked = bench.neat_genomes, []

    def first_30(n, *args, **kwargs):
        asked.append(n)
        config, genomes = grown(n, *args, **kwargs)
        return config, genomes[:30]

    monkeypatch.setattr(bench, "neat_genomes", first_30)
    r = bench_neat_report(repeats=1)
    assert asked == [150]  # the workload's population
    assert r["max_abs_diff_m"] <= r["tolerance_m"] == NEAT_REPORT_TOL_M
    assert 0 < r["episode_steps"] < r["step_slots"] == 30 * 168 * 30
    assert r["value"] > 0 and r["baseline_value"] > 0


def test_vector_env_workload_runs_small():
    r = bench_vector_env(repeats=1, num_envs=8, steps=5, baseline_steps=2)
    assert r["value"] > 0 and r["baseline_value"] > 0 and r["num_envs"] == 8
