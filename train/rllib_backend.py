"""PPO on RLlib (``backend: rllib`` in a training config), on the same registered environment through its native
batched env (``gym_env_vectorize_mode="vector_entry_point"``), evaluated by the same held-out benchmark metrics as
the SB3 runs (CEP50 on the config's eval seeds), the result loadable as the ``rllib`` controller.

RLlib is the optional extra ``[rllib]`` (it pins gymnasium 1.2.2; the project accepts gymnasium >= 1.2.2). Ray runs
locally (``address="local"``) unless Ray is already initialised; hyperparameters map from the config's
``hyperparams`` (learning_rate, gamma, gae_lambda, clip_range, ent_coef, n_epochs, batch_size, n_steps per env)
and ``policy_kwargs.net_arch`` to RLlib's names.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from chute_env.envs import LEVELS
from chute_env.eval.benchmark import fly_test_set, metrics
from chute_env.fileio import atomic_write
from chute_env.params import ConfigError

HYPERPARAMS = {"learning_rate": "lr", "gamma": "gamma", "gae_lambda": "lambda_", "clip_range": "clip_param",
               "ent_coef": "entropy_coeff", "n_epochs": "num_epochs", "batch_size": "minibatch_size"}


def check_rllib_config(cfg) -> None:
    """What RLlib here does not do is an error naming the field."""
    if cfg.algo != "PPO":
        raise ConfigError(f"algo {cfg.algo!r}: backend rllib trains PPO only")
    if cfg.normalize.enabled:
        raise ConfigError("normalize.enabled: backend rllib has no VecNormalize; set normalize.enabled: false")
    unknown = sorted(set(cfg.hyperparams) - set(HYPERPARAMS) - {"n_steps"})
    if unknown:
        raise ConfigError(f"hyperparams {unknown}: backend rllib maps only {sorted(set(HYPERPARAMS) | {'n_steps'})}")


def _connector(frame: str):
    """An env-to-module connector: the config's observation frame (chute_env.observation.obs_transform), then every
    observation divided by OBS_UNIT_SCALE (RLlib has no VecNormalize; a fixed scale keeps the module usable on its
    own, and the `rllib` controller applies the same two steps)."""
    from ray.rllib.connectors.env_to_module.observation_preprocessor import SingleAgentObservationPreprocessor

    from chute_env.observation import OBS_UNIT_SCALE, obs_transform

    transform = obs_transform(frame)

    class FrameAndScale(SingleAgentObservationPreprocessor):
        def preprocess(self, observation, episode):
            o = transform(np.asarray(observation, dtype=np.float32)[None])[0]
            return (o / OBS_UNIT_SCALE).astype(np.float32)

    return lambda *_args, **_kwargs: FrameAndScale()


def ppo_config(cfg):
    """The RLlib PPOConfig of a training config."""
    from ray.rllib.algorithms.ppo import PPOConfig

    hp = cfg.hyperparams
    training = {HYPERPARAMS[k]: v for k, v in hp.items() if k in HYPERPARAMS}
    training["train_batch_size_per_learner"] = int(hp.get("n_steps", 256)) * cfg.n_envs
    net = (cfg.policy_kwargs or {}).get("net_arch", [128, 128])
    return (PPOConfig()
            .environment(cfg.env_id, env_config=dict(cfg.env_kwargs))
            .env_runners(num_env_runners=0, num_envs_per_env_runner=cfg.n_envs,
                         gym_env_vectorize_mode="vector_entry_point",
                         env_to_module_connector=_connector(cfg.observation_frame))
            .training(**training)
            .rl_module(model_config={"fcnet_hiddens": list(net), "fcnet_activation": "tanh"})
            .debugging(seed=cfg.seed))


def evaluate_module(cfg, module) -> dict:
    """The benchmark metrics of the module's greedy policy on the config's held-out seeds."""
    from chute_env.agents.rllib_policy import ModulePolicy

    seeds = list(range(cfg.eval.seed, cfg.eval.seed + cfg.eval.episodes))
    return metrics(fly_test_set(LEVELS[cfg.env_id], lambda: ModulePolicy(module, cfg.observation_frame), seeds,
                                len(seeds), overrides=cfg.env_kwargs))


def train_rllib(cfg, run_dir: Path) -> Path:
    """Train until cfg.total_timesteps environment steps, evaluating every cfg.eval.freq_steps; writes eval.json,
    learning_curve.json (steps, mean episode return), rllib_module/ (the best module by CEP50) and
    rllib_checkpoint/ (the final algorithm)."""
    import ray

    from chute_env.agents.rllib_policy import import_rllib

    import_rllib()
    check_rllib_config(cfg)
    if not ray.is_initialized():
        ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    algo = ppo_config(cfg).build_algo()
    steps, next_eval, best = 0, cfg.eval.freq_steps, math.inf
    history, curve = [], []
    try:
        while steps < cfg.total_timesteps:
            r = algo.train()
            steps = int(r["env_runners"]["num_env_steps_sampled_lifetime"])
            ret = r["env_runners"].get("episode_return_mean")
            if ret is not None and math.isfinite(ret):
                curve.append([steps, float(ret)])
            if steps >= next_eval or steps >= cfg.total_timesteps:
                next_eval += cfg.eval.freq_steps
                m = evaluate_module(cfg, algo.get_module())
                m["timesteps"] = steps
                history.append(m)
                if m["cep50_m"] < best:
                    best = m["cep50_m"]
                    algo.get_module().save_to_path(str((run_dir / "rllib_module").resolve()))
                    atomic_write(run_dir / "rllib_module" / "chute_frame.json",  # the controller's observation frame
                                 json.dumps({"observation_frame": cfg.observation_frame}) + "\n")
        algo.save_to_path(str((run_dir / "rllib_checkpoint").resolve()))
    finally:
        algo.stop()
    atomic_write(run_dir / "eval.json", json.dumps(history, indent=2) + "\n")
    atomic_write(run_dir / "learning_curve.json", json.dumps(curve) + "\n")
    return run_dir
