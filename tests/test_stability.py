"""Lester (1962): the kernel's planar motion is his Kirchhoff form (Eqs. 19-21); Henn's form (Eqs. 22-24) loses
energy in an ideal fluid where Kirchhoff's keeps it; the frequency cubic (Eqs. 42-46) has the roots of the
kernel's own linearization reduced to Lester's assumptions; Eq. 47 agrees with those roots."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from chute_env import dynamics as dyn
from chute_env.aerodynamics import cd_identified
from chute_env.atmosphere import air_density
from chute_env.kernel import SystemVector
from chute_env.mass_properties import compute_mass_properties
from chute_env.modes import Trim, _state, kernel_inputs, linearize
from chute_env.params import SystemParams
from chute_env.stability import (
    LesterParameters,
    henn_rates,
    kinetic_energy,
    kirchhoff_rates,
    lester_cubic,
    lester_parameters,
    lester_roots,
    reduce_to_lester,
    routh_hurwitz,
    stability_map,
)


def _inputs(altitude=1000.0, **aero):
    system = SystemParams.default()
    if aero:
        system = system.model_copy(update={"aero": system.aero.model_copy(update=aero)})
    sp, env, wtab = kernel_inputs(system, altitude)
    return system, sp, env, wtab, air_density(altitude, 0.0, 0)


def test_kernel_planar_motion_is_lester_s_kirchhoff_form():
    """With gravity and aerodynamics off, the kernel's (w, u, q) rates equal Eqs. 19-21 with u_L = w, v_L = u,
    r = q, M + A = m + rho alpha33, M + B = m + rho alpha11, F = K + rho alpha15, R = I_yy + rho alpha44."""
    _, sp, env, wtab, rho = _inputs()
    v = SystemVector(sp)
    v.gravity_mps2, v.aerodynamics_on = 0.0, 0.0
    p = LesterParameters(M=float(v.mass_kg), A=rho * float(v.alpha33), B=rho * float(v.alpha11),
                         F=float(v.first_moment_kg_m) + rho * float(v.alpha15),
                         R=float(v.i_yy) + rho * float(v.alpha44), s=0.0, K=float(v.r0_m), V0=9.0, rho=rho, CD=0.8)
    rng = np.random.default_rng(3)
    for _ in range(5):
        u, w, q, th = rng.normal(0, 3), rng.uniform(2, 12), rng.normal(0, 0.3), rng.normal(0, 0.3)
        x = _state(u, w, th, 1000.0)
        x[11] = q
        d = dyn.derivative(x, sp, env, wtab)
        assert np.allclose([d[9], d[7], d[11]], kirchhoff_rates(np.array([w, u, q]), p), rtol=1e-12, atol=1e-12)


def _energy_drift(rates, p, y0, t_end=60.0):
    sol = solve_ivp(lambda t, y: rates(y, p), (0.0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-12,
                    dense_output=True)
    e = np.array([kinetic_energy(sol.sol(t), p) for t in np.linspace(0.0, t_end, 200)])
    return np.max(np.abs(e / e[0] - 1.0)), sol


def test_henn_loses_energy_in_an_ideal_fluid_where_kirchhoff_keeps_it():
    """Lester Sec. 3: Henn's moment equation (24) is not the Kirchhoff one (25). In an ideal fluid with no forces
    Kirchhoff's planar system keeps its kinetic energy to the integrator's tolerance; Henn's changes it by per cents
    within a minute when A != B (2.7 % here), and is exact only when A = B (then both equations agree)."""
    p = LesterParameters(M=1000.0, A=600.0, B=300.0, F=0.0, R=2000.0, s=-20.0, K=9.75, V0=9.0, rho=1.1, CD=0.8)
    y0 = np.array([9.0, 2.0, 0.15])
    kirchhoff, _ = _energy_drift(kirchhoff_rates, p, y0)
    henn, _ = _energy_drift(henn_rates, p, y0)
    assert kirchhoff < 1e-9
    assert henn > 0.01
    equal = LesterParameters(**{**p.__dict__, "B": p.A})
    assert _energy_drift(henn_rates, equal, y0)[0] < 1e-9
    assert np.allclose(henn_rates(y0, equal), kirchhoff_rates(y0, equal), rtol=1e-12)


def _reduced_modes(sp, env, wtab, altitude=1000.0):
    spr = reduce_to_lester(sp)
    w0 = brentq(lambda w: dyn.derivative(_state(0.0, w, 0.0, altitude), spr, env, wtab)[9], 0.5, 200.0, xtol=1e-14)
    a = linearize(Trim(_state(0.0, w0, 0.0, altitude), w0, 0.0, spr, env, wtab))
    block = a[np.ix_([0, 4, 7], [0, 4, 7])]  # u, q, pitch: the pitch-plane swing
    return spr, w0, np.linalg.eigvals(block)


@pytest.mark.parametrize("altitude, k_cm", [(1000.0, 0.6), (3000.0, 0.6), (500.0, 2.5), (1000.0, 0.0)])
def test_lester_cubic_has_the_roots_of_the_reduced_kernel(altitude, k_cm):
    """Reduced to Lester's assumptions (the mass a point at the origin, the force there, no rate terms), the
    kernel's linearized pitch-plane swing has the eigenvalues of Eqs. 42-46, within 1e-6 relative."""
    _, sp, env, wtab, rho = _inputs(altitude, k_cm=k_cm)
    spr, w0, lam = _reduced_modes(sp, env, wtab, altitude)
    v = SystemVector(spr)
    cd = cd_identified(0.0, float(v.cd0_bar), float(v.cd_alpha_drop), float(v.k_cd0), float(v.k_cda))
    roots = lester_roots(lester_parameters(spr, rho, w0, cd))
    a, b = np.sort_complex(lam), np.sort_complex(roots)
    assert np.allclose(a, b, rtol=1e-6, atol=1e-9 * np.max(np.abs(b)))


def test_routh_hurwitz_agrees_with_the_roots():
    """Eq. 47 says stable exactly where every root of the cubic has a negative real part."""
    _, sp, _, _, rho = _inputs()
    p = lester_parameters(sp, rho, 9.0, 0.78, load_distance_m=21.2)
    slopes, ratios = np.linspace(-0.6, 0.6, 25), np.linspace(0.2, 2.0, 10)
    grid = stability_map(p, slopes, ratios)
    for i, r in enumerate(ratios):
        for j, c in enumerate(slopes):
            q = LesterParameters(**{**p.__dict__, "dCN_deta": c, "B": r * p.A})
            if np.isfinite(grid[i, j]):
                assert bool(grid[i, j]) == bool(np.all(lester_roots(q).real < 0)), (r, c)


def test_g12_under_lester_s_assumptions():
    """The G-12 with its load at the payload point: stable by Eq. 47, its pendulum within 10 % of Table 3; a
    destabilizing moment slope (a canopy unstable at alpha = 0) makes it unstable."""
    system, sp, _, _, rho = _inputs()
    load = compute_mass_properties(system).components[3].z_m
    p = lester_parameters(sp, rho, 8.97, 0.78, load_distance_m=load)
    assert routh_hurwitz(lester_cubic(p))
    f = max(abs(lester_roots(p).imag)) / (2 * math.pi)
    assert f == pytest.approx(0.11, rel=0.10)
    assert not routh_hurwitz(lester_cubic(LesterParameters(**{**p.__dict__, "dCN_deta": 0.4})))
