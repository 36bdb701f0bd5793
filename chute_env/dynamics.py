"""The controlled 6-DoF model, compiled: Kirchhoff equations with apparent masses (Eqs. 2-7, 16-24 of
Dobrokhodov et al. 2003) in Fossen's form, and the fixed-step RK4 that advances it.

Equations (frames in :mod:`chute_env.frames`; nu = [v_b, omega_b] of the body origin O):

    (M_RB + A) nu_dot = tau - C_RB(nu) nu - C_A(nu_r) nu_r + A [dvw_b/dt; 0] + [F_FK; z_p x F_FK]

with nu_r = [v_b - v_w_b, omega_b] and v_w_b = R_ub^T w_u (Eq. 20). The fluid terms act on the air-relative
velocity (Fossen's nu_r), so a steady uniform wind carries the system along without changing its motion
relative to the air. In still air this is term by term the paper's Eqs. 4-5 (tested), including the Munk moment
(alpha33 - alpha11) v w that Henn's form lacks (Lester 1962).

The air's own acceleration (docs/model.md, "The air's acceleration"). The air impulse A nu_r changes as the body
moves through a non-uniform wind: dvw_b/dt = -omega x v_w_b + R_ub^T J p_dot, the rate of the wind along the path
of O (J = dw_u/dp_u, the gradient of the mean profile and the thermal columns). For a sphere whose slip is along
the gradient this is the added-mass force on the air's material acceleration plus the shear lift of Auton, Hunt &
Prud'homme (J. Fluid Mech. 197, 1988; C_L = C_M = 1/2). The pressure gradient that accelerates the undisturbed
air pushes the volume the canopy encloses, V = m_a / rho (Eq. 14's hemispheroid): F_FK = rho V R_ub^T Dw_u/Dt
with the material derivative Dw_u/Dt = J w_u, applied at the hemispheroid centroid z_p. In a steady horizontal
shear Dw_u/Dt = 0 (no horizontal pressure gradient), so F_FK acts only in the thermal columns. The included air's
weight and static buoyancy are both left out (Eq. 16: the apparent masses do not weigh). The Dryden gusts enter
nu_r but not J: their first-order forms have no finite rate (white-noise derivative).

Neglected, on purpose: the time derivative of A as rho changes along the descent (dA/dt nu is about
1e-3 /s x A v, below 0.1 % of the weight); payload aerodynamics (assumption 4 of the paper). The tensors do not
change with riser state (the paper's assumption).

tau holds gravity and the component weight moments (Eq. 16; their sum is r_G x m g), the canopy force of
Eq. 21 and the riser force of Eq. 24 acting at the centre of pressure P_CP = [0, 0, z_p], the canopy moment of
Eq. 22 with Eq. 26's scaling, and the yaw moment of Eq. 23:
    N = 2 q S0 R0 C_n^asym(l) - (I_zz + alpha66) r / T_r.
We read the paper's "C_n^r = 2 s" as T_r, the e-folding time of the yaw rate. A literal coefficient
(2 q S0 R0 * 2 s * r) would damp the small yaw inertia (about 1,700 kg m^2) with a 3 ms time constant,
far stiffer than any observed yaw motion and than the integration step.

The riser force (Eq. 24, Fig. 12) is F_r = -kappa C_D(0) q S0 sum_k l_k e_k: each vented riser adds a
horizontal push away from itself, so two adjacent vented risers drive sqrt(2) harder than one. kappa is
``ControlParams.drive_ratio``, the steady ratio of horizontal air-relative speed to descent rate (the force
balances the horizontal component of the drag, C_D q S0 v_h / V).

The container swing (effect ``payload_swing``, states ``swing`` of :data:`chute_env.kernel.STATE_FIELDS`): where it
is switched on, the container is a body of its own on a two-axis hinge, and the system's equations become those of
two bodies in 8 speeds (:func:`swing_solve`); the canopy side keeps every term above. Off, the swing states stay
at rest and the closed-form 6x6 solve runs as before.

Parameters reach the kernel packed in a float array, the environment per drop likewise; their named layouts are
in :mod:`chute_env.kernel`, filled only by :func:`pack_system` and :func:`pack_env`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numba import njit, prange

from chute_env.actuators import pressure_after, relative_length
from chute_env.aerodynamics import cd_identified, cm_star, flow_angles, yaw_asymmetry_coefficient
from chute_env.apparent_mass import apparent_mass_terms
from chute_env.atmosphere import air_density
from chute_env.jit_cache import drop_stale_kernel_cache
from chute_env.kernel import ENV_SLICES, NE, NP, NX, RIGID_NX, STATE_SLICES, SYSTEM_SLICES, EnvVector, SystemVector
from chute_env.mass_properties import compute_mass_properties
from chute_env.params import SystemParams
from chute_env.turbulence import dryden_step, dryden_step_path
from chute_env.wind import (
    mean_wind_and_slope_at,
    mean_wind_at,
    thermal_vertical_wind,
    thermal_vertical_wind_and_gradient,
)

G_EARTH = 9.80665

drop_stale_kernel_cache(Path(__file__).resolve().parent)  # before any kernel is loaded from the disk cache

# State x (NX): p_u[0:3] (m, ENU, of O), q_nb[3:7] (w, x, y, z), v_b[7:10] (m/s), omega_b[10:13] (rad/s), then the
# container swing [13:17] (angles, rates): the layout of chute_env.kernel.STATE_FIELDS, written out for compiled code
# Recorded per substep: state (NX), relative riser lengths (4), wind at O incl. gust (3, ENU m/s)
NREC = NX + 7
X_SWING = STATE_SLICES["swing"].start
SCRATCH_SHAPE = (11, 9)  # R_ub (3x3), then the swing's 8x9 linear system (swing_solve)

# Offsets into the parameter and environment vectors, derived from their named layouts (chute_env.kernel); only
# this module indexes them, every other one goes through kernel.SystemVector / kernel.EnvVector.
_S, _E = SYSTEM_SLICES, ENV_SLICES
P_M, P_K, P_IXX, P_IYY, P_IZZ = (_S[f].start for f in ("mass_kg", "first_moment_kg_m", "i_xx", "i_yy", "i_zz"))
P_A11, P_A33, P_A44, P_A15, P_A66 = (_S[f].start for f in ("alpha11", "alpha33", "alpha44", "alpha15", "alpha66"))
P_S0, P_R0, P_ZCP, P_ZBOT = (_S[f].start for f in ("s0_m2", "r0_m", "z_cp_m", "z_bottom_m"))
P_CD0, P_CDDROP, P_CMSLOPE = (_S[f].start for f in ("cd0_bar", "cd_alpha_drop", "cm_slope_per_rad"))
P_KCD0, P_KCDA, P_KCM = (_S[f].start for f in ("k_cd0", "k_cda", "k_cm"))
P_DRIVE, P_YAWPEAK, P_YAWTAU = (_S[f].start for f in ("drive_ratio", "yaw_moment_peak", "yaw_damping_time_s"))
P_RISERAZ, P_TAUPMA, P_G, P_AERO = (_S[f].start for f in ("riser_azimuth_rad", "transition_time_s", "gravity_mps2",
                                                           "aerodynamics_on"))
P_TAUK, P_DRVK = _S["tau_factor"].start, _S["drive_factor"].start
P_CN0, P_CDV1, P_CDV2 = (_S[f].start for f in ("cn0", "cd_vented1", "cd_vented2"))
P_BRA, P_BRF, P_BRP = (_S[f].start for f in ("breathing_amplitude", "breathing_frequency_hz", "breathing_phase_rad"))
P_CNA, P_TRIM = _S["cn_alpha_per_rad"].start, _S["trim_rad"].start
P_AIRACC, P_VINC = _S["air_acceleration_on"].start, _S["included_volume_m3"].start
P_MPL, P_ZPL, P_IPL = (_S[f].start for f in ("payload_mass_kg", "payload_z_m", "payload_inertia_kg_m2"))
P_SWING, P_ZHINGE, P_KSW, P_CSW = (_S[f].start for f in ("swing_on", "hinge_z_m", "swing_stiffness_nm_per_rad",
                                                          "swing_damping_nms_per_rad"))
E_ZGROUND, E_DT, E_ATM, E_SEVERITY = (_E[f].start for f in ("z_ground_msl", "temperature_offset_k", "atmosphere",
                                                             "turbulence_severity"))
E_WZ0, E_WDZ, E_TSCALE, E_TMODEL = (_E[f].start for f in ("wind_z0_m", "wind_dz_m", "turbulence_scale",
                                                           "turbulence_model"))

# Status codes
FLYING, LANDED, NONFINITE, DIVERGED = 0, 1, 2, 3
MAX_SPEED = 300.0  # m/s, |v_b| beyond this is a divergence
MAX_RATE = 50.0  # rad/s


def pack_system(params: SystemParams, *, gravity: bool = True, aerodynamics: bool = True,
                air_acceleration: bool = True) -> np.ndarray:
    """The kernel's parameter vector for a system (the one place it is filled); apparent masses per unit density
    (rho = 1 kg/m^3). Effect knobs start neutral. ``air_acceleration=False`` drops the forces of the air's own
    acceleration (the model before they were added, for comparison)."""
    mp = compute_mass_properties(params)
    am = apparent_mass_terms(params.geometry, params.apparent, rho=1.0)
    a, c = params.aero, params.control
    sp = np.zeros(NP)
    v = SystemVector(sp)
    v.mass_kg, v.first_moment_kg_m = mp.mass_kg, mp.first_moment_kg_m
    v.i_xx, v.i_yy, v.i_zz = mp.i_xx, mp.i_yy, mp.i_zz
    v.alpha11, v.alpha33, v.alpha44 = am["alpha11"], am["alpha33"], am["alpha44"]
    v.alpha15, v.alpha66 = am["alpha15"], am["alpha66"]
    v.s0_m2, v.r0_m = mp.reference_area_m2, params.geometry.canopy_radius_uninflated_m
    v.z_cp_m, v.z_bottom_m = mp.z_cp_m, mp.z_payload_bottom_m
    v.cd0_bar, v.cd_alpha_drop, v.cm_slope_per_rad = a.cd0_bar, a.cd_alpha_drop, a.cm_slope_per_rad
    v.k_cd0, v.k_cda, v.k_cm = a.k_cd0, a.k_cda, a.k_cm
    v.drive_ratio, v.yaw_moment_peak, v.yaw_damping_time_s = c.drive_ratio, c.yaw_moment_peak, c.yaw_damping_time_s
    v.riser_azimuth_rad, v.transition_time_s = math.radians(c.riser_azimuth_deg), c.transition_time_s
    v.tau_factor = 1.0
    v.drive_factor = 1.0
    v.trim_rad = 0.2
    v.gravity_mps2 = G_EARTH if gravity else 0.0
    v.aerodynamics_on = 1.0 if aerodynamics else 0.0
    v.air_acceleration_on = 1.0 if air_acceleration else 0.0
    v.included_volume_m3 = am["m_a"]  # m_a at rho = 1 kg/m^3 is the hemispheroid's volume (Eq. 14)
    payload = mp.components[3]
    v.payload_mass_kg, v.payload_z_m, v.payload_inertia_kg_m2 = payload.mass_kg, payload.z_m, payload.i_cc_centroid
    v.hinge_z_m = payload.z_m
    if a.k_cd0 * a.cd0_bar - a.k_cda * a.cd0_bar * a.cd_alpha_drop <= 0.0:
        raise ValueError("aero: k_cd0, k_cda and cd_alpha_drop make C_D(90 deg) <= 0; Eq. 25 needs C_D > 0")
    return sp


def pack_env(*, z_ground_msl: float, temperature_offset_k: float, atmosphere: int, turbulence_severity: int,
             wind_z0_m: float, wind_dz_m: float, turbulence_scale: float, turbulence_model: int = 0) -> np.ndarray:
    """The kernel's environment vector of one drop (the one place it is filled); units in chute_env.kernel."""
    env = np.zeros(NE)
    v = EnvVector(env)
    v.z_ground_msl, v.temperature_offset_k, v.atmosphere = z_ground_msl, temperature_offset_k, atmosphere
    v.turbulence_severity, v.wind_z0_m, v.wind_dz_m = turbulence_severity, wind_z0_m, wind_dz_m
    v.turbulence_scale, v.turbulence_model = turbulence_scale, turbulence_model
    return env


