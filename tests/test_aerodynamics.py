"""Eqs. 18-26: the chosen C_D*, C_m* curves, flow angles, axisymmetry, riser drive and the yaw moment."""

import math

import numpy as np
import pytest

from chute_env import dynamics as dyn
from chute_env.aerodynamics import cd_identified, cd_star, cm_star, flow_angles, yaw_asymmetry_coefficient

from .helpers import calm_setup, fly, kernel_inputs


def test_cd_star_properties(system):
    a = system.aero
    angles = np.radians(np.linspace(0, 90, 91))
    cd = np.array([cd_star(x, a.cd0_bar, a.cd_alpha_drop) for x in angles])
    assert cd[0] == pytest.approx(a.cd0_bar)
    assert np.all(np.diff(cd) < 0)  # decreasing on (0, 90 deg]
    assert cd[-1] == pytest.approx(a.cd0_bar * (1 - a.cd_alpha_drop))
    assert cd_star(-0.3, a.cd0_bar, a.cd_alpha_drop) == cd_star(0.3, a.cd0_bar, a.cd_alpha_drop)


def test_identified_zero_angle_drag_is_flat_circular(system):
    a = system.aero
    cd0 = cd_identified(0.0, a.cd0_bar, a.cd_alpha_drop, a.k_cd0, a.k_cda)
    assert 0.75 <= cd0 <= 0.80
    # Eq. 25: k_CDalpha scales only the change with angle
    d1 = cd_identified(0.5, a.cd0_bar, a.cd_alpha_drop, a.k_cd0, 1.0) - cd0
    d2 = cd_identified(0.5, a.cd0_bar, a.cd_alpha_drop, a.k_cd0, 2.0) - cd0
    assert d2 == pytest.approx(2 * d1)


def test_cm_star_properties(system):
    s = system.aero.cm_slope_per_rad
    angles = np.radians(np.linspace(-89, 89, 179))
    cm = np.array([cm_star(x, s) for x in angles])
    assert cm_star(0.0, s) == 0.0
    assert np.allclose(cm, -cm[::-1])  # odd
    assert np.all(np.sign(cm) == np.sign(angles))  # restoring in {b} (see the aerodynamics module)
    assert (cm_star(1e-4, s) / 1e-4) == pytest.approx(s, rel=1e-6)
    assert angles[np.argmax(cm)] == pytest.approx(math.radians(45), abs=math.radians(1))


def test_flow_angles():
    alpha_sp, alpha, beta = flow_angles(0.0, 0.0, 8.0)
    assert (alpha_sp, alpha, beta) == (0.0, 0.0, 0.0)
    alpha_sp, alpha, beta = flow_angles(8.0 * math.tan(0.2), 0.0, 8.0)
    assert alpha == pytest.approx(0.2) and beta == 0.0 and alpha_sp == pytest.approx(0.2)
    alpha_sp, alpha, beta = flow_angles(1.0, 2.0, 8.0)
    assert math.cos(alpha_sp) == pytest.approx(8.0 / math.sqrt(69.0))  # Eq. 18


def _moment_for_airflow(system, v_air_b):
    setup = calm_setup(system, gravity=False)
    sp, env, wtab = kernel_inputs(setup)
    x = np.zeros(13)
    x[2], x[3] = 1000.0, 1.0
    x[7:10] = v_air_b
    d = dyn.derivative(x, sp, env, wtab)
    return d[10:13]  # angular accelerations; axisymmetric inertia in x/y


def test_canopy_moment_is_axisymmetric_and_restoring(system):
    # flow with +u: alpha > 0 -> a positive pitch acceleration turns z_b towards the flow
    wdot_pitch = _moment_for_airflow(system, [1.0, 0.0, 8.0])
    assert wdot_pitch[1] > 0 and abs(wdot_pitch[0]) < 1e-12
    # the same flow rotated by +90 deg about z_b (u -> v): the moment rotates with it: M_x = -M_y(before)
    wdot_roll = _moment_for_airflow(system, [0.0, 1.0, 8.0])
    assert wdot_roll[0] == pytest.approx(-wdot_pitch[1], rel=1e-9)
    assert abs(wdot_roll[1]) < 1e-12


def test_symmetric_pair_from_neutral_has_no_yaw_asymmetry():
    assert yaw_asymmetry_coefficient(np.array([0.5, 0.5, 0.0, 0.0]), 1e-3) == pytest.approx(0.0)
    assert yaw_asymmetry_coefficient(np.array([1.0, 0.5, 0.0, 0.0]), 1e-3) > 0.0
    assert yaw_asymmetry_coefficient(np.array([0.0, 0.5, 1.0, 0.0]), 1e-3) < 0.0


def test_yaw_damping_is_not_stiff(system):
    """C_n^r read as a 2 s time constant: a yaw rate decays by e in about 2 s, smoothly at the 0.05 s step."""
    sim = fly([calm_setup(system, omega_b=np.array([0.0, 0.0, 0.3]))], until=2.0)
    tr = sim.trajectory(0)
    r = tr["r"]
    assert r[-1] / r[0] == pytest.approx(math.exp(-2.0 / system.control.yaw_damping_time_s), rel=0.02)
    assert np.all(np.diff(r) < 0)
