"""neuroarm compare: one convergence figure with a line per run, one table of their summaries; the
run report's configuration section."""

import csv
import json
import shutil

import matplotlib.image
import numpy as np
import pytest
from typer.testing import CliRunner

from neuroarm.cli import app
from neuroarm.viz.compare import COLUMNS, plot_runs, read_run, run_names


@pytest.fixture(scope="module")
def second_run(toy_run, tmp_path_factory):
    """A copy of the real toy run relabelled as seed 1 with a different curve (compare reads only
    the files; a second training run would cost a minute on two cores)."""
    out = tmp_path_factory.mktemp("cmp") / "run"
    shutil.copytree(toy_run, out)
    summary = json.loads((out / "summary.json").read_text())
    (out / "summary.json").write_text(json.dumps({**summary, "seed": 1, "best_train_cost": summary["best_train_cost"] / 2}))
    lines = [json.loads(x) for x in (out / "metrics.jsonl").read_text().splitlines()]
    (out / "metrics.jsonl").write_text("".join(json.dumps({**ln, "best_so_far": ln["best_so_far"] / 2}) + "\n" for ln in lines))
    return out


def test_compare_writes_one_figure_and_one_table(toy_run, second_run, tmp_path):
    out = tmp_path / "cmp"
    res = CliRunner().invoke(app, ["compare", str(toy_run), str(second_run), "--out", str(out)])
    assert res.exit_code == 0, res.output
    with (out / "compare.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == COLUMNS and len(rows) == 2
    for row, run in zip(rows, (toy_run, second_run)):
        s = json.loads((run / "summary.json").read_text())
        assert (row["protocol"], row["algo"], int(row["seed"]), int(row["evals"])) == ("toy-reach", "cmaes", s["seed"], s["evals"])
        assert float(row["test_mean_distance_cm"]) == pytest.approx(s["test"]["mean_distance_m"] * 100, abs=1e-3)
        assert float(row["best_train_cost"]) == pytest.approx(s["best_train_cost"], rel=1e-12)
    md = (out / "compare.md").read_text()
    assert md.count("| toy-reach | cmaes |") == 2 and "![convergence](convergence.png)" in md
    image = matplotlib.image.imread(out / "convergence.png")
    assert image.ndim == 3 and image.shape[0] > 100 and np.ptp(image) > 0
    # a second compare into the same directory needs --overwrite (exit 2, one line)
    res = CliRunner().invoke(app, ["compare", str(toy_run), "--out", str(out)])
    assert res.exit_code == 2 and "exists; pass --overwrite" in res.output


def test_one_line_per_run_on_the_figure(toy_run, second_run, tmp_path):
    runs = [read_run(toy_run), read_run(second_run)]
    labels = plot_runs(["a", "b"], runs, tmp_path / "c.png")
    assert labels == ["a (toy-reach, cmaes, seed 0)", "b (toy-reach, cmaes, seed 1)"]
    assert run_names([toy_run, second_run]) == [str(toy_run), str(second_run)]  # both are called "run"
    assert run_names([tmp_path / "x", tmp_path / "y"]) == ["x", "y"]


@pytest.mark.parametrize("make, match", [
    (lambda d: None, "no such run directory"),
    (lambda d: d.mkdir(), "no summary.json"),
])
def test_compare_refuses_what_is_not_a_run(tmp_path, make, match):
    d = tmp_path / "notarun"
    make(d)
    res = CliRunner().invoke(app, ["compare", str(d), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and match in res.output and not (tmp_path / "o").exists()