@njit(cache=True, inline="always")
def steady_descent_speed(mass_kg: float, g: float, rho: float, cd0: float, s0_m2: float) -> float:
    """Vertical speed (m/s) at which the drag C_D(0) q S0 of Eq. 21 equals the weight m g."""
    return math.sqrt(2.0 * mass_kg * g / (rho * cd0 * s0_m2))


@njit(cache=True, inline="always")
def yaw_asymmetry_moment(two_q_s0_r0: float, lbar, yaw_peak: float, cn0: float) -> float:
    """The riser-driven part of Eq. 23 (N m): 2 q S0 R0 (C_n^asym(l) + C_n0)."""
    return two_q_s0_r0 * (yaw_asymmetry_coefficient(lbar, yaw_peak) + cn0)


@njit(cache=True, inline="always")
def yaw_damping_moment(izz_total: float, r: float, yaw_tau: float) -> float:
    """The damping part of Eq. 23 (N m, to be subtracted): (I_zz + alpha66) r / T_r."""
    return izz_total * r / yaw_tau


@njit(cache=True, inline="always")
def _r_ub(q: np.ndarray, r: np.ndarray) -> None:
    """R_ub of q_nb into r (3x3): rows of R_nb permuted to ENU (frames.quat_to_r_ub, allocation-free)."""
    n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]
    s = 2.0 / n2
    w, x, y, z = q[0], q[1], q[2], q[3]
    r[1, 0] = 1.0 - s * (y * y + z * z)
    r[1, 1] = s * (x * y - w * z)
    r[1, 2] = s * (x * z + w * y)
    r[0, 0] = s * (x * y + w * z)
    r[0, 1] = 1.0 - s * (x * x + z * z)
    r[0, 2] = s * (y * z - w * x)
    r[2, 0] = -s * (x * z - w * y)
    r[2, 1] = -s * (y * z + w * x)
    r[2, 2] = -(1.0 - s * (x * x + y * y))


