"""Training configurations: YAML files (shipped in configs/train/, or any path), validated on load (unknown keys are
errors)."""

from __future__ import annotations

import inspect
import itertools
import re
from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator

from chute_env import config_files
from chute_env.envs import LEVELS, env_overrides
from chute_env.params import (  # noqa: F401  (parse_overrides: the train CLI's KEY=VALUE)
    NAME_PATTERN,
    ConfigError,
    _Frozen,
    check_number_argument,
    deep_merge,
    parse_overrides,
    read_yaml,
    validate_model,
)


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


class FanOut(_Frozen):
    """Independent runs of one config (``chute train --processes N`` / ``--ray`` run them in parallel): every seed
    of ``seeds`` crossed with every combination of ``grid`` (dotted config keys, e.g. ``hyperparams.learning_rate``,
    to lists of values). Each run gets its own run folder, named after its values."""

    seeds: list[int] = Field([], max_length=1000)
    grid: dict[str, list] = {}


class TrainConfig(_Frozen):
    name: str = Field("unnamed", pattern=NAME_PATTERN, max_length=100,
                      description="run name: a name, not a path (letters, digits, _ . -)")
    env_id: str = "chute_env/Landing-v0"
    env_kwargs: dict = {}
    backend: Literal["sb3", "rllib"] = Field("sb3", description="sb3 (Stable-Baselines3) or rllib (PPO on RLlib, the "
                                             "[rllib] extra; chute_env.train.rllib_backend)")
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
    fan_out: FanOut | None = None

    @model_validator(mode="after")
    def _check(self) -> TrainConfig:
        if self.env_id not in LEVELS:
            raise ValueError(f"env_id {self.env_id!r}: allowed {sorted(LEVELS)}")
        if self.backend == "rllib" and self.wind_estimate:
            raise ValueError(f"env_id {self.env_id!r}: the wind-estimate observations are not supported on the rllib "
                             "backend yet; use backend sb3 or a v0 env")
        if self.algo in ("DQN", "QRDQN") and self.policy not in ("MlpPolicy",):
            raise ValueError(f"policy {self.policy!r}: {self.algo} supports MlpPolicy here")
        if self.algo == "RecurrentPPO" and self.policy != "MlpLstmPolicy":
            raise ValueError("policy: RecurrentPPO needs 'MlpLstmPolicy'")
        return self

    @property
    def scenario_overrides(self) -> dict:
        """The scenario overrides of the env: its version's (:data:`chute_env.envs.VERSION_OVERRIDES`) and
        ``env_kwargs``."""
        return env_overrides(self.env_id, self.env_kwargs)

    @property
    def wind_estimate(self) -> bool:
        """Whether the env's observations carry the wind estimate (the v1 envs, or env_kwargs saying so)."""
        return bool(self.scenario_overrides.get("observation", {}).get("wind_estimate", False))


def load_train_config(name_or_path: str | Path, overrides: list[str] | None = None) -> TrainConfig:
    """A training config by name (``landing_ppo``, ``smoke``; :mod:`chute_env.config_files`) or YAML path, with
    KEY=VALUE overrides, validated."""
    path = config_files.resolve(name_or_path, "train")
    data = read_yaml(path) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping")
    data.setdefault("name", path.stem)
    if overrides:
        data = deep_merge(data, parse_overrides(overrides))
    return validate_model(TrainConfig, data, source=str(path))


def expand_runs(cfg: TrainConfig) -> list[TrainConfig]:
    """The runs of ``cfg.fan_out`` as configs of their own (``[cfg]`` without one); each validated, named
    ``NAME-s<seed>[-<key><value>...]``."""
    if cfg.fan_out is None:
        return [cfg]
    base = cfg.model_dump() | {"fan_out": None}
    keys = sorted(cfg.fan_out.grid)
    seeds = cfg.fan_out.seeds or [cfg.seed]
    runs = []
    for seed in seeds:
        for values in itertools.product(*(cfg.fan_out.grid[k] for k in keys)):
            data = deep_merge(base, {"seed": seed})
            tag = [f"s{seed}"]
            for k, v in zip(keys, values, strict=True):
                data = deep_merge(data, parse_overrides([f"{k}={v!r}"]))
                tag.append(re.sub(r"[^A-Za-z0-9_.-]", "_", f"{k.split('.')[-1]}{v}"))
            data["name"] = f"{cfg.name}-{'-'.join(tag)}"[:100]
            runs.append(validate_model(TrainConfig, data, source=f"fan_out run {data['name']}"))
    return runs


# Ranges of the SB3 hyperparameters whose meaning bounds them (the algorithms accept anything and fail later).
HYPERPARAM_RANGES = {
    "learning_rate": (0.0, 1.0, False), "gamma": (0.0, 1.0, True), "gae_lambda": (0.0, 1.0, True),
    "ent_coef": (0.0, 10.0, True), "vf_coef": (0.0, 100.0, True), "clip_range": (0.0, 10.0, False),
    "max_grad_norm": (0.0, 1e6, False), "n_steps": (1, 1e7, True), "batch_size": (1, 1e7, True),
    "n_epochs": (1, 1e4, True), "buffer_size": (1, 1e9, True), "tau": (0.0, 1.0, True),
}


def check_hyperparams(algo_cls, hyperparams: dict, *, source: str = "hyperparams") -> None:
    """Every key is an argument of the algorithm; a value whose default is a number is a finite number of that
    kind, inside :data:`HYPERPARAM_RANGES` where listed. ConfigError names the key, the value and the rule."""
    params = inspect.signature(algo_cls.__init__).parameters
    allowed = set(params) - {"self", "policy", "env", "seed", "policy_kwargs", "tensorboard_log", "verbose", "device"}
    unknown = set(hyperparams) - allowed
    if unknown:
        raise ConfigError(f"{source}: unknown key(s) {sorted(unknown)} for {algo_cls.__name__}; "
                          f"allowed {sorted(allowed)}")
    for key, value in hyperparams.items():
        lo, hi, closed = HYPERPARAM_RANGES.get(key, (None, None, True))
        check_number_argument(f"{source}.{key}", value, params[key].default,
                              None if lo is None else (lo, hi), open_low=not closed)


def steps_to_calls(freq_steps: int, n_envs: int) -> int:
    """SB3 callbacks count vectorized steps (n_envs environment steps each): the call period for a period in
    total environment steps, at least 1."""
    return max(1, int(freq_steps) // int(n_envs))
