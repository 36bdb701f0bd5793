"""Package a trained run as the shipped policy: model, VecNormalize statistics, config, checksums, curve."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import yaml

from chute_env.agents.sb3_policy import SHIPPED_POLICY_DIR, sha256_of
from chute_env.fileio import atomic_write
from chute_env.train.runner import learning_curve


def learning_curve_png(run_dir: Path) -> bytes:
    """Training return (mean of the last 100 episodes) and the held-out CEP50 against environment steps."""
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    curve = learning_curve(run_dir)
    evals = json.loads((run_dir / "eval.json").read_text()) if (run_dir / "eval.json").is_file() else []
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


def ship_policy(run_dir: Path, dest: Path = SHIPPED_POLICY_DIR, *, wall_time_s: float | None = None) -> Path:
    """Copy the run's best model into ``dest`` with manifest.json (sha256 of each pickled file)."""
    run_dir, dest = Path(run_dir), Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(run_dir / "best_model.zip", dest / "model.zip")
    files = ["model.zip"]
    if (run_dir / "best_vecnormalize.pkl").is_file():
        shutil.copyfile(run_dir / "best_vecnormalize.pkl", dest / "vecnormalize.pkl")
        files.append("vecnormalize.pkl")
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    atomic_write(dest / "config.yaml", yaml.safe_dump(cfg, sort_keys=False))
    atomic_write(dest / "learning_curve.png", learning_curve_png(run_dir))
    evals = json.loads((run_dir / "eval.json").read_text()) if (run_dir / "eval.json").is_file() else []
    best = min(evals, key=lambda e: e["cep50_m"]) if evals else None
    run = json.loads((run_dir / "run.json").read_text())
    curve = learning_curve(run_dir)
    manifest = {
        "algo": cfg["algo"],
        "env_id": cfg["env_id"],
        "observation_frame": cfg.get("observation_frame", "enu"),
        "sha256": {f: sha256_of(dest / f) for f in files},
        "total_timesteps": cfg["total_timesteps"],
        "best_eval": best,
        "final_training_return": float(curve[-1, 1]) if len(curve) else None,
        "training_wall_time_s": wall_time_s,
        "git_commit": run.get("git_commit"),
        "chute_env_version": run.get("chute_env_version"),
    }
    atomic_write(dest / "manifest.json", json.dumps(manifest, indent=2, default=_np) + "\n")
    return dest


def _np(o):
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(type(o).__name__)
