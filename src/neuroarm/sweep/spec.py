"""Sweep files: a grid and random samples over run-config fields, crossed with seeds.

Every key is checked (unknown keys are errors that name the field)::

    base:                       # EvolveConfig fields of every run (as in `neuroarm evolve --config`)
      protocol: toy-reach
      evals: 3000
    grid:                       # field -> values; the cartesian product, in file order
      algo: [cmaes, de]
      sigma0: [0.1, 0.5]
    random:                     # n samples drawn once (seeded) and crossed with the grid
      n: 4
      seed: 0
      fields:
        popsize: {loguniform: [8, 64], integer: true}
        algo_params.crossover_rate: {uniform: [0.1, 0.9]}
        hidden: {choice: [[8], [16]]}
    seeds: [0, 1, 2]            # or runs: 3 (seeds 0, 1, 2)
    compare:                    # Wilcoxon rank-sum on the runs' test mean distance
      - {a: {algo: cmaes, sigma0: 0.5}, b: {algo: de, sigma0: 0.5}, alternative: two-sided}

A cell is one point of grid x samples; its name (``field=value,...``, or ``base`` when nothing
varies) is its directory under ``DIR/runs``. ``algo_params.NAME`` varies one optimizer parameter.
Relative paths (targets CSVs, an arm file, ``seed_from``) are relative to the sweep file.
Sampled floats keep 4 significant digits, so the table shows the values that ran.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
import re
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from neuroarm.errors import UserError
from neuroarm.experiments.config import EvolveConfig, make_config, read_yaml_mapping
from neuroarm.experiments.setup import build
from neuroarm.reproduce.spec import RunSpec
from neuroarm.reproduce.stats import ALPHA

PARAM_PREFIX = "algo_params."
PATH_FIELDS = ("train_targets", "test_targets", "seed_from")
MAX_NAME = 120  # longer cell names are cut and end in a hash (file names stop at 255 bytes)


def _check_field(name: str) -> str:
    if name == "seed":
        raise ValueError("'seed' is set by seeds: [...] or runs: N")
    if name.startswith(PARAM_PREFIX) and len(name) > len(PARAM_PREFIX):
        return name
    if name not in EvolveConfig.model_fields or name == "algo_params":
        raise ValueError(f"{name!r} is not a run-config field; use one of "
                         f"{', '.join(f for f in EvolveConfig.model_fields if f not in ('seed', 'algo_params'))} "
                         f"or {PARAM_PREFIX}NAME")
    return name


class Distribution(BaseModel):
    """One of ``uniform: [low, high]``, ``loguniform: [low, high]`` or ``choice: [values]``."""

    model_config = ConfigDict(extra="forbid")

    uniform: tuple[float, float] | None = None
    loguniform: tuple[float, float] | None = None
    choice: list[Any] | None = Field(None, min_length=1)
    integer: bool = Field(False, description="round uniform / loguniform samples to integers")

    @model_validator(mode="after")
    def _one_kind(self):
        given = [k for k in ("uniform", "loguniform", "choice") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of uniform: [low, high], loguniform: [low, high], choice: [values]")
        bounds = self.uniform or self.loguniform
        if bounds is None and self.integer:
            raise ValueError("integer applies to uniform and loguniform only")
        if bounds is not None and not bounds[0] < bounds[1]:
            raise ValueError(f"expected low < high, got [{bounds[0]}, {bounds[1]}]")
        if self.loguniform is not None and bounds[0] <= 0:
            raise ValueError("loguniform needs low > 0")
        return self

    def sample(self, rng: np.random.Generator) -> Any:
        if self.choice is not None:
            return self.choice[int(rng.integers(len(self.choice)))]
        lo, hi = self.uniform or self.loguniform
        x = rng.uniform(lo, hi) if self.uniform else math.exp(rng.uniform(math.log(lo), math.log(hi)))
        return int(round(x)) if self.integer else float(f"{x:.4g}")


class RandomSamples(BaseModel):
    model_config = ConfigDict(extra="forbid")

    n: int = Field(ge=1, description="number of samples")
    seed: int = Field(0, ge=0, description="seed of the sampler")
    fields: dict[str, Distribution] = Field(min_length=1, description="field -> distribution")

    @field_validator("fields")
    @classmethod
    def _names(cls, v):
        for name in v:
            _check_field(name)
        return v

    def draw(self) -> list[dict]:
        rng = np.random.default_rng(self.seed)
        return [{name: dist.sample(rng) for name, dist in self.fields.items()} for _ in range(self.n)]


class Comparison(BaseModel):
    """Two cells, each a cell name or varied field -> value (matching exactly one cell)."""

    model_config = ConfigDict(extra="forbid")

    a: str | dict[str, Any]
    b: str | dict[str, Any]
    alternative: Literal["two-sided", "less", "greater"] = Field(
        "two-sided", description="less: a has the lower test distance (one-tailed)")
    alpha: float = Field(ALPHA, gt=0, lt=1, description="significance level")


class Sweep(BaseModel):
    model_config = ConfigDict(extra="forbid")

    base: dict[str, Any] = Field(default_factory=dict, description="run-config fields of every run")
    grid: dict[str, list[Any]] = Field(default_factory=dict, description="field -> values (cartesian product)")
    random: RandomSamples | None = None
    seeds: list[int] | None = Field(None, min_length=1, description="seeds of every cell")
    runs: int | None = Field(None, ge=1, description="seeds 0 .. runs-1")
    compare: list[Comparison] = Field(default_factory=list)

    @field_validator("base")
    @classmethod
    def _no_seed(cls, v):
        if "seed" in v:
            raise ValueError("'seed' is set by seeds: [...] or runs: N")
        return v

    @field_validator("grid")
    @classmethod
    def _grid(cls, v):
        for name, values in v.items():
            _check_field(name)
            if not values:
                raise ValueError(f"{name}: give at least one value")
            if any(values[i] in values[:i] for i in range(len(values))):
                raise ValueError(f"{name}: repeats a value")
        return v

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, v):
        if v is not None and (min(v) < 0 or len(set(v)) != len(v)):
            raise ValueError("seeds must be distinct and >= 0")
        return v

    @model_validator(mode="after")
    def _one_seed_source(self):
        if (self.seeds is None) == (self.runs is None):
            raise ValueError("give seeds: [...] or runs: N (one of them)")
        both = set(self.grid) & set(self.random.fields if self.random else ())
        if both:
            raise ValueError(f"{sorted(both)[0]!r} is both in grid and in random")
        return self

    @property
    def seed_list(self) -> list[int]:
        return list(self.seeds) if self.seeds is not None else list(range(self.runs))


@dataclasses.dataclass(frozen=True)
class Cell:
    """One setting: ``values`` (varied field -> value) applied to the base; ``config`` holds every
    EvolveConfig field but the seed."""

    name: str
    values: dict
    config: dict


def _error(exc: ValidationError, source: str, prefix: str = "") -> UserError:
    err = exc.errors()[0]
    field = ".".join(str(p) for p in (*([prefix] if prefix else []), *err["loc"])) or "sweep"
    return UserError(f"{source}: field {field!r}: {err['msg'].removeprefix('Value error, ')}")


def load_sweep(path: str | Path) -> Sweep:
    path = Path(path)
    data = read_yaml_mapping(path, "sweep", "a mapping with base, grid, random, seeds or runs, compare", allow_empty=False)
    try:
        return Sweep(**data)
    except ValidationError as exc:
        raise _error(exc, str(path)) from None


def _apply(config: dict, values: dict) -> dict:
    config = {**config, "algo_params": dict(config.get("algo_params") or {})}
    for name, value in values.items():
        if name.startswith(PARAM_PREFIX):
            config["algo_params"][name[len(PARAM_PREFIX):]] = value
        else:
            config[name] = value
    return config


def _resolve_paths(config: dict, base_dir: Path) -> dict:
    config = dict(config)
    for name in PATH_FIELDS:
        if config.get(name) and not Path(config[name]).is_absolute():
            config[name] = str(base_dir / config[name])
    arm = config.get("arm")
    if arm and (base_dir / arm).is_file():
        config["arm"] = str(base_dir / arm)
    return config


def format_value(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return str(value).lower()
    if isinstance(value, (list, tuple)):
        return "x".join(map(format_value, value)) or "none"
    text = repr(value) if isinstance(value, float) else str(value)
    return re.sub(r"[^A-Za-z0-9._+-]", "_", text)


def cell_name(values: dict) -> str:
    name = ",".join(f"{k}={format_value(v)}" for k, v in values.items()) or "base"
    if len(name) > MAX_NAME:
        name = f"{name[:MAX_NAME - 9]}-{hashlib.sha1(name.encode()).hexdigest()[:8]}"
    return name


def _check_values(sweep: Sweep, base: dict, source: str) -> None:
    """Each grid value and the base alone are valid configs: errors name ``grid.FIELD[i]``."""
    try:
        make_config(base, source)
    except UserError as exc:
        raise UserError(str(exc).replace("field '", "field 'base.", 1)) from None
    for name, values in sweep.grid.items():
        for i, value in enumerate(values):
            try:
                EvolveConfig(**_apply(base, {name: value}))
            except ValidationError as exc:
                raise UserError(f"{source}: field 'grid.{name}[{i}]': {exc.errors()[0]['msg']}") from None


def expand(sweep: Sweep, source: str, base_dir: Path) -> list[Cell]:
    """The cells of the sweep, grid-major; every one is checked by building its run (protocol,
    algorithm, parameters, target files), so a bad cell fails before any run starts."""
    base = _resolve_paths(sweep.base, base_dir)
    _check_values(sweep, base, source)
    points = [dict(zip(sweep.grid, combo)) for combo in itertools.product(*sweep.grid.values())]
    samples = sweep.random.draw() if sweep.random else [{}]
    cells: dict[str, Cell] = {}
    for values in ({**g, **r} for g in points for r in samples):
        name = cell_name(values)
        if name in cells:
            if cells[name].values != values:
                raise UserError(f"{source}: cells {cells[name].values} and {values} have the same name {name!r}")
            continue  # a random sample that repeats a cell is that cell
        config = make_config(_resolve_paths(_apply(base, values), base_dir), f"{source}: cell {name}")
        try:
            build(config)
        except UserError as exc:
            raise UserError(f"{source}: cell {name}: {exc}") from None
        cells[name] = Cell(name, values, {k: v for k, v in config.model_dump(mode="json").items() if k != "seed"})
    return list(cells.values())


def select(cells: list[Cell], selector: str | dict, source: str, field: str) -> Cell:
    """The one cell a ``compare`` side names."""
    if isinstance(selector, str):
        found = [c for c in cells if c.name == selector]
    else:
        varied = list(cells[0].values)
        for key in selector:
            if key not in varied:
                raise UserError(f"{source}: field {field!r}: {key!r} is not varied by the sweep; varied: "
                                f"{', '.join(varied) or 'nothing'}")
        found = [c for c in cells if all(c.values[k] == v for k, v in selector.items())]
    if len(found) != 1:
        what = "no cell" if not found else f"{len(found)} cells ({', '.join(c.name for c in found)})"
        raise UserError(f"{source}: field {field!r}: {selector!r} matches {what}; it must match one")
    return found[0]


def comparisons(sweep: Sweep, cells: list[Cell], source: str) -> list[tuple[Cell, Cell, Comparison]]:
    return [(select(cells, c.a, source, f"compare.{i}.a"), select(cells, c.b, source, f"compare.{i}.b"), c)
            for i, c in enumerate(sweep.compare)]


def run_specs(cells: list[Cell], seeds: list[int]) -> list[RunSpec]:
    """One run per cell and seed, named ``<cell>/<seed>`` (its directory under ``DIR/runs``)."""
    return [RunSpec(f"{c.name}/{seed}", c.name, {**c.config, "seed": seed}) for c in cells for seed in seeds]
