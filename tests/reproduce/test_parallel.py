"""Measurement jobs side by side in fresh interpreters (neuroarm.reproduce.parallel)."""

from __future__ import annotations

import json
import signal
import time

import pytest

from neuroarm import interrupts
from neuroarm.reproduce.beyond.measure import PARTS
from neuroarm.reproduce.beyond.results import measurement_calls
from neuroarm.reproduce.parallel import _resolve, run_calls


def test_calls_run_side_by_side_and_do_their_work(tmp_path):
    src = tmp_path / "a.txt"
    src.write_text("part")
    t0 = time.perf_counter()
    run_calls([("time:sleep", [2.0]), ("time:sleep", [2.0]), ("shutil:copyfile", [str(src), str(tmp_path / "b.txt")])],
              workers=2)
    assert time.perf_counter() - t0 < 3.7  # one after another: at least 4.0 s
    assert (tmp_path / "b.txt").read_text() == "part"


def test_a_failing_call_lets_the_running_ones_finish_starts_no_other_and_raises(tmp_path):
    src = tmp_path / "a.txt"
    src.write_text("x")
    t0 = time.perf_counter()
    with pytest.raises(RuntimeError, match="sys:exit failed .exit code 3"):
        run_calls([("sys:exit", [3]), ("time:sleep", [1.0]), ("shutil:copyfile", [str(src), str(tmp_path / "c.txt")])],
                  workers=2)
    assert time.perf_counter() - t0 >= 1.0  # the running sleep was waited for
    assert not (tmp_path / "c.txt").exists()  # queued behind the failure: never started


def test_a_stop_request_ends_the_workers_at_once():
    interrupts._pending.append(signal.SIGTERM)  # as the CLI's handler records a (possibly swallowed) signal
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        run_calls([("time:sleep", [30.0]), ("time:sleep", [30.0])], workers=2)
    assert time.perf_counter() - t0 < 10.0


def test_beyond_schedules_every_uncached_part_and_the_animations_and_each_target_resolves(tmp_path):
    (tmp_path / "evals").mkdir()
    (tmp_path / "evals" / "tracking.json").write_text(json.dumps({"nets": {}}))
    calls = measurement_calls(tmp_path, 5)
    parts = [args[1] for target, args in calls if target.endswith(":measure_part")]
    assert sorted(parts) == sorted(set(PARTS) - {"tracking"})
    assert sum(target.endswith(":make_animations") for target, _ in calls) == 1
    assert all(callable(_resolve(target)) for target, _ in calls)
