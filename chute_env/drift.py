"""The drift of an unsteered drop released fully open: the offset of the classic computed air release point."""

from __future__ import annotations

import numpy as np

from chute_env.atmosphere import ATMOSPHERE_MODELS, air_density
from chute_env.params import SystemParams
from chute_env.simulator import steady_descent_rate
from chute_env.wind import WindProfile


def drift(wind: WindProfile, descent_rate, *, z_ground_msl: float, altitude_agl_m: float,
          temperature_offset_k: float = 0.0, atmosphere_model: int = 0, dz: float = 5.0) -> np.ndarray:
    """Horizontal drift (m, ENU) of an unsteered drop from altitude_agl_m to the ground: the sum over altitude slices
    of w(z) dz / V_d(z), with ``descent_rate(rho)`` (m/s) the steady descent rate at the local density."""
    z = z_ground_msl + np.arange(0.0, altitude_agl_m, dz) + 0.5 * dz
    vd = np.array([descent_rate(air_density(zz, temperature_offset_k, atmosphere_model)) for zz in z])
    return (wind(z)[:, :2] * (dz / vd)[:, None]).sum(axis=0)


def carp_offset(system: SystemParams, wind: WindProfile, *, z_ground_msl: float, altitude_agl_m: float,
                temperature_offset_k: float = 0.0, atmosphere: str = "isa", dz: float = 5.0) -> np.ndarray:
    """Horizontal drift (m, ENU) of an unsteered drop of ``system`` from altitude_agl_m to the ground
    (:func:`drift` at its steady descent rate); the computed air release point is target - drift."""
    return drift(wind, lambda rho: steady_descent_rate(system, rho), z_ground_msl=z_ground_msl,
                 altitude_agl_m=altitude_agl_m, temperature_offset_k=temperature_offset_k,
                 atmosphere_model=ATMOSPHERE_MODELS[atmosphere], dz=dz)
