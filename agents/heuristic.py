"""Trajectory tracking in the spirit of the AGAS bang-bang controller.

At each decision, predict where the canopy lands if it holds each of the nine commands for a look-ahead of
``horizon_s`` (or to the ground, if sooner) and then drifts unsteered:
    L_a = (position - target) + forecast drift to the ground + kappa_a * drive_a * V_d * min(t_go, horizon_s),
where drive_a is the action's drive direction (ENU, from the heading; a pair drives sqrt 2 harder than one riser)
and kappa_a its drive ratio. Pick the command with the smallest |L_a|; keep the present command unless another
improves the predicted miss by more than ``switch_margin_m`` (the deadband against chattering). The bounded
look-ahead makes it correct as soon as the miss is worth a command, instead of waiting until the whole remaining
descent is needed (holding to the ground, ``horizon_s=inf``, waits and leaves no reserve for gusts: 91 m instead
of 74 m CEP50 on the Landing-v0 test set; the look-ahead was chosen on development seeds 50000+).

The forecast is corrected in flight: the wind actually met is the ground velocity minus the canopy's own drive
(estimated from the riser lengths, the heading and the descent rate); its difference from the forecast at this
altitude, low-pass filtered over ``wind_filter_s``, is assumed to persist below, adding error * t_go to the drift.
"""

from __future__ import annotations

import math

import numpy as np

from chute_env.actuators import drive_vectors_u
from chute_env.agents.base import Controller, register
from chute_env.observation import OBS_INDEX
from chute_env.wind_estimator import measured_wind_error


@register
class HeuristicControl(Controller):
    name = "heuristic"

    arg_ranges = {"drive_ratio_plan": (0.01, 1.0), "drive_ratio_single": (0.01, 1.0), "switch_margin_m": (0.0, 1e4),
                  "wind_filter_s": (0.01, 1e4), "decision_dt": (0.01, 60.0), "horizon_s": (0.01, math.inf)}

    def __init__(self, drive_ratio_plan: float = 0.39, drive_ratio_single: float = 0.26, switch_margin_m: float = 15.0,
                 wind_filter_s: float = 15.0, decision_dt: float = 1.0, horizon_s: float = 20.0) -> None:
        self.horizon_s = horizon_s  # drive judged over at most this look-ahead (inf: held to the ground)
        self.drive_ratio_plan = drive_ratio_plan  # pair; measured 0.39 (chute validate)
        self.drive_ratio_single = drive_ratio_single  # measured 0.26, used to estimate the present drive
        self.switch_margin_m = switch_margin_m
        self.alpha = min(1.0, decision_dt / wind_filter_s)

    def reset(self, seed=None, infos=None):
        super().reset(seed)
        self._prev = None
        self._wind_err = None

    def wind_error(self, o: np.ndarray) -> np.ndarray:
        """Filtered (measured - forecast) horizontal wind at the present altitude (m/s), shape (N, 2)."""
        err = measured_wind_error(o, self.drive_ratio_single)
        if self._wind_err is None or len(self._wind_err) != len(o):
            self._wind_err = err
        else:
            self._wind_err = self._wind_err + self.alpha * (err - self._wind_err)
        return self._wind_err

    def predicted_misses(self, obs: np.ndarray) -> np.ndarray:
        """|L_a| (m) for every action, shape (N, 9); updates the wind-error filter (call once per decision)."""
        o = np.asarray(obs, dtype=float)
        h = np.maximum(o[:, OBS_INDEX["h_agl"]], 0.0)
        t_go = h / np.maximum(-o[:, OBS_INDEX["vz"]], 1.0)
        base = (o[:, [OBS_INDEX["dx"], OBS_INDEX["dy"]]]
                + o[:, [OBS_INDEX["forecast_drift_x"], OBS_INDEX["forecast_drift_y"]]]
                + self.wind_error(o) * t_go[:, None])
        drive = drive_vectors_u(o[:, OBS_INDEX["cos_yaw"]], o[:, OBS_INDEX["sin_yaw"]])
        reach = self.drive_ratio_plan * np.minimum(h, self.horizon_s * np.maximum(-o[:, OBS_INDEX["vz"]], 1.0))
        land = base[:, None, :] + drive * reach[:, None, None]
        return np.linalg.norm(land, axis=-1)

    def act_batch(self, obs):
        miss = self.predicted_misses(obs)
        best = np.argmin(miss, axis=1)
        if self._prev is not None and len(self._prev) == len(best):
            rows = np.arange(len(best))
            keep = miss[rows, self._prev] <= miss[rows, best] + self.switch_margin_m
            best = np.where(keep, self._prev, best)
        self._prev = best.astype(np.int64)
        return self._prev.copy()