@njit(cache=True, inline="always")
def wind_u(x, gust_u, env, wtab, therm) -> tuple[float, float, float]:
    """Air velocity (m/s, ENU) at the body origin: mean profile + thermal columns + gust."""
    wx, wy = mean_wind_at(x[2], env[E_WZ0], env[E_WDZ], wtab)
    wz = thermal_vertical_wind(x[0], x[1], x[2] - env[E_ZGROUND], therm)
    return wx + gust_u[0], wy + gust_u[1], wz + gust_u[2]


@njit(cache=True)
def state_derivative(x, lbar, gust_u, sp, env, wtab, therm, t, r, out) -> None:
    """dx/dt of the model at time t (s) into ``out`` (NX: the rigid body's 13 states, then the swing's); ``r`` is
    scratch (:data:`SCRATCH_SHAPE`), R_ub in its first 3x3. See the module docstring. Long because it is the
    compiled equation of motion, every term in one allocation-free numba function (the hot loop); its parts are
    tested one by one against the paper's equations."""
    _r_ub(x[3:7], r)
    rho = air_density(x[2], env[E_DT], int(env[E_ATM]))
    # Air velocity at O (ENU) and the gradient J of its mean and thermal parts, from one table and thermal lookup
    wx, wy, sx, sy = mean_wind_and_slope_at(x[2], env[E_WZ0], env[E_WDZ], wtab)
    wz, tx, ty, tz = thermal_vertical_wind_and_gradient(x[0], x[1], x[2] - env[E_ZGROUND], therm)
    wu0, wu1, wu2 = wx + gust_u[0], wy + gust_u[1], wz + gust_u[2]
    # Wind in {b} (Eq. 20): v_w_b = R_ub^T w_u
    vw0 = r[0, 0] * wu0 + r[1, 0] * wu1 + r[2, 0] * wu2
    vw1 = r[0, 1] * wu0 + r[1, 1] * wu1 + r[2, 1] * wu2
    vw2 = r[0, 2] * wu0 + r[1, 2] * wu1 + r[2, 2] * wu2
    u, v, w = x[7], x[8], x[9]
    p, q, rr = x[10], x[11], x[12]
    ur, vr, wr = u - vw0, v - vw1, w - vw2

    m, k = sp[P_M], sp[P_K]
    a11, a33, a44 = rho * sp[P_A11], rho * sp[P_A33], rho * sp[P_A44]
    a15, a66 = rho * sp[P_A15], rho * sp[P_A66]
    ixx, iyy, izz = sp[P_IXX], sp[P_IYY], sp[P_IZZ]
    izz_system = izz
    swing = sp[P_SWING] != 0.0
    if swing:  # the container is a body of its own (swing_solve): the terms below are the rest of the system's
        mpl, zpl, ipl = sp[P_MPL], sp[P_ZPL], sp[P_IPL]
        m -= mpl
        k -= mpl * zpl
        ixx -= ipl + mpl * zpl * zpl
        iyy -= ipl + mpl * zpl * zpl
        izz -= ipl

    # Momenta P = M11 v + M12 w and H = M21 v + M22 w, rigid body on nu, fluid on nu_r (Eq. 11 structure).
    prb0, prb1, prb2 = m * u + k * q, m * v - k * p, m * w
    hrb0, hrb1, hrb2 = -k * v + ixx * p, k * u + iyy * q, izz * rr
    pa0, pa1, pa2 = a11 * ur + a15 * q, a11 * vr - a15 * p, a33 * wr
    ha0, ha1, ha2 = -a15 * vr + a44 * p, a15 * ur + a44 * q, a66 * rr
    pt0, pt1, pt2 = prb0 + pa0, prb1 + pa1, prb2 + pa2
    ht0, ht1, ht2 = hrb0 + ha0, hrb1 + ha1, hrb2 + ha2
    # C(nu) nu = [w x P ; w x H + v x P] for each part, with its own velocity.
    f0 = -(q * pt2 - rr * pt1)
    f1 = -(rr * pt0 - p * pt2)
    f2 = -(p * pt1 - q * pt0)
    m0 = -(q * ht2 - rr * ht1) - (v * prb2 - w * prb1) - (vr * pa2 - wr * pa1)
    m1 = -(rr * ht0 - p * ht2) - (w * prb0 - u * prb2) - (wr * pa0 - ur * pa2)
    m2 = -(p * ht1 - q * ht0) - (u * prb1 - v * prb0) - (ur * pa1 - vr * pa0)
    # A [dvw_b/dt; 0] with dvw_b/dt = -omega x v_w_b + R_ub^T dw_u/dt (along the path of O)
    d0 = -(q * vw2 - rr * vw1)
    d1 = -(rr * vw0 - p * vw2)
    d2 = -(p * vw1 - q * vw0)
    if sp[P_AIRACC] != 0.0:
        # J is of the mean and thermal air velocity only (the gust is not differentiable: see docstring)
        pd0 = r[0, 0] * u + r[0, 1] * v + r[0, 2] * w
        pd1 = r[1, 0] * u + r[1, 1] * v + r[1, 2] * w
        pd2 = r[2, 0] * u + r[2, 1] * v + r[2, 2] * w
        # along the path, J p_dot (the rate the Kirchhoff impulse A nu_r sees) ...
        ap0, ap1, ap2 = sx * pd2, sy * pd2, tx * pd0 + ty * pd1 + tz * pd2
        d0 += r[0, 0] * ap0 + r[1, 0] * ap1 + r[2, 0] * ap2
        d1 += r[0, 1] * ap0 + r[1, 1] * ap1 + r[2, 1] * ap2
        d2 += r[0, 2] * ap0 + r[1, 2] * ap1 + r[2, 2] * ap2
        # ... and the air's material acceleration J w_u, whose pressure gradient pushes the enclosed volume
        # (Froude-Krylov) at its centroid z_p (Table A3)
        am0, am1, am2 = sx * wu2, sy * wu2, tx * wu0 + ty * wu1 + tz * wu2
        fk = rho * sp[P_VINC]
        fk0 = fk * (r[0, 0] * am0 + r[1, 0] * am1 + r[2, 0] * am2)
        fk1 = fk * (r[0, 1] * am0 + r[1, 1] * am1 + r[2, 1] * am2)
        f0 += fk0
        f1 += fk1
        f2 += fk * (r[0, 2] * am0 + r[1, 2] * am1 + r[2, 2] * am2)
        m0 += -sp[P_ZCP] * fk1
        m1 += sp[P_ZCP] * fk0
    f0 += a11 * d0
    f1 += a11 * d1
    f2 += a33 * d2
    m0 += -a15 * d1
    m1 += a15 * d0

    # Gravity (Eq. 16): m g_b at the c.g.; sum of the component weight moments = [0, 0, K] x g_b.
    g = sp[P_G]
    gb0, gb1, gb2 = -g * r[2, 0], -g * r[2, 1], -g * r[2, 2]
    f0 += m * gb0
    f1 += m * gb1
    f2 += m * gb2
    m0 += -k * gb1
    m1 += k * gb0

    if sp[P_AERO] != 0.0:
        speed = math.sqrt(ur * ur + vr * vr + wr * wr)
        if speed > 1e-9:
            qs = 0.5 * rho * speed * speed * sp[P_S0]
            alpha_sp, alpha, beta = flow_angles(ur, vr, wr)
            cd = cd_identified(alpha_sp, sp[P_CD0], sp[P_CDDROP], sp[P_KCD0], sp[P_KCDA])
            vented = lbar[0] + lbar[1] + lbar[2] + lbar[3]
            cd *= (1.0 + sp[P_CDV1] * min(vented, 1.0) + (sp[P_CDV2] - sp[P_CDV1]) * min(max(vented - 1.0, 0.0), 1.0)
                   + sp[P_BRA] * math.sin(2.0 * math.pi * sp[P_BRF] * t + sp[P_BRP]))
            # Eq. 21 (drag opposes the air-relative velocity) + Eq. 24, both at P_CP.
            fa0 = -cd * qs * ur / speed
            fa1 = -cd * qs * vr / speed
            fa2 = -cd * qs * wr / speed
            push = -sp[P_DRIVE] * sp[P_KCD0] * sp[P_CD0] * qs
            for kk in range(4):
                az = sp[P_RISERAZ] + 0.5 * math.pi * kk
                fa0 += push * sp[P_DRVK + kk] * lbar[kk] * math.cos(az)
                fa1 += push * sp[P_DRVK + kk] * lbar[kk] * math.sin(az)
            if sp[P_CNA] != 0.0:
                # normal force in the plane of V_a and z_b, along the lateral flow where C_N < 0 (|a| < a0)
                lat = math.sqrt(ur * ur + vr * vr)
                if lat > 1e-9:
                    a0 = sp[P_TRIM]
                    cn = sp[P_CNA] / (2.0 * a0 * a0) * (alpha_sp**3 - a0 * a0 * alpha_sp)
                    # Eq. 6 is a fit about the trim: its a^3 reaches C_N 62 at 90 deg (C_Na 2.25/rad, a0 15 deg), a
                    # lateral force stiffer than the RK4 step at a gusty release. Held at the canopy's drag
                    # (a documented choice, docs/model.md, effect knobs), it does not bind near the trim.
                    cn = min(max(cn, -abs(cd)), abs(cd))
                    fa0 += -cn * qs * ur / lat
                    fa1 += -cn * qs * vr / lat
            zcp = sp[P_ZCP]
            f0 += fa0
            f1 += fa1
            f2 += fa2
            m0 += -zcp * fa1
            m1 += zcp * fa0
            # Eq. 22 with Eq. 26 and Eq. 23 (signs: aerodynamics module docstring).
            arm = 2.0 * qs * sp[P_R0]
            m0 += -arm * sp[P_KCM] * cm_star(beta, sp[P_CMSLOPE])
            m1 += arm * sp[P_KCM] * cm_star(alpha, sp[P_CMSLOPE])
            m2 += yaw_asymmetry_moment(arm, lbar, sp[P_YAWPEAK], sp[P_CN0])
        m2 += -yaw_damping_moment(izz_system + a66, rr, sp[P_YAWTAU])

    # Solve (M_RB + A) nu_dot = tau: (u, q), (v, p) pairs, w and r decouple.
    mt, mt3 = m + a11, m + a33
    kt = k + a15
    ixt, iyt, izt = ixx + a44, iyy + a44, izz + a66
    if swing:
        swing_solve(x, sp, mt, mt3, kt, ixt, iyt, izt, f0, f1, f2, m0, m1, m2, gb0, gb1, gb2, r, out)
    else:
        det_uq = mt * iyt - kt * kt
        det_vp = mt * ixt - kt * kt
        out[7] = (iyt * f0 - kt * m1) / det_uq
        out[11] = (mt * m1 - kt * f0) / det_uq
        out[8] = (ixt * f1 + kt * m0) / det_vp
        out[10] = (mt * m0 + kt * f1) / det_vp
        out[9] = f2 / mt3
        out[12] = m2 / izt
        for i in range(X_SWING, NX):
            out[i] = 0.0
    # Kinematics: Eq. 9 with the quaternion (q_dot = 1/2 q (x) [0, omega_b]).
    for i in range(3):
        out[i] = r[i, 0] * u + r[i, 1] * v + r[i, 2] * w
    qw, qx, qy, qz = x[3], x[4], x[5], x[6]
    out[3] = 0.5 * (-qx * p - qy * q - qz * rr)
    out[4] = 0.5 * (qw * p + qy * rr - qz * q)
    out[5] = 0.5 * (qw * q - qx * rr + qz * p)
    out[6] = 0.5 * (qw * rr + qx * q - qy * p)


