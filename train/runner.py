"""``chute train``: a run folder per training, resumable, with checkpoints, evaluation and logs.

runs/<config-name>/<YYYYmmdd-HHMMSS>/
    config.yaml            the resolved configuration
    run.json               package version, git commit, command line, start time
    monitor.csv            per-episode return, length, miss, success (SB3 VecMonitor)
    tb/                    TensorBoard logs
    checkpoints/           ckpt_<steps>_steps.zip and ckpt_vecnormalize_<steps>_steps.pkl
    best_model.zip, best_vecnormalize.pkl    best held-out CEP50
    final_model.zip, final_vecnormalize.pkl
    eval.json              the held-out evaluations
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from chute_env import __version__
from chute_env.agents.sb3_policy import algo_class, read_verified
from chute_env.envs import LEVELS
from chute_env.fileio import atomic_write
from chute_env.observation import obs_transform
from chute_env.params import ConfigError, read_yaml, validate_model
from chute_env.train.config import TrainConfig, check_hyperparams, steps_to_calls


def _policy_kwargs(kw: dict) -> dict:
    import torch

    kw = dict(kw)
    if isinstance(kw.get("activation_fn"), str):
        acts = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU, "elu": torch.nn.ELU}
        if kw["activation_fn"] not in acts:
            raise ConfigError(f"policy_kwargs.activation_fn {kw['activation_fn']!r}: allowed {sorted(acts)}")
        kw["activation_fn"] = acts[kw["activation_fn"]]
    return kw


def make_vec_env(cfg: TrainConfig, run_dir: Path | None):
    """The training VecEnv (native batched by default), with VecMonitor and, if enabled, VecNormalize."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor, VecNormalize

    info_keys = ("miss_distance_m", "is_success")
    if cfg.vectorization == "native":
        from chute_env.envs.sb3_vec import SB3LandingVecEnv

        venv = SB3LandingVecEnv(num_envs=cfg.n_envs, scenario=LEVELS[cfg.env_id], seed=cfg.seed,
                                obs_transform=obs_transform(cfg.observation_frame), **cfg.scenario_overrides)
    else:
        import gymnasium as gym

        cls = SubprocVecEnv if cfg.vectorization == "subproc" else DummyVecEnv
        env_id, kwargs, frame = cfg.env_id, cfg.env_kwargs, cfg.observation_frame

        def make():
            env = gym.make(env_id, **kwargs)
            return gym.wrappers.TransformObservation(env, obs_transform(frame), env.observation_space)

        venv = cls([make for _ in range(cfg.n_envs)])
        venv.seed(cfg.seed)
    venv = VecMonitor(venv, filename=str(run_dir / "monitor.csv") if run_dir else None, info_keywords=info_keys)
    if cfg.normalize.enabled:
        n = cfg.normalize
        venv = VecNormalize(venv, norm_obs=n.norm_obs, norm_reward=n.norm_reward, clip_obs=n.clip_obs,
                            clip_reward=n.clip_reward, gamma=cfg.hyperparams.get("gamma", 0.99))
    return venv


def check_config(cfg: TrainConfig) -> None:
    """Everything about a config that only the algorithm can tell, checked before anything is written."""
    check_hyperparams(algo_class(cfg.algo), cfg.hyperparams)
    _policy_kwargs(cfg.policy_kwargs)


def build_model(cfg: TrainConfig, venv, run_dir: Path | None):
    cls = algo_class(cfg.algo)
    check_hyperparams(cls, cfg.hyperparams)
    return cls(cfg.policy, venv, seed=cfg.seed, policy_kwargs=_policy_kwargs(cfg.policy_kwargs), verbose=0,
               tensorboard_log=str(run_dir / "tb") if run_dir else None, device="cpu", **cfg.hyperparams)


def _git_commit() -> str | None:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                              cwd=Path(__file__).resolve().parent).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def new_run_dir(cfg: TrainConfig, root: Path) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    run_dir = root / cfg.name / stamp
    if not run_dir.resolve().is_relative_to(Path(root).resolve()):  # the name pattern forbids it; never write outside
        raise ConfigError(f"run name {cfg.name!r} leads outside {root}")
    k = 1
    while run_dir.exists():
        run_dir = root / cfg.name / f"{stamp}-{k}"
        k += 1
    run_dir.mkdir(parents=True)
    atomic_write(run_dir / "config.yaml", yaml.safe_dump(cfg.model_dump(), sort_keys=False))
    atomic_write(run_dir / "run.json", json.dumps({"chute_env_version": __version__, "git_commit": _git_commit(),
                                                   "argv": sys.argv, "started": time.strftime("%Y-%m-%dT%H:%M:%S")},
                                                  indent=2) + "\n")
    return run_dir


