"""Compiled point-mass integrators of the airdrop's first three phases (Heinrich et al. 1973, Secs. III.B-III.E).

The report writes these phases as planar point-mass equations in still air (Eqs. 2-7, 8-12, 15-20, 28-34). Here
they are the same equations in three dimensions and in the air: every drag force acts on the velocity relative to
the mean wind at the body's altitude, and the fluid (included and apparent) masses carry momentum relative to the
air, so that in a uniform wind a drop is the calm-air drop carried along (tested). Gravity acts on the material
masses only; the included air's weight is its buoyancy.

Units SI, frame ENU {u} (z up, MSL). All functions are pure; traces are returned as (n, 8) arrays of
[t, x, y, z, vx, vy, vz, force] with the force in N (the riser load on the payload, Eq. 53, or the extraction
force in the aircraft).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from chute_env.atmosphere import air_density
from chute_env.wind import mean_wind_and_slope_at

G = 9.80665
REF_PRESSURE_PA = 124.54  # 1/2 in of water: the pressure difference of a fabric's rated air permeability
TRACE_COLUMNS = ("t", "x", "y", "z", "vx", "vy", "vz", "force")


@njit(cache=True)
def _air(p, dT, model, z0, dzw, wtab):
    rho = air_density(p[2], dT, model)
    wx, wy, sx, sy = mean_wind_and_slope_at(p[2], z0, dzw, wtab)
    return rho, wx, wy, sx, sy


@njit(cache=True)
def _accel(p, v, m_mat, m_fl, dm_fl, cds, dT, model, z0, dzw, wtab):
    """Acceleration (m/s^2) of a point mass with material mass m_mat, fluid mass m_fl gaining dm_fl (kg/s), and
    drag area cds (m^2): (m_mat + m_fl) dv/dt = m_mat g + D - dm_fl v_r + m_fl dw/dt (the rate of the fluid's
    momentum m_fl v_r, Eq. 30 in the air), and the air-relative velocity v_r."""
    rho, wx, wy, sx, sy = _air(p, dT, model, z0, dzw, wtab)
    vr0, vr1, vr2 = v[0] - wx, v[1] - wy, v[2]
    s = math.sqrt(vr0 * vr0 + vr1 * vr1 + vr2 * vr2)
    k = 0.5 * rho * s * cds + dm_fl
    mt = m_mat + m_fl
    a = np.empty(3)
    a[0] = (-k * vr0 + m_fl * sx * v[2]) / mt
    a[1] = (-k * vr1 + m_fl * sy * v[2]) / mt
    a[2] = (-m_mat * G - k * vr2) / mt
    return a, vr0, vr1, vr2, s, rho


@njit(cache=True)
def riser_force(m_load, cds_load, a, vr0, vr1, vr2, s, rho):
    """Force (N) the risers carry to the load: F = (m_A g + D_A - m_A a) . e, e the direction of motion through
    the air (Eq. 53 with the load's drag)."""
    if s <= 0.0:
        return 0.0
    e0, e1, e2 = vr0 / s, vr1 / s, vr2 / s
    return m_load * (-G * e2 - (a[0] * e0 + a[1] * e1 + a[2] * e2)) - 0.5 * rho * s * s * cds_load


@njit(cache=True)
def in_aircraft(v0, m, cds, travel, rho, dt):
    """Extraction inside the aircraft (Eqs. 8-11): the load, pulled by the extraction drag alone (no floor friction,
    no gravity), slows in the air while the aircraft keeps its airspeed v0, until it has moved ``travel`` (m)
    relative to the floor. Returns (time (s), load airspeed (m/s), along-track distance flown (m, air frame),
    trace of [t, distance, 0, 0, airspeed, 0, 0, extraction force])."""
    nmax = int(60.0 / dt) + 2
    tr = np.zeros((nmax, 8))
    t, v, x = 0.0, v0, 0.0
    n = 0
    while v0 * t - x < travel and n < nmax - 1:
        tr[n, 0], tr[n, 1], tr[n, 4], tr[n, 7] = t, x, v, 0.5 * rho * v * v * cds
        n += 1
        # exact solution of m dv/dt = -k v^2 over one step
        kk = 0.5 * rho * cds / m
        x += math.log1p(kk * v * dt) / kk
        v = v / (1.0 + kk * v * dt)
        t += dt
    tr[n, 0], tr[n, 1], tr[n, 4], tr[n, 7] = t, x, v, 0.5 * rho * v * v * cds
    return t, v, x, tr[: n + 1]


@njit(cache=True)
def coast(t, p, v, m_mat, m_fl, cds, m_load, cds_load, t_end, anchor, anchor_v, reach, z_stop, dT, model, z0, dzw, wtab,
          dt):
    """Ballistic flight at constant mass and drag area (Eqs. 2-7) by RK4, until t_end (s) or, when reach > 0, until
    the body is reach (m) from an anchor moving at anchor_v (the aircraft's static-line anchor, Eq. 12), or it is
    down to z_stop (m MSL; the last step is cut to land on it). Returns (t, p, v, trace)."""
    nmax = int(max(t_end - t, 0.0) / dt) + 3 if reach <= 0.0 else int(120.0 / dt) + 3
    tr = np.zeros((nmax, 8))
    p, v = p.copy(), v.copy()
    n = 0
    while n < nmax - 1:
        a, vr0, vr1, vr2, s, rho = _accel(p, v, m_mat, m_fl, 0.0, cds, dT, model, z0, dzw, wtab)
        tr[n, 0] = t
        tr[n, 1:4], tr[n, 4:7] = p, v
        tr[n, 7] = riser_force(m_load, cds_load, a, vr0, vr1, vr2, s, rho)
        if p[2] <= z_stop:
            break
        if reach > 0.0:
            d = p - (anchor + anchor_v * t)
            if math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) >= reach:
                break
        elif t >= t_end - 1e-12:
            break
        h = dt if reach > 0.0 else min(dt, t_end - t)
        if p[2] + h * v[2] < z_stop and v[2] < 0.0:
            h = max((z_stop - p[2]) / v[2], 1e-9)
        k1v = a
        k1p = v
        k2v = _accel(p + 0.5 * h * k1p, v + 0.5 * h * k1v, m_mat, m_fl, 0.0, cds, dT, model, z0, dzw, wtab)[0]
        k2p = v + 0.5 * h * k1v
        k3v = _accel(p + 0.5 * h * k2p, v + 0.5 * h * k2v, m_mat, m_fl, 0.0, cds, dT, model, z0, dzw, wtab)[0]
        k3p = v + 0.5 * h * k2v
        k4v = _accel(p + h * k3p, v + h * k3v, m_mat, m_fl, 0.0, cds, dT, model, z0, dzw, wtab)[0]
        k4p = v + h * k3v
        p = p + h / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p)
        v = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        t += h
        n += 1
    return t, p, v, tr[: n + 1]


