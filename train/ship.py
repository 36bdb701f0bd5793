"""Package a trained run as the shipped policy: model, VecNormalize statistics, config, checksums, curve."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import yaml

from chute_env.agents.sb3_policy import SHIPPED_POLICY_DIR, sha256_of, shipped_checksums
from chute_env.fileio import replace_folder, write_file
from chute_env.params import ConfigError, read_yaml, validate_model
from chute_env.train.config import TrainConfig
from chute_env.train.runner import learning_curve


def learning_curve_png(curve: np.ndarray, evals: list[dict]) -> bytes:
    """Training return (mean of the last 100 episodes, :func:`learning_curve`) and the held-out CEP50 of the
    evaluations (eval.json) against environment steps."""
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 3.5), dpi=100)
    canvas = FigureCanvasAgg(fig)
    a, b = fig.subplots(1, 2)
    a.plot(curve[:, 0], curve[:, 1])
    a.set_xlabel("environment steps")
    a.set_ylabel("episode return (mean of 100)")
    a.set_title("training")
    if evals:
        b.plot([e["timesteps"] for e in evals], [e["cep50_m"] for e in evals], "o-")
    b.set_xlabel("environment steps")
    b.set_ylabel("CEP50 on held-out seeds (m)")
    b.set_title("evaluation")
    fig.tight_layout()
    buf = io.BytesIO()
    canvas.print_png(buf)
    return buf.getvalue()


def ship_policy(run_dir: Path, dest: Path = SHIPPED_POLICY_DIR, *, wall_time_s: float | None = None,
                warn=None) -> Path:
    """Package the run's best model as the policy folder ``dest``: model, VecNormalize statistics, config,
    learning curve and manifest.json (sha256 of each pickled file).

    Everything is read and checked before the first write, and ``dest`` is built beside itself and swapped in
    whole, so a run that lacks a file leaves the shipped policy as it was. ``warn(message)`` hears about a run
    that was never evaluated on held-out seeds (it is packaged, but its manifest says so)."""
    run_dir, dest = Path(run_dir), Path(dest)
    if not run_dir.is_dir():
        raise ConfigError(f"--ship {run_dir}: no such run folder")
    for name in ("best_model.zip", "config.yaml", "run.json", "monitor.csv"):
        if not (run_dir / name).is_file():
            raise ConfigError(f"--ship {run_dir}: not a finished run folder (no {name})")
    cfg = validate_model(TrainConfig, read_yaml(run_dir / "config.yaml"), source=str(run_dir / "config.yaml"))
    run = _read_json(run_dir / "run.json")
    evals = _read_json(run_dir / "eval.json") if (run_dir / "eval.json").is_file() else []
    if not isinstance(run, dict) or not isinstance(evals, list):
        raise ConfigError(f"--ship {run_dir}: run.json must be an object and eval.json a list")
    try:
        best = min(evals, key=lambda e: e["cep50_m"]) if evals else None
    except (TypeError, KeyError):
        raise ConfigError(f"{run_dir / 'eval.json'}: every evaluation needs a number cep50_m") from None
    if best is None and warn is not None:
        warn(f"{run_dir} was never evaluated on held-out seeds: shipping its final model without a CEP "
             "(manifest best_eval: null); run `chute eval` on it before relying on it")
    curve = learning_curve(run_dir)
    png = learning_curve_png(curve, evals)
    pickled = ["model.zip"] + (["vecnormalize.pkl"] if (run_dir / "best_vecnormalize.pkl").is_file() else [])
    sources = {"model.zip": run_dir / "best_model.zip", "vecnormalize.pkl": run_dir / "best_vecnormalize.pkl"}
    with replace_folder(dest, marker="manifest.json", what="a policy folder", option="--dest") as tmp:
        for f in pickled:
            shutil.copyfile(sources[f], tmp / f)
        write_file(tmp / "config.yaml", yaml.safe_dump(cfg.model_dump(), sort_keys=False))
        write_file(tmp / "learning_curve.png", png)
        manifest = {
            "algo": cfg.algo,
            "env_id": cfg.env_id,
            "observation_frame": cfg.observation_frame,
            "wind_estimate": cfg.wind_estimate,
            "sha256": {f: sha256_of(tmp / f) for f in pickled},
            "total_timesteps": cfg.total_timesteps,
            "best_eval": best,
            "final_training_return": float(curve[-1, 1]) if len(curve) else None,
            "training_wall_time_s": wall_time_s,
            "git_commit": run.get("git_commit"),
            "chute_env_version": run.get("chute_env_version"),
        }
        write_file(tmp / "manifest.json", json.dumps(manifest, indent=2, default=_np) + "\n")
    shipped_checksums.cache_clear()
    return dest


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (ValueError, RecursionError):
        raise ConfigError(f"{path}: not valid JSON") from None


def _np(o):
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(type(o).__name__)