@njit(cache=True)
def solve_in_place(a) -> None:
    """Solve A z = b for the augmented n x (n + 1) array [A | b], z into its last column: Gaussian elimination
    without pivoting, for a symmetric positive definite A (a mass matrix)."""
    n = a.shape[0]
    for col in range(n):
        piv = a[col, col]
        for row in range(col + 1, n):
            fac = a[row, col] / piv
            if fac != 0.0:
                for j in range(col, n + 1):
                    a[row, j] -= fac * a[col, j]
    for row in range(n - 1, -1, -1):
        acc = a[row, n]
        for j in range(row + 1, n):
            acc -= a[row, j] * a[j, n]
        a[row, n] = acc / a[row, row]


@njit(cache=True)
def swing_solve(x, sp, mt, mt3, kt, ixt, iyt, izt, f0, f1, f2, m0, m1, m2, gb0, gb1, gb2, scratch, out) -> None:
    """The accelerations of the system with its container swinging about a hinge, into ``out`` (nu_dot, swing);
    ``scratch``: the kernel's (:data:`SCRATCH_SHAPE`), rows 3-10 used.

    Kane's equations in the speeds z = [v_b, omega_b, theta_dot] (8): the rest of the system (canopy, lines, PMAs,
    with the apparent masses; mass matrix from mt .. izt, applied forces f, m about O, all of it as in the rigid
    model) plus the container, a solid cube (isotropic inertia I_p about its centroid, mass m_p) whose centroid
    hangs r_p = [0, 0, z_h] + R_x(th1) R_y(th2) [0, 0, L] below O, L = z_payload - z_h. Its velocity is V_p z and
    its angular velocity W_p z (V_p = [I, -[r_p]x, dr_p/dth], W_p = [0, I, E], E = [e_x, R_x(th1) e_y]), so

        (M_c + m_p V_p^T V_p + I_p W_p^T W_p) z_dot = [f; m; 0] + m_p V_p^T (g_b - a_p0) - I_p W_p^T al_p0
                                                       - [0; 0; k th + c th_dot]

    a_p0 and al_p0 the container's accelerations at z_dot = 0 (the velocity-product terms), the hinge moment
    -k th - c th_dot acting between the bodies. Its aerodynamics are left out, as in the rigid model (the paper's
    assumption 4). With the hinge locked (th = th_dot = 0 for all time) this is the rigid model: m_p V_p^T V_p +
    I_p W_p^T W_p is then the container's part of M_RB (tested: identical descent from rest, free fall keeps the
    swing, energy and momentum conserved). Long because the 8x8 system is assembled and solved allocation-free
    in the compiled hot loop."""
    mpl, ipl, zh = sp[P_MPL], sp[P_IPL], sp[P_ZHINGE]
    ln = sp[P_ZPL] - zh
    th1, th2, w1, w2 = x[X_SWING], x[X_SWING + 1], x[X_SWING + 2], x[X_SWING + 3]
    s1, c1, s2, c2 = math.sin(th1), math.cos(th1), math.sin(th2), math.cos(th2)
    u, v, w, p, q, r = x[7], x[8], x[9], x[10], x[11], x[12]
    # r_p, its partials by th1 (e_x x d) and th2, and the second-order part of its relative acceleration
    rx, ry, rz = ln * s2, -ln * c2 * s1, zh + ln * c2 * c1
    j1y, j1z = -ln * c2 * c1, -ln * c2 * s1  # its x part is 0
    j2x, j2y, j2z = ln * c2, ln * s2 * s1, -ln * s2 * c1
    vrx, vry, vrz = j2x * w2, j1y * w1 + j2y * w2, j1z * w1 + j2z * w2
    ww11, ww12, ww22 = w1 * w1, 2.0 * w1 * w2, w2 * w2
    relx = -ln * s2 * ww22
    rely = ln * c2 * s1 * (ww11 + ww22) + ln * s2 * c1 * ww12
    relz = -ln * c2 * c1 * (ww11 + ww22) + ln * s2 * s1 * ww12
    # omega x r_p, then a_p0 = omega x v + omega x (omega x r_p) + 2 omega x v_rel + rel
    ox, oy, oz = q * rz - r * ry, r * rx - p * rz, p * ry - q * rx
    ax = (q * w - r * v) + (q * oz - r * oy) + 2.0 * (q * vrz - r * vry) + relx
    ay = (r * u - p * w) + (r * ox - p * oz) + 2.0 * (r * vrx - p * vrz) + rely
    az = (p * v - q * u) + (p * oy - q * ox) + 2.0 * (p * vry - q * vrx) + relz
    # the container's angular velocity relative to {b} is E th_dot = [w1, c1 w2, s1 w2]; al_p0 = E_dot th_dot +
    # omega x E th_dot (isotropic inertia: no gyroscopic moment)
    ex, ey, ez = w1, c1 * w2, s1 * w2
    bx = q * ez - r * ey
    by = -s1 * w1 * w2 + r * ex - p * ez
    bz = c1 * w1 * w2 + p * ey - q * ex
    # m_p V_p^T V_p + I_p W_p^T W_p by blocks: [[I, -[r_p]x, J], [., |r_p|^2 I - r_p r_p^T, r_p x J], [., ., J^T J]]
    # times m_p, plus I_p [[0, 0, 0], [0, I, E], [0, E^T, E^T E = I]]; the right side V_p^T f_p - I_p W_p^T al_p0.
    a = scratch[3:11]
    a[:, :] = 0.0
    rv = (rx, ry, rz)
    jv = ((0.0, j1y, j1z), (j2x, j2y, j2z))
    ev = ((1.0, 0.0, 0.0), (0.0, c1, s1))
    rr2 = rx * rx + ry * ry + rz * rz
    fpx, fpy, fpz = mpl * (gb0 - ax), mpl * (gb1 - ay), mpl * (gb2 - az)
    fv = (fpx, fpy, fpz)
    for i in range(3):
        a[i, i] = mpl
        for j in range(3):
            a[3 + i, 3 + j] = -mpl * rv[i] * rv[j]
        a[3 + i, 3 + i] += mpl * rr2 + ipl
    a[0, 4], a[0, 5], a[1, 5] = mpl * rz, -mpl * ry, mpl * rx
    a[1, 3], a[2, 3], a[2, 4] = -mpl * rz, mpl * ry, -mpl * rx
    for kk in range(2):
        jx, jy, jz = jv[kk]
        cx, cy, cz = ry * jz - rz * jy, rz * jx - rx * jz, rx * jy - ry * jx  # r_p x j_k
        ex, ey, ez = ev[kk]
        col = (jx, jy, jz, cx, cy, cz)
        ecol = (0.0, 0.0, 0.0, ex, ey, ez)
        for i in range(6):
            a[i, 6 + kk] = a[6 + kk, i] = mpl * col[i] + ipl * ecol[i]
        for ll in range(2):
            a[6 + kk, 6 + ll] = mpl * (jx * jv[ll][0] + jy * jv[ll][1] + jz * jv[ll][2]) + (ipl if kk == ll else 0.0)
        a[6 + kk, 8] = jx * fpx + jy * fpy + jz * fpz - ipl * (ex * bx + ey * by + ez * bz)
    for i in range(3):
        for j in range(3):
            a[3 + j, i] = a[i, 3 + j]
        a[i, 8] = fv[i]
    a[3, 8] = ry * fpz - rz * fpy - ipl * bx
    a[4, 8] = rz * fpx - rx * fpz - ipl * by
    a[5, 8] = rx * fpy - ry * fpx - ipl * bz
    # the rest of the system: its M_RB + A (the closed-form solve's blocks) and its applied forces
    diag, tau = (mt, mt, mt3, ixt, iyt, izt), (f0, f1, f2, m0, m1, m2)
    for i in range(6):
        a[i, i] += diag[i]
        a[i, 8] += tau[i]
    a[0, 4] += kt
    a[4, 0] += kt
    a[1, 3] -= kt
    a[3, 1] -= kt
    a[6, 8] -= sp[P_KSW] * th1 + sp[P_CSW] * w1
    a[7, 8] -= sp[P_KSW] * th2 + sp[P_CSW] * w2
    solve_in_place(a)
    for i in range(6):
        out[7 + i] = a[i, 8]
    out[X_SWING], out[X_SWING + 1] = w1, w2
    out[X_SWING + 2], out[X_SWING + 3] = a[6, 8], a[7, 8]


