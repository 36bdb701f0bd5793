"""Eqs. 11-15 (apparent masses) and the Kirchhoff form of Eqs. 4-5 as M nu_dot + C(nu) nu."""

import numpy as np
import pytest

from chute_env.apparent_mass import (
    apparent_mass_matrix,
    apparent_mass_terms,
    coriolis_matrix,
    rigid_body_matrix,
)
from chute_env.mass_properties import compute_mass_properties


def test_paper_values_at_unit_density(system):
    a = apparent_mass_terms(system.geometry, system.apparent, rho=1.0)
    assert a["m_a"] == pytest.approx(472.0, rel=0.005)
    assert a["alpha11"] == pytest.approx(236.0, rel=0.005)
    assert a["alpha33"] == pytest.approx(472.0, rel=0.005)
    assert a["alpha44"] == pytest.approx(1600.0, rel=0.01)
    assert abs(a["alpha15"]) == pytest.approx(707.0, rel=0.005)
    assert a["alpha66"] == 0.0


def test_scales_with_density(system):
    a1 = apparent_mass_terms(system.geometry, system.apparent, rho=1.0)
    a2 = apparent_mass_terms(system.geometry, system.apparent, rho=1.225)
    for k in ("m_a", "alpha11", "alpha33", "alpha44", "alpha15"):
        assert a2[k] == pytest.approx(1.225 * a1[k])


@pytest.mark.parametrize("rho", [0.0, -1.0, float("nan")])
def test_bad_density(system, rho):
    with pytest.raises(ValueError, match="rho"):
        apparent_mass_terms(system.geometry, system.apparent, rho=rho)


def _matrices(system, rho=1.1):
    mp = compute_mass_properties(system)
    a = apparent_mass_terms(system.geometry, system.apparent, rho=rho)
    return mp, a, rigid_body_matrix(mp), apparent_mass_matrix(a)


def test_mass_matrix_symmetric_positive_definite(system):
    _, _, m_rb, m_a = _matrices(system)
    m = m_rb + m_a
    assert np.allclose(m, m.T)
    assert np.all(np.linalg.eigvalsh(m) > 0)


def test_coriolis_does_no_work(system, rng):
    _, _, m_rb, m_a = _matrices(system)
    for _ in range(20):
        nu = rng.normal(size=6)
        c = coriolis_matrix(m_rb + m_a, nu)
        assert np.allclose(c, -c.T)
        assert abs(nu @ c @ nu) < 1e-9 * np.abs(nu).max() ** 2 * np.abs(m_rb).max()


def eqs_4_5(mp, a, nu, nu_dot):
    """Dobrokhodov et al. 2003, Eqs. 4 and 5, typed from the paper."""
    m, K = mp.mass_kg, mp.first_moment_kg_m
    a11, a33, a44, a15, a66 = a["alpha11"], a["alpha33"], a["alpha44"], a["alpha15"], a["alpha66"]
    ixx, iyy, izz = mp.i_xx, mp.i_yy, mp.i_zz
    u, v, w, p, q, r = nu
    du, dv, dw, dp, dq, dr = nu_dot
    f = np.array([
        (m + a11) * (du - v * r) + (m + a33) * w * q + (K + a15) * (dq + r * p),
        (m + a11) * (dv + u * r) - (m + a33) * w * p - (K + a15) * (dp - q * r),
        (m + a33) * dw - (m + a11) * (u * q - v * p) - (K + a15) * (p**2 + q**2),
    ])
    mom = np.array([
        (ixx + a44) * dp - (K + a15) * (dv - w * p + u * r) - (iyy + a44 - izz - a66) * q * r + (a33 - a11) * v * w,
        (iyy + a44) * dq + (K + a15) * (du + w * q - v * r) + (iyy + a44 - izz - a66) * p * r - (a33 - a11) * u * w,
        (izz + a66) * dr + (iyy - ixx) * p * q,
    ])
    return np.concatenate([f, mom])


def test_matrix_form_equals_eqs_4_5(system, rng):
    mp, a, m_rb, m_a = _matrices(system)
    m = m_rb + m_a
    for _ in range(50):
        nu, nu_dot = rng.normal(scale=3.0, size=6), rng.normal(size=6)
        lhs = m @ nu_dot + coriolis_matrix(m, nu) @ nu
        assert np.allclose(lhs, eqs_4_5(mp, a, nu, nu_dot), rtol=1e-12, atol=1e-8)


def test_munk_moment_present(system):
    """Pure translation v, w: the roll moment is (alpha33 - alpha11) v w, absent from Henn's form (Lester 1962)."""
    _, a, m_rb, m_a = _matrices(system)
    m = m_rb + m_a
    v, w = 2.0, 8.0
    nu = np.array([0.0, v, w, 0.0, 0.0, 0.0])
    moment = coriolis_matrix(m, nu) @ nu
    munk = (a["alpha33"] - a["alpha11"]) * v * w
    assert munk > 1000.0
    assert moment[3] == pytest.approx(munk)
    # the rigid body alone gives no such moment: it is purely the fluid's
    assert (coriolis_matrix(m_rb, nu) @ nu)[3] == pytest.approx(0.0, abs=1e-9)
