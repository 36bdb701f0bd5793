"""Training: a smoke run that writes a run folder, resumes, loads and evaluates; config validation; frequency
arithmetic; determinism."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from chute_env.agents.sb3_policy import SB3Policy  # noqa: E402
from chute_env.eval.benchmark import fly_test_set  # noqa: E402
from chute_env.params import ConfigError  # noqa: E402
from chute_env.train.config import load_train_config, parse_overrides, steps_to_calls  # noqa: E402
from chute_env.train.runner import latest_checkpoint, train  # noqa: E402

SMOKE = Path(__file__).resolve().parent.parent / "configs" / "train" / "smoke.yaml"


def _returns(run_dir):
    rows = list(csv.reader(open(run_dir / "monitor.csv")))[2:]
    return [float(r[0]) for r in rows]


def test_smoke_run_resume_load_evaluate(tmp_path):
    cfg = load_train_config(SMOKE)
    run = train(cfg, runs_root=tmp_path, progress_bar=False)
    assert run.parent.name == "smoke"
    for name in ("config.yaml", "run.json", "monitor.csv", "final_model.zip", "final_vecnormalize.pkl",
                 "best_model.zip", "eval.json", "tb"):
        assert (run / name).exists(), name
    assert latest_checkpoint(run)[1] == 2048
    # resume to a larger budget from the latest checkpoint, in the same folder
    import yaml

    data = yaml.safe_load((run / "config.yaml").read_text())
    data["total_timesteps"] = 3072
    (run / "config.yaml").write_text(yaml.safe_dump(data))
    before = json.loads((run / "eval.json").read_text())
    from chute_env.train.callbacks import SeededEval

    assert before and SeededEval(cfg, run, 1).best == min(e["cep50_m"] for e in before)  # a resume keeps the bar
    train(resume=run, progress_bar=False, trust=True)
    assert latest_checkpoint(run)[1] == 3072
    after = json.loads((run / "eval.json").read_text())
    assert after[:len(before)] == before and len(after) > len(before)  # the history goes on, not over
    # the final model loads (trusted: it is our own file) and flies the benchmark
    ctrl = SB3Policy(run / "final_model.zip", trust=True, vecnormalize=run / "final_vecnormalize.pkl")
    res = fly_test_set("landing_calm", lambda: ctrl, [1, 2], 2)
    assert np.all(np.isfinite(res["miss"])) and res["landed"].all()


def test_same_seed_same_learning_curve(tmp_path):
    cfg = load_train_config(SMOKE, ["total_timesteps=1024", "eval.freq_steps=100000"])
    a = train(cfg, runs_root=tmp_path / "a", progress_bar=False)
    b = train(cfg, runs_root=tmp_path / "b", progress_bar=False)
    assert len(_returns(a)) > 3 and _returns(a) == _returns(b)


def test_frequency_arithmetic():
    assert steps_to_calls(50_000, 8) == 6250
    assert steps_to_calls(1000, 32) == 31
    assert steps_to_calls(10, 32) == 1  # at least every vectorized step


@pytest.mark.parametrize("override, field", [
    (["learning_rat=3"], "learning_rat"),
    (["n_envs=zero"], "n_envs"),
    (["algo=SAC"], "algo"),
    (["eval.episodes=-1"], "eval.episodes"),
    (["env_id=chute_env/Nope-v0"], "env_id"),
])
def test_bad_config_names_the_key(override, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_train_config(SMOKE, override)


def test_unknown_hyperparameter_is_rejected(tmp_path):
    cfg = load_train_config(SMOKE, ["hyperparams.n_stepz=64"])
    with pytest.raises(ConfigError, match="n_stepz"):
        train(cfg, runs_root=tmp_path, progress_bar=False)


def test_parse_overrides():
    assert parse_overrides(["a.b=3", "c=[1, 2]", "d=x"]) == {"a": {"b": 3}, "c": [1, 2], "d": "x"}
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        parse_overrides(["nokey"])


def test_untrusted_checkpoint_is_refused(tmp_path):
    cfg = load_train_config(SMOKE, ["total_timesteps=512", "eval.freq_steps=100000"])
    run = train(cfg, runs_root=tmp_path, progress_bar=False)
    with pytest.raises(PermissionError, match="trust"):
        SB3Policy(run / "final_model.zip")


def test_ctrl_c_saves_a_checkpoint_and_resume_continues(tmp_path, monkeypatch):
    from chute_env.train import callbacks

    original = callbacks.SeededEval._on_step

    def interrupt(self):
        if self.n_calls == 300:
            raise KeyboardInterrupt
        return original(self)

    monkeypatch.setattr(callbacks.SeededEval, "_on_step", interrupt)
    cfg = load_train_config(SMOKE, ["checkpoint_freq_steps=100000", "eval.freq_steps=100000"])
    with pytest.raises(KeyboardInterrupt):
        train(cfg, runs_root=tmp_path, progress_bar=False)
    run = next((tmp_path / "smoke").iterdir())
    path, steps = latest_checkpoint(run)
    assert steps == 300 * cfg.n_envs and (run / "checkpoints" / f"ckpt_vecnormalize_{steps}_steps.pkl").is_file()
    monkeypatch.setattr(callbacks.SeededEval, "_on_step", original)
    train(resume=run, progress_bar=False, trust=True)
    assert (run / "final_model.zip").is_file()


def test_rerun_training_log(tmp_path):
    pytest.importorskip("rerun")
    from .test_rerun import read_entities

    cfg = load_train_config(SMOKE, ["rerun.enabled=true", "rerun.every_n_evals=1", "eval.freq_steps=1024"])
    run = train(cfg.model_copy(update={"env_kwargs": {"episode": {"time_limit_s": 40.0}}}), runs_root=tmp_path,
                progress_bar=False)
    ents = read_entities(run / "training.rrd")
    assert "/train/miss_distance_m" in ents and "/eval/cep50_m" in ents
    assert any(e.startswith("/eval_drops/step_") and e.endswith("/system") for e in ents)
    assert any(e.startswith("/losses/") for e in ents)


@pytest.mark.parametrize("vectorization", ["dummy", "native"])
def test_vectorization_and_heading_frame(tmp_path, vectorization):
    cfg = load_train_config(SMOKE, [f"vectorization={vectorization}", "observation_frame=heading",
                                    "total_timesteps=512", "eval.freq_steps=512", "n_envs=2"])
    run = train(cfg, runs_root=tmp_path, progress_bar=False)
    assert (run / "monitor.csv").is_file() and (run / "final_model.zip").is_file()
    ctrl = SB3Policy(run / "final_model.zip", trust=True, vecnormalize=run / "final_vecnormalize.pkl",
                     observation_frame="heading")
    assert fly_test_set("landing_calm", lambda: ctrl, [5], 1)["landed"].all()


@pytest.mark.parametrize("algo, extra", [
    ("A2C", "hyperparams: {n_steps: 16}"),
    ("DQN", "hyperparams: {learning_starts: 64, buffer_size: 2000, train_freq: 4}"),
    ("RecurrentPPO", "policy: MlpLstmPolicy\nhyperparams: {n_steps: 64, batch_size: 64, n_epochs: 1}"),
])
def test_other_algorithms_train_and_evaluate(tmp_path, algo, extra):
    if algo == "RecurrentPPO":
        pytest.importorskip("sb3_contrib")
    path = tmp_path / f"{algo}.yaml"
    path.write_text(f"env_id: chute_env/LandingCalm-v0\nalgo: {algo}\nn_envs: 4\ntotal_timesteps: 512\n"
                    f"eval: {{freq_steps: 512, seed: 900000, episodes: 2}}\n{extra}\n")
    run = train(load_train_config(path), runs_root=tmp_path, progress_bar=False)
    evals = __import__("json").loads((run / "eval.json").read_text())
    assert len(evals) == 1 and evals[0]["landed"] == 2


def test_ship_packages_a_finished_run_whole(tmp_path):
    import json

    from chute_env.agents.sb3_policy import sha256_of
    from chute_env.train.ship import ship_policy

    run = train(load_train_config(SMOKE, ["total_timesteps=1024", "eval.freq_steps=512"]), runs_root=tmp_path,
                progress_bar=False)
    dest = ship_policy(run, tmp_path / "policy")
    manifest = json.loads((dest / "manifest.json").read_text())
    assert set(manifest["sha256"]) == {"model.zip", "vecnormalize.pkl"}
    assert all(sha256_of(dest / f) == h for f, h in manifest["sha256"].items())
    assert manifest["best_eval"]["cep50_m"] > 0 and (dest / "learning_curve.png").stat().st_size > 1000
    ctrl = SB3Policy(dest, pinned_sha256=list(manifest["sha256"].values()))
    assert fly_test_set("landing_calm", lambda: ctrl, [1], 1)["landed"].all()
