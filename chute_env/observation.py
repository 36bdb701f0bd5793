"""What a real airdrop system knows, as one float vector: GPS/IMU-like state and the dropsonde forecast.

Never the true wind or gusts. One row per drop; ``OBSERVATION_FIELDS`` documents every element and gives the
bounds of the Gymnasium Box. The forecast drift is what the system's own planner computes from its forecast:
the horizontal distance an unsteered canopy would still drift from the current altitude to the ground.
"""

from __future__ import annotations

import math

import numpy as np

from chute_env.atmosphere import ATMOSPHERE_MODELS, air_density
from chute_env.frames import quat_to_euler
from chute_env.kernel import ENV_SLICES
from chute_env.simulator import container_attitude, steady_descent_rate

_ZG = ENV_SLICES["z_ground_msl"].start  # per-step hot path: the layout's offset, not a view object

# (name, unit, frame, low, high, meaning)
OBSERVATION_FIELDS = (
    ("dx", "m", "ENU", -50000.0, 50000.0, "payload east of the target"),
    ("dy", "m", "ENU", -50000.0, 50000.0, "payload north of the target"),
    ("h_agl", "m", "ENU", -100.0, 15000.0, "payload altitude above the drop-zone ground"),
    ("vx", "m/s", "ENU", -150.0, 150.0, "payload velocity, east"),
    ("vy", "m/s", "ENU", -150.0, 150.0, "payload velocity, north"),
    ("vz", "m/s", "ENU", -150.0, 150.0, "payload velocity, up"),
    ("roll", "rad", "NED z-y-x", -math.pi, math.pi, "roll angle phi"),
    ("pitch", "rad", "NED z-y-x", -math.pi / 2, math.pi / 2, "pitch angle theta"),
    ("cos_yaw", "-", "NED z-y-x", -1.0, 1.0, "cosine of the heading psi of x_b (from north)"),
    ("sin_yaw", "-", "NED z-y-x", -1.0, 1.0, "sine of the heading psi of x_b (towards east)"),
    ("p", "rad/s", "body", -50.0, 50.0, "roll rate"),
    ("q", "rad/s", "body", -50.0, 50.0, "pitch rate"),
    ("r", "rad/s", "body", -50.0, 50.0, "yaw rate"),
    ("l1", "-", "riser", 0.0, 1.0, "relative length of riser 1 (0 pressurized, 1 vented)"),
    ("l2", "-", "riser", 0.0, 1.0, "relative length of riser 2"),
    ("l3", "-", "riser", 0.0, 1.0, "relative length of riser 3"),
    ("l4", "-", "riser", 0.0, 1.0, "relative length of riser 4"),
    ("forecast_wx", "m/s", "ENU", -100.0, 100.0, "forecast wind at the current altitude, east"),
    ("forecast_wy", "m/s", "ENU", -100.0, 100.0, "forecast wind at the current altitude, north"),
    ("forecast_drift_x", "m", "ENU", -50000.0, 50000.0, "forecast drift from here to the ground, east"),
    ("forecast_drift_y", "m", "ENU", -50000.0, 50000.0, "forecast drift from here to the ground, north"),
)
# Appended when the scenario's ``observation.wind_estimate`` is on (the v1 envs): the in-flight wind estimator's
# outputs (chute_env.wind_estimator.WindObservation), computed from the observations above and nothing else.
ESTIMATE_FIELDS = (
    ("wind_error_x", "m/s", "ENU", -100.0, 100.0, "estimated forecast error at the current altitude, east"),
    ("wind_error_y", "m/s", "ENU", -100.0, 100.0, "estimated forecast error at the current altitude, north"),
    ("wind_error_std", "m/s", "-", 0.0, 100.0, "standard deviation of that estimate, per axis"),
    ("estimated_drift_x", "m", "ENU", -50000.0, 50000.0, "forecast drift plus the estimated error's drift, east"),
    ("estimated_drift_y", "m", "ENU", -50000.0, 50000.0, "forecast drift plus the estimated error's drift, north"),
    ("estimated_drift_std", "m", "-", 0.0, 50000.0, "standard deviation of the estimated drift, per axis"),
)
OBS_INDEX = {f[0]: i for i, f in enumerate(OBSERVATION_FIELDS + ESTIMATE_FIELDS)}
OBS_LOW = np.array([f[3] for f in OBSERVATION_FIELDS], dtype=np.float32)
OBS_HIGH = np.array([f[4] for f in OBSERVATION_FIELDS], dtype=np.float32)
N_OBS = len(OBSERVATION_FIELDS)
N_ESTIMATE = len(ESTIMATE_FIELDS)
# Typical magnitudes of the fields (km for distances, 10 m/s for velocities and winds, 1 for angles, rates and
# lengths): obs / OBS_UNIT_SCALE is of order one, for learners without a running normalization (the RLlib backend).
OBS_UNIT_SCALE = np.array([1000.0, 1000.0, 1000.0, 10.0, 10.0, 10.0] + [1.0] * 11 + [10.0, 10.0, 1000.0, 1000.0],
                          dtype=np.float32)
FORECAST_SPACING_M = 10.0


