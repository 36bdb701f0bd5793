"""What a real airdrop system knows, as one float vector: GPS/IMU-like state and the dropsonde forecast.

Never the true wind or gusts. One row per drop; ``OBSERVATION_FIELDS`` documents every element and gives the
bounds of the Gymnasium Box.
"""

from __future__ import annotations

import math

import numpy as np

from chute_env.frames import quat_to_euler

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
)
OBS_INDEX = {f[0]: i for i, f in enumerate(OBSERVATION_FIELDS)}
OBS_LOW = np.array([f[3] for f in OBSERVATION_FIELDS], dtype=np.float32)
OBS_HIGH = np.array([f[4] for f in OBSERVATION_FIELDS], dtype=np.float32)
N_OBS = len(OBSERVATION_FIELDS)


def observe(sim, forecasts, target_xy: np.ndarray) -> np.ndarray:
    """Observation rows (N, N_OBS) float64 for all drops of a Simulator; ``forecasts``: one WindProfile each."""
    n = sim.n
    obs = np.empty((n, N_OBS))
    target_xy = np.broadcast_to(np.asarray(target_xy, dtype=float), (n, 2))
    for i in range(n):
        pos, vel = sim.payload_position_velocity_u(sim.X[i], i)
        obs[i, 0:2] = pos[0, :2] - target_xy[i]
        obs[i, 2] = pos[0, 2] - sim.setups[i].z_ground_msl
        obs[i, 3:6] = vel[0]
        obs[i, 17:19] = forecasts[i](pos[0, 2])[:2]
    eul = quat_to_euler(sim.X[:, 3:7])
    obs[:, 6], obs[:, 7] = eul[:, 0], eul[:, 1]
    obs[:, 8], obs[:, 9] = np.cos(eul[:, 2]), np.sin(eul[:, 2])
    obs[:, 10:13] = sim.X[:, 10:13]
    obs[:, 13:17] = sim.lbar
    return np.clip(obs, OBS_LOW, OBS_HIGH)
