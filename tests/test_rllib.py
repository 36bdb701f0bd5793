"""RLlib as a training backend (the [rllib] extra): a short PPO run on the native batched env, evaluated by the
benchmark's metrics, and its module loads as the `rllib` controller only with trust. Skipped without RLlib."""

import json

import numpy as np
import pytest

pytest.importorskip("ray.rllib")

from chute_env.agents import make_controller  # noqa: E402
from chute_env.agents.sb3_policy import UntrustedFileError  # noqa: E402
from chute_env.eval.benchmark import fly_test_set, metrics  # noqa: E402
from chute_env.train.config import load_train_config  # noqa: E402
from chute_env.train.runner import train  # noqa: E402


@pytest.mark.slow
def test_rllib_ppo_trains_evaluates_and_loads_with_trust(tmp_path):
    """A short PPO run on LandingCalm-v0 through the native batched env: evaluated on 20 held-out drops by the
    benchmark's metrics, its best module saved, loadable as the `rllib` controller only with trust, and flying the
    held-out drops to the CEP50 the run recorded. (Learning to beat `none` takes longer than a test: docs/training.md
    has the measured run.)"""
    base = load_train_config("rllib_ppo")
    cfg = base.model_copy(update={"total_timesteps": 16384, "eval": base.eval.model_copy(update={"freq_steps": 16384})})
    run = train(cfg, runs_root=tmp_path)
    ev = json.loads((run / "eval.json").read_text())
    assert ev and ev[-1]["timesteps"] >= 16384 and (run / "rllib_checkpoint").is_dir()
    seeds = list(range(cfg.eval.seed, cfg.eval.seed + cfg.eval.episodes))
    learned = metrics(fly_test_set("landing_calm", lambda: make_controller("rllib", path=str(run), trust=True),
                                   seeds, len(seeds)))
    assert learned["cep50_m"] == pytest.approx(min(e["cep50_m"] for e in ev), rel=1e-9)  # the best module kept
    none = metrics(fly_test_set("landing_calm", lambda: make_controller("none"), seeds, len(seeds)))
    assert np.isfinite(none["cep50_m"]) and len(learned) == len(none)
    with pytest.raises(UntrustedFileError):
        make_controller("rllib", path=str(run))


def test_rllib_config_errors_name_the_field():
    from chute_env.params import ConfigError
    from chute_env.train.rllib_backend import check_rllib_config

    cfg = load_train_config("rllib_ppo")
    for update, needle in (({"algo": "DQN"}, "algo"), ({"hyperparams": {"foo": 1}}, "hyperparams")):
        with pytest.raises(ConfigError, match=needle):
            check_rllib_config(cfg.model_copy(update=update))
    assert np.isfinite(cfg.total_timesteps)
