"""The benchmark workloads run and check themselves (JAX against the NumPy / neat-python baselines)."""

from neuroarm.bench import bench_neat_report, bench_report_reach, bench_vector_env


def test_report_reach_workload_runs_and_agrees_with_numpy():
    r = bench_report_reach(repeats=1)
    assert r["max_abs_diff_m"] < 1e-3 and r["value"] > 0 and r["ratio"] > 0


def test_neat_report_workload_runs():
    r = bench_neat_report(repeats=1)
    assert r["value"] > 0 and r["baseline_value"] > 0


def test_vector_env_workload_runs_small():
    r = bench_vector_env(repeats=1, num_envs=8, steps=5, baseline_steps=2)
    assert r["value"] > 0 and r["baseline_value"] > 0 and r["num_envs"] == 8
