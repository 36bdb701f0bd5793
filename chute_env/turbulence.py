"""Dryden turbulence, MIL-F-8785C (as in MIL-HDBK-1797), seeded and altitude dependent.

Scales and intensities (the specification is in feet; converted at this boundary only):
  h < 1000 ft:  L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2;
                sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4
  h > 2000 ft:  L_u = L_v = L_w = 1750 ft; sigma_u = sigma_v = sigma_w from the exceedance table
                (light 1e-2, moderate 1e-3, severe 1e-5 probability of exceedance)
  in between:   linear interpolation in h of the values at 1000 and 2000 ft.
W20 (wind speed 20 ft above ground): light 15 kt, moderate 30 kt, severe 45 kt. h is height above ground,
floored at 10 ft.

Spectra (spatial frequency Omega, rad/m): Phi_u = sigma^2 (2 L/pi) / (1 + (L Omega)^2) and
Phi_v,w = sigma^2 (L/pi) (1 + 3 (L Omega)^2) / (1 + (L Omega)^2)^2, i.e. correlations
R_u(xi) = sigma^2 exp(-xi/L) and R_v,w(xi) = sigma^2 exp(-xi/L) (1 - xi/(2L)).

Frozen turbulence: the system moves through the field at its airspeed V, so time lag t is distance V t.
Each component is a linear filter driven by white noise and discretized *exactly* over a step h
(first order for u, a double real pole for v and w), with unit output variance scaled by sigma(h). The
pre-drawn normals come from the caller's ``numpy.random.Generator`` (5 per step: u, v1, v2, w1, w2).

Two ways to orient and advect the field (``TurbulenceConfig.model``):

``aircraft`` (kept for comparison): the specification as written for an aircraft in horizontal flight. u along the
local mean wind's horizontal direction (north when calm), v horizontal and 90 deg to the left of u, w up; the
field is crossed at the airspeed.

``path`` (the default): the field a canopy actually crosses. A canopy drifts with the air, so its path through the
field is its velocity relative to the mean air, nearly vertical at the descent rate. By Taylor's hypothesis along a
vertical path, the vertical gust gets the longitudinal (first-order) form with sigma_w and L_w, the two horizontal
ones the transverse (second-order) forms with sigma_u and L_u. A slow body sees the eddies change in time as much as
it crosses them, so the frozen field also decays: eddies live about one turnover time T = L / sigma (the Lagrangian
integral time of the energy-containing eddies is of that order: the Lagrangian length scale is the integral time
times the rms velocity; Tennekes & Lumley, A First Course in Turbulence, 1972), which multiplies the spatial
correlation by exp(-t / T); the filters then run at the crossing rate (V + sigma) / L instead of V / L, V the speed
relative to the mean air -- exact for the longitudinal form, the closest Dryden form for the transverse ones (a
documented approximation).

The gust's components are held on the fixed ENU axes; only the rate follows the path. Until session 14 the forms
were laid along the path's own direction, the states riding on those axes. A canopy drifts with the horizontal
gust, so that direction leans with the gust itself, and the axes carried part of the horizontal gust into the
vertical one, always upward: a path leaning east by g_e / V tips the transverse axis made orthogonal to it up by
the same angle, so the east gust g_e on that axis adds g_e^2 / V to the vertical (sigma_u^2 / V per horizontal
axis, on average): a mean updraft of 1.2-1.5 m/s at the light level (measured: 1.4-1.6 m/s from the
filter alone, a canopy drifting with the gust at 7-9 m/s; 0.45-0.56 m/s for the same canopy moving only vertically,
which is the loitering of a settling body). At a hover the path's direction is the pendulum's few tenths of a m/s,
and a gust laid on it turned within a substep: a study drop diverged that way. The path of a canopy through the air
stays within about 20 deg of the vertical (drive 2-3 m/s, the gust's drift about sigma_u, against 6-9 m/s of
descent), where the vertical path's forms hold. This is a rebuilt model (no flight spectrum of a canopy's gusts in
the sources), chosen for its stated properties, tested.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

FT = 0.3048
KT = 0.514444
SEVERITY = {"none": -1, "light": 0, "moderate": 1, "severe": 2}
W20_KT = np.array([15.0, 30.0, 45.0])
# Exceedance table (ft/s) at these altitudes (ft); rows: 1e-2, 1e-3, 1e-5 (MIL-HDBK-1797 fig., as tabulated
# in the usual implementations of the specification).
HIGH_ALT_FT = np.array([500.0, 1750.0, 3750.0, 7500.0, 15000.0, 25000.0, 35000.0, 45000.0, 55000.0, 65000.0])
HIGH_SIGMA_FTPS = np.array(
    [
        [6.6, 6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0, 0.0, 0.0],
        [8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7, 0.0],
        [15.6, 17.6, 23.0, 23.6, 22.1, 20.0, 16.0, 15.1, 12.1, 7.9],
    ]
)
N_TURB_STATE = 5
N_TURB_NOISE = 5


@njit(cache=True)
def _interp(x: float, xs: np.ndarray, ys: np.ndarray) -> float:
    if x <= xs[0]:
        return ys[0]
    for i in range(1, xs.shape[0]):
        if x <= xs[i]:
            f = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
            return ys[i - 1] + f * (ys[i] - ys[i - 1])
    return ys[-1]


@njit(cache=True)
def dryden_scales(h_agl: float, severity: int) -> tuple[float, float, float, float, float, float]:
    """(sigma_u, sigma_v, sigma_w (m/s), L_u, L_v, L_w (m)) at height h_agl (m) for a severity index >= 0."""
    h = max(h_agl / FT, 10.0)
    w20 = W20_KT[severity] * KT / FT  # ft/s
    lo_h, hi_h = 1000.0, 2000.0
    hh = min(h, lo_h)
    d = 0.177 + 0.000823 * hh
    lw_lo, lu_lo = hh, hh / d**1.2
    sw_lo = 0.1 * w20
    su_lo = sw_lo / d**0.4
    s_hi = _interp(max(h, hi_h), HIGH_ALT_FT, HIGH_SIGMA_FTPS[severity])
    l_hi = 1750.0
    if h <= lo_h:
        su, sw, lu, lw = su_lo, sw_lo, lu_lo, lw_lo
    elif h >= hi_h:
        su, sw, lu, lw = s_hi, s_hi, l_hi, l_hi
    else:
        f = (h - lo_h) / (hi_h - lo_h)
        su = su_lo + f * (s_hi - su_lo)
        sw = sw_lo + f * (s_hi - sw_lo)
        lu = lu_lo + f * (l_hi - lu_lo)
        lw = lw_lo + f * (l_hi - lw_lo)
    return su * FT, su * FT, sw * FT, lu * FT, lu * FT, lw * FT


@njit(cache=True, inline="always")
def _first_order(x: float, a: float, h: float, n: float) -> float:
    """Exact step of the unit-variance OU process x' = -a x + sqrt(2a) eta."""
    e = math.exp(-a * h)
    return e * x + math.sqrt(max(1.0 - e * e, 0.0)) * n


