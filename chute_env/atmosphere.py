"""Atmosphere: ISA density and temperature versus altitude above mean sea level, with a temperature offset;
Heinrich's two-exponential density fit (Eq. 1 of Heinrich & Rust 1973) as an option.

Altitude is geometric height above MSL (m), used as the geopotential one: the density is then low by 0.19 % at
10 km and 0.98 % at 20 km against the exact ISA (docs/model.md). The model covers [-1,000, 20,000] m
(:data:`H_MIN`, :data:`H_MAX`); :class:`chute_env.simulator.DropSetup` refuses a drop outside it.
A temperature offset dT (K) follows the aviation 'ISA + dT' convention: the pressure at a given altitude stays
standard and the temperature shifts, so rho = p_ISA(h) / (R (T_ISA(h) + dT)).

Heinrich's Eq. 1 fits two straight lines to log(rho) versus altitude, breaking at 35,000 ft, with
rho_0 = 0.002378 slug/ft^3. The OCR of the printed constants is unreadable, so :func:`heinrich_coefficients`
refits the two lines to ISA by least squares in log(rho) on [0, 35,000 ft] and [35,000, 60,000 ft], as
Heinrich did against the standard atmosphere of his Ref. 2.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

R_AIR = 287.05287  # J/(kg K)
G0 = 9.80665  # m/s^2
T0 = 288.15  # K
P0 = 101325.0  # Pa
RHO0 = P0 / (R_AIR * T0)  # 1.225 kg/m^3
LAPSE = 0.0065  # K/m
H_TROPOPAUSE = 11000.0  # m
T_TROPOPAUSE = T0 - LAPSE * H_TROPOPAUSE
P_TROPOPAUSE = P0 * (T_TROPOPAUSE / T0) ** (G0 / (R_AIR * LAPSE))
H_MIN, H_MAX = -1000.0, 20000.0  # m, the modelled atmosphere
FT = 0.3048  # m

ATM_ISA = 0
ATM_HEINRICH = 1
ATM_CONSTANT = 2  # constant density rho0 * (T0 / (T0 + dT)): for conservation tests only
ATMOSPHERE_MODELS = {"isa": ATM_ISA, "heinrich": ATM_HEINRICH, "constant": ATM_CONSTANT}


@njit(cache=True)
def isa_temperature_pressure(h_msl: float) -> tuple[float, float]:
    """Standard temperature (K) and pressure (Pa) at h_msl (m), troposphere and lower stratosphere."""
    h = min(max(h_msl, H_MIN), H_MAX)  # inside the kernel only; setups are checked against the range
    if h <= H_TROPOPAUSE:
        t = T0 - LAPSE * h
        return t, P0 * (t / T0) ** (G0 / (R_AIR * LAPSE))
    return T_TROPOPAUSE, P_TROPOPAUSE * math.exp(-G0 * (h - H_TROPOPAUSE) / (R_AIR * T_TROPOPAUSE))


def heinrich_coefficients() -> tuple[float, float, float, float]:
    """Least-squares fit of Heinrich's Eq. 1 to ISA: (H1, ln A1, H2, ln A2), rho = rho0 A exp(-h/H) (m)."""
    out = []
    for lo, hi in ((0.0, 35000.0 * FT), (35000.0 * FT, 60000.0 * FT)):
        h = np.linspace(lo, hi, 200)
        rho = np.array([isa_temperature_pressure(x)[1] / (R_AIR * isa_temperature_pressure(x)[0]) for x in h])
        slope, intercept = np.polyfit(h, np.log(rho / RHO0), 1)
        out += [-1.0 / slope, intercept]
    return tuple(out)


_H1, _LNA1, _H2, _LNA2 = heinrich_coefficients()
H_BREAK = 35000.0 * FT


@njit(cache=True)
def air_density(h_msl: float, dT: float, model: int) -> float:
    """Air density rho (kg/m^3) at h_msl (m) for temperature offset dT (K) and atmosphere ``model``."""
    if model == ATM_HEINRICH:
        if h_msl < H_BREAK:
            rho = RHO0 * math.exp(_LNA1 - h_msl / _H1)
        else:
            rho = RHO0 * math.exp(_LNA2 - h_msl / _H2)
        return rho * T0 / (T0 + dT)
    if model == ATM_CONSTANT:
        return RHO0 * T0 / (T0 + dT)
    t, p = isa_temperature_pressure(h_msl)
    return p / (R_AIR * (t + dT))


def temperature(h_msl: float, dT: float = 0.0) -> float:
    """Air temperature (K) at h_msl (m) with offset dT (K)."""
    return isa_temperature_pressure(h_msl)[0] + dT


def density(h_msl, dT: float = 0.0, model: str = "isa"):
    """Vectorised :func:`air_density` for NumPy arrays or scalars; ``model`` by name."""
    if model not in ATMOSPHERE_MODELS:
        raise ValueError(f"atmosphere model {model!r}: allowed {sorted(ATMOSPHERE_MODELS)}")
    code = ATMOSPHERE_MODELS[model]
    h = np.asarray(h_msl, dtype=float)
    out = np.array([air_density(float(x), float(dT), code) for x in h.ravel()]).reshape(h.shape)
    return float(out) if out.ndim == 0 else out


def measured_temperature_offset(z_msl: np.ndarray, temperature_k: np.ndarray) -> tuple[float, float, int] | None:
    """(mean, standard error, count) of T - T_ISA(z) (K) over a sounding's finite levels, or None without one.

    The standard error treats the levels as independent (a sonde's temperature noise is, its bias is not)."""
    z, t = np.asarray(z_msl, dtype=float), np.asarray(temperature_k, dtype=float)
    ok = np.isfinite(z) & np.isfinite(t)
    if not ok.any():
        return None
    d = t[ok] - np.array([isa_temperature_pressure(h)[0] for h in z[ok]])
    se = float(np.std(d, ddof=1) / math.sqrt(d.size)) if d.size > 1 else math.inf
    return float(d.mean()), se, int(d.size)
