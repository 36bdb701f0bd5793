"""The natively batched landing env: all drops step in one call of the compiled dynamics.

A :class:`gymnasium.vector.VectorEnv` in ``AutoresetMode.SAME_STEP``: when a drop's episode ends, ``step``
returns the first observation of its next episode and puts the last one in ``info["final_obs"]`` (with the end
summary in ``info["final_info"]``), as Gymnasium's SyncVectorEnv does in that mode. Sub-environment i reset with
``seed=s`` is seeded ``s + i`` (SyncVectorEnv's convention), and reproduces ``LandingEnv`` reset with ``seed=s + i``
step for step.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from chute_env.actuators import N_ACTIONS
from chute_env.envs.core import LandingCore
from chute_env.envs.landing import resolve_scenario
from chute_env.observation import observation_bounds
from chute_env.params import deep_merge
from chute_env.scenario import Scenario

END_KEYS = ("miss_distance_m", "touchdown_velocity", "actuations", "is_success", "flight_time_s",
            "touchdown_point_m")


class LandingVectorEnv(VectorEnv):
    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, scenario: str | Scenario = "landing", version_overrides: dict | None = None,
                 **overrides) -> None:
        overrides.pop("max_episode_steps", None)  # the time limit lives in the scenario (episode.time_limit_s)
        overrides = deep_merge(version_overrides or {}, overrides)  # a v1 id's own settings, under the user's
        if int(num_envs) < 1:
            raise ValueError(f"num_envs = {num_envs}: need at least 1")
        self.num_envs = int(num_envs)
        self.scenario = resolve_scenario(scenario, overrides)
        self.single_action_space = spaces.Discrete(N_ACTIONS)
        low, high = observation_bounds(self.scenario.observation.wind_estimate)
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.core = LandingCore(self.scenario, self.num_envs)
        self._rngs: list[np.random.Generator] | None = None
        self.render_mode = None

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        if options:
            raise ValueError("LandingVectorEnv.reset: per-episode options are not supported; pass scenario "
                             "overrides to the constructor")
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset: {len(seeds)} seeds for {self.num_envs} environments")
        if self._rngs is None or seed is not None:
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        obs = self.core.reset_drops(range(self.num_envs), self._rngs)
        infos: dict = {}
        for i in range(self.num_envs):  # the single env's reset info, stacked as Gymnasium's vector envs do
            infos = self._add_info(infos, self.core.episode_info(i), i)
        return obs, infos

    def step(self, actions):
        if self._rngs is None:
            raise RuntimeError("LandingVectorEnv.step called before reset")
        obs, reward, terminated, truncated, ended = self.core.step(np.asarray(actions))
        sim = self.core.sim
        infos: dict = {"actuations": sim.actuations.copy(), "t": sim.t.copy(),
                       "_actuations": np.ones(self.num_envs, bool), "_t": np.ones(self.num_envs, bool)}
        if ended:
            idx = sorted(ended)
            final_obs = np.full(self.num_envs, None, dtype=object)
            final_info: dict = {}
            mask = np.zeros(self.num_envs, dtype=bool)
            mask[idx] = True
            for key in END_KEYS:
                sample = np.asarray(ended[idx[0]][key])
                arr = np.zeros((self.num_envs, *sample.shape), dtype=sample.dtype)
                for i in idx:
                    arr[i] = ended[i][key]
                final_info[key], final_info[f"_{key}"] = arr, mask.copy()
            for i in idx:
                final_obs[i] = obs[i].copy()
            infos.update({"final_obs": final_obs, "_final_obs": mask.copy(), "final_info": final_info,
                          "_final_info": mask.copy()})
            new = self.core.reset_drops(idx, [self._rngs[i] for i in idx])
            obs[idx] = new
        return obs, reward, terminated, truncated, infos
