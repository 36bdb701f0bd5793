"""Mean wind profiles versus altitude, in ENU {u} (m/s).

A profile is a table of altitude above MSL (m) against the horizontal wind (w_x east, w_y north), as a
dropsonde gives it, or built from a parametric power-law shear with linear veer. The compiled dynamics read
a uniform resampling of it (:meth:`WindProfile.grid`), linear between nodes and held constant outside.

Directions in parametric profiles are meteorological: the direction the wind blows FROM, clockwise from north
(deg). A wind from 270 deg blows towards the east (w_x > 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass(frozen=True)
class WindProfile:
    """Tabulated mean wind: z_msl (m, strictly increasing), w_xy (m/s, shape (n, 2), ENU east/north)."""

    z_msl: np.ndarray
    w_xy: np.ndarray

    def __post_init__(self) -> None:
        z = np.asarray(self.z_msl, dtype=float)
        w = np.asarray(self.w_xy, dtype=float)
        if z.ndim != 1 or len(z) < 1 or w.shape != (len(z), 2):
            raise ValueError(f"wind profile: z has shape {z.shape}, w_xy {w.shape}; need (n,) and (n, 2)")
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(w))):
            raise ValueError("wind profile: non-finite altitude or wind value")
        if np.any(np.diff(z) <= 0):
            i = int(np.argmax(np.diff(z) <= 0))
            raise ValueError(f"wind profile: altitudes must increase strictly (row {i + 1}: {z[i + 1]} m)")
        if np.any(np.abs(w) > 100.0):
            raise ValueError("wind profile: |wind| above 100 m/s is outside the allowed range")
        object.__setattr__(self, "z_msl", z)
        object.__setattr__(self, "w_xy", w)

    def __call__(self, z_msl) -> np.ndarray:
        """Mean wind (m/s, ENU, shape (..., 3) with w_z = 0) at altitudes z_msl (m)."""
        z = np.asarray(z_msl, dtype=float)
        out = np.zeros(z.shape + (3,))
        out[..., 0] = np.interp(z, self.z_msl, self.w_xy[:, 0])
        out[..., 1] = np.interp(z, self.z_msl, self.w_xy[:, 1])
        return out

    def grid(self, z_lo: float, z_hi: float, n: int) -> tuple[float, float, np.ndarray]:
        """Uniform resampling with n >= 2 nodes over [z_lo, z_hi] for the kernel: (z0 (m), dz (m), table (n, 2))."""
        z = np.linspace(z_lo, z_hi, n)
        return float(z_lo), float(z[1] - z[0]), self(z)[:, :2].copy()

    @classmethod
    def uniform(cls, w_x: float, w_y: float) -> WindProfile:
        """Constant wind (m/s, ENU) at every altitude."""
        return cls(np.array([-1000.0, 30000.0]), np.array([[w_x, w_y], [w_x, w_y]]))

    @classmethod
    def power_law(
        cls,
        *,
        z_ground_msl: float,
        speed_ref_mps: float,
        ref_height_agl_m: float,
        shear_exponent: float,
        direction_ground_deg: float,
        veer_deg: float,
        top_agl_m: float = 5000.0,
    ) -> WindProfile:
        """Speed (h / h_ref)^alpha (h above ground, floored at 1 m) and direction veering linearly up to h_ref."""
        h = np.concatenate([[0.0, 1.0], np.geomspace(2.0, top_agl_m, 80)])
        speed = speed_ref_mps * (np.maximum(h, 1.0) / ref_height_agl_m) ** shear_exponent
        speed[0] = speed[1]
        from_deg = direction_ground_deg + veer_deg * np.clip(h / ref_height_agl_m, 0.0, 1.0)
        to_rad = np.radians(from_deg + 180.0)
        w = np.stack([speed * np.sin(to_rad), speed * np.cos(to_rad)], axis=1)
        return cls(z_ground_msl + h, w)


@njit(cache=True, inline="always")
def mean_wind_and_slope_at(z_msl: float, z0: float, dz: float, table: np.ndarray) -> tuple[float, float, float, float]:
    """Linear interpolation in a uniform wind table (kernel side of :meth:`WindProfile.grid`): (w_x, w_y) (m/s)
    and their slope d/dz (1/s), the table segment's, 0 outside the table where the wind is held."""
    n = table.shape[0]
    s = (z_msl - z0) / dz
    if s < 0.0:
        return table[0, 0], table[0, 1], 0.0, 0.0
    if s >= n - 1:
        return table[n - 1, 0], table[n - 1, 1], 0.0, 0.0
    i = int(s)
    f = s - i
    d0, d1 = table[i + 1, 0] - table[i, 0], table[i + 1, 1] - table[i, 1]
    return table[i, 0] + f * d0, table[i, 1] + f * d1, d0 / dz, d1 / dz


@njit(cache=True, inline="always")
def mean_wind_at(z_msl: float, z0: float, dz: float, table: np.ndarray) -> tuple[float, float]:
    """(w_x, w_y) (m/s) of :func:`mean_wind_and_slope_at`."""
    wx, wy, _, _ = mean_wind_and_slope_at(z_msl, z0, dz, table)
    return wx, wy


THERMAL_TAPER_M = 100.0  # vertical air motion fades linearly to zero over the last 100 m above ground


@njit(cache=True)
def thermal_vertical_wind_and_gradient(x_u: float, y_u: float, h_agl: float,
                                       thermals: np.ndarray) -> tuple[float, float, float, float]:
    """Vertical air velocity (m/s, up > 0) of thermal/downdraft columns at (x_u, y_u) and height h_agl (m), and its
    gradient (d/dx, d/dy, d/dz, 1/s).

    thermals: (K, 4) rows [x_c (m E), y_c (m N), radius (m), w_peak (m/s)]; a Gaussian column
    w = w_peak exp(-(r/R)^2), tapering linearly to zero at the ground (air cannot flow through it).
    Rows with w_peak = 0 are unused.
    """
    taper = min(1.0, max(0.0, h_agl / THERMAL_TAPER_M))
    gx, gy, w = 0.0, 0.0, 0.0
    for k in range(thermals.shape[0]):
        if thermals[k, 3] != 0.0:
            dx, dy, r2 = x_u - thermals[k, 0], y_u - thermals[k, 1], thermals[k, 2] * thermals[k, 2]
            wk = thermals[k, 3] * math.exp(-(dx * dx + dy * dy) / r2)
            w += wk
            gx += -2.0 * dx / r2 * wk
            gy += -2.0 * dy / r2 * wk
    gz = w / THERMAL_TAPER_M if 0.0 < h_agl < THERMAL_TAPER_M else 0.0
    return w * taper, gx * taper, gy * taper, gz


@njit(cache=True)
def thermal_vertical_wind(x_u: float, y_u: float, h_agl: float, thermals: np.ndarray) -> float:
    """The vertical air velocity (m/s) of :func:`thermal_vertical_wind_and_gradient`."""
    return thermal_vertical_wind_and_gradient(x_u, y_u, h_agl, thermals)[0]
