"""Present :class:`~chute_env.envs.vector.LandingVectorEnv` as a Stable-Baselines3 ``VecEnv``.

SB3 expects same-step resets with the last observation in ``infos[i]["terminal_observation"]`` and
``infos[i]["TimeLimit.truncated"]`` for episodes cut by the time limit; ``dones`` is terminated or truncated.
The native env already resets in the same step, so this adapter only reshapes the outputs.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from chute_env.envs.vector import END_KEYS, LandingVectorEnv


class SB3LandingVecEnv(VecEnv):
    def __init__(self, num_envs: int = 1, scenario="landing", seed: int | None = None, obs_transform=None,
                 **overrides) -> None:
        self.venv = LandingVectorEnv(num_envs=num_envs, scenario=scenario, **overrides)
        self._tf = obs_transform or (lambda o: o)
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._seed = seed
        self._actions = None

    def reset(self):
        seed = self._seed
        self._seed = None  # seed only the first reset, as SB3's VecEnv.seed does
        obs, _ = self.venv.reset(seed=seed)
        return self._tf(obs)

    def seed(self, seed: int | None = None):
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs)

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        infos = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = self._tf(info["final_obs"][i])
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            for key in END_KEYS:
                infos[i][key] = info["final_info"][key][i]
        return self._tf(obs), reward.astype(np.float32), dones, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        return [getattr(self.venv, method_name)(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]

    def _get_indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else indices
