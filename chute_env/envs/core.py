"""The landing task for N drops at once: episodes, observations, rewards and episode ends.

Both :class:`~chute_env.envs.landing.LandingEnv` (N = 1) and :class:`~chute_env.envs.vector.LandingVectorEnv`
run on this one core, over one batched :class:`~chute_env.simulator.Simulator`.

Reward (weights in the scenario's ``reward`` section, distances scaled by ``distance_scale_m`` D):
    r_t = w_p (|L_{t-1}| - |L_t|) / D                       progress of the predicted landing point L
        - c_a [command changed]                             actuation cost
        + at the episode end: -w_m miss / D + b [miss < success_radius_m]
L = (payload position - target) + forecast drift to the ground, i.e. where the canopy would land unsteered under
the forecast; at truncation the end term uses |L| for the miss. With ``reward.shaping: estimate`` (the wind
estimate observed, v1 envs) L also carries the drift the estimate adds to the forecast's (the observed
estimated_drift - forecast_drift).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from chute_env import dynamics as dyn
from chute_env.actuators import check_actions
from chute_env.episodes import sample_episode
from chute_env.kernel import ENV_SLICES
from chute_env.observation import N_OBS, OBS_HIGH, OBS_INDEX, OBS_LOW, ForecastTables, observe
from chute_env.scenario import Scenario
from chute_env.simulator import Simulator
from chute_env.wind_estimator import WindObservation

_ZG = ENV_SLICES["z_ground_msl"].start  # per-step hot path: the layout's offset, not a view object
_EDX, _FDX = OBS_INDEX["estimated_drift_x"], OBS_INDEX["forecast_drift_x"]
FORECAST_TOP_AGL_M = 10_500.0  # highest release (ReleaseConfig) + the forecast's 500 m above it


class LandingCore:
    """N independent landing episodes advanced together."""

    def __init__(self, scenario: Scenario, n: int, *, record: bool = False, effects: tuple = ()) -> None:
        self.scenario, self.n, self.effects = scenario, n, tuple(effects)
        self.sim = Simulator(physics_dt=scenario.sim.physics_dt_s, decision_dt=scenario.sim.decision_dt_s,
                             record=record, max_time_s=scenario.episode.time_limit_s)
        o = scenario.observation
        std = np.zeros(N_OBS)
        std[0:3], std[3:6] = o.position_noise_m, o.velocity_noise_mps
        std[6:10], std[10:13] = o.attitude_noise_rad, o.rate_noise_radps
        self.noise_std = std
        self.latency = o.latency_steps
        self.rngs: list[np.random.Generator] = [None] * n
        self.episodes = [None] * n
        self.forecasts = ForecastTables(n)
        self.target = np.zeros((n, 2))
        self._buffers: list[list[np.ndarray]] = [[] for _ in range(n)]
        self._potential = np.zeros(n)  # predicted miss |L| at the previous decision (m)
        self._started = False
        fe = scenario.forecast
        self.wind_obs = WindObservation(n, bias_std_mps=fe.bias_std_mps, random_std_mps=fe.random_std_mps,
                                        correlation_m=fe.correlation_m) if o.wind_estimate else None

    # -- episodes ----------------------------------------------------------------------------------------
    def reset_drops(self, indices, rngs) -> np.ndarray:
        """Start new episodes for ``indices`` with their generators; returns their observations (k, N_OBS), with the
        wind estimate appended (k, N_OBS + N_ESTIMATE) when the scenario's ``observation.wind_estimate`` is on."""
        indices = list(indices)
        for i, rng in zip(indices, rngs, strict=True):
            self.rngs[i] = rng
            self.episodes[i] = sample_episode(self.scenario, rng)
            if self.effects:
                self.episodes[i].setup = dataclasses.replace(self.episodes[i].setup, effects=self.effects)
        setups = [self.episodes[i].setup for i in indices]
        if not self._started:
            self.sim.reset([self.episodes[i].setup for i in range(self.n)])
            self._started = True
        else:
            self.sim.reset_drops(indices, setups)
        for i in indices:
            self.forecasts.set(i, self.episodes[i].forecast, self.episodes[i].setup)
            self.target[i] = self.episodes[i].target_xy
        obs = observe(self.sim, self.forecasts, self.target)
        out = np.empty((len(indices), N_OBS), dtype=np.float32)
        for k, i in enumerate(indices):
            noisy = self._noisy(i, obs[i])
            self._buffers[i] = [noisy] * (self.latency + 1)
            out[k] = noisy
        if self.wind_obs is not None:
            out = self.wind_obs.start(indices, out)
        payload = self.sim.payload_state()
        rows = self.forecasts.lookup(payload[0][:, 2] - self.sim.ENV[:, _ZG])
        full = np.zeros((self.n, out.shape[1]), dtype=np.float32)
        full[indices] = out
        potential = self._shaping_potential(self._predicted_miss(payload, rows), payload, rows, full)
        self._potential[indices] = potential[indices]
        return out

    def episode_info(self, i: int) -> dict:
        """What the system knows before release (reset info): the dropsonde forecast (wind profile and the
        temperature offset) and its error model (``forecast_error``: the sonde's bias and altitude-correlated error,
        for :class:`chute_env.wind_estimator.WindEstimator`), the turbulence forecast (``turbulence_forecast``: the
        scenario's severity and intensity scale, for the estimator's gust state), the drop-zone elevation, the
        target and the rigged payload mass.

        Every value has a shape fixed by the scenario, so infos stack across environments (Gymnasium's vector
        envs): the forecast table is continued on its own altitude grid up to :data:`FORECAST_TOP_AGL_M` with its
        top value, which changes no interpolated wind (a profile holds its top value above it anyway)."""
        ep = self.episodes[i]
        spacing = self.scenario.forecast.spacing_m
        n = int(math.ceil(FORECAST_TOP_AGL_M / spacing)) + 1
        z0 = float(ep.forecast.z_msl[0])
        z = z0 + spacing * np.arange(max(n, len(ep.forecast.z_msl)))  # the forecast's own grid (np.arange's formula)
        z[:len(ep.forecast.z_msl)] = ep.forecast.z_msl
        fe = self.scenario.forecast
        info = {"forecast_wind": {"z_msl": z, "w_xy": ep.forecast(z)[:, :2]},
                "temperature_offset_k": ep.setup.temperature_offset_k, "z_ground_msl": ep.setup.z_ground_msl,
                "target_m": ep.target_xy.copy(), "payload_mass_kg": ep.setup.system.masses.payload_kg,
                "forecast_error": {"bias_std_mps": fe.bias_std_mps, "random_std_mps": fe.random_std_mps,
                                   "correlation_m": fe.correlation_m},
                "turbulence_forecast": {"severity": self.scenario.turbulence.severity,
                                        "intensity_scale": self.scenario.turbulence.intensity_scale}}
        if ep.airdrop is not None:  # a release from the aircraft: the episode begins at full open
            a = ep.airdrop
            info["airdrop"] = {"release_point_m": np.asarray(a["release_point_m"]),
                               "time_to_full_open_s": a["time_to_full_open_s"],
                               "altitude_lost_m": a["altitude_lost_m"],
                               "forward_throw_m": a["forward_throw_m"]["total"],
                               "peak_opening_force_n": a["peak_opening_force_n"]}
        return info

    def _noisy(self, i: int, row: np.ndarray) -> np.ndarray:
        if self.noise_std.any():
            row = row + self.noise_std * self.rngs[i].standard_normal(N_OBS)
        return np.clip(row, OBS_LOW, OBS_HIGH).astype(np.float32)

    def _predicted_miss(self, payload=None, forecast_rows=None) -> np.ndarray:
        pos, _ = self.sim.payload_state() if payload is None else payload
        if forecast_rows is None:
            forecast_rows = self.forecasts.lookup(pos[:, 2] - self.sim.ENV[:, _ZG])
        return np.linalg.norm(pos[:, :2] - self.target + forecast_rows[:, 2:4], axis=1)

    def _shaping_potential(self, miss_pred, payload, rows, out) -> np.ndarray:
        """|L| of the progress reward: the forecast-predicted miss, or (``reward.shaping: estimate``) the miss
        predicted with the drift the wind estimate observed in ``out`` adds to the forecast's."""
        if self.scenario.reward.shaping == "forecast":
            return miss_pred
        pos = payload[0]
        extra = out[:, [_EDX, _EDX + 1]] - out[:, [_FDX, _FDX + 1]]
        return np.linalg.norm(pos[:, :2] - self.target + rows[:, 2:4] + extra, axis=1)

    def _observed(self, obs: np.ndarray) -> np.ndarray:
        """This decision's rows through each drop's latency buffer (and the wind estimate, when on)."""
        out = np.empty((self.n, N_OBS), dtype=np.float32)
        for i in range(self.n):
            buf = self._buffers[i]
            buf.append(self._noisy(i, obs[i]))
            del buf[0]
            out[i] = buf[0]
        return out if self.wind_obs is None else self.wind_obs.advance(out)

    # -- stepping ----------------------------------------------------------------------------------------
    def step(self, actions):
        """Advance every drop one decision. Returns obs (N, N_OBS) float32, reward, terminated, truncated (N,)
        and the per-drop end summaries {i: info} of the drops whose episode ended in this step."""
        actions = check_actions(actions, self.n)
        sim, rw = self.sim, self.scenario.reward
        changed = actions != sim.actions
        sim.step(actions)
        terminated = sim.status == dyn.LANDED
        truncated = sim.truncated & ~terminated
        payload = sim.payload_state()
        rows = self.forecasts.lookup(payload[0][:, 2] - sim.ENV[:, _ZG])
        out = self._observed(observe(sim, self.forecasts, self.target, payload, rows))
        miss_pred = self._predicted_miss(payload, rows)
        potential = self._shaping_potential(miss_pred, payload, rows, out)
        scale = rw.distance_scale_m
        reward = rw.progress_weight * (self._potential - potential) / scale - rw.actuation_cost * changed
        self._potential = potential
        ended = {}
        for i in np.flatnonzero(terminated | truncated):
            s = sim.summary(int(i), self.target[i])
            miss = s["miss_distance_m"] if terminated[i] else float(miss_pred[i])
            success = bool(terminated[i] and miss < self.scenario.episode.success_radius_m)
            reward[i] += -rw.miss_weight * miss / scale + rw.success_bonus * success
            ended[int(i)] = {"miss_distance_m": miss, "touchdown_velocity": np.array(s["touchdown_velocity_mps"]),
                             "actuations": s["actuations"], "is_success": success,
                             "flight_time_s": s["flight_time_s"], "touchdown_point_m": np.array(s["touchdown_point_m"])}
        return out, reward.astype(np.float64), terminated.copy(), truncated.copy(), ended
