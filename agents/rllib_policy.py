"""A policy trained with RLlib (``chute train`` with ``backend: rllib``) as a controller.

An RLlib checkpoint is pickled Python: loading one runs code from it, so the controller refuses to load without
``trust=True`` (``--trust``), as for any SB3 file not shipped with the package (docs/security.md). RLlib is the
optional extra ``[rllib]``; without it the controller says which extra to install.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from chute_env.agents.base import Controller, register
from chute_env.agents.sb3_policy import UntrustedFileError


def import_rllib():
    try:
        import ray  # noqa: F401
        from ray.rllib.core.rl_module.rl_module import RLModule
    except ImportError as exc:
        raise ImportError(f"RLlib is not installed ({exc}): pip install 'chute-env[rllib]' (the [rllib] extra)") \
            from None
    return RLModule


class ModulePolicy(Controller):
    """Greedy actions of an RLlib RLModule (the argmax of its action logits) on the observation divided by
    :data:`chute_env.observation.OBS_UNIT_SCALE`, as the RLlib backend trains it."""

    name = "rllib-module"

    def __init__(self, module, frame: str = "enu") -> None:
        from chute_env.observation import obs_transform

        self.module, self.transform = module, obs_transform(frame)

    def act_batch(self, obs):
        import torch

        from chute_env.observation import OBS_UNIT_SCALE

        x = self.transform(np.asarray(obs, dtype=np.float32)) / OBS_UNIT_SCALE
        with torch.no_grad():
            out = self.module.forward_inference({"obs": torch.as_tensor(x)})
        return out["action_dist_inputs"].argmax(dim=-1).numpy().astype(np.int64)


@register
class RLlibPolicy(ModulePolicy):
    """The RLModule saved in a run folder's ``rllib_module/`` (or the path given), greedy."""

    name = "rllib"

    def __init__(self, path: str, trust: bool = False) -> None:
        p = Path(path)
        module_dir = p / "rllib_module" if (p / "rllib_module").is_dir() else p
        if not module_dir.is_dir():
            raise FileNotFoundError(f"{path}: no RLlib module folder (a run folder with rllib_module/, or the folder)")
        if not trust:
            raise UntrustedFileError(f"{module_dir}: an RLlib checkpoint is pickled code; load it only if you made it "
                                     "or can trace it, with --trust (trust=True)")
        frame_file = module_dir / "chute_frame.json"  # written by the RLlib backend beside the module
        frame = json.loads(frame_file.read_text())["observation_frame"] if frame_file.is_file() else "enu"
        super().__init__(import_rllib().from_checkpoint(str(module_dir.resolve())), frame)
