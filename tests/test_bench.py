"""The benchmark workloads run and check themselves (JAX against the NumPy / neat-python baselines)."""

from neuroarm.bench import bench_neat_report, bench_report_reach


def test_report_reach_workload_runs_and_agrees_with_numpy():
    r = bench_report_reach(repeats=1)
    assert r["max_abs_diff_m"] < 1e-3 and r["value"] > 0 and r["ratio"] > 0


def test_neat_report_workload_runs():
    r = bench_neat_report(repeats=1)
    assert r["value"] > 0 and r["baseline_value"] > 0