SWING_STEP_MAX = 0.75  # rad: omega_c h of the coupled swing mode; RK4 damps it by (omega_c h)^6 / 144 a step, 0.12 %


def swing_mode_rate(sp) -> float:
    """Angular frequency (rad/s) of the fast mode the container's swing couples into, 0 where it does not swing.

    The rest of the system is light beside the container (71 kg and its apparent masses against 990 kg), so it
    gives way and the container rocks about nearly its own centroid: omega_c^2 = (k + m_p g L) / I_p =
    omega^2 (1 + m_p L^2 / I_p), omega the swing frequency with the canopy held still. Against the kernel's
    linearized modes in steady descent (hinges 0.1-2 m, 0.5-1.5 Hz) it is within -1 % and +7 % (tested)."""
    v = SystemVector(sp)
    if v.swing_on == 0.0:
        return 0.0
    ln = v.payload_z_m - v.hinge_z_m
    return math.sqrt((v.swing_stiffness_nm_per_rad + v.payload_mass_kg * v.gravity_mps2 * ln) / v.payload_inertia_kg_m2)


def derivative(x, sp, env, wtab, lbar=None, gust_u=None, therm=None, t: float = 0.0) -> np.ndarray:
    """Python entry to :func:`state_derivative`: dx/dt (NX,) for a state x (NX,) (tests, identification); for a
    rigid state (13,) of a rigid system, dx/dt (13,)."""
    out = np.empty(NX)
    lbar = np.zeros(4) if lbar is None else np.asarray(lbar, dtype=float)
    gust_u = np.zeros(3) if gust_u is None else np.asarray(gust_u, dtype=float)
    therm = np.zeros((0, 4)) if therm is None else np.asarray(therm, dtype=float)
    rigid = np.shape(x)[-1] == RIGID_NX
    if rigid and sp[P_SWING] != 0.0:
        raise ValueError(f"derivative: a rigid state ({RIGID_NX},) for a system whose container swings; give all {NX}")
    state_derivative(full_state(x), lbar, gust_u, sp, env, wtab, therm, t, np.empty(SCRATCH_SHAPE), out)
    return out[:RIGID_NX] if rigid else out


