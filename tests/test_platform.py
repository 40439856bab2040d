"""Process-level settings: how many cores a process may use."""

import os

import pytest

from neuroarm._platform import cpu_quota, usable_cores


def _cgroup(tmp_path, files):
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    return str(tmp_path)


@pytest.mark.parametrize("files, quota", [
    ({"cpu.max": "200000 100000\n"}, 2.0),
    ({"cpu.max": "150000 100000\n"}, 1.5),
    ({"cpu.max": "max 100000\n"}, None),
    ({"cpu/cpu.cfs_quota_us": "50000\n", "cpu/cpu.cfs_period_us": "100000\n"}, 0.5),
    ({"cpu/cpu.cfs_quota_us": "-1\n", "cpu/cpu.cfs_period_us": "100000\n"}, None),
    ({"cpu.max": "garbage"}, None),
    ({}, None),
])
def test_cpu_quota_reads_cgroup_v2_and_v1(tmp_path, files, quota):
    assert cpu_quota(_cgroup(tmp_path, files)) == quota


def test_usable_cores_is_the_affinity_capped_by_the_quota_rounded_up(tmp_path):
    cores = len(os.sched_getaffinity(0))
    assert usable_cores(_cgroup(tmp_path / "none", {})) == cores
    assert usable_cores(_cgroup(tmp_path / "half", {"cpu.max": "50000 100000"})) == 1
    assert usable_cores(_cgroup(tmp_path / "wide", {"cpu.max": f"{(cores + 8) * 100000} 100000"})) == cores
    if cores >= 2:
        assert usable_cores(_cgroup(tmp_path / "one-and-a-bit", {"cpu.max": "120000 100000"})) == 2