@njit(cache=True, inline="always")
def _second_order(x1: float, x2: float, a: float, h: float, n1: float, n2: float) -> tuple[float, float, float]:
    """Exact step of the Dryden v/w filter; states scaled to unit variance, returns (x1, x2, y).

    Continuous form: x1' = -a x1 + x2, x2' = -a x2 + eta, y = tau^-1.5 ((1 - sqrt 3) x1 + sqrt 3 tau x2) with
    tau = 1/a has unit variance. Here s1 = 2 a^1.5 x1 and s2 = sqrt(2a) x2 (unit variances).
    """
    e = math.exp(-a * h)
    # Transition of (x1, x2): e [[1, h], [0, 1]]; in scaled states s1 = c1 x1, s2 = c2 x2:
    c1 = 2.0 * a**1.5
    c2 = math.sqrt(2.0 * a)
    s1 = e * (x1 + h * x2 * c1 / c2)
    s2 = e * x2
    # Process noise covariance of (x1, x2) over h, scaled.
    e2 = e * e
    ah = a * h
    q11 = (2.0 - e2 * (2.0 + 4.0 * ah + 4.0 * ah * ah)) / (8.0 * a**3) * c1 * c1
    q12 = (1.0 - e2 * (1.0 + 2.0 * ah)) / (4.0 * a * a) * c1 * c2
    q22 = (1.0 - e2) / (2.0 * a) * c2 * c2
    l11 = math.sqrt(max(q11, 0.0))
    l21 = q12 / l11 if l11 > 0.0 else 0.0
    l22 = math.sqrt(max(q22 - l21 * l21, 0.0))
    s1 += l11 * n1
    s2 += l21 * n1 + l22 * n2
    # y in scaled states: x1 = s1 / c1, x2 = s2 / c2, tau = 1/a.
    y = a**1.5 * ((1.0 - math.sqrt(3.0)) * s1 / c1 + math.sqrt(3.0) / a * s2 / c2)
    return s1, s2, y


