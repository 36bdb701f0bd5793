"""The drift of an unsteered drop released fully open: the offset of the classic computed air release point."""

from __future__ import annotations

import numpy as np

from chute_env.atmosphere import ATMOSPHERE_MODELS, air_density
from chute_env.params import SystemParams
from chute_env.simulator import steady_descent_rate
from chute_env.wind import WindProfile


def carp_offset(system: SystemParams, wind: WindProfile, *, z_ground_msl: float, altitude_agl_m: float,
                temperature_offset_k: float = 0.0, atmosphere: str = "isa", dz: float = 5.0) -> np.ndarray:
    """Horizontal drift (m, ENU) of an unsteered drop from altitude_agl_m to the ground.

    The computed air release point is target - drift: sum over altitude slices of w(z) dz / V_d(z), with the
    steady descent rate V_d at the local density.
    """
    z = z_ground_msl + np.arange(0.0, altitude_agl_m, dz) + 0.5 * dz
    model = ATMOSPHERE_MODELS[atmosphere]
    vd = np.array([steady_descent_rate(system, air_density(zz, temperature_offset_k, model)) for zz in z])
    w = wind(z)[:, :2]
    return (w * (dz / vd)[:, None]).sum(axis=0)
