"""The computed air release point (CARP) of a whole airdrop: where the aircraft must release so that the load,
thrown forward and down through separation, deployment and inflation and then descending unsteered, lands on
the target in the forecast wind.

:func:`solve_carp` is a solve, not an offset: it flies the whole drop (:func:`chute_env.airdrop.drop.fly_airdrop`,
turbulence off) from a candidate release point and moves the candidate by the predicted miss until the miss is
below a tolerance. In a wind that varies with altitude only, the drop's displacement does not depend on where it
starts, so the second flight already lands within the tolerance; thermals (which vary across the ground) take
a few more.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from chute_env.airdrop.drop import AirdropSpec, Weather, fly_airdrop
from chute_env.atmosphere import ATMOSPHERE_MODELS
from chute_env.drift import carp_offset, drift

TOLERANCE_M = 0.5
MAX_ITERATIONS = 8


@dataclass(frozen=True)
class CarpSolution:
    """Release point (m ENU, the aircraft at the exit), the full-open point and the predicted touchdown of the
    drop flown from it, the flights it took, and the full-open-only CARP (the drift of a drop released fully
    open at the aircraft's altitude, without the opening's throw or height loss) for comparison."""

    release_xy_m: np.ndarray
    full_open_xy_m: np.ndarray
    touchdown_xy_m: np.ndarray
    predicted_miss_m: float
    flights: int
    full_open_only_release_xy_m: np.ndarray
    summary: dict

    def as_dict(self) -> dict:
        return {
            "release_point_m": self.release_xy_m.tolist(),
            "full_open_point_m": self.full_open_xy_m.tolist(),
            "predicted_touchdown_m": self.touchdown_xy_m.tolist(),
            "predicted_miss_m": self.predicted_miss_m,
            "flights": self.flights,
            "full_open_only_release_point_m": self.full_open_only_release_xy_m.tolist(),
            "difference_to_full_open_only_m": float(np.hypot(*(self.release_xy_m
                                                               - self.full_open_only_release_xy_m))),
            "forward_throw_m": self.summary["forward_throw_m"],
            "altitude_lost_m": self.summary["altitude_lost_m"],
            "time_to_full_open_s": self.summary["time_to_full_open_s"],
            "flight_time_s": self.summary["flight_time_s"],
        }


def drift_to_ground(spec: AirdropSpec, weather: Weather, dz: float = 5.0) -> np.ndarray:
    """Horizontal drift (m) of a drop released fully open at the aircraft's altitude and descending at its steady
    rate: sum of w(z) dz / V_d(z) (the full-open-only CARP's offset, as :func:`chute_env.drift.carp_offset`)."""
    rig = spec.rigging()
    if rig.descent == "g12":
        return carp_offset(spec.descent_system(rig), weather.wind,
                           z_ground_msl=weather.z_ground_msl, altitude_agl_m=spec.altitude_agl_m,
                           temperature_offset_k=weather.temperature_offset_k, atmosphere=weather.atmosphere, dz=dz)
    weight = (rig.m_load_kg + rig.m_lines_kg + rig.m_canopy_kg) * 9.80665
    return drift(weather.wind, lambda rho: math.sqrt(2.0 * weight / (rho * (rig.cds_full_m2 + rig.cds_load_m2))),
                 z_ground_msl=weather.z_ground_msl, altitude_agl_m=spec.altitude_agl_m,
                 temperature_offset_k=weather.temperature_offset_k,
                 atmosphere_model=ATMOSPHERE_MODELS[weather.atmosphere], dz=dz)


def solve_carp(spec: AirdropSpec, forecast: Weather, target_xy, *, tolerance_m: float = TOLERANCE_M,
               max_iterations: int = MAX_ITERATIONS, thermals: np.ndarray | None = None) -> CarpSolution:
    """The release point for ``spec`` (its release_xy_m is ignored) over ``target_xy`` (m ENU) in the forecast
    (its turbulence is ignored: a CARP is planned on the mean wind)."""
    target = np.asarray(target_xy, dtype=float)
    calm = dataclasses.replace(forecast, turbulence="none")
    xy = target - drift_to_ground(spec, calm)
    for k in range(1, max_iterations + 1):
        res = fly_airdrop(dataclasses.replace(spec, release_xy_m=(float(xy[0]), float(xy[1]))), calm,
                          target_xy=target, record=False)
        touchdown = np.asarray(res.summary["touchdown_point_m"])
        miss = touchdown - target
        if np.hypot(*miss) <= tolerance_m or k == max_iterations:
            break
        xy = xy - miss
    return CarpSolution(xy, np.asarray(res.opening.p[:2]), touchdown, float(np.hypot(*miss)), k,
                        target - drift_to_ground(spec, calm), res.summary)
