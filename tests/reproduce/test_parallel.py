"""Measurement jobs side by side in fresh interpreters (neuroarm.reproduce.parallel)."""

from __future__ import annotations

import time

import pytest

from neuroarm.reproduce.parallel import run_calls


def test_calls_run_side_by_side_and_do_their_work(tmp_path):
    src = tmp_path / "a.txt"
    src.write_text("part")
    t0 = time.perf_counter()
    run_calls([("time:sleep", [1.5]), ("time:sleep", [1.5]), ("shutil:copyfile", [str(src), str(tmp_path / "b.txt")])],
              workers=2)
    assert time.perf_counter() - t0 < 2.8  # one after another: at least 3.0 s
    assert (tmp_path / "b.txt").read_text() == "part"


def test_a_failing_call_raises_and_names_itself():
    with pytest.raises(RuntimeError, match="sys:exit failed"):
        run_calls([("sys:exit", [3]), ("time:sleep", [0.1])], workers=2)


def test_one_worker_calls_here(tmp_path):
    src = tmp_path / "a.txt"
    src.write_text("x")
    run_calls([("shutil:copyfile", [str(src), str(tmp_path / "c.txt")])], workers=4)  # one call: no process
    assert (tmp_path / "c.txt").read_text() == "x"
