"""Load a trained Stable-Baselines3 policy as a controller -- carefully, because loading is code execution.

An SB3 zip (and VecNormalize statistics) unpickles Python objects. The shipped policy is loaded only after its
files' sha256 match the ``manifest.json`` beside them; any other file needs ``trust=True`` (``--trust`` on the
command line), otherwise loading is refused with an explanation.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

import chute_env
from chute_env.agents.base import Controller, register

SHIPPED_POLICY_DIR = Path(chute_env.__file__).resolve().parent / "policies" / "landing"


class UntrustedFileError(PermissionError):
    """A policy file would be unpickled without a verified checksum or an explicit trust decision."""


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def verify_or_refuse(path: Path, *, trust: bool, manifest: dict | None) -> None:
    """Allow loading ``path`` if its sha256 matches the manifest entry, or if the caller trusts it."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    recorded = (manifest or {}).get("sha256", {}).get(path.name)
    if recorded is not None:
        actual = sha256_of(path)
        if actual != recorded:
            raise UntrustedFileError(f"{path}: sha256 {actual} does not match the recorded {recorded}; the file was "
                                     "changed after it was shipped, refusing to unpickle it")
        return
    if not trust:
        raise UntrustedFileError(
            f"{path}: loading an SB3 file unpickles arbitrary Python objects, i.e. runs code from the file. It has no "
            "recorded checksum here; pass trust=True (--trust) only if you know where the file comes from.")


@register
class SB3Policy(Controller):
    """A trained SB3 policy (PPO, A2C, DQN...) acting on the (optionally VecNormalize-normalised) observation."""

    name = "sb3"

    def __init__(self, path: str | Path | None = None, *, trust: bool = False, algo: str | None = None,
                 vecnormalize: str | Path | None = None, deterministic: bool = True,
                 observation_frame: str | None = None) -> None:
        folder = SHIPPED_POLICY_DIR if path is None else Path(path)
        manifest_path = (folder if folder.is_dir() else folder.parent) / "manifest.json"
        manifest = json.loads(manifest_path.read_text()) if manifest_path.is_file() else None
        model_path = folder / "model.zip" if folder.is_dir() else folder
        if vecnormalize is None and folder.is_dir() and (folder / "vecnormalize.pkl").is_file():
            vecnormalize = folder / "vecnormalize.pkl"
        verify_or_refuse(model_path, trust=trust, manifest=manifest)
        if vecnormalize is not None:
            verify_or_refuse(Path(vecnormalize), trust=trust, manifest=manifest)
        import stable_baselines3 as sb3

        algo = algo or (manifest or {}).get("algo", "PPO")
        self.model = getattr(sb3, algo).load(str(model_path), device="cpu")
        self.obs_rms = None
        if vecnormalize is not None:
            import pickle

            with open(vecnormalize, "rb") as f:
                vn = pickle.load(f)  # verified or trusted above
            self.obs_rms, self.clip_obs, self.epsilon = vn.obs_rms, vn.clip_obs, vn.epsilon
        self.deterministic = deterministic
        self.frame = observation_frame or (manifest or {}).get("observation_frame", "enu")
        if self.frame not in ("enu", "heading"):
            raise ValueError(f"observation_frame {self.frame!r}: allowed 'enu', 'heading'")

    def reset(self, seed=None, infos=None):
        super().reset(seed)
        self._state, self._start = None, True  # recurrent policies start each episode from a zero state

    def act_batch(self, obs):
        o = np.asarray(obs, dtype=np.float32)
        if self.frame == "heading":
            from chute_env.observation import heading_frame

            o = heading_frame(o)
        if self.obs_rms is not None:
            o = np.clip((o - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon),
                        -self.clip_obs, self.clip_obs).astype(np.float32)
        actions, self._state = self.model.predict(o, state=getattr(self, "_state", None),
                                                  episode_start=np.full(len(o), getattr(self, "_start", True)),
                                                  deterministic=self.deterministic)
        self._start = False
        return np.asarray(actions, dtype=np.int64).reshape(len(o))