def full_state(x) -> np.ndarray:
    """The kernel's state (..., NX) from a rigid one (..., 13), the swing at rest; a full one comes back as floats."""
    x = np.asarray(x, dtype=float)
    if x.shape[-1] == NX:
        return x
    if x.shape[-1] != RIGID_NX:
        raise ValueError(f"state of shape {x.shape}: expected (..., {RIGID_NX}) or (..., {NX})")
    return np.concatenate([x, np.zeros(x.shape[:-1] + (NX - RIGID_NX,))], axis=-1)


@njit(cache=True)
def rk4_step(x, l0, l1, l2, gust_u, sp, env, wtab, therm, t, h, work, r) -> None:
    """One classical RK4 step of size h (s) from time t in place; riser lengths l0, l1, l2 at t, t + h/2, t + h.

    work: scratch (5, NX). The gust is held over the step. The quaternion is renormalised after the step.
    """
    k1, k2, k3, k4, xt = work[0], work[1], work[2], work[3], work[4]
    n = NX if sp[P_SWING] != 0.0 else RIGID_NX  # the swing states of a rigid system stay at rest
    for i in range(n, NX):
        xt[i] = x[i]
    state_derivative(x, l0, gust_u, sp, env, wtab, therm, t, r, k1)
    for i in range(n):
        xt[i] = x[i] + 0.5 * h * k1[i]
    state_derivative(xt, l1, gust_u, sp, env, wtab, therm, t + 0.5 * h, r, k2)
    for i in range(n):
        xt[i] = x[i] + 0.5 * h * k2[i]
    state_derivative(xt, l1, gust_u, sp, env, wtab, therm, t + 0.5 * h, r, k3)
    for i in range(n):
        xt[i] = x[i] + h * k3[i]
    state_derivative(xt, l2, gust_u, sp, env, wtab, therm, t + h, r, k4)
    for i in range(n):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    n = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6])
    for i in range(3, 7):
        x[i] /= n


