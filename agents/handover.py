"""A trained policy for the descent, the MPC for its last metres (docs/guidance.md, "the terminal handover").

The policies put more drops near the target than the MPC, but the MPC's terminal phase is the more precise: it
rolls the drop out to the ground and picks the correction that lands it nearest, where the policy acts on what it
learned on average. Above ``handover_agl_m`` the shipped policy ``policy`` flies (an SB3 policy,
:class:`chute_env.agents.sb3_policy.SB3Policy`); once a drop is below it, for good, the MPC
(:class:`chute_env.agents.mpc.MPCControl`, as shipped) does. The MPC watches the whole descent, so its measured wind
error is as filtered at the handover as it would be had it flown from the release. The handover altitude was
chosen on development seeds 50000-50119 (docs/guidance.md) and measured on others.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from chute_env.agents.base import Controller, check_controller_kwargs, register
from chute_env.agents.mpc import MPCControl
from chute_env.agents.sb3_policy import SB3Policy
from chute_env.observation import OBS_INDEX


@register
class HandoverControl(Controller):
    """``policy`` (a shipped SB3 policy; or ``path``, a policy of one's own) above ``handover_agl_m`` metres
    above the ground, the MPC below it (``mpc``: its arguments, default as shipped)."""

    name = "handover"
    arg_ranges = {"handover_agl_m": (0.0, 15000.0)}

    def __init__(self, policy: str | None = "landing_wind", handover_agl_m: float = 150.0, *,
                 path: str | Path | None = None, trust: bool = False, pinned_sha256: Iterable[str] = (),
                 mpc: dict | None = None) -> None:
        if mpc is not None:
            check_controller_kwargs("mpc", mpc, source="handover: mpc")
        self.policy = SB3Policy(path, policy=None if path is not None else policy, trust=trust,
                                pinned_sha256=pinned_sha256)
        self.mpc = MPCControl(**(mpc or {}))
        self.handover_agl_m = float(handover_agl_m)

    def reset(self, seed=None, infos=None):
        super().reset(seed)
        self.policy.reset(seed, infos)
        self.mpc.reset(seed, infos)
        self._below = None
        self._previous = None

    def act_batch(self, obs):
        o = np.asarray(obs)
        if self._below is None:
            self._below = np.zeros(len(o), dtype=bool)
            self._previous = np.zeros(len(o), dtype=np.int64)
        self._below |= o[:, OBS_INDEX["h_agl"]] < self.handover_agl_m
        from_policy = self.policy.act_batch(o)  # every step: a recurrent or wind-estimating policy keeps its state
        from_mpc = self.mpc.act_batch(o, active=self._below, previous=self._previous)
        self._previous = np.where(self._below, from_mpc, from_policy).astype(np.int64)
        return self._previous.copy()
