"""Apparent-mass tensor (Eqs. 11-15) and the generalized mass and Coriolis matrices (Eqs. 4-7).

The paper's Eqs. 4-5 are exactly Fossen's form M nu_dot + C(nu) nu = tau with nu = [V, Omega] in {b} and
M = M_RB + A; :func:`coriolis_matrix` builds C from any symmetric M, used for both M_RB and A. These NumPy
functions are the readable reference; the compiled kernel in :mod:`chute_env.dynamics` uses the same entries
and is tested against them.
"""

from __future__ import annotations

import math

import numpy as np

from chute_env.mass_properties import MassProperties
from chute_env.params import ApparentMassCoefficients, Geometry


def apparent_mass_terms(geometry: Geometry, coeffs: ApparentMassCoefficients, *, rho: float) -> dict:
    """Eqs. 12-15: m_a and alpha_mn for air density rho (kg/m^3).

    m_a = 0.5 * 4/3 pi rho R_p^3 eps (air in a hemispheroid, Eqs. 12, 14); I~_xxa = m_a R_p^2 (1 + eps^2)/5 and
    I~_zza = 2/5 m_a R_p^2 (Eq. 13); alpha15 = k15 m_a z_p with z_p = -3/8 eps R_p, so alpha15 < 0: the air
    mass sits above O, like the canopy's own contribution to K.
    """
    if not (math.isfinite(rho) and rho > 0.0):
        raise ValueError(f"rho = {rho!r}: air density must be a positive finite number (kg/m^3)")
    r_p = geometry.canopy_radius_uninflated_m * geometry.inflated_radius_ratio
    eps = geometry.canopy_shape_ratio
    m_a = 0.5 * 4.0 / 3.0 * math.pi * rho * r_p**3 * eps
    i_xxa = 0.2 * m_a * r_p**2 * (1.0 + eps**2)
    i_zza = 0.4 * m_a * r_p**2
    z_p = -3.0 / 8.0 * eps * r_p
    return {
        "rho": rho,
        "m_a": m_a,
        "alpha11": coeffs.k11 * m_a,
        "alpha33": coeffs.k33 * m_a,
        "alpha44": coeffs.k44 * i_xxa,
        "alpha15": coeffs.k15 * m_a * z_p,
        "alpha66": coeffs.k66 * i_zza,
    }


def apparent_mass_matrix(terms: dict) -> np.ndarray:
    """Eq. 11 with the axial symmetry alpha22 = alpha11, alpha55 = alpha44, alpha24 = -alpha15 (6x6)."""
    a = np.zeros((6, 6))
    a[0, 0] = a[1, 1] = terms["alpha11"]
    a[2, 2] = terms["alpha33"]
    a[3, 3] = a[4, 4] = terms["alpha44"]
    a[5, 5] = terms["alpha66"]
    a[0, 4] = a[4, 0] = terms["alpha15"]
    a[1, 3] = a[3, 1] = -terms["alpha15"]
    return a


def skew(v: np.ndarray) -> np.ndarray:
    """S(v) with S(v) w = v x w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rigid_body_matrix(mp: MassProperties) -> np.ndarray:
    """M_RB about O with the c.g. at r_G = [0, 0, z_G]: [[m I, -m S(r_G)], [m S(r_G), I_O]] (6x6)."""
    m = np.zeros((6, 6))
    m[:3, :3] = mp.mass_kg * np.eye(3)
    s = skew(np.array([0.0, 0.0, mp.z_g_m]))
    m[:3, 3:] = -mp.mass_kg * s
    m[3:, :3] = mp.mass_kg * s
    m[3:, 3:] = np.diag([mp.i_xx, mp.i_yy, mp.i_zz])
    return m


def coriolis_matrix(m: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Fossen's C(nu) for a symmetric 6x6 M: [[0, -S(P)], [-S(P), -S(H)]], P = M11 v + M12 w, H = M21 v + M22 w.

    C is skew-symmetric, so nu^T C(nu) nu = 0 (it does no work).
    """
    p = m[:3, :3] @ nu[:3] + m[:3, 3:] @ nu[3:]
    h = m[3:, :3] @ nu[:3] + m[3:, 3:] @ nu[3:]
    c = np.zeros((6, 6))
    c[:3, 3:] = -skew(p)
    c[3:, :3] = -skew(p)
    c[3:, 3:] = -skew(h)
    return c
