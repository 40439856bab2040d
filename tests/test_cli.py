"""CLI smoke tests on tiny budgets: outputs, files, exit codes and one-line errors."""

import json
import stat
import subprocess
import sys

import numpy as np
import pytest
from cli_probe import run_in_process
from random_runs import random_run_dir


def cli(*args, check_code=0, fresh=False):
    """``neuroarm ARGS`` in this process, or with ``fresh`` in a new interpreter (what a user's shell
    shows: import-time warnings included)."""
    if fresh:
        proc = subprocess.run([sys.executable, "-m", "neuroarm.cli", *map(str, args)], capture_output=True, text=True)
    else:
        proc = run_in_process(*args)
    assert proc.returncode == check_code, (proc.returncode, proc.stdout, proc.stderr)
    return proc


@pytest.fixture(scope="module")
def toy_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "run"
    proc = cli("evolve", "--protocol", "toy-reach", "--evals", "1500", "--popsize", "10", "--sigma0", "0.5",
               "--out", out, "--no-progress")
    assert "test mean distance" in proc.stdout
    return out


def test_arms_lists_presets():
    out = cli("arms").stdout
    for name in ("oscar6", "thesis6", "planar2"):
        assert name in out


def test_targets_writes_csv(tmp_path):
    f = tmp_path / "test.csv"
    cli("targets", "--protocol", "thesis", "--n", "1000", "--seed", "7", "--out", f)
    lines = f.read_text().splitlines()
    assert lines[0] == "x,y,z" and len(lines) == 1001
    p = np.loadtxt(f, delimiter=",", skiprows=1)
    r, phi = np.hypot(p[:, 0], p[:, 1]), np.degrees(np.arctan2(p[:, 1], p[:, 0]))
    # the thesis floor sector: 25-45 cm, +-60 deg, z = 0 (CSV rounding 1e-6 m)
    assert (r > 0.25 - 2e-6).all() and (r < 0.45 + 2e-6).all() and (np.abs(phi) < 60 + 1e-3).all() and (p[:, 2] == 0).all()
    assert r.min() < 0.26 and r.max() > 0.44 and phi.min() < -55 and phi.max() > 55  # the whole sector, not a corner
    g = tmp_path / "report.csv"
    assert cli("targets", "--protocol", "report", "--n", "5", "--out", g).stdout.startswith("wrote 5 targets")
    assert g.read_text().splitlines()[0] == "x,y,z" and len(g.read_text().splitlines()) == 6


def test_targets_refuses_to_replace_a_file_without_overwrite(tmp_path):
    f = tmp_path / "mine.csv"
    f.write_text("keep me\n")
    proc = cli("targets", "--protocol", "toy", "--n", "5", "--out", f, check_code=2)
    assert f"{f}: exists; pass --overwrite" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert f.read_text() == "keep me\n"
    cli("targets", "--protocol", "toy", "--n", "5", "--out", f, "--overwrite")
    assert f.read_text().startswith("x,y,z")


def test_targets_of_arm_reach_are_in_the_reach_of_the_chosen_arm(tmp_path):
    f = tmp_path / "ur5.csv"
    cli("targets", "--protocol", "arm-reach", "--n", "50", "--out", f)
    p = np.loadtxt(f, delimiter=",", skiprows=1)
    # no farther from the base than the sum of the UR5's DH link lengths (0.089 + 0.425 + 0.392 + 0.109 + 0.095 + 0.082 m)
    assert p.shape == (50, 3) and np.linalg.norm(p, axis=1).max() <= 1.1925
    cli("targets", "--protocol", "arm-reach", "--arm", "planar2", "--n", "50", "--out", f, "--overwrite")
    p = np.loadtxt(f, delimiter=",", skiprows=1)
    assert (p[:, 2] == 0).all() and np.linalg.norm(p, axis=1).max() <= 0.9 + 1e-6  # links of 0.5 + 0.4 m
    proc = cli("targets", "--protocol", "thesis", "--arm", "ur5", "--out", f, check_code=2)
    assert "--arm: only for" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_targets_of_a_moving_sphere_protocol_are_evaluated_with_its_three_spheres(tmp_path):
    f = tmp_path / "moving.csv"
    out = cli("targets", "--protocol", "beyond-moving-obstacles", "--n", "6", "--out", f).stdout
    assert "evaluate` draws its moving-spheres world" in out
    assert f.read_text().splitlines()[0] == "x,y,z"  # no static sphere: evaluate draws the world's three
    run = tmp_path / "moving-run"
    random_run_dir(run, "beyond-moving-obstacles")  # what evaluate reads of a run; evolving it cost 40 s of compiling
    m = json.loads(cli("evaluate", run, "--targets", f, "--json").stdout)
    assert m["n_targets"] == 6 and m["collisions"] + m["avoided"] == 6


