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


def _steady_drive(system, action):
    sim = fly([calm_setup(system, release_u=np.array([0.0, 0.0, 3150.0]))], actions=action, until=70.0)
    tr = sim.trajectory(0)
    m = tr["t"] > 45.0
    vh = np.array([tr["vx"][m].mean(), tr["vy"][m].mean()])
    return vh, -tr["vz"][m].mean()


def test_riser_drive_ratio_and_direction(system):
    """Steady horizontal air-relative speed / descent rate with one riser vented ~ drive_ratio; the push is away
    from the vented riser (riser 1 at azimuth 45 deg, heading north: drive towards 225 deg)."""
    vh1, vd1 = _steady_drive(system, 1)
    ratio1 = np.linalg.norm(vh1) / vd1
    assert 0.25 <= ratio1 <= 0.4
    assert ratio1 == pytest.approx(system.control.drive_ratio, rel=0.15)
    heading = math.degrees(math.atan2(vh1[0], vh1[1])) % 360
    assert heading == pytest.approx(225.0, abs=5.0)
    vh2, vd2 = _steady_drive(system, 5)  # risers 1 and 2 vented: drive towards 270 deg (west)
    assert np.linalg.norm(vh2) / vd2 > 1.3 * ratio1
    assert math.degrees(math.atan2(vh2[0], vh2[1])) % 360 == pytest.approx(270.0, abs=5.0)


def test_yaw_during_riser_transition_with_adjacent_vented(system):
    """Riser 2 vents while riser 1 is already vented: 15-20 deg of yaw over the 4.5 s transition (paper, Fig. 9)."""
    sim = fly([calm_setup(system, release_u=np.array([0.0, 0.0, 3150.0]))], actions=lambda t: 1 if t < 30 else 5,
              until=36.0)
    tr = sim.trajectory(0)
    t, yaw = tr["t"], np.unwrap(tr["yaw"])
    i0, i1 = np.searchsorted(t, 30.0), np.searchsorted(t, 30.0 + system.control.transition_time_s)
    assert tr["l2"][i0] == pytest.approx(0.0) and tr["l2"][i1] == pytest.approx(1.0)
    assert 15.0 <= abs(math.degrees(yaw[i1] - yaw[i0])) <= 20.0
    # a symmetric pair from neutral produces no net asymmetry moment
    assert yaw_asymmetry_coefficient(np.array([0.5, 0.5, 0.0, 0.0]), 1e-3) == pytest.approx(0.0)


def test_yaw_damping_is_not_stiff(system):
    """C_n^r read as a 2 s time constant: a yaw rate decays by e in about 2 s, smoothly at the 0.05 s step."""
    sim = fly([calm_setup(system, omega_b=np.array([0.0, 0.0, 0.3]))], until=2.0)
    tr = sim.trajectory(0)
    r = tr["r"]
    assert r[-1] / r[0] == pytest.approx(math.exp(-2.0 / system.control.yaw_damping_time_s), rel=0.02)
    assert np.all(np.diff(r) < 0)
