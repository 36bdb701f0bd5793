"""Training configurations: YAML files in configs/train/, validated on load (unknown keys are errors)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import yaml
from pydantic import Field, model_validator

from chute_env.envs import LEVELS
from chute_env.params import ConfigError, _Frozen, deep_merge, read_yaml, validate_model

ALGOS = ("PPO", "A2C", "DQN", "QRDQN", "RecurrentPPO")


class NormalizeConfig(_Frozen):
    enabled: bool = True
    norm_obs: bool = True
    norm_reward: bool = True
    clip_obs: float = Field(10.0, gt=0.0)
    clip_reward: float = Field(10.0, gt=0.0)


class EvalConfig(_Frozen):
    """Evaluation on held-out seeds (never used for training episodes)."""

    freq_steps: int = Field(50_000, ge=1, description="total environment steps between evaluations")
    seed: int = Field(900_000, ge=0, description="first held-out seed")
    episodes: int = Field(20, ge=1, le=10_000)
    deterministic: bool = True


class RerunConfig(_Frozen):
    enabled: bool = False
    every_n_evals: int = Field(5, ge=1, description="log one whole evaluation drop every n evaluations")
    live: bool = False  # stream to a spawned viewer instead of writing run_dir/training.rrd


class TrainConfig(_Frozen):
    name: str = "unnamed"
    env_id: str = "chute_env/Landing-v0"
    env_kwargs: dict = {}
    algo: Literal["PPO", "A2C", "DQN", "QRDQN", "RecurrentPPO"] = "PPO"
    policy: str = "MlpPolicy"
    policy_kwargs: dict = {}
    n_envs: int = Field(8, ge=1, le=4096)
    vectorization: Literal["native", "subproc", "dummy"] = "native"
    observation_frame: Literal["enu", "heading"] = "enu"  # "heading": see chute_env.observation.heading_frame
    normalize: NormalizeConfig = NormalizeConfig()
    total_timesteps: int = Field(100_000, ge=1)
    hyperparams: dict = {}
    eval: EvalConfig = EvalConfig()
    checkpoint_freq_steps: int = Field(100_000, ge=1, description="total environment steps between checkpoints")
    seed: int = Field(0, ge=0)
    torch_threads: int = Field(1, ge=1, le=64)
    rerun: RerunConfig = RerunConfig()

    @model_validator(mode="after")
    def _check(self) -> TrainConfig:
        if self.env_id not in LEVELS:
            raise ValueError(f"env_id {self.env_id!r}: allowed {sorted(LEVELS)}")
        if self.algo in ("DQN", "QRDQN") and self.policy not in ("MlpPolicy",):
            raise ValueError(f"policy {self.policy!r}: {self.algo} supports MlpPolicy here")
        if self.algo == "RecurrentPPO" and self.policy != "MlpLstmPolicy":
            raise ValueError("policy: RecurrentPPO needs 'MlpLstmPolicy'")
        return self


def parse_overrides(items: list[str]) -> dict:
    """["a.b=3", "algo=A2C"] -> {"a": {"b": 3}, "algo": "A2C"} (values parsed as YAML)."""
    out: dict = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"override {item!r}: expected KEY=VALUE (dotted keys for nested fields)")
        key, raw = item.split("=", 1)
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError as exc:
            raise ConfigError(f"override {item!r}: value is not valid YAML: {exc}") from None
        node = out
        parts = key.strip().split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    return out


def load_train_config(path: str | Path, overrides: list[str] | None = None) -> TrainConfig:
    path = Path(path)
    data = read_yaml(path) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping")
    data.setdefault("name", path.stem)
    if overrides:
        data = deep_merge(data, parse_overrides(overrides))
    return validate_model(TrainConfig, data, source=str(path))


def steps_to_calls(freq_steps: int, n_envs: int) -> int:
    """SB3 callbacks count vectorized steps (n_envs environment steps each): the call period for a period in
    total environment steps, at least 1."""
    return max(1, int(freq_steps) // int(n_envs))
