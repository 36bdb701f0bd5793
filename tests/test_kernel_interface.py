"""The kernel's named interface: one layout per vector, views by name, and a Simulator API to restart drops."""

import numpy as np
import pytest

from chute_env import dynamics as dyn
from chute_env.kernel import ENV_FIELDS, NE, NP, NX, STATE_FIELDS, SYSTEM_FIELDS, EnvVector, StateVector, SystemVector
from chute_env.simulator import Simulator, steady_descent_rate
from tests.helpers import calm_setup


def test_layouts_are_contiguous_and_named_once():
    for fields, n in ((SYSTEM_FIELDS, NP), (ENV_FIELDS, NE), (STATE_FIELDS, NX)):
        names = [f[0] for f in fields]
        assert len(set(names)) == len(names)
        assert sum(f[1] for f in fields) == n
    assert (dyn.NP, dyn.NE, dyn.NX) == (NP, NE, NX)


def test_pack_system_by_name_matches_the_parameters(system):
    v = SystemVector(dyn.pack_system(system))
    assert v.k_cd0 == system.aero.k_cd0 and v.yaw_damping_time_s == system.control.yaw_damping_time_s
    assert np.all(v.tau_factor == 1.0) and v.cn0 == 0.0
    assert v.riser_azimuth_rad == pytest.approx(np.radians(system.control.riser_azimuth_deg))
    v.tau_factor[2] *= 3.0  # a size-4 field is a writable view
    assert v.array[dyn.P_TAUK + 2] == 3.0
    with pytest.raises(AttributeError, match="no field 'k_cdzero'"):
        _ = v.k_cdzero
    with pytest.raises(ValueError, match="expected"):
        SystemVector(np.zeros(NP + 1))


def test_model_functions_are_the_kernels(system):
    """The steady descent and Eq. 23 that sysid uses are the kernel's own: an undisturbed drop settles at the
    descent rate of steady_descent_speed, and with risers neutral and r = 0 the yaw moment is C_n0's alone."""
    from tests.helpers import fly

    sim = fly([calm_setup(system)], until=60.0)
    v = SystemVector(sim.SP[0])
    rho = 1.0
    assert steady_descent_rate(system, rho) == pytest.approx(
        dyn.steady_descent_speed(v.mass_kg, v.gravity_mps2, rho, v.k_cd0 * v.cd0_bar, v.s0_m2), rel=1e-12)
    vz = sim.trajectory(0)["vz"][-1]
    from chute_env.atmosphere import ATMOSPHERE_MODELS, air_density

    z = sim.X[0, 2]
    vd = dyn.steady_descent_speed(v.mass_kg, v.gravity_mps2, air_density(z, 0.0, ATMOSPHERE_MODELS["isa"]),
                                  v.k_cd0 * v.cd0_bar, v.s0_m2)
    assert -vz == pytest.approx(vd, rel=0.01)
    assert dyn.yaw_asymmetry_moment(2.0, np.zeros(4), v.yaw_moment_peak, 1e-3) == pytest.approx(2e-3)
    assert dyn.yaw_damping_moment(1000.0, 0.1, 2.0) == pytest.approx(50.0)


def test_restart_drops_continues_from_a_given_state(system):
    """Restarting a drop from the state it reached reproduces the flight from there (same setup, no turbulence)."""
    a = Simulator(record=False)
    a.reset([calm_setup(system)])
    for _ in range(10):
        a.step([5])
    x, p = a.X.copy(), a.P.copy()
    for _ in range(10):
        a.step([5])
    b = Simulator(record=False)
    b.reset([calm_setup(system)])
    b.restart_drops([0], x, p, t_s=10.0, actions=[5])
    for _ in range(10):
        b.step([5])
    assert np.array_equal(a.X, b.X) and b.t[0] == pytest.approx(20.0) and b.actuations[0] == 0
    state = StateVector(b.X)
    assert state.q_nb.shape == (1, 4) and np.allclose(np.linalg.norm(state.q_nb, axis=1), 1.0)
    b.offset_mean_wind(np.array([[3.0, -1.0]]))
    assert np.allclose(b.WTAB[0], b._wtab_base[0] + [3.0, -1.0])
    assert EnvVector(b.ENV).z_ground_msl[0] == 150.0


def test_an_altitude_dependent_wind_offset_is_that_wind_profile(system):
    """offset_mean_wind with one offset per wind-table node flies as a setup whose wind is the sum profile (a shear
    of 0.01 /s east plus a constant 2 m/s north, exact on the linear interpolation between nodes) from the same
    state."""
    base = calm_setup(system)
    a = Simulator(record=False)
    a.reset([base])
    z = a.wind_nodes_msl[0]
    a.offset_mean_wind(np.stack([0.01 * (z - 150.0), np.full_like(z, 2.0)], axis=1)[None])
    from chute_env.wind import WindProfile
    b = Simulator(record=False)
    b.reset([calm_setup(system, wind=WindProfile(z, np.stack([0.01 * (z - 150.0), np.full_like(z, 2.0)], axis=1)))])
    assert np.allclose(b.wind_nodes_msl, a.wind_nodes_msl)
    a.restart_drops([0], b.X.copy(), b.P.copy())  # released moving with the air, as b's setup starts
    for _ in range(60):
        a.step([0])
        b.step([0])
    assert np.allclose(a.X, b.X, atol=1e-9) and a.X[0, 1] > 100.0  # carried north by the offset
    with pytest.raises(ValueError, match=r"allowed \(1, 2\)"):
        a.offset_mean_wind(np.zeros((1, 3, 2)))


def test_an_effect_by_name_changes_the_flight(system):
    from chute_env.effects import EFFECTS

    eff = EFFECTS["rigging_yaw_bias"]
    setup = calm_setup(system, effects=((eff, eff.values({"cn0": 5e-4})),))
    sim = Simulator(record=False)
    sim.reset([setup, calm_setup(system)])
    assert sim.params.cn0[0] == 5e-4 and sim.params.cn0[1] == 0.0
    for _ in range(30):
        sim.step([0, 0])
    assert abs(sim.X[0, 12]) > 1e-4 > abs(sim.X[1, 12])