def latest_checkpoint(run_dir: Path) -> tuple[Path, int] | None:
    best = None
    for p in (run_dir / "checkpoints").glob("ckpt_*_steps.zip"):
        m = re.fullmatch(r"ckpt_(\d+)_steps\.zip", p.name)
        if m and (best is None or int(m.group(1)) > best[1]):
            best = (p, int(m.group(1)))
    return best


def train(cfg: TrainConfig | None = None, *, runs_root: Path = Path("runs"), resume: Path | None = None,
          progress_bar: bool = True, trust: bool = False) -> Path:
    """Train (or resume) and return the run folder.

    Resuming unpickles the run's latest checkpoint and VecNormalize statistics: code from that folder runs, so it
    needs ``trust=True`` (``--trust``), as for any SB3 file not shipped with the package. A new run whose model
    cannot be built leaves no run folder behind."""
    import torch

    if resume is None and cfg is not None and cfg.backend == "rllib":
        return _train_rllib(cfg, Path(runs_root))
    if resume is not None:
        cfg, run_dir, ckpt = _resumable(Path(resume), trust)
    else:
        check_config(cfg)
        ckpt, run_dir = None, new_run_dir(cfg, Path(runs_root))
    torch.set_num_threads(cfg.torch_threads)
    try:
        model = _model(cfg, run_dir, ckpt)
    except BaseException:
        if resume is None:
            _remove_run_dir(run_dir, Path(runs_root))
        raise
    callbacks, evaluator, rerun_cb = _callbacks(cfg, run_dir)
    remaining = cfg.total_timesteps - model.num_timesteps
    try:
        if remaining > 0:
            from stable_baselines3.common.callbacks import CallbackList

            model.learn(remaining, callback=CallbackList(callbacks), reset_num_timesteps=ckpt is None,
                        progress_bar=progress_bar, tb_log_name="run")
    except KeyboardInterrupt:
        _save_checkpoint(model, run_dir)
        if rerun_cb is not None:
            rerun_cb.close()
        print(f"\ninterrupted: checkpoint saved at {model.num_timesteps} steps; resume with "
              f"chute train --resume {run_dir} --trust", file=sys.stderr)
        raise
    _save_final(model, run_dir, evaluator.history)
    return run_dir


def _train_rllib(cfg: TrainConfig, runs_root: Path) -> Path:
    """A run on the RLlib backend (:mod:`chute_env.train.rllib_backend`); a run that fails to start leaves no
    folder."""
    from chute_env.agents.rllib_policy import import_rllib
    from chute_env.train.rllib_backend import check_rllib_config, train_rllib

    import_rllib()
    check_rllib_config(cfg)
    run_dir = new_run_dir(cfg, runs_root)
    try:
        return train_rllib(cfg, run_dir)
    except BaseException:
        _remove_run_dir(run_dir, runs_root)
        raise


def train_task(job: tuple) -> dict:
    """One run of a fan-out (:func:`chute_env.train.config.expand_runs`) as a task for any executor
    (:mod:`chute_env.executor`): (config as a dict, runs root) in; its run folder and evaluations out."""
    data, runs_root = job
    cfg = validate_model(TrainConfig, data, source=f"run {data.get('name')}")
    run_dir = train(cfg, runs_root=Path(runs_root), progress_bar=False)
    return {"name": cfg.name, "run_dir": str(run_dir), "eval": json.loads((run_dir / "eval.json").read_text())}


def _resumable(run_dir: Path, trust: bool):
    """(config, run folder, (model bytes, VecNormalize bytes or None)) of a run's latest checkpoint, verified or
    trusted; what is unpickled later is exactly these bytes."""
    if not (run_dir / "config.yaml").is_file():
        raise ConfigError(f"--resume {run_dir}: not a run folder (no config.yaml)")
    cfg = validate_model(TrainConfig, read_yaml(run_dir / "config.yaml"), source=str(run_dir / "config.yaml"))
    check_config(cfg)
    ckpt = latest_checkpoint(run_dir)
    if ckpt is None:
        raise ConfigError(f"--resume {run_dir}: no checkpoint in {run_dir / 'checkpoints'}")
    vn_path = _vecnormalize_of(run_dir, ckpt[1])
    model_bytes = read_verified(ckpt[0], trust=trust)
    vn_bytes = read_verified(vn_path, trust=trust) if vn_path.is_file() else None
    return cfg, run_dir, (model_bytes, vn_bytes)