def test_evolve_report_and_evaluate_json(toy_run, tmp_path):
    assert (toy_run / "report.md").is_file()
    for fig in ("convergence.png", "distance_hist.png", "paths3d.png"):
        assert (toy_run / "figures" / fig).stat().st_size > 1000
    targets = tmp_path / "t.csv"
    targets.write_text("x,y,z\n0.5,0.2,0\n0.4,-0.3,0\n")
    m = json.loads(cli("evaluate", toy_run, "--targets", targets, "--json").stdout)
    for key in ("n_targets", "mean_distance_m", "median_distance_m", "p95_distance_m", "success_1cm",
                "success_5cm", "mean_path_length_m"):
        assert key in m
    assert m["n_targets"] == 2


def test_run_files_share_one_mode(toy_run):
    """controller.json, summary.json and the .npz files (temp file + rename) are as readable as
    config.yaml (written directly): mkstemp's 0600 is not left on them."""
    modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in toy_run.iterdir() if p.is_file()}
    assert {"controller.json", "summary.json", "controller.npz", "config.yaml"} <= set(modes)
    assert modes["config.yaml"] & 0o044 and set(modes.values()) == {modes["config.yaml"]}, modes


@pytest.mark.parametrize("args, match", [
    (["evolve", "--protocol", "nope", "--out", "{tmp}/r"], "unknown protocol 'nope'"),
    (["evolve", "--algo", "nope", "--out", "{tmp}/r"], "unknown algorithm 'nope'"),
    (["evolve", "--config", "{tmp}/bad.yaml", "--out", "{tmp}/r"], "field 'evals'"),
    (["evaluate", "{run}", "--targets", "{tmp}/cols.csv"], "row 3: expected 3 columns"),
    (["evaluate", "{run}", "--targets", "{tmp}/nan.csv"], "row 2: non-finite"),
    (["evaluate", "{run}", "--targets", "{tmp}/far.csv"], "row 2: target .* outside the reach"),
    (["evaluate", "{tmp}"], "no controller.json"),
    (["bench", "--workload", "nope"], "unknown 'nope'"),
    (["evolve", "--protocol", "thesis-pickplace", "--minutes", "1", "--out", "{tmp}/r"], "--minutes: not an option of the pick"),
    (["evolve", "--protocol", "thesis-pickplace", "--checkpoint-every", "9", "--out", "{tmp}/r"], "--checkpoint-every: not an"),
    (["evolve", "--protocol", "thesis-pickplace-anystart", "--no-report", "--out", "{tmp}/r"], "--no-report: not an option"),
])
def test_user_errors_exit_2_with_one_line(toy_run, tmp_path, args, match):
    (tmp_path / "bad.yaml").write_text("protocol: toy-reach\nevals: -5\n")
    (tmp_path / "cols.csv").write_text("x,y,z\n0.1,0.2,0\n0.1,0.2\n")
    (tmp_path / "nan.csv").write_text("x,y,z\n0.1,nan,0\n")
    (tmp_path / "far.csv").write_text("x,y,z\n5,0,0\n")
    args = [a.format(tmp=tmp_path, run=toy_run) for a in args]
    proc = cli(*args, check_code=2, fresh=True)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    import re
    assert re.search(match, lines[0]), lines[0]


def test_algos_lists_thesis_defaults():
    out = cli("algos").stdout
    assert "de " in out and "popsize=200" in out and "crossover_rate=0.9" in out
    assert "pso " in out and "inertia_coeff=0.4" in out and "sep_cma_es" in out


