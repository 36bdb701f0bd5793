"""Callbacks: evaluation on held-out seeds with the benchmark's metrics, and Rerun logging of training."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from chute_env.agents.base import Controller
from chute_env.envs import LEVELS
from chute_env.eval.benchmark import fly_test_set, metrics
from chute_env.fileio import atomic_write
from chute_env.observation import obs_transform


class LiveModel(Controller):
    """The model being trained as a controller, normalising observations with the current VecNormalize stats."""

    name = "live"

    def __init__(self, model, vecnorm=None, deterministic: bool = True, frame: str = "enu") -> None:
        self.model, self.vecnorm, self.deterministic = model, vecnorm, deterministic
        self.tf = obs_transform(frame)
        self._state, self._start = None, True

    def reset(self, seed=None, infos=None):
        super().reset(seed)
        self._state, self._start = None, True  # recurrent policies start each episode from a zero state

    def act_batch(self, obs):
        o = self.tf(np.asarray(obs, dtype=np.float32))
        if self.vecnorm is not None:
            o = self.vecnorm.normalize_obs(o)
        a, self._state = self.model.predict(o, state=self._state, episode_start=np.full(len(o), self._start),
                                            deterministic=self.deterministic)
        self._start = False
        return np.asarray(a, dtype=np.int64).reshape(len(o))


class SeededEval(BaseCallback):
    """Every ``every_calls`` vectorized steps, fly the held-out seeds with the current policy, log the
    benchmark metrics (eval/cep50_m, eval/mean_miss_m, eval/within_50m), and keep the best model by CEP50.

    ``eval.json`` is rewritten after every evaluation, and a resumed run starts from the history (and the best
    CEP50) it finds there: an interrupted run keeps its evaluations, and its best model is replaced only by a
    better one."""

    def __init__(self, cfg, run_dir: Path, every_calls: int, on_eval=None) -> None:
        super().__init__()
        self.cfg, self.run_dir, self.every_calls, self.on_eval = cfg, Path(run_dir), every_calls, on_eval
        path = self.run_dir / "eval.json"
        self.history: list[dict] = json.loads(path.read_text()) if path.is_file() else []
        self.best = min((e["cep50_m"] for e in self.history), default=np.inf)

    def _evaluate(self) -> dict:
        vecnorm = self.model.get_vec_normalize_env()
        seeds = list(range(self.cfg.eval.seed, self.cfg.eval.seed + self.cfg.eval.episodes))
        res = fly_test_set(LEVELS[self.cfg.env_id], lambda: LiveModel(self.model, vecnorm, self.cfg.eval.deterministic,
                                                                     self.cfg.observation_frame),
                           seeds, len(seeds), overrides=self.cfg.scenario_overrides)
        return metrics(res)

    def _on_step(self) -> bool:
        if self.n_calls % self.every_calls:
            return True
        m = self._evaluate()
        m["timesteps"] = int(self.num_timesteps)
        self.history.append(m)
        atomic_write(self.run_dir / "eval.json", json.dumps(self.history, indent=2) + "\n")
        for k in ("cep50_m", "cep90_m", "mean_miss_m", "within_50m", "within_100m"):
            self.logger.record(f"eval/{k}", m[k])
        if m["cep50_m"] < self.best:
            self.best = m["cep50_m"]
            self.model.save(self.run_dir / "best_model.zip")
            vn = self.model.get_vec_normalize_env()
            if vn is not None:
                vn.save(str(self.run_dir / "best_vecnormalize.pkl"))
        if self.on_eval is not None:
            self.on_eval(self, m)
        return True


class RerunTraining(BaseCallback):
    """Learning curves on a ``timesteps`` timeline (episode return, miss, success, losses) and, every n
    evaluations, one whole evaluation drop."""

    def __init__(self, cfg, run_dir: Path) -> None:
        super().__init__()
        import rerun as rr

        from chute_env.rerun_log import RrdFile

        self.rr, self.cfg = rr, cfg
        if cfg.rerun.live:
            self.file = None
            self.rec = rr.RecordingStream("chute_env_training")
            self.rec.spawn()
        else:
            self.file = RrdFile(Path(run_dir) / "training.rrd", prefixes=[], plots=False)
            self.rec = self.file.rec
        self.n_evals = 0

    def _scalar(self, path: str, value: float) -> None:
        self.rec.set_time("timesteps", sequence=int(self.num_timesteps))
        self.rec.log(path, self.rr.Scalars(float(value)))

    def _on_step(self) -> bool:
        for info, done in zip(self.locals.get("infos", []), self.locals.get("dones", []), strict=False):
            if done and "miss_distance_m" in info:
                self._scalar("train/miss_distance_m", info["miss_distance_m"])
                self._scalar("train/is_success", float(info["is_success"]))
                if "episode" in info:
                    self._scalar("train/episode_return", info["episode"]["r"])
        return True

    def _on_rollout_end(self) -> None:
        for key, value in self.model.logger.name_to_value.items():
            if key.startswith("train/") and np.isfinite(value):
                self._scalar(f"losses/{key[6:]}", value)

    def on_eval(self, evaluator: SeededEval, m: dict) -> None:
        for k in ("cep50_m", "mean_miss_m", "within_50m"):
            self._scalar(f"eval/{k}", m[k])
        self.n_evals += 1
        if self.n_evals % self.cfg.rerun.every_n_evals == 0:
            self._log_eval_drop(evaluator)

    def _log_eval_drop(self, evaluator: SeededEval) -> None:
        from chute_env.rerun_log import log_drop

        vecnorm = self.model.get_vec_normalize_env()
        frame = self.cfg.observation_frame
        res = fly_test_set(LEVELS[self.cfg.env_id], lambda: LiveModel(self.model, vecnorm, frame=frame),
                           [self.cfg.eval.seed], 1, log_rate_hz=5.0, overrides=self.cfg.scenario_overrides)
        d = res["drops"][0]
        log_drop(self.rec, d["columns"], z_ground=d["z_ground"], system=d["system"], wind_profile=d["wind"],
                 prefix=f"eval_drops/step_{int(self.num_timesteps)}", miss_m=d["miss"])

    def _on_training_end(self) -> None:
        self.close()

    def close(self) -> None:
        """Finish the recording (also after an interrupted run: it then holds the training so far)."""
        if self.file is not None:
            self.file.close()
            self.file = None
