"""Steer a G-12/A-22 from release (after full inflation) to a ground target.

## Description
A guided round cargo parachute descends from release to the ground; four pneumatic-muscle risers distort the
canopy and make it drift. Each episode draws a drop from the scenario (release altitude and offset around the
computed air release point for the forecast, payload mass, wind profile, turbulence, temperature offset,
drop-zone elevation, thermals) from ``self.np_random``. The physics is the 6-DoF model of
Dobrokhodov et al. 2003 (:mod:`chute_env.dynamics`).

## Action Space
``Discrete(9)``; each action is a riser command held for one decision interval (default 1 s):

| Num | Action | vented risers |
|-----|--------|---------------|
| 0 | neutral | none |
| 1 | riser 1 vented | 1 |
| 2 | riser 2 vented | 2 |
| 3 | riser 3 vented | 3 |
| 4 | riser 4 vented | 4 |
| 5 | pair (1, 2) vented | 1, 2 |
| 6 | pair (2, 3) vented | 2, 3 |
| 7 | pair (3, 4) vented | 3, 4 |
| 8 | pair (4, 1) vented | 4, 1 |

Risers sit at body azimuths 45, 135, 225 and 315 deg (from x_b towards y_b); venting drives the system away from
the vented side at about 0.26 (one riser) or 0.39 (a pair) of the descent rate. Transitions take 4.5 s.
For SAC/TD3-style agents, :class:`~chute_env.envs.wrappers.ContinuousDriveAction` maps a desired drive vector to
the nearest feasible command.

## Observation Space
``Box(21,)`` float32 with finite bounds (table from :data:`chute_env.observation.OBSERVATION_FIELDS`):

| Num | Observation | Unit | Frame | Min | Max |
|-----|-------------|------|-------|-----|-----|
| 0 | dx: payload east of the target | m | ENU | -50000 | 50000 |
| 1 | dy: payload north of the target | m | ENU | -50000 | 50000 |
| 2 | h_agl: payload altitude above ground | m | ENU | -100 | 15000 |
| 3 | vx: payload velocity east | m/s | ENU | -150 | 150 |
| 4 | vy: payload velocity north | m/s | ENU | -150 | 150 |
| 5 | vz: payload velocity up | m/s | ENU | -150 | 150 |
| 6 | roll | rad | NED z-y-x | -pi | pi |
| 7 | pitch | rad | NED z-y-x | -pi/2 | pi/2 |
| 8 | cos_yaw | - | NED z-y-x | -1 | 1 |
| 9 | sin_yaw | - | NED z-y-x | -1 | 1 |
| 10 | p: roll rate | rad/s | body | -50 | 50 |
| 11 | q: pitch rate | rad/s | body | -50 | 50 |
| 12 | r: yaw rate | rad/s | body | -50 | 50 |
| 13 | l1: relative length riser 1 | - | riser | 0 | 1 |
| 14 | l2: relative length riser 2 | - | riser | 0 | 1 |
| 15 | l3: relative length riser 3 | - | riser | 0 | 1 |
| 16 | l4: relative length riser 4 | - | riser | 0 | 1 |
| 17 | forecast_wx: forecast wind east at this altitude | m/s | ENU | -100 | 100 |
| 18 | forecast_wy: forecast wind north at this altitude | m/s | ENU | -100 | 100 |
| 19 | forecast_drift_x: forecast drift to the ground, east | m | ENU | -50000 | 50000 |
| 20 | forecast_drift_y: forecast drift to the ground, north | m | ENU | -50000 | 50000 |

What a real system knows (GPS/IMU-like state and a dropsonde forecast), never the true wind or gusts. Sensor
noise and latency are scenario settings (``observation``).

Version 1 (``observation.wind_estimate: true``) appends the in-flight wind estimator's outputs, ``Box(27,)``
(:data:`chute_env.observation.ESTIMATE_FIELDS`, computed from the 21 fields above by
:class:`chute_env.wind_estimator.WindObservation`):

| Num | Observation | Unit | Frame | Min | Max |
|-----|-------------|------|-------|-----|-----|
| 21 | wind_error_x: estimated forecast error at this altitude, east | m/s | ENU | -100 | 100 |
| 22 | wind_error_y: estimated forecast error at this altitude, north | m/s | ENU | -100 | 100 |
| 23 | wind_error_std: its standard deviation per axis | m/s | - | 0 | 100 |
| 24 | estimated_drift_x: forecast drift plus the estimated error's drift, east | m | ENU | -50000 | 50000 |
| 25 | estimated_drift_y: the same, north | m | ENU | -50000 | 50000 |
| 26 | estimated_drift_std: its standard deviation per axis | m | - | 0 | 50000 |

## Rewards
See :mod:`chute_env.envs.core`: progress of the forecast-predicted landing point, an actuation cost per command
change, and at the end the scaled miss distance and a success bonus; all weights in the scenario's ``reward``.

## Starting State
Full inflation at release, hanging level at the drawn heading, moving with the wind at the steady descent rate.

## Episode End
Terminated at touchdown (the container's bottom reaches the ground, interpolated). Truncated at
``episode.time_limit_s``. ``info`` at the end: ``miss_distance_m``, ``touchdown_velocity`` (m/s ENU),
``actuations``, ``is_success`` (miss below ``episode.success_radius_m``, default 50 m), ``flight_time_s``.

## Arguments
``gym.make("chute_env/Landing-v0", render_mode=None, scenario="landing", **overrides)``. ``render_mode``:
``"rgb_array"`` (top and side views, usable with RecordVideo) or ``"rerun"`` (every ``rerun_every``-th episode
is written to ``rerun_dir/episode_NNNNNN.rrd``, see :mod:`chute_env.rerun_log`). ``scenario`` is a
scenario name or YAML path; any scenario field can be overridden by keyword (nested dicts, e.g.
``wind={"speed_ref_mps": 5}``) or per episode by ``reset(options={...})`` with the same nested keys.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from chute_env.actuators import N_ACTIONS, check_action
from chute_env.envs.core import LandingCore
from chute_env.observation import observation_bounds
from chute_env.params import ConfigError, deep_merge, validate_model
from chute_env.scenario import Scenario, apply_overrides, load_scenario


def resolve_scenario(scenario: str | Scenario, overrides: dict | None) -> Scenario:
    """A Scenario from a name/path/object plus nested overrides, validated."""
    if isinstance(scenario, Scenario):
        if not overrides:
            return scenario
        data = apply_overrides(scenario.model_dump(), overrides, source="overrides")
        return validate_model(Scenario, data, source="overrides")
    return load_scenario(scenario, overrides or None)


class LandingEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array", "rerun"], "render_fps": 10}

    def __init__(self, scenario: str | Scenario = "landing", render_mode: str | None = None,
                 rerun_dir: str = "rerun-episodes", rerun_every: int = 1, version_overrides: dict | None = None,
                 **overrides) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r}: allowed {self.metadata['render_modes']} or None")
        self.base_scenario = resolve_scenario(scenario, deep_merge(version_overrides or {}, overrides))
        self.render_mode = render_mode
        self.action_space = spaces.Discrete(N_ACTIONS)
        low, high = observation_bounds(self.base_scenario.observation.wind_estimate)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._core: LandingCore | None = None
        self._trail: list[np.ndarray] = []
        self.record_trajectory = render_mode == "rerun"  # keep the physics-rate history (Rerun wrapper, replay)
        self._rerun = None
        if render_mode == "rerun":
            from chute_env.rerun_log import EpisodeRecorder

            self._rerun = EpisodeRecorder(rerun_dir, every=rerun_every)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        unknown = set(options or {}) - set(Scenario.model_fields)
        if unknown:
            raise ConfigError(f"reset options: unknown scenario field(s) {sorted(unknown)}")
        scenario = resolve_scenario(self.base_scenario, options) if options else self.base_scenario
        if (self._core is None or self._core.scenario is not scenario
                or self._core.sim.record != self.record_trajectory):
            self._core = LandingCore(scenario, 1, record=self.record_trajectory)
        obs = self._core.reset_drops([0], [self.np_random])[0]
        self._ended = False
        self._trail = [self._payload_position()]
        return obs, self._core.episode_info(0)

    def _payload_position(self) -> np.ndarray:
        sim = self._core.sim
        return sim.payload_position_velocity_u(sim.X[:1], 0)[0][0]

    def step(self, action):
        if self._core is None:
            raise RuntimeError("LandingEnv.step called before reset()")
        if self._ended:
            raise RuntimeError("LandingEnv.step called after the episode ended (terminated or truncated); call "
                               "reset() first")
        a = check_action(action)
        obs, reward, terminated, truncated, ended = self._core.step([a])
        self._trail.append(self._payload_position())
        info = {"actuations": int(self._core.sim.actuations[0]), "t": float(self._core.sim.t[0])}
        if 0 in ended:
            self._ended = True
            info.update(ended[0])
            if self._rerun is not None:
                self._rerun.log_simulator(self._core.sim, 0, self._core.episodes[0])
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), info

    def render(self):
        if self.render_mode == "rgb_array":
            from chute_env.envs.render import render_rgb

            ep = self._core.episodes[0]
            return render_rgb(np.array(self._trail), ep.target_xy, ep.setup.z_ground_msl,
                              self.base_scenario.episode.success_radius_m)
        return None