def observation_bounds(wind_estimate: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the observation Box: the base fields, plus :data:`ESTIMATE_FIELDS` with ``wind_estimate``."""
    fields = OBSERVATION_FIELDS + (ESTIMATE_FIELDS if wind_estimate else ())
    return (np.array([f[3] for f in fields], dtype=np.float32), np.array([f[4] for f in fields], dtype=np.float32))


class ForecastTables:
    """Per-drop forecast wind and forecast drift to the ground on uniform grids of height above ground."""

    def __init__(self, n: int, n_grid: int = 2) -> None:
        self.table = np.zeros((n, n_grid, 4))  # wx, wy, drift_x, drift_y at h = k * spacing

    def set(self, i: int, forecast, setup) -> None:
        """Tabulate drop i's forecast from its ground to 500 m above its release."""
        top = setup.release_u[2] - setup.z_ground_msl + 500.0
        n = int(math.ceil(top / FORECAST_SPACING_M)) + 1
        if n > self.table.shape[1]:
            grow = np.repeat(self.table[:, -1:], n - self.table.shape[1], axis=1)
            self.table = np.concatenate([self.table, grow], axis=1)
        n = self.table.shape[1]
        h = FORECAST_SPACING_M * np.arange(n)
        z = setup.z_ground_msl + h
        w = forecast(z)[:, :2]
        model = ATMOSPHERE_MODELS[setup.atmosphere]
        vd = np.array([steady_descent_rate(setup.system, air_density(zz, setup.temperature_offset_k, model))
                       for zz in z[::10]])
        vd = np.interp(h, h[::10], vd)
        rate = w / vd[:, None]  # drift per metre of descent
        drift = np.concatenate([[[0.0, 0.0]], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * FORECAST_SPACING_M, axis=0)])
        self.table[i] = np.concatenate([w, drift], axis=1)

    def lookup(self, h_agl: np.ndarray) -> np.ndarray:
        """(N, 4) [wx, wy, drift_x, drift_y] at heights h_agl (N,), linear between grid nodes."""
        s = np.clip(h_agl / FORECAST_SPACING_M, 0.0, self.table.shape[1] - 1.000001)
        k = s.astype(int)
        f = (s - k)[:, None]
        rows = np.arange(len(h_agl))
        return self.table[rows, k] * (1 - f) + self.table[rows, k + 1] * f


def observe(sim, forecasts: ForecastTables, target_xy: np.ndarray, payload=None, forecast_rows=None) -> np.ndarray:
    """Noise-free observation rows (N, N_OBS) float64 for all drops of a Simulator (``payload``: the
    container's (position, velocity), ``forecast_rows``: forecasts.lookup at its height, if already computed)."""
    obs = np.empty((sim.n, N_OBS))
    pos, vel = sim.payload_state() if payload is None else payload
    obs[:, 0:2] = pos[:, :2] - target_xy
    obs[:, 2] = pos[:, 2] - sim.ENV[:, _ZG]
    obs[:, 3:6] = vel
    q_np, rates = container_attitude(sim.X)  # the IMU rides on the container (the canopy's where it is rigid)
    eul = quat_to_euler(q_np)
    obs[:, 6], obs[:, 7] = eul[:, 0], eul[:, 1]
    obs[:, 8], obs[:, 9] = np.cos(eul[:, 2]), np.sin(eul[:, 2])
    obs[:, 10:13] = rates
    obs[:, 13:17] = sim.lbar
    obs[:, 17:21] = forecasts.lookup(obs[:, 2]) if forecast_rows is None else forecast_rows
    return np.clip(obs, OBS_LOW, OBS_HIGH)


# Horizontal ENU vector pairs of the observation, turned into the heading frame by :func:`heading_frame`.
_HORIZONTAL_PAIRS = (("dx", "dy"), ("vx", "vy"), ("forecast_wx", "forecast_wy"),
                     ("forecast_drift_x", "forecast_drift_y"))
_ESTIMATE_PAIRS = (("wind_error_x", "wind_error_y"), ("estimated_drift_x", "estimated_drift_y"))


def heading_frame(obs: np.ndarray) -> np.ndarray:
    """The observation with every horizontal ENU pair expressed along (forward, right) of the heading psi.

    forward = east sin psi + north cos psi, right = east cos psi - north sin psi, i.e. the body x_b/y_b axes of
    a level canopy, in which the riser drives are fixed: a policy need not learn the rotation by yaw. Rows with
    the estimate fields have their pairs turned too.
    """
    o = np.array(obs, dtype=np.float32, copy=True)
    c, s = o[..., OBS_INDEX["cos_yaw"]], o[..., OBS_INDEX["sin_yaw"]]
    for ex, ny in _HORIZONTAL_PAIRS + (_ESTIMATE_PAIRS if o.shape[-1] > N_OBS else ()):
        e, n = o[..., OBS_INDEX[ex]].copy(), o[..., OBS_INDEX[ny]].copy()
        o[..., OBS_INDEX[ex]] = e * s + n * c
        o[..., OBS_INDEX[ny]] = e * c - n * s
    return o


def obs_transform(frame: str):
    """The observation transform of an ``observation_frame`` setting: :func:`heading_frame` or the identity."""
    if frame not in ("enu", "heading"):
        raise ValueError(f"observation_frame {str(frame)[:40]!r}: allowed 'enu', 'heading'")
    return heading_frame if frame == "heading" else (lambda o: o)