@njit(cache=True)
def _payout_rates(p, v, v2r, m1, cds1, m2, cds2, line_density, restraint, dT, model, z0, dzw, wtab):
    """Rates of the two bodies on one line: the primary's acceleration (3-vector) and the secondary's along the
    path, both with the pull of the lines leaving the bag: line_density (v_1r - v_2r)^2 (the momentum flux that
    brings each line element from the bag's speed to the load's) and the restraint (N) of the line stows while
    the bodies separate."""
    a, vr0, vr1, vr2, s, rho = _accel(p, v, m1, 0.0, 0.0, cds1, dT, model, z0, dzw, wtab)
    rel = s - v2r
    pull = line_density * rel * rel + restraint if rel > 0.0 else 0.0
    a[0] -= pull / m1 * vr0 / s
    a[1] -= pull / m1 * vr1 / s
    a[2] -= pull / m1 * vr2 / s
    a2 = G * (-vr2 / s) - 0.5 * rho * v2r * v2r * cds2 / m2 + pull / m2  # -vr2 / s: cos of theta, Eq. 15
    return a, a2, rel


@njit(cache=True)
def payout(t, p, v, v2r, sep, sep_end, m1, cds1, m2, cds2, line_density, restraint, dT, model, z0, dzw, wtab,
           dt):
    """Two bodies on one trajectory line (Eqs. 15-20 and 28-29, in the air): the primary (the load) flies its own
    path; the secondary (bag and pilot or extraction chute) slows along it with air-relative speed v2r, so the
    separation sep grows at v_1r - v_2r (Eq. 20). Runs until sep >= sep_end (line stretch, or the canopy
    unfolded). Integrated by RK4. Returns (t, p, v, v2r, sep, trace); the trace force is the lines' pull (N)."""
    nmax = int(60.0 / dt) + 3
    tr = np.zeros((nmax, 8))
    p, v = p.copy(), v.copy()
    n = 0
    while n < nmax - 1:
        a1, b1, l1 = _payout_rates(p, v, v2r, m1, cds1, m2, cds2, line_density, restraint, dT, model, z0,
                                       dzw, wtab)
        tr[n, 0] = t
        tr[n, 1:4], tr[n, 4:7] = p, v
        tr[n, 7] = line_density * l1 * l1 + restraint
        if sep >= sep_end:
            break
        h = dt
        a2, b2, l2 = _payout_rates(p + 0.5 * h * v, v + 0.5 * h * a1, v2r + 0.5 * h * b1, m1, cds1, m2, cds2,
                                   line_density, restraint, dT, model, z0, dzw, wtab)
        v2 = v + 0.5 * h * a1
        a3, b3, l3 = _payout_rates(p + 0.5 * h * v2, v + 0.5 * h * a2, v2r + 0.5 * h * b2, m1, cds1, m2, cds2,
                                   line_density, restraint, dT, model, z0, dzw, wtab)
        v3 = v + 0.5 * h * a2
        a4, b4, l4 = _payout_rates(p + h * v3, v + h * a3, v2r + h * b3, m1, cds1, m2, cds2, line_density,
                                   restraint, dT, model, z0, dzw, wtab)
        v4 = v + h * a3
        p = p + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        v2r += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        sep += h / 6.0 * (l1 + 2.0 * l2 + 2.0 * l3 + l4)
        t += h
        n += 1
    return t, p, v, v2r, sep, tr[: n + 1]