@njit(cache=True)
def dryden_step(
    state: np.ndarray, noise: np.ndarray, h_agl: float, airspeed: float, severity: int, dt: float,
    heading_u_rad: float, gust_u: np.ndarray,
) -> None:
    """Advance the 5 scaled filter states by dt (s) in place and write the ENU gust (m/s) into gust_u.

    heading_u_rad: direction of the Dryden u axis, clockwise from north (rad).
    """
    if severity < 0:
        gust_u[0] = gust_u[1] = gust_u[2] = 0.0
        return
    su, sv, sw, lu, lv, lw = dryden_scales(h_agl, severity)
    v = max(airspeed, 0.5)
    state[0] = _first_order(state[0], v / lu, dt, noise[0])
    state[1], state[2], yv = _second_order(state[1], state[2], v / lv, dt, noise[1], noise[2])
    state[3], state[4], yw = _second_order(state[3], state[4], v / lw, dt, noise[3], noise[4])
    gu, gv, gw = su * state[0], sv * yv, sw * yw
    s, c = math.sin(heading_u_rad), math.cos(heading_u_rad)
    # u along (sin, cos) in (east, north); v to the left of u: (-cos, sin).
    gust_u[0] = gu * s - gv * c
    gust_u[1] = gu * c + gv * s
    gust_u[2] = gw


@njit(cache=True)
def dryden_step_path(
    state: np.ndarray, noise: np.ndarray, h_agl: float, v_rel_u: np.ndarray, severity: int, dt: float,
    gust_u: np.ndarray,
) -> None:
    """The ``path`` model (module docstring): advance the 5 scaled states by dt (s) for a body whose velocity
    relative to the mean air is v_rel_u (m/s, ENU), and write the ENU gust (m/s) into gust_u."""
    if severity < 0:
        gust_u[0] = gust_u[1] = gust_u[2] = 0.0
        return
    su, sv, sw, lu, lv, lw = dryden_scales(h_agl, severity)
    cross = max(math.sqrt(v_rel_u[0] ** 2 + v_rel_u[1] ** 2 + v_rel_u[2] ** 2), 0.5)
    state[0] = _first_order(state[0], (cross + sw) / lw, dt, noise[0])  # crossing plus decay over L / sigma
    state[1], state[2], y1 = _second_order(state[1], state[2], (cross + su) / lu, dt, noise[1], noise[2])
    state[3], state[4], y2 = _second_order(state[3], state[4], (cross + sv) / lv, dt, noise[3], noise[4])
    # the signs the earlier path-aligned axes had on a vertical path (along: down; across: east, south)
    gust_u[0] = su * y1
    gust_u[1] = -sv * y2
    gust_u[2] = -sw * state[0]


TURBULENCE_MODELS = {"aircraft": 0, "path": 1}


def stationary_state(rng: np.random.Generator) -> np.ndarray:
    """A draw of the 5 scaled states from their stationary distribution (no start-up transient)."""
    s = rng.standard_normal(N_TURB_STATE)
    # s1, s2 of each second-order filter are correlated: corr = c1 c2 P12 / ... = sqrt(3)/2 ... computed
    # from the stationary covariances P11 = 1/(4a^3), P12 = 1/(4a^2), P22 = 1/(2a) scaled -> rho = 1/sqrt(2).
    rho = 1.0 / math.sqrt(2.0)
    for i, j in ((1, 2), (3, 4)):
        s[j] = rho * s[i] + math.sqrt(1.0 - rho * rho) * s[j]
    return s
