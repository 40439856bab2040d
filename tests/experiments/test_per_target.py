"""evaluate --out: per-target rows equal the run's own recorded test episodes; the training region;
collision kinds; refusal of an existing --out."""

import csv
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from neuroarm.cli import app
from neuroarm.experiments.per_target import COLUMNS, outside_region, per_target_rows, training_region
from neuroarm.experiments.protocols import get_protocol


def floor(r, phi_deg, z=0.0):
    phi = np.radians(phi_deg)
    return np.stack([r * np.cos(phi), r * np.sin(phi), np.full_like(r, z)], axis=-1)


def test_training_region_is_the_cylindrical_box_of_the_training_targets():
    rng = np.random.default_rng(0)
    train = floor(rng.uniform(0.25, 0.45, 500), rng.uniform(-60, 60, 500))
    train = np.concatenate([train, floor(np.array([0.25, 0.45]), np.array([-60.0, 60.0]))])  # the corners
    region = training_region(train)
    assert math.isclose(region["width"], math.radians(120), rel_tol=1e-9)
    inside = floor(np.array([0.3, 0.44, 0.26, 0.35]), np.array([0.0, 59.0, -59.0, 30.0]))
    outside = np.concatenate([floor(np.array([0.2, 0.5, 0.35, 0.35]), np.array([0.0, 0.0, 70.0, -90.0])),
                              floor(np.array([0.35]), np.array([0.0]), z=0.05)])
    assert not outside_region(region, inside).any()
    assert outside_region(region, outside).all()


def test_azimuth_arc_across_180_degrees():
    train = floor(np.full(3, 0.5), np.array([170.0, 180.0, -170.0]))  # the arc 170..190 deg, not -170..170
    region = training_region(train)
    assert math.isclose(region["width"], math.radians(20), rel_tol=1e-9)
    got = outside_region(region, floor(np.full(4, 0.5), np.array([175.0, -175.0, 0.0, 160.0])))
    assert got.tolist() == [False, False, True, True]


def test_rows_are_the_runs_recorded_test_episodes(toy_run):
    rows = per_target_rows(toy_run)
    rec = np.load(toy_run / "evaluation.npz")  # written by the run itself (rundir.write_summary)
    assert len(rows) == len(rec["test_targets"]) and set(rows[0]) == set(COLUMNS)
    np.testing.assert_allclose([[r["x"], r["y"], r["z"]] for r in rows], rec["test_targets"], atol=1e-9)
    np.testing.assert_allclose([r["final_distance_m"] for r in rows], rec["test_final_distance"], atol=1e-6)
    np.testing.assert_allclose([r["path_length_m"] for r in rows], rec["test_path_length"], atol=1e-6)
    assert [r["steps"] for r in rows] == rec["test_steps"].tolist()
    assert [r["collided"] for r in rows] == rec["test_collided"].tolist()
    # toy targets: 0.3-0.8 m, -90..90 deg, on the floor; the 10 training targets span part of that
    train = get_protocol("toy-reach").train_targets()
    r_train = np.hypot(train[:, 0], train[:, 1])
    for row in rows:
        if np.hypot(row["x"], row["y"]) > r_train.max() + 2e-3:
            assert row["outside_training_region"]


def test_training_targets_are_inside_and_collision_kinds(toy_run, tmp_path):
    train = get_protocol("toy-reach").train_targets()
    f = tmp_path / "train.csv"
    np.savetxt(f, train, delimiter=",", header="x,y,z", comments="", fmt="%.9f")
    assert not any(r["outside_training_region"] for r in per_target_rows(toy_run, f))
    # planar2 starts at (0, 90 deg): the forearm runs from (0.5, 0, 0) to (0.5, 0.4, 0); a sphere on it
    # collides before any move, one far away never does
    s = tmp_path / "spheres.csv"
    s.write_text("x,y,z,ox,oy,oz,radius\n0.6,0.3,0,0.5,0.2,0,0.05\n0.6,0.3,0,-0.8,-0.8,0,0.05\n")
    first, second = per_target_rows(toy_run, s)
    assert (first["collided"], first["collision_kind"], first["steps"]) == (True, "start_pose", 0)
    assert (second["collided"], second["collision_kind"]) == (False, "")


def test_cli_writes_the_csv_and_refuses_an_existing_out(toy_run, tmp_path):
    out = tmp_path / "results.csv"
    runner = CliRunner()
    res = runner.invoke(app, ["evaluate", str(toy_run), "--out", str(out)])
    assert res.exit_code == 0, res.output
    with out.open() as fh:
        table = list(csv.DictReader(fh))
    assert tuple(table[0]) == COLUMNS and len(table) == 100
    assert all(r["outside_training_region"] in ("0", "1") for r in table)
    res = runner.invoke(app, ["evaluate", str(toy_run), "--out", str(out)])
    assert res.exit_code == 2 and "exists; pass --overwrite" in res.output
    assert runner.invoke(app, ["evaluate", str(toy_run), "--out", str(out), "--overwrite"]).exit_code == 0


@pytest.mark.parametrize("bad", ["nodir/results.csv", "."])
def test_cli_bad_out(toy_run, tmp_path, bad):
    res = CliRunner().invoke(app, ["evaluate", str(toy_run), "--out", str(tmp_path / bad)])
    assert res.exit_code == 2 and "--out" in res.output