@njit(cache=True)
def canopy_shape(T, d0, dp_max, ls):
    """Projected diameter D_p (Eq. 35, D_p = D_pmax sqrt(T)), inlet diameter d (Eq. 41) and the cone-and-cap volume
    (m^3) at dimensionless time T. The cap is a hemisphere on D_p; the cone runs from the inlet to it, its slant
    the cloth left over: D0/2 - pi D_p / 4 (the canopy's meridian), zero once the cap takes all of it."""
    dp = dp_max * math.sqrt(max(T, 0.0))
    d = min(4.0 * ls * dp / (4.0 * ls + 2.0 * d0 - math.pi * dp), dp)  # an inlet no wider than the canopy
    slant = max(0.5 * d0 - 0.25 * math.pi * dp, 0.0)
    rr, r = 0.5 * d, 0.5 * dp
    h = math.sqrt(max(slant * slant - (r - rr) * (r - rr), 0.0))
    return dp, d, math.pi * dp**3 / 12.0 + math.pi * h * (r * r + r * rr + rr * rr) / 3.0


@njit(cache=True)
def fluid_mass(T, rho, volume, d0, dp_max, ls):
    """Included plus apparent air mass (kg) at dimensionless time T (Eqs. 42-44, rebuilt): the included mass rho V
    scales the full volume by the cone-and-cap shape's; the apparent mass is the sphere-on-D_p value
    rho pi D_p^3 / 12 (half the displaced sphere, Lamb)."""
    dp, _, vg = canopy_shape(T, d0, dp_max, ls)
    vg1 = canopy_shape(1.0, d0, dp_max, ls)[2]
    return rho * (volume * vg / vg1 + math.pi * dp**3 / 12.0)


@njit(cache=True)
def _inflate_once(t0, p0, v0, t_f, Ta, Tb, n, m_mat, m_load, cds_load, cds_full, volume, d0, dp_max, ls,
                  porosity, kappa, c_in, dT, model, z0, dzw, wtab):
    """March one inflation stage of duration t_f (T from Ta to Tb linearly, Eqs. 48-49 / 64-65) by RK4 in n steps;
    returns (p, v, volume gained (m^3), peak riser force (N), trace)."""
    tr = np.zeros((n + 1, 8))
    p, v = p0.copy(), v0.copy()
    vol = 0.0
    dTdt = (Tb - Ta) / t_f
    h = t_f / n
    fmax = -1e30
    for j in range(n + 1):
        T = Ta + (Tb - Ta) * j / n
        # state derivative at (T, p, v): acceleration and the net volume inflow (Eq. 36, rebuilt)
        a, vr0, vr1, vr2, s, rho = _rates(T, p, v, dTdt, m_mat, cds_load, cds_full, volume, d0, dp_max, ls,
                                          dT, model, z0, dzw, wtab)
        f = riser_force(m_load, cds_load, a, vr0, vr1, vr2, s, rho)
        tr[j, 0] = t0 + j * h
        tr[j, 1:4], tr[j, 4:7], tr[j, 7] = p, v, f
        fmax = max(fmax, f)
        if j == n:
            break
        k1v, k1p, k1q = a, v, _inflow(T, s, rho, d0, dp_max, ls, porosity, kappa, c_in)
        T2 = T + 0.5 * (Tb - Ta) / n
        p2, v2 = p + 0.5 * h * k1p, v + 0.5 * h * k1v
        r2 = _rates(T2, p2, v2, dTdt, m_mat, cds_load, cds_full, volume, d0, dp_max, ls, dT, model, z0, dzw, wtab)
        k2v, k2p, k2q = r2[0], v2, _inflow(T2, r2[4], r2[5], d0, dp_max, ls, porosity, kappa, c_in)
        p3, v3 = p + 0.5 * h * k2p, v + 0.5 * h * k2v
        r3 = _rates(T2, p3, v3, dTdt, m_mat, cds_load, cds_full, volume, d0, dp_max, ls, dT, model, z0, dzw, wtab)
        k3v, k3p, k3q = r3[0], v3, _inflow(T2, r3[4], r3[5], d0, dp_max, ls, porosity, kappa, c_in)
        T4 = T + (Tb - Ta) / n
        p4, v4 = p + h * k3p, v + h * k3v
        r4 = _rates(T4, p4, v4, dTdt, m_mat, cds_load, cds_full, volume, d0, dp_max, ls, dT, model, z0, dzw, wtab)
        k4v, k4p, k4q = r4[0], v4, _inflow(T4, r4[4], r4[5], d0, dp_max, ls, porosity, kappa, c_in)
        p = p + h / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p)
        v = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        vol += h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
    return p, v, vol, fmax, tr


