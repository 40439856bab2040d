"""Typed run configuration: what the CLI and YAML experiment files both produce."""

from __future__ import annotations

import math
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from neuroarm.errors import UserError
from neuroarm.experiments.protocols import PROTOCOLS
from neuroarm.readers import read_yaml
from neuroarm.seeds import MAX_SEED

# With --minutes and no --evals a run is limited by time alone; the evaluation budget is then this
# cap (the generation counter is int32 inside the jitted chunks).
UNBOUNDED_EVALS = 2**31 - 1
# Documented bounds of the network's hidden layers (docs/protocols.md "Bounds of the inputs"): what a
# run can hold is checked against the machine's memory besides (neuroarm.experiments.memory).
MAX_HIDDEN_LAYERS = 16
MAX_HIDDEN_UNITS = 4096
MAX_MINUTES = 1e6  # about two years; a larger budget is a typo (datetime.timedelta(minutes=1e300) overflows)
_NUMBERS = ("evals", "seed", "popsize", "sigma0", "hidden", "disabled_joints", "chunk_evals", "checkpoint_every_s",
            "minutes")


class EvolveConfig(BaseModel):
    """One evolution run. Every field is written to the run's ``config.yaml``."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)  # inf/nan: "a finite number"

    protocol: str = Field("thesis-multistep", description="protocol name (neuroarm protocols)")
    algo: str = Field("cmaes", description="optimizer name")
    evals: int = Field(100_000, ge=1, le=UNBOUNDED_EVALS,  # the generation counter is int32
                       description="budget of network evaluations (each on the whole training set; "
                                   "default: the protocol's, 100000 for the thesis protocols)")
    seed: int = Field(0, ge=0, le=MAX_SEED, description="PRNG seed of the optimizer (neuroarm.seeds)")
    popsize: int | None = Field(None, ge=2, description="population size (default: the algorithm's thesis value)")
    sigma0: float = Field(0.1, gt=0, description="CMA-ES initial step size")
    hidden: tuple[int, ...] | None = Field(None, description="hidden layer sizes (default: the protocol's)")
    arm: str | None = Field(None, description="arm preset or DH file replacing the protocol's arm")
    train_targets: str | None = Field(None, description="CSV (x,y,z) replacing the protocol's training targets "
                                                        "(a scene protocol: a scenario file of neuroarm targets --scene)")
    test_targets: str | None = Field(None, description="CSV (x,y,z) replacing the protocol's test targets "
                                                       "(a scene protocol: a scenario file)")
    scene: str | None = Field(None, description="scene file (docs/scenes.md) of a scene protocol (scene-reach), "
                                                "replacing its shipped scene")
    algo_params: dict[str, bool | int | float] = Field(
        default_factory=dict, description="optimizer parameters by name (CLI: --set algo.name=value)")
    disabled_joints: tuple[int, ...] = Field(
        (), description="1-based joints taken from the controller: held at the start pose, no output for them")
    seed_from: str | None = Field(None, description="run directory whose controller seeds the search (mean + injection)")
    chunk_evals: int = Field(2000, ge=1, le=UNBOUNDED_EVALS,
                             description="evaluations per jitted chunk (fixes the checkpoint schedule)")
    checkpoint_every_s: float = Field(5.0, ge=0, description="seconds of work between checkpoints")
    minutes: float | None = Field(None, gt=0, le=MAX_MINUTES, description="wall-clock budget: stop after this many minutes of run "
                                                          "time (setup and compilation included; resumed runs count "
                                                          "their earlier time), then checkpoint and summarise as usual; "
                                                          "without evals the budget is time alone")

    @model_validator(mode="before")
    @classmethod
    def _protocol_budget(cls, data):
        """No ``evals`` given: the protocol's default budget (the improved protocols have larger ones),
        or with ``minutes`` no evaluation budget at all (:data:`UNBOUNDED_EVALS`)."""
        if isinstance(data, dict) and data.get("evals") is None and data.get("minutes") is not None:
            return {**data, "evals": UNBOUNDED_EVALS}
        if isinstance(data, dict) and data.get("evals") is None:
            name = data.get("protocol", "thesis-multistep")
            proto = PROTOCOLS.get(name) if isinstance(name, str) else None  # a non-string: the field's own error
            data = {**data, "evals": proto.default_evals if proto else 100_000}
        return data

    @field_validator(*_NUMBERS, mode="before")
    @classmethod
    def _no_booleans(cls, v):
        """YAML's ``true`` would pass as 1 (pydantic's lax mode); a number field takes numbers only."""
        if any(isinstance(x, bool) for x in (v if isinstance(v, (list, tuple)) else [v])):
            raise ValueError(f"expected a number, got {str(v).lower()!r}")
        return v

    @field_validator("algo_params", mode="before")
    @classmethod
    def _finite_params(cls, v):
        for name, x in (v.items() if isinstance(v, dict) else ()):
            if isinstance(x, float) and not math.isfinite(x):
                raise ValueError(f"{name}: expected a finite number, got {x}")
        return v

    @field_validator("disabled_joints")
    @classmethod
    def _joint_numbers(cls, v):
        if any(j < 1 for j in v) or len(set(v)) != len(v):
            raise ValueError("joints are numbered from 1 and may appear once each")
        return tuple(sorted(v))

    @field_validator("hidden")
    @classmethod
    def _positive_layers(cls, v):
        if v is not None and any(h < 1 for h in v):
            raise ValueError("every hidden layer size must be >= 1")
        if v is not None and (len(v) > MAX_HIDDEN_LAYERS or any(h > MAX_HIDDEN_UNITS for h in v)):
            raise ValueError(f"at most {MAX_HIDDEN_LAYERS} hidden layers of at most {MAX_HIDDEN_UNITS} units each, "
                             f"got {','.join(map(str, v))}")
        return v


def read_yaml_mapping(path: str | Path, kind: str, expected: str, allow_empty: bool = True) -> dict:
    """The mapping in a YAML file (an empty file is {} if ``allow_empty``); one-line UserErrors naming
    the file otherwise. ``kind`` names the file in the missing-file error, ``expected`` the mapping."""
    path = Path(path)
    data = read_yaml(path, kind)  # UTF-8 (BOM accepted), no duplicate keys
    data = {} if data is None and allow_empty else data
    if not isinstance(data, dict):
        raise UserError(f"{path}: expected {expected}")
    return data


def config_from_yaml(path: str | Path, **overrides) -> EvolveConfig:
    """Read a YAML experiment file; ``overrides`` (non-None) win over its fields."""
    data = read_yaml_mapping(path, "config", "a mapping of config fields")
    data.pop("resolved", None)  # written by runs for readers; always recomputed
    data.update({k: v for k, v in overrides.items() if v is not None})
    return make_config(data, source=str(path))


def make_config(data: dict, source: str = "options") -> EvolveConfig:
    odd = [k for k in data if not isinstance(k, str)] if isinstance(data, dict) else []
    if odd:  # YAML keys may be numbers, null, lists ...
        odd = odd[0]
        raise UserError(f"{source}: field {odd!r}: field names are text (one of {', '.join(EvolveConfig.model_fields)})")
    try:
        return EvolveConfig(**data)
    except ValidationError as exc:
        err = exc.errors()[0]
        field = ".".join(str(p) for p in err["loc"]) or "config"
        raise UserError(f"{source}: field {field!r}: {err['msg']}") from None