def test_de_with_set_and_seed_from(toy_run, tmp_path):
    out = tmp_path / "de"
    cli("evolve", "--protocol", "toy-reach", "--algo", "de", "--evals", "400", "--popsize", "20",
        "--set", "de.crossover_rate=0.5", "--out", out, "--no-progress", "--no-report")
    import yaml
    assert yaml.safe_load((out / "config.yaml").read_text())["algo_params"] == {"crossover_rate": 0.5}
    seeded = tmp_path / "seeded"
    cli("evolve", "--protocol", "toy-reach", "--evals", "300", "--seed-from", toy_run, "--out", seeded,
        "--no-progress", "--no-report")
    first = json.loads((seeded / "metrics.jsonl").read_text().splitlines()[0])
    base = json.loads((toy_run / "summary.json").read_text())["best_train_cost"]
    assert first["injecting"] == 1.0 and first["best"] <= base + 1e-6  # the seed is in generation 1


def test_cmaes_restart_sigma_from_the_command_line(tmp_path):
    out = tmp_path / "restarts"
    cli("evolve", "--protocol", "toy-reach", "--evals", "4000", "--set", "cmaes.restart_sigma=9e-2", "--out", out,
        "--no-progress", "--no-report")
    import yaml
    assert yaml.safe_load((out / "config.yaml").read_text())["algo_params"] == {"restart_sigma": 0.09}
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    restarted = [r for r in rows if r["restarted"]]
    assert restarted and all(r["step"] < 0.09 and r["sigma"] == pytest.approx(0.1) for r in restarted)
    assert all(r["step"] >= 0.09 for r in rows if not r["restarted"])


@pytest.mark.parametrize("args, match", [
    (["--algo", "de", "--set", "de.crossover_rate=2"], "outside the allowed range"),
    (["--algo", "cmaes", "--set", "cmaes.restart_sigma=fast"], "must be a number"),
    (["--algo", "cmaes", "--set", "cmaes.restart_sigma=0.2"], "must be below sigma0"),
    (["--algo", "de", "--set", "pso.inertia_coeff=1"], "the run uses --algo de"),
    (["--algo", "de", "--set", "de.nope=1"], "unknown parameter"),
    (["--algo", "de", "--popsize", "3"], "popsize must be >= 4"),
    (["--protocol", "thesis-multistep", "--seed-from", "{run}"], "its network is 5-8-3"),
])
def test_optimizer_option_errors_exit_2(toy_run, tmp_path, args, match):
    args = [a.format(run=toy_run) for a in args]
    proc = cli("evolve", *args, "--out", tmp_path / "r", "--evals", "100", check_code=2)
    assert match in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_report_obstacle_scenarios_file_and_evaluate_counts_collisions(tmp_path, toy_run):
    f = tmp_path / "obst.csv"
    cli("targets", "--protocol", "report-obstacles", "--n", "12", "--seed", "3", "--out", f)
    lines = f.read_text().splitlines()
    assert lines[0] == "x,y,z,ox,oy,oz,radius" and len(lines) == 13
    run = tmp_path / "obst-run"
    cli("evolve", "--protocol", "report-obstacles", "--evals", "60", "--popsize", "6", "--out", run, "--no-progress",
        "--no-report")
    m = json.loads(cli("evaluate", run, "--targets", f, "--json").stdout)
    assert m["n_targets"] == 12 and m["collisions"] + m["avoided"] == 12
    rows = [line.split(",") for line in lines[1:]]
    # the same targets with known outcomes: a sphere around the base (the first link starts inside it at
    # step 0) is hit in every episode; a sphere 3 m away in none, and reaching is then within 5 cm
    for where, collisions in (("0,0,0,0.05", 12), ("3,3,3,0.01", 0)):
        g = tmp_path / f"known{collisions}.csv"
        g.write_text(lines[0] + "\n" + "".join(",".join(r[:3]) + "," + where + "\n" for r in rows))
        k = json.loads(cli("evaluate", run, "--targets", g, "--json").stdout)
        assert (k["collisions"], k["avoided"]) == (collisions, 12 - collisions), k
        reached = 0 if collisions else round(k["success_5cm"] * 12)
        assert k["reached_without_collision"] == reached, k
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y,z,ox,oy,oz,radius\n0.5,0.1,0.5,0.3,0.0,0.5,0\n")
    assert "radius must be > 0" in cli("evaluate", run, "--targets", bad, check_code=2).stderr