@njit(cache=True)
def _rates(T, p, v, dTdt, m_mat, cds_load, cds_full, volume, d0, dp_max, ls, dT, model, z0, dzw, wtab):
    rho = air_density(p[2], dT, model)
    e = 1e-4
    m_fl = fluid_mass(T, rho, volume, d0, dp_max, ls)
    dm = (fluid_mass(min(T + e, 1.0), rho, volume, d0, dp_max, ls)
          - fluid_mass(max(T - e, 0.0), rho, volume, d0, dp_max, ls)) / (min(T + e, 1.0) - max(T - e, 0.0)) * dTdt
    return _accel(p, v, m_mat, m_fl, dm, cds_load + cds_full * T, dT, model, z0, dzw, wtab)


@njit(cache=True)
def _inflow(T, s, rho, d0, dp_max, ls, porosity, kappa, c_in):
    """Net volume rate (m^3/s), Eq. 36 rebuilt: inflow through the inlet at kappa v (1 + 2c (1 - T)) (Eq. 37) less
    the porosity outflow through the inflated cap (area pi D_p^2 / 2) at the fabric's rated porosity scaled to
    the dynamic pressure, u = porosity sqrt(q / 124.5 Pa) (orifice-like flow through the weave)."""
    dp, d, _ = canopy_shape(T, d0, dp_max, ls)
    q = 0.5 * rho * s * s
    u_out = porosity * math.sqrt(q / REF_PRESSURE_PA)
    return 0.25 * math.pi * d * d * kappa * s * (1.0 + 2.0 * c_in * (1.0 - T)) - 0.5 * math.pi * dp * dp * u_out


@njit(cache=True)
def inflate(t0, p0, v0, Ta, Tb, m_mat, m_load, cds_load, cds_full, volume, d0, dp_max, ls, porosity, kappa, c_in,
            dT, model, z0, dzw, wtab, n):
    """One inflation stage from T = Ta to Tb (Ta = 0, Tb = 1 unreefed; Ta = R0^2, Tb = R1^2 reefed, Eq. 59): the
    stage time t_f is the one at which the volume let in equals the stage's volume (full volume times the shape's
    growth from Ta to Tb), found by the report's fixed-point iteration (Eq. 50). Returns (t_f (s), p, v,
    peak force (N), trace, iterations); t_f < 0 where the canopy cannot fill (porosity outflow wins)."""
    vg1 = canopy_shape(1.0, d0, dp_max, ls)[2]
    target = volume * (canopy_shape(Tb, d0, dp_max, ls)[2] - canopy_shape(Ta, d0, dp_max, ls)[2]) / vg1
    s0 = math.sqrt(v0[0] ** 2 + v0[1] ** 2 + v0[2] ** 2)
    t_f = max(8.0 * d0 / max(s0, 1.0) * (Tb - Ta), 0.05)
    for it in range(60):
        p, v, vol, fmax, tr = _inflate_once(t0, p0, v0, t_f, Ta, Tb, n, m_mat, m_load, cds_load, cds_full, volume,
                                            d0, dp_max, ls, porosity, kappa, c_in, dT, model, z0, dzw, wtab)
        if vol <= 0.0:
            if t_f > 120.0:
                return -1.0, p, v, fmax, tr, it
            t_f *= 2.0
            continue
        ratio = target / vol
        if abs(ratio - 1.0) < 1e-6:
            return t_f, p, v, fmax, tr, it
        t_f *= ratio ** 0.7  # under-relaxed: a longer fill also slows the canopy, which lets in less per second
        if t_f > 120.0:
            return -1.0, p, v, fmax, tr, it
    return t_f, p, v, fmax, tr, 60