def _vecnormalize_of(run_dir: Path, steps: int) -> Path:
    return run_dir / "checkpoints" / f"ckpt_vecnormalize_{steps}_steps.pkl"


def _model(cfg: TrainConfig, run_dir: Path, ckpt):
    """A new model on the training VecEnv, or the checkpoint's (bytes verified by the caller) with its statistics."""
    import io
    import pickle

    from stable_baselines3.common.vec_env import VecNormalize

    venv = make_vec_env(cfg, run_dir)
    if ckpt is None:
        return build_model(cfg, venv, run_dir)
    model_bytes, vn_bytes = ckpt
    if isinstance(venv, VecNormalize) and vn_bytes is not None:
        stats = pickle.loads(vn_bytes)  # what VecNormalize.load does, on the checked bytes
        stats.set_venv(venv.venv)
        venv = stats
    return algo_class(cfg.algo).load(io.BytesIO(model_bytes), env=venv, device="cpu",
                                     tensorboard_log=str(run_dir / "tb"))


def _callbacks(cfg: TrainConfig, run_dir: Path):
    """Checkpoints, the held-out evaluation and (if enabled) Rerun logging: (all, evaluator, rerun callback)."""
    from stable_baselines3.common.callbacks import CheckpointCallback

    from chute_env.train.callbacks import RerunTraining, SeededEval

    callbacks = [CheckpointCallback(steps_to_calls(cfg.checkpoint_freq_steps, cfg.n_envs), str(run_dir / "checkpoints"),
                                    name_prefix="ckpt", save_vecnormalize=True)]
    rerun_cb = RerunTraining(cfg, run_dir) if cfg.rerun.enabled else None
    if rerun_cb is not None:
        callbacks.append(rerun_cb)
    evaluator = SeededEval(cfg, run_dir, steps_to_calls(cfg.eval.freq_steps, cfg.n_envs),
                           on_eval=rerun_cb.on_eval if rerun_cb else None)
    callbacks.append(evaluator)
    return callbacks, evaluator, rerun_cb


def _save_final(model, run_dir: Path, evaluations: list[dict]) -> None:
    """The final model and statistics, the evaluation history (the whole run's, resumed parts included: the
    evaluator starts from the eval.json it finds), and a best model if no evaluation chose one."""
    model.save(run_dir / "final_model.zip")
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(str(run_dir / "final_vecnormalize.pkl"))
    atomic_write(run_dir / "eval.json", json.dumps(evaluations, indent=2) + "\n")
    if not (run_dir / "best_model.zip").exists():  # no evaluation ran: the final model is the best we have
        model.save(run_dir / "best_model.zip")
        if vn is not None:
            vn.save(str(run_dir / "best_vecnormalize.pkl"))


def _remove_run_dir(run_dir: Path, root: Path) -> None:
    """Remove a run folder that never trained, and the folders above it that it alone filled."""
    import shutil

    shutil.rmtree(run_dir, ignore_errors=True)
    for d in (run_dir.parent, root):
        try:
            d.rmdir()
        except OSError:
            break


def _save_checkpoint(model, run_dir: Path) -> None:
    (run_dir / "checkpoints").mkdir(exist_ok=True)
    steps = model.num_timesteps
    model.save(run_dir / "checkpoints" / f"ckpt_{steps}_steps.zip")
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(str(run_dir / "checkpoints" / f"ckpt_vecnormalize_{steps}_steps.pkl"))


def learning_curve(run_dir: Path) -> np.ndarray:
    """(timesteps, mean return over the last 100 episodes) from the run's monitor.csv (SB3's ``load_results``)."""
    from stable_baselines3.common.monitor import LoadMonitorResultsError, load_results

    try:
        df = load_results(str(run_dir))
    except (LoadMonitorResultsError, ValueError, KeyError) as exc:
        raise ConfigError(f"{run_dir / 'monitor.csv'}: not a readable SB3 monitor file ({exc})") from None
    r, length = df["r"].to_numpy(dtype=float), df["l"].to_numpy(dtype=float)
    steps = np.cumsum(length)
    smooth = np.convolve(r, np.ones(100) / 100, mode="valid") if len(r) >= 100 else r
    return np.stack([steps[len(steps) - len(smooth):], smooth], axis=1)
