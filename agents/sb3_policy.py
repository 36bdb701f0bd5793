"""Load a trained Stable-Baselines3 policy as a controller -- carefully, because loading is code execution.

An SB3 zip (and VecNormalize statistics) unpickles Python objects: loading a file runs whatever code its author
put in it. A checksum is a trust anchor only if it does not travel with the file, so a ``manifest.json`` beside a
policy is read for its metadata (algorithm, observation frame) but never for trust. A file is loaded when

- its sha256 is one of those recorded in the manifests of the policies shipped inside the installed package
  (``chute_env/policies/*/manifest.json``; a shipped file that no longer matches its own manifest is refused even
  when trusted: the installation was changed), or
- its sha256 is in ``pinned_sha256``, a list the caller pinned on purpose (``--trust-sha256 HEX``), or
- the caller says so: ``trust=True`` in Python, ``--trust`` on ``chute simulate``, ``chute synth-drop``,
  ``chute eval`` and ``chute train --resume``.

Otherwise loading is refused with :class:`UntrustedFileError`. A suite or scenario file cannot grant trust.
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
from collections.abc import Iterable
from pathlib import Path

import numpy as np

import chute_env
from chute_env.agents.base import Controller, register
from chute_env.fileio import sha256_of  # noqa: F401  (re-exported: the checksum of manifests and pins)
from chute_env.observation import N_OBS

POLICIES_DIR = Path(chute_env.__file__).resolve().parent / "policies"
SHIPPED_POLICY_DIR = POLICIES_DIR / "landing"
ALGOS = ("PPO", "A2C", "DQN", "QRDQN", "RecurrentPPO")
TRUST_HINT = ("pass trust=True in Python or --trust on the command line (chute simulate / synth-drop / eval, "
              "chute train --resume) only if you know where the file comes from, or pin its checksum "
              "(pinned_sha256=[...], --trust-sha256 HEX)")


class UntrustedFileError(PermissionError):
    """A policy file would be unpickled without a trusted checksum or an explicit trust decision."""


@functools.lru_cache(maxsize=1)
def shipped_checksums() -> dict[str, Path]:
    """sha256 -> file, for every file recorded in a manifest of the policies inside the installed package."""
    out: dict[str, Path] = {}
    for manifest in sorted(POLICIES_DIR.glob("*/manifest.json")):
        try:
            recorded = json.loads(manifest.read_text()).get("sha256", {})
        except (OSError, ValueError):
            continue
        for name, digest in recorded.items():
            if isinstance(name, str) and isinstance(digest, str):
                out[digest.lower()] = manifest.parent / name
    return out


def algo_class(name: str):
    """The SB3 (or sb3-contrib) algorithm class of a name in :data:`ALGOS`."""
    import stable_baselines3 as sb3

    if name not in ALGOS:
        raise ValueError(f"algo {str(name)[:40]!r}: allowed {list(ALGOS)}")
    if name in ("QRDQN", "RecurrentPPO"):
        try:
            import sb3_contrib
        except ImportError:
            raise ValueError(f"algo {name}: needs sb3-contrib (pip install -e '.[contrib]')") from None
        return getattr(sb3_contrib, name)
    return getattr(sb3, name)


def _check_pins(pinned: Iterable[str]) -> set[str]:
    pins = set()
    for p in pinned:
        if not (isinstance(p, str) and len(p) == 64 and all(c in "0123456789abcdefABCDEF" for c in p)):
            raise ValueError(f"pinned sha256 {str(p)[:80]!r}: expected 64 hexadecimal digits")
        pins.add(p.lower())
    return pins


def verify_or_refuse(path: Path, *, trust: bool = False, pinned_sha256: Iterable[str] = ()) -> str:
    """Allow unpickling ``path``: returns "shipped", "pinned" or "trusted"; raises UntrustedFileError otherwise.

    The file may change after this check; :func:`read_verified` checks the very bytes it returns."""
    return _checked(path, trust, pinned_sha256)[1]


def read_verified(path: Path, *, trust: bool = False, pinned_sha256: Iterable[str] = ()) -> bytes:
    """The bytes of ``path``, once they passed the trust rule of the module docstring: what is unpickled is exactly
    what was checked (no window in which the file could be swapped)."""
    return _checked(path, trust, pinned_sha256)[0]


def _checked(path: Path, trust: bool, pinned_sha256: Iterable[str]) -> tuple[bytes, str]:
    path = Path(path)
    pins = _check_pins(pinned_sha256)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    data = path.read_bytes()
    return data, _decision(path, hashlib.sha256(data).hexdigest(), trust=trust, pins=pins)


def _decision(path: Path, actual: str, *, trust: bool, pins: set[str]) -> str:
    shipped = shipped_checksums()
    if actual in shipped:
        return "shipped"
    resolved = path.resolve()
    if resolved.parent.parent == POLICIES_DIR and resolved in shipped.values():
        raise UntrustedFileError(f"{path}: sha256 {actual} does not match the checksum shipped with chute-env; the "
                                 "installed file was changed, refusing to unpickle it (reinstall chute-env)")
    if actual in pins:
        return "pinned"
    if trust:
        return "trusted"
    raise UntrustedFileError(f"{path}: refusing to load it: loading an SB3 file unpickles Python objects, i.e. runs "
                             f"code from the file, and its sha256 {actual[:16]}... is not that of a policy shipped "
                             f"with chute-env (a manifest beside a file does not count); {TRUST_HINT}")


@register
class SB3Policy(Controller):
    """A trained SB3 policy (PPO, A2C, DQN...) acting on the (optionally VecNormalize-normalised) observation.

    ``policy`` names a policy shipped with chute-env (a folder of ``chute_env/policies``; default ``landing``);
    ``path`` a policy folder or model file of one's own instead. A policy trained on a v1 env (manifest
    ``wind_estimate: true``) runs the in-flight wind estimator itself on the v0 observations it is given
    (:class:`chute_env.wind_estimator.WindObservation`, from the reset infos), so it flies the frozen v0 drops of the
    benchmark as it would fly the v1 env.
    """

    name = "sb3"

    def __init__(self, path: str | Path | None = None, *, policy: str | None = None, trust: bool = False,
                 pinned_sha256: Iterable[str] = (), algo: str | None = None, vecnormalize: str | Path | None = None,
                 deterministic: bool = True, observation_frame: str | None = None) -> None:
        if path is not None and policy is not None:
            raise ValueError("sb3 controller: give either path (a policy of one's own) or policy (a shipped one)")
        folder = Path(path) if path is not None else shipped_policy_dir(policy or SHIPPED_POLICY_DIR.name)
        if not folder.exists():
            raise FileNotFoundError(f"sb3 policy {folder}: no such file or folder")
        meta = _manifest_metadata((folder if folder.is_dir() else folder.parent) / "manifest.json")
        model_path = folder / "model.zip" if folder.is_dir() else folder
        if vecnormalize is None and folder.is_dir() and (folder / "vecnormalize.pkl").is_file():
            vecnormalize = folder / "vecnormalize.pkl"
        algo = algo or meta.get("algo", "PPO")
        if algo not in ALGOS:
            raise ValueError(f"sb3 policy {folder}: algo {str(algo)[:40]!r}: allowed {list(ALGOS)}")
        model_bytes = read_verified(model_path, trust=trust, pinned_sha256=pinned_sha256)
        vn_bytes = None if vecnormalize is None else read_verified(Path(vecnormalize), trust=trust,
                                                                   pinned_sha256=pinned_sha256)
        self.model = algo_class(algo).load(io.BytesIO(model_bytes), device="cpu")  # the checked bytes, not the file
        self.obs_rms = None
        if vn_bytes is not None:
            import pickle

            vn = pickle.loads(vn_bytes)  # verified or trusted above
            self.obs_rms, self.clip_obs, self.epsilon = vn.obs_rms, vn.clip_obs, vn.epsilon
        self.deterministic = deterministic
        self.wind_estimate = bool(meta.get("wind_estimate", False))
        self._wind = None  # the drops' wind estimator (reset), for a wind_estimate policy given v0 rows
        self.frame = observation_frame or meta.get("observation_frame", "enu")
        if self.frame not in ("enu", "heading"):
            raise ValueError(f"observation_frame {str(self.frame)[:40]!r}: allowed 'enu', 'heading'")

    def reset(self, seed=None, infos=None):
        super().reset(seed)
        self._state, self._start = None, True  # recurrent policies start each episode from a zero state
        self._wind = None
        if self.wind_estimate and infos:
            from chute_env.wind_estimator import WindObservation

            self._wind = WindObservation.from_infos(infos)

    def act_batch(self, obs):
        o = np.asarray(obs, dtype=np.float32)
        if self.wind_estimate and o.shape[-1] == N_OBS:  # v0 rows: estimate here, as the v1 env does
            if self._wind is None:
                raise ValueError("sb3 policy with wind_estimate: on v0 observations it needs the drops' reset infos; "
                                 "call reset(seed, infos=...) first")
            o = self._wind.start(np.arange(len(o)), o) if self._start else self._wind.advance(o)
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


def _manifest_metadata(path: Path) -> dict:
    """The manifest's descriptive fields (never its checksums: see the module docstring); {} when absent."""
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError, RecursionError):
        raise ValueError(f"{path}: not a readable JSON manifest") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a manifest is a JSON object")
    return {k: data[k] for k in ("algo", "observation_frame", "wind_estimate") if k in data}


def shipped_policy_names() -> list[str]:
    """The policies shipped inside the installed package (folders of chute_env/policies with a manifest)."""
    return sorted(m.parent.name for m in POLICIES_DIR.glob("*/manifest.json"))


def shipped_policy_dir(name: str) -> Path:
    """The folder of the shipped policy ``name``; an unknown name is an error listing the shipped ones."""
    if name not in shipped_policy_names():
        raise ValueError(f"sb3 policy {str(name)[:60]!r}: not a shipped policy; shipped {shipped_policy_names()}")
    return POLICIES_DIR / name
