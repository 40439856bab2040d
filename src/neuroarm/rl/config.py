"""Typed configuration of ``neuroarm rl-baseline`` and the fixed hyperparameters of each algorithm.

The off-policy settings are rl-baselines3-zoo's for FetchReach-v1 (hyperparams/her.yml: SAC with
HER, learning rate 1e-3, batch 256, gamma 0.95, 1000 warm-up steps, buffer 1e6, normalised
observations), the closest published reaching task; TD3 takes the same numbers and Gaussian
exploration noise N(0, 0.1). PPO steps the batched env (64 episodes at a time) with SB3's defaults
except 64 steps per env and update (4096 transitions), minibatches of 512 and gamma 0.95 (20-step
episodes). docs/results.md records what they gave.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from neuroarm.errors import UserError
from neuroarm.seeds import MAX_SEED

ALGOS = ("sac", "td3", "ppo")
OFF_POLICY = ("sac", "td3")

_OFF_POLICY = dict(learning_rate=1e-3, buffer_size=1_000_000, batch_size=256, gamma=0.95, learning_starts=1000)
HYPERPARAMETERS: dict[str, dict] = {
    "sac": dict(_OFF_POLICY, ent_coef="auto"),
    "td3": dict(_OFF_POLICY, action_noise_std=0.1),  # N(0, 0.1) on actions in [-1, 1]
    "ppo": dict(learning_rate=3e-4, n_steps=64, batch_size=512, n_epochs=10, gamma=0.95, gae_lambda=0.95,
                clip_range=0.2, ent_coef=0.0),
}
HER_KWARGS = dict(n_sampled_goal=4, goal_selection_strategy="future")
DEFAULT_N_ENVS = {"sac": 1, "td3": 1, "ppo": 64}


class RLConfig(BaseModel):
    """One deep-RL baseline run; every field is written to the run's ``summary.json``."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)  # --minutes inf: "a finite number"

    algo: Literal["sac", "td3", "ppo"] = Field(..., description="Stable-Baselines3 algorithm")
    her: bool = Field(False, description="hindsight experience replay on neuroarm/ReachGoal-v0 (sac, td3)")
    protocol: str = Field("thesis-multistep", description="multi-step protocol: env, episode length, test targets")
    minutes: float = Field(..., gt=0, description="wall-clock training budget (env and model setup included)")
    seed: int = Field(0, ge=0, le=MAX_SEED, description="seed of the model, the exploration and the training targets")
    n_envs: int | None = Field(None, ge=1, description="parallel episodes (default: 1 for sac/td3, 64 for ppo)")
    device: str = Field("cpu", description="torch device of the networks (cpu, cuda, auto)")
    torch_threads: int = Field(1, ge=1, description="torch CPU threads (one: on a busy 2-core machine two threads "
                                                    "made an MLP update 17x slower, docs/results.md)")

    @model_validator(mode="after")
    def _her_is_off_policy(self):
        if self.her and self.algo not in OFF_POLICY:
            raise ValueError(f"--her relabels a replay buffer: use it with {' or '.join(OFF_POLICY)}, not {self.algo}")
        return self

    @property
    def envs(self) -> int:
        return self.n_envs or DEFAULT_N_ENVS[self.algo]

    @property
    def label(self) -> str:
        return self.algo + ("+her" if self.her else "")


def make_rl_config(**fields) -> RLConfig:
    """An :class:`RLConfig` from CLI fields (``None`` = default); validation errors become one-line UserErrors."""
    try:
        return RLConfig(**{k: v for k, v in fields.items() if v is not None})
    except ValidationError as exc:
        err = exc.errors()[0]
        msg = err["msg"].removeprefix("Value error, ")
        raise UserError(f"field {'.'.join(map(str, err['loc']))!r}: {msg}" if err["loc"] else msg) from None