@njit(cache=True, inline="always")
def payload_bottom_height(x, sp, z_ground: float) -> float:
    """Height (m) of the centre of the container's bottom face above the ground: z_u + R_ub[2, :] b, with b =
    [0, 0, z_bot] in {b}, or, swinging, swung about the hinge as the container's centroid is (swing_solve)."""
    n2 = x[3] ** 2 + x[4] ** 2 + x[5] ** 2 + x[6] ** 2
    r22 = -(1.0 - 2.0 * (x[4] * x[4] + x[5] * x[5]) / n2)
    zbot = sp[P_ZBOT]
    if sp[P_SWING] == 0.0:
        return x[2] + r22 * zbot - z_ground
    r20, r21 = -2.0 * (x[4] * x[6] - x[3] * x[5]) / n2, -2.0 * (x[5] * x[6] + x[3] * x[4]) / n2
    zh = sp[P_ZHINGE]
    lb = zbot - zh
    th1, th2 = x[X_SWING], x[X_SWING + 1]
    bx, by, bz = lb * math.sin(th2), -lb * math.cos(th2) * math.sin(th1), zh + lb * math.cos(th2) * math.cos(th1)
    return x[2] + r20 * bx + r21 * by + r22 * bz - z_ground


@njit(cache=True)
def advance_one(i, X, P, target, status, t, SP, ENV, WTAB, TURB, THERM, noise, h, nsub, rec, nrec) -> None:
    """Advance drop i by nsub RK4 steps of h (s): turbulence, PMA pressures, ground contact, divergence. Long because
    it is the compiled per-drop loop of the batch kernel (numba, no allocation per substep)."""
    x = X[i]
    sp, env, wtab, therm = SP[i], ENV[i], WTAB[i], THERM[i]
    work = np.empty((5, NX))
    r = np.empty(SCRATCH_SHAPE)
    x_prev = np.empty(NX)
    gust = np.zeros(3)
    v_rel = np.empty(3)
    l0, l1, l2, p0 = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    severity = int(env[E_SEVERITY])
    tau = sp[P_TAUPMA]
    nrec[i] = 0
    for s in range(nsub):
        if severity >= 0:
            _r_ub(x[3:7], r)
            wx, wy = mean_wind_at(x[2], env[E_WZ0], env[E_WDZ], wtab)
            vu0 = r[0, 0] * x[7] + r[0, 1] * x[8] + r[0, 2] * x[9] - wx
            vu1 = r[1, 0] * x[7] + r[1, 1] * x[8] + r[1, 2] * x[9] - wy
            # The eddies ride with the air, a thermal column's rising air included: the path through them is the
            # velocity relative to the mean wind and the column (crossed at the ground speed instead, a canopy slowed
            # to a hover by an updraft stays in one gust).
            vu2 = (r[2, 0] * x[7] + r[2, 1] * x[8] + r[2, 2] * x[9]
                   - thermal_vertical_wind(x[0], x[1], x[2] - env[E_ZGROUND], therm))
            if env[E_TMODEL] == 1.0:
                v_rel[0], v_rel[1], v_rel[2] = vu0, vu1, vu2
                dryden_step_path(TURB[i], noise[i, s], x[2] - env[E_ZGROUND], v_rel, severity, h, gust)
            else:
                airspeed = math.sqrt(vu0 * vu0 + vu1 * vu1 + vu2 * vu2)
                heading = math.atan2(wx, wy) if wx * wx + wy * wy > 1e-6 else 0.0
                dryden_step(TURB[i], noise[i, s], x[2] - env[E_ZGROUND], airspeed, severity, h, heading, gust)
            for j in range(3):
                gust[j] *= env[E_TSCALE]
        for kk in range(4):
            pk, tau_k = P[i, kk], tau * sp[P_TAUK + kk]
            p0[kk] = pk
            l0[kk] = relative_length(pk)
            l1[kk] = relative_length(pressure_after(pk, target[i, kk], 0.5 * h, tau_k))
            P[i, kk] = pressure_after(pk, target[i, kk], h, tau_k)
            l2[kk] = relative_length(P[i, kk])
        x_prev[:] = x
        hb0 = payload_bottom_height(x, sp, env[E_ZGROUND])
        rk4_step(x, l0, l1, l2, gust, sp, env, wtab, therm, t[i], h, work, r)
        finite = True
        for j in range(NX):
            if not math.isfinite(x[j]):
                finite = False
        if not finite:
            status[i] = NONFINITE
            return
        if (x[7] ** 2 + x[8] ** 2 + x[9] ** 2 > MAX_SPEED**2
                or x[10] ** 2 + x[11] ** 2 + x[12] ** 2 > MAX_RATE**2):
            status[i] = DIVERGED
            return
        hb1 = payload_bottom_height(x, sp, env[E_ZGROUND])
        landed = hb1 <= 0.0
        dt_step = h
        if landed:
            frac = hb0 / (hb0 - hb1) if hb0 > hb1 else 1.0
            frac = min(1.0, max(0.0, frac))
            for j in range(NX):
                x[j] = x_prev[j] + frac * (x[j] - x_prev[j])
            # The pressures too stop at the contact, not at the step's end: the riser lengths a drop ends on
            # would otherwise disagree with its recorded contact row, and a replay's move in steps of h as a
            # parameter moves the contact within a step (docs/sysid.md, section 2).
            for kk in range(4):
                P[i, kk] = pressure_after(p0[kk], target[i, kk], frac * h, tau * sp[P_TAUK + kk])
                l2[kk] = relative_length(P[i, kk])
            dt_step = frac * h
        t[i] += dt_step
        if rec.shape[1] > 0:
            n = nrec[i]
            rec[i, n, :NX] = x
            rec[i, n, NX:NX + 4] = l2
            rec[i, n, NX + 4], rec[i, n, NX + 5], rec[i, n, NX + 6] = wind_u(x, gust, env, wtab, therm)
            nrec[i] = n + 1
        if landed:
            status[i] = LANDED
            return


@njit(cache=True, parallel=True)
def advance_batch(X, P, target, status, t, SP, ENV, WTAB, TURB, THERM, noise, h, nsub, rec, nrec) -> None:
    """advance_one for every flying drop, in parallel threads (one compiled kernel for any batch size)."""
    for i in prange(X.shape[0]):
        if status[i] == FLYING:
            advance_one(i, X, P, target, status, t, SP, ENV, WTAB, TURB, THERM, noise, h, nsub, rec, nrec)


@njit(cache=True)
def advance_serial(X, P, target, status, t, SP, ENV, WTAB, TURB, THERM, noise, h, nsub, rec, nrec) -> None:
    """The same as advance_batch on one thread (lower overhead for a single drop)."""
    for i in range(X.shape[0]):
        if status[i] == FLYING:
            advance_one(i, X, P, target, status, t, SP, ENV, WTAB, TURB, THERM, noise, h, nsub, rec, nrec)
