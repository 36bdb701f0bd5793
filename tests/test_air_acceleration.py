"""The forces of the air's own acceleration (chute_env.dynamics, docs/model.md): against an independent NumPy
integration in a linear shear and a thermal column, and their size in a real drop."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from chute_env.apparent_mass import apparent_mass_matrix, apparent_mass_terms, coriolis_matrix, rigid_body_matrix
from chute_env.atmosphere import RHO0
from chute_env.frames import r_ub_batch
from chute_env.mass_properties import compute_mass_properties
from chute_env.scenario import load_scenario
from chute_env.simulator import initial_state
from chute_env.wind import WindProfile, thermal_vertical_wind

from .helpers import calm_setup, fly

SHEAR = 0.02  # 1/s: w_x grows by 2 m/s per 100 m
THERMAL = np.array([[40.0, 0.0, 60.0, 3.0]])  # a 3 m/s column 40 m east of the release, radius 60 m


def _linear_shear(z_ground: float) -> WindProfile:
    z = np.array([z_ground - 100.0, z_ground + 3000.0])
    return WindProfile(z, np.stack([SHEAR * (z - z_ground), np.zeros(2)], axis=1))


def _reference_rhs(system, setup):
    """nu_dot from the 6x6 matrices, with finite-difference wind gradients: shares no code with the kernel but the
    wind's definition. Free body (no gravity, no aerodynamics, constant density)."""
    mp = compute_mass_properties(system)
    terms = apparent_mass_terms(system.geometry, system.apparent, rho=RHO0)
    a = apparent_mass_matrix(terms)
    m = rigid_body_matrix(mp) + a
    volume = terms["m_a"] / RHO0
    z_p = -3.0 / 8.0 * system.geometry.canopy_shape_ratio * system.geometry.canopy_radius_uninflated_m \
        * system.geometry.inflated_radius_ratio
    therm = np.zeros((0, 4)) if setup.thermals is None else setup.thermals

    def wind(p):
        w = setup.wind(p[2])
        w[2] = thermal_vertical_wind(p[0], p[1], p[2] - setup.z_ground_msl, therm)
        return w

    def rate(p, direction, eps=1e-3):
        return (wind(p + eps * direction) - wind(p - eps * direction)) / (2 * eps)

    def rhs(_t, x):
        p, q, nu = x[:3], x[3:7] / np.linalg.norm(x[3:7]), x[7:]
        r = r_ub_batch(q[None])[0]
        omega = nu[3:]
        p_dot = r @ nu[:3]
        w_u = wind(p)
        nu_r = nu - np.concatenate([r.T @ w_u, np.zeros(3)])
        w_b_dot = -np.cross(omega, r.T @ w_u) + r.T @ rate(p, p_dot)
        f_fk = RHO0 * volume * (r.T @ rate(p, w_u))
        tau = (-coriolis_matrix(m - a, nu) @ nu - coriolis_matrix(a, nu_r) @ nu_r
               + a @ np.concatenate([w_b_dot, np.zeros(3)])
               + np.concatenate([f_fk, np.cross([0.0, 0.0, z_p], f_fk)]))
        qw, qx, qy, qz = q
        p_, q_, r_ = omega
        q_dot = 0.5 * np.array([-qx * p_ - qy * q_ - qz * r_, qw * p_ + qy * r_ - qz * q_,
                                qw * q_ - qx * r_ + qz * p_, qw * r_ + qx * q_ - qy * p_])
        return np.concatenate([p_dot, q_dot, np.linalg.solve(m, tau)])

    return rhs


@pytest.mark.parametrize("thermals", [None, THERMAL], ids=["shear", "shear+thermal"])
def test_kernel_matches_independent_integration(system, thermals):
    """A free body sinking at 8 m/s through a linear shear (and a thermal column): the compiled RK4 and a DOP853
    integration of the matrix form agree within 1 cm after 60 s, and the air's acceleration moved the body by
    metres (the comparison is not of two calm flights)."""
    z_ground = 150.0
    common = dict(wind=_linear_shear(z_ground), gravity=False, aerodynamics=False, atmosphere="constant",
                  velocity_u=np.array([SHEAR * 1500.0, 0.0, -8.0]), pitch_rad=0.05, thermals=thermals)
    with_acc = calm_setup(system, **common)
    without = calm_setup(system, air_acceleration=False, **common)
    sim = fly([with_acc, without], until=60.0)
    sol = solve_ivp(_reference_rhs(system, with_acc), (0, 60), initial_state(with_acc)[:13], method="DOP853",
                    rtol=1e-11, atol=1e-11)
    assert sol.success
    assert np.linalg.norm(sim.X[0, :3] - sol.y[:3, -1]) < 0.01
    assert np.allclose(sim.X[0, 7:13], sol.y[7:, -1], atol=1e-5)
    assert np.linalg.norm(sim.X[0, :3] - sim.X[1, :3]) > 2.0


def test_uniform_wind_has_no_air_acceleration_force(system):
    """In a uniform wind the gradient is zero: the term changes nothing, bit for bit."""
    common = dict(wind=WindProfile.uniform(7.0, -2.0), velocity_u=np.array([7.0, -2.0, -8.0]), pitch_rad=0.1)
    sim = fly([calm_setup(system, **common), calm_setup(system, air_acceleration=False, **common)], until=30.0)
    assert np.array_equal(sim.X[0], sim.X[1])


def test_touchdown_shift_in_the_default_shear(system):
    """In the default scenario's sheared wind, uncontrolled from 1,500 m: the touchdown moves by metres, not by
    hundreds (the term is a correction, and it acts along the shear, i.e. mostly along the mean wind)."""
    wind = load_scenario("default").wind.profile(150.0)
    common = dict(wind=wind, velocity_u=np.concatenate([wind(1650.0)[:2], [-8.0]]))
    sim = fly([calm_setup(system, **common), calm_setup(system, air_acceleration=False, **common)])
    assert sim.done.all()
    shift = sim.X[0, :2] - sim.X[1, :2]
    assert 0.5 < np.linalg.norm(shift) < 30.0
    along = wind(150.0 + 500.0)[:2] / np.linalg.norm(wind(150.0 + 500.0)[:2])
    assert abs(shift @ along) > 0.5 * np.linalg.norm(shift)
