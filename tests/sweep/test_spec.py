"""Sweep files: validation (errors name the field), cells, samples, names and comparisons."""

from pathlib import Path

import pytest

from neuroarm.errors import UserError
from neuroarm.sweep.spec import cell_name, comparisons, expand, load_sweep, run_specs

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "sweep-toy.yaml"


def _sweep(tmp_path, text):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    sweep = load_sweep(path)
    return sweep, expand(sweep, str(path), tmp_path)


def test_example_is_twenty_runs_of_four_cells():
    sweep = load_sweep(EXAMPLE)
    cells = expand(sweep, str(EXAMPLE), EXAMPLE.parent)
    assert [c.name for c in cells] == ["algo=cmaes,sigma0=0.2", "algo=cmaes,sigma0=0.5", "algo=de,sigma0=0.2",
                                       "algo=de,sigma0=0.5"]
    specs = run_specs(cells, sweep.seed_list)
    assert len(specs) == 20 and specs[0].name == "algo=cmaes,sigma0=0.2/0" and specs[-1].name == "algo=de,sigma0=0.5/4"
    assert specs[7].config == {**cells[1].config, "seed": 2}
    assert cells[2].config["algo"] == "de" and cells[2].config["sigma0"] == 0.2 and cells[2].config["evals"] == 3000
    pairs = comparisons(sweep, cells, "x")
    assert [(a.name, b.name) for a, b, _ in pairs] == [("algo=cmaes,sigma0=0.5", "algo=de,sigma0=0.5"),
                                                       ("algo=cmaes,sigma0=0.2", "algo=cmaes,sigma0=0.5")]


def test_random_samples_cross_the_grid(tmp_path):
    text = """
base: {protocol: toy-reach}
grid: {algo: [cmaes, de]}
random:
  n: 3
  seed: 4
  fields:
    sigma0: {loguniform: [0.05, 1.0]}
    popsize: {uniform: [8, 20], integer: true}
    hidden: {choice: [[4], [8, 8]]}
runs: 2
"""
    sweep, cells = _sweep(tmp_path, text)
    assert len(cells) == 6 and sweep.seed_list == [0, 1]
    first, second = cells[:3], cells[3:]
    assert [c.values["sigma0"] for c in first] == [c.values["sigma0"] for c in second]  # drawn once
    for c in cells:
        assert 0.05 <= c.values["sigma0"] <= 1.0 and float(f"{c.values['sigma0']:.4g}") == c.values["sigma0"]
        assert isinstance(c.values["popsize"], int) and 8 <= c.values["popsize"] <= 20
        assert c.config["hidden"] in ([4], [8, 8]) and c.config["popsize"] == c.values["popsize"]
    assert [c.values for c in _sweep(tmp_path, text)[1]] == [c.values for c in cells]  # seeded


def test_algo_params_relative_paths_and_names(tmp_path):
    (tmp_path / "t.csv").write_text("x,y,z\n0.5,0.2,0\n0.4,-0.3,0\n")
    _, cells = _sweep(tmp_path, """
base: {protocol: toy-reach, algo: de, test_targets: t.csv}
grid: {algo_params.crossover_rate: [0.5, 0.9]}
seeds: [3]
""")
    assert cells[0].name == "algo_params.crossover_rate=0.5"
    assert cells[1].config["algo_params"] == {"crossover_rate": 0.9}
    assert cells[0].config["test_targets"] == str(tmp_path / "t.csv")
    assert cell_name({}) == "base" and cell_name({"hidden": [32, 32], "arm": "a/b.yaml"}) == "hidden=32x32,arm=a_b.yaml"
    long = cell_name({f"algo_params.p{i}": 0.123456789 for i in range(10)})
    assert len(long) == 120 and long != cell_name({f"algo_params.p{i}": 0.123456788 for i in range(10)})


@pytest.mark.parametrize("text, match", [
    ("gird: {algo: [de]}\nruns: 1", "field 'gird': Extra inputs are not permitted"),
    ("base: {evals: 0}\nruns: 1", "field 'base.evals': Input should be greater than or equal to 1"),
    ("base: {seed: 3}\nruns: 1", "field 'base': 'seed' is set by seeds"),
    ("base: {protocol: toy-reach}", "give seeds: \\[...\\] or runs: N"),
    ("seeds: [0]\nruns: 2", "give seeds: \\[...\\] or runs: N"),
    ("seeds: [1, 1]", "field 'seeds': seeds must be distinct"),
    ("grid: {sigma: [0.1]}\nruns: 1", "field 'grid': 'sigma' is not a run-config field"),
    ("grid: {sigma0: []}\nruns: 1", "field 'grid': sigma0: give at least one value"),
    ("grid: {sigma0: [0.1, -1]}\nruns: 1", "field 'grid.sigma0\\[1\\]': Input should be greater than 0"),
    ("random: {n: 2, fields: {sigma0: {normal: [0, 1]}}}\nruns: 1", "field 'random.fields.sigma0.normal'"),
    ("random: {n: 2, fields: {sigma0: {uniform: [1, 0]}}}\nruns: 1", "field 'random.fields.sigma0': expected low < high"),
    ("random: {n: 2, fields: {sigma0: {loguniform: [0, 1]}}}\nruns: 1", "loguniform needs low > 0"),
    ("random: {n: 2, fields: {sigma0: {uniform: [0, 1], choice: [1]}}}\nruns: 1", "give exactly one of"),
    ("grid: {sigma0: [0.1]}\nrandom: {n: 1, fields: {sigma0: {choice: [1]}}}\nruns: 1", "both in grid and in random"),
    ("grid: {algo: [cmaes, nope]}\nruns: 1", "cell algo=nope: unknown algorithm 'nope'"),
    ("base: {protocol: toy-reach, algo: de}\ngrid: {algo_params.bogus: [1]}\nruns: 1",
     "cell algo_params.bogus=1: --set de.bogus: unknown parameter"),
    ("grid: {algo: [cmaes, de], sigma0: [0.1, 0.2]}\nruns: 1\ncompare: [{a: {algo: de}, b: {algo: cmaes, sigma0: 0.1}}]",
     "field 'compare.0.a': \\{'algo': 'de'\\} matches 2 cells"),
    ("grid: {algo: [cmaes, de]}\nruns: 1\ncompare: [{a: {popsize: 4}, b: {algo: de}}]",
     "field 'compare.0.a': 'popsize' is not varied by the sweep"),
    ("grid: {algo: [cmaes, de]}\nruns: 1\ncompare: [{a: algo=de, b: algo=pso}]", "field 'compare.0.b': 'algo=pso' matches no cell"),
    ("grid: {algo: [cmaes, de]}\nruns: 1\ncompare: [{a: algo=de, b: algo=cmaes, alternative: lower}]",
     "field 'compare.0.alternative'"),
    ("- 1", "expected a mapping"),
])
def test_bad_sweep_files_name_the_field(tmp_path, text, match):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(UserError, match=match) as info:
        sweep = load_sweep(path)
        comparisons(sweep, expand(sweep, str(path), tmp_path), str(path))
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)
