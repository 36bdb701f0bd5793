"""RLlib as a training backend (the [rllib] extra): a short PPO run on the native batched env learns to beat `none`
on held-out drops, and its module loads as the `rllib` controller only with trust. Skipped without RLlib."""

import json

import pytest

pytest.importorskip("ray.rllib")

from chute_env.agents import make_controller  # noqa: E402
from chute_env.agents.sb3_policy import UntrustedFileError  # noqa: E402
from chute_env.eval.benchmark import fly_test_set, metrics  # noqa: E402
from chute_env.train.config import load_train_config  # noqa: E402
from chute_env.train.runner import train  # noqa: E402


@pytest.mark.slow
def test_rllib_ppo_learns_to_beat_no_control(tmp_path):
    """A few minutes of PPO on RLlib (410k steps of LandingCalm-v0 through the native batched env): on 20 held-out
    drops its greedy module beats the `none` controller's CEP50; the best module is saved, loads as the `rllib`
    controller only with trust, and flies the held-out drops to exactly the CEP50 the run recorded."""
    base = load_train_config("rllib_ppo")
    cfg = base.model_copy(update={"total_timesteps": 410_000,
                                  "eval": base.eval.model_copy(update={"freq_steps": 205_000})})
    run = train(cfg, runs_root=tmp_path)
    ev = json.loads((run / "eval.json").read_text())
    assert ev and ev[-1]["timesteps"] >= 410_000 and (run / "rllib_checkpoint").is_dir()
    seeds = list(range(cfg.eval.seed, cfg.eval.seed + cfg.eval.episodes))
    learned = metrics(fly_test_set("landing_calm", lambda: make_controller("rllib", path=str(run), trust=True),
                                   seeds, len(seeds)))
    assert learned["cep50_m"] == pytest.approx(min(e["cep50_m"] for e in ev), rel=1e-9)  # the best module kept
    none = metrics(fly_test_set("landing_calm", lambda: make_controller("none"), seeds, len(seeds)))
    assert learned["cep50_m"] < none["cep50_m"]
    with pytest.raises(UntrustedFileError):
        make_controller("rllib", path=str(run))


def test_rllib_config_errors_name_the_field():
    from chute_env.params import ConfigError
    from chute_env.train.rllib_backend import check_rllib_config

    cfg = load_train_config("rllib_ppo")
    for update, needle in (({"algo": "DQN"}, "algo"), ({"hyperparams": {"foo": 1}}, "hyperparams")):
        with pytest.raises(ConfigError, match=needle):
            check_rllib_config(cfg.model_copy(update=update))
