"""The one controller interface: reset with a seed, act on observations, and SB3-style ``predict``."""

from __future__ import annotations

import numpy as np


class Controller:
    """Base class. Subclasses implement :meth:`act_batch` on observation rows (N, N_OBS) -> actions (N,)."""

    name = "base"

    def reset(self, seed: int | None = None, infos: list[dict] | None = None) -> None:
        """Start new episodes. ``infos``: the environments' reset info per drop (forecast, drop zone, target);
        controllers that plan with the forecast need them, the others ignore them."""
        self.rng = np.random.default_rng(seed)

    def act_batch(self, obs: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def act(self, obs: np.ndarray) -> int:
        return int(self.act_batch(np.asarray(obs)[None])[0])

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """Stable-Baselines3's signature, so ``evaluate_policy`` works: returns (actions, state)."""
        obs = np.asarray(observation)
        if obs.ndim == 1:
            return np.array(self.act(obs)), state
        return self.act_batch(obs), state


CONTROLLERS: dict[str, type[Controller]] = {}


def register(cls: type[Controller]) -> type[Controller]:
    CONTROLLERS[cls.name] = cls
    return cls


def make_controller(name: str, **kwargs) -> Controller:
    """A controller by name; an unknown name lists the allowed ones."""
    from chute_env.agents import heuristic, mpc, sb3_policy, simple  # noqa: F401  (register the built-ins)

    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}: allowed {sorted(CONTROLLERS)}")
    c = CONTROLLERS[name](**kwargs)
    c.reset()
    return c
