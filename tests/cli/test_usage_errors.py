"""Values click itself rejects (before a command runs) are user errors like ours: exit 2, one line."""

import subprocess
import sys

import pytest


@pytest.mark.parametrize("args, names", [
    (["evolve", "--protocol", "toy-reach", "--evals", "0", "--out", "x"], "'--evals'"),
    (["evolve", "--protocol", "toy-reach", "--sigma0", "abc", "--out", "x"], "'--sigma0'"),
    (["evolve", "--protocol", "toy-reach"], "'--out'"),
    (["evolve", "--no-such-option"], "--no-such-option"),
    (["no-such-command"], "'no-such-command'"),
])
def test_click_usage_errors_are_one_line_and_exit_2(args, names, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "neuroarm.cli", *args], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and names in lines[0], proc.stderr
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_help_still_exits_0():
    proc = subprocess.run([sys.executable, "-m", "neuroarm.cli", "evolve", "--help"], capture_output=True, text=True)
    assert proc.returncode == 0 and "--protocol" in proc.stdout
