"""A hand-edited controller.json is validated as a schema: every key present with its type, every
number finite, the network's sizes those of its inputs and outputs (issue 19 part 5). Each edit
goes through `neuroarm evaluate` and must exit 2 with one line naming the key."""

import json
import shutil

import numpy as np
import pytest
from typer.testing import CliRunner

from neuroarm.cli import app
from neuroarm.errors import UserError
from neuroarm.experiments.controller_io import load_controller


def _set(path, value):
    def edit(meta):
        *parents, last = path
        node = meta
        for p in parents:
            node = node[p]
        node[last] = value
    return edit


def _drop(path):
    def edit(meta):
        *parents, last = path
        node = meta
        for p in parents:
            node = node[p]
        del node[last]
    return edit


EDITS = [  # (edit of the toy run's controller.json, what the one-line error names)
    (_set(("network", "sizes"), [6, 8, 3]), "key 'network.sizes[0]': 6"),  # toy-reach reads 5 numbers
    (_set(("network", "sizes"), [5, 8, 4]), "key 'network.sizes[-1]': 4"),  # and acts with 3
    (_set(("network", "n_params"), 76), "key 'network.n_params': 76"),
    (_set(("network", "sizes"), [5, 0, 3]), "key 'network.sizes[1]'"),
    (_drop(("network", "sizes")), "key 'network.sizes': Field required"),
    (_drop(("n_steps",)), "key 'n_steps': Field required"),
    (_drop(("arm", "tool_frame")), "key 'arm.tool_frame': Field required"),
    (_set(("n_steps",), 11), "key 'n_steps': 11"),  # disagrees with task.n_steps
    (_set(("n_steps",), "10"), "key 'n_steps'"),
    (_set(("max_delta_rad",), float("nan")), "key 'max_delta_rad': expected a finite number"),
    (_set(("arm", "a", 0), float("inf")), "key 'arm.a[0]': expected a finite number"),
    (_set(("arm", "active"), [1, 1]), "key 'arm.active'"),
    (_set(("task", "link_radius"), float("-inf")), "key 'task.link_radius'"),
    (_set(("task", "n_steps"), 12), "key 'n_steps'"),
    (_set(("inputs", 0, "block"), "tool_xyz"), "key 'inputs'"),
    (_set(("kind",), "lstm"), "key 'kind'"),
    (_set(("surprise",), 1), "key 'surprise'"),
]


@pytest.fixture(scope="module")
def cli_runner():
    return CliRunner()


@pytest.mark.parametrize("k", range(len(EDITS)))
def test_a_hand_edited_controller_json_is_refused_naming_the_key(toy_run, tmp_path, cli_runner, k):
    edit, names = EDITS[k]
    run = tmp_path / "run"
    shutil.copytree(toy_run, run)
    meta = json.loads((run / "controller.json").read_text())
    edit(meta)
    (run / "controller.json").write_text(json.dumps(meta))  # json writes NaN and Infinity, as a hand edit can
    res = cli_runner.invoke(app, ["evaluate", str(run)])
    assert res.exit_code == 2, res.output
    err = res.stderr.strip()
    assert err.count("\n") == 0 and names in err and str(run / "controller.json") in err, err


def test_the_unedited_file_and_its_npz_are_checked_against_each_other(toy_run, tmp_path):
    meta, theta = load_controller(toy_run)
    assert theta.shape == (meta["network"]["n_params"],)
    run = tmp_path / "run"
    shutil.copytree(toy_run, run)
    bad = np.array(theta)
    bad[3] = np.nan
    np.savez(run / "controller.npz", theta=bad)
    with pytest.raises(UserError, match="controller.npz: array 'theta' holds non-finite values"):
        load_controller(run)
    np.savez(run / "controller.npz", theta=theta[:-1])
    with pytest.raises(UserError, match=r"array 'theta' has shape \(74,\)"):
        load_controller(run)
