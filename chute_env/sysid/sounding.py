"""The dropsonde's wind levels as a noisy measurement of the mean wind a replay flies in.

A sonde's level winds carry its error, independent from level to level in large part (the synthetic drops draw it
so: :class:`chute_env.synth.SensorConfig` ``sonde_std_mps``). Interpolated linearly, every level-to-level jump of
that noise becomes shear along the replay's path, which swings the canopy; the fit then removes the swing by
lowering the pitch stiffness: in calm air, levels every 20 m with 0.7 m/s noise took a fit started at the truth to
k_CDalpha 0.19-0.44 and k_Cm near 0 (truth 1.25, 0.6; docs/sysid.md). Coarse levels fail the other way: linear
interpolation between levels 100 m apart misses the surface layer's shear, where the wind falls steeply to the
ground, and the replay's last 20 s tilt off the drop's by about 1 deg with perfect sensors.

So the replay's wind is a smoothing spline of each component (:func:`scipy.interpolate.make_smoothing_spline`), its
smoothness chosen by generalized cross-validation (no stated sonde error needed), in the surface layer's coordinate
ln(h + H0) of the height h above ground: the log wind law of the surface layer (and the power law, nearly) is a
straight line in it, so a smoothness penalty there keeps the near-ground shear while it damps the noise aloft. H0 =
10 m is a choice (3 to 100 m moved the errors on a power-law profile by 0.06 m/s at most). Below the ground the
coordinate continues along its tangent, so it increases strictly with any level. A known limit of cross-validation:
a feature one level wide (a jet sampled once) cannot be told from noise and is smoothed away; the residual RMS the
note reports says how much was taken off.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import make_smoothing_spline

from chute_env.wind import WindProfile

H0_M = 10.0  # offset of the log-height coordinate (m)
MIN_LEVELS = 5  # fewer levels than this cannot choose a smoothness: they are interpolated as written
NODE_SPACING_M = 5.0  # the smoothed profile's table (the kernel tabulates every 10 m)


def log_height(h_agl: np.ndarray) -> np.ndarray:
    """The smoothing coordinate of heights above ground h (m): ln(h + H0), continued below ground along its
    tangent ln(H0) + h / H0 (strictly increasing and smooth at h = 0)."""
    h = np.asarray(h_agl, dtype=float)
    return np.where(h >= 0.0, np.log(np.maximum(h, 0.0) + H0_M), math.log(H0_M) + h / H0_M)


def smoothed_profile(z_msl: np.ndarray, w_xy: np.ndarray, z_ground_msl: float) -> tuple[WindProfile, np.ndarray | None]:
    """The sonde's levels (altitudes z_msl (m, increasing), winds w_xy (m/s, ENU, (n, 2))) smoothed as the module
    says: the profile on nodes every NODE_SPACING_M across the levels' span (held constant outside, as any
    :class:`WindProfile`), and the RMS (m/s, east and north) of the levels about it, or None where fewer than
    MIN_LEVELS levels were interpolated as written."""
    raw = WindProfile(z_msl, w_xy)
    if len(raw.z_msl) < MIN_LEVELS:
        return raw, None
    s = log_height(raw.z_msl - z_ground_msl)
    splines = [make_smoothing_spline(s, raw.w_xy[:, j]) for j in range(2)]
    n = int(math.ceil((raw.z_msl[-1] - raw.z_msl[0]) / NODE_SPACING_M)) + 1
    z = np.linspace(raw.z_msl[0], raw.z_msl[-1], n)
    sz = log_height(z - z_ground_msl)
    smooth = WindProfile(z, np.stack([f(sz) for f in splines], axis=1))
    resid = raw.w_xy - np.stack([f(s) for f in splines], axis=1)
    return smooth, np.sqrt(np.mean(resid ** 2, axis=0))
