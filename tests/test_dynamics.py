"""The compiled equations of motion: against the NumPy reference, conservation laws, an independent
integrator, sign conventions and Galilean invariance in a steady wind."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from chute_env import dynamics as dyn
from chute_env.actuators import pressure_after, relative_length
from chute_env.apparent_mass import apparent_mass_matrix, apparent_mass_terms, coriolis_matrix, rigid_body_matrix
from chute_env.atmosphere import RHO0
from chute_env.frames import euler_rate_matrix, euler_to_quat, quat_to_euler, r_ub_batch
from chute_env.mass_properties import compute_mass_properties
from chute_env.scenario import load_scenario
from chute_env.simulator import SimulationError, initial_state
from chute_env.wind import WindProfile

from .helpers import calm_setup, fly, kernel_inputs


def _free_body(system):
    """No gravity, no aerodynamics, constant density: a free body in an ideal fluid."""
    return calm_setup(system, gravity=False, aerodynamics=False, atmosphere="constant")


def _random_state(rng):
    q = rng.normal(size=4)
    return np.concatenate([rng.normal(scale=100, size=3), q / np.linalg.norm(q),
                           rng.normal(scale=4, size=3), rng.normal(scale=0.3, size=3)])


def test_kernel_equals_reference_solution(system, rng):
    setup = _free_body(system)
    sp, env, wtab = kernel_inputs(setup)
    mp = compute_mass_properties(system)
    m = rigid_body_matrix(mp) + apparent_mass_matrix(apparent_mass_terms(system.geometry, system.apparent, rho=RHO0))
    for _ in range(20):
        x = _random_state(rng)
        nu = x[7:13]
        d = dyn.derivative(x, sp, env, wtab)
        nu_dot = np.linalg.solve(m, -coriolis_matrix(m, nu) @ nu)
        assert np.allclose(d[7:], nu_dot, rtol=1e-10, atol=1e-12)
        r = r_ub_batch(x[None, 3:7])[0]
        assert np.allclose(d[:3], r @ nu[:3])


def test_free_motion_conserves_energy_and_impulse(system, rng):
    """(a) gravity and aerodynamics off: 0.5 nu^T M nu and the inertial impulse are constant to 1e-8 over 100 s."""
    setup = _free_body(system)
    sp, env, wtab = kernel_inputs(setup)
    mp = compute_mass_properties(system)
    m = rigid_body_matrix(mp) + apparent_mass_matrix(apparent_mass_terms(system.geometry, system.apparent, rho=RHO0))
    x0 = _random_state(rng)
    x0[:3] = [10.0, -20.0, 1500.0]
    sol = solve_ivp(lambda t, x: dyn.derivative(x, sp, env, wtab), (0, 100), x0, method="DOP853",
                    rtol=1e-12, atol=1e-12, dense_output=False, t_eval=np.linspace(0, 100, 11))
    assert sol.success

    def invariants(x):
        nu = x[7:]
        h = m @ nu
        r = r_ub_batch(x[None, 3:7])[0]
        lin = r @ h[:3]
        ang = r @ h[3:] + np.cross(x[:3], lin)
        return 0.5 * nu @ m @ nu, lin, ang

    e0, l0, a0 = invariants(sol.y[:, 0])
    assert abs(sol.y[10:, 0]).max() > 0.1  # it really rotates
    for k in range(1, sol.y.shape[1]):
        e, lin, ang = invariants(sol.y[:, k])
        assert abs(e / e0 - 1) < 1e-8
        assert np.linalg.norm(lin - l0) / np.linalg.norm(l0) < 1e-8
        assert np.linalg.norm(ang - a0) / np.linalg.norm(a0) < 1e-8


def test_rk4_agrees_with_dop853(system):
    """(d) the production RK4 at its default step vs solve_ivp DOP853 (rtol 1e-10): < 1 cm after 100 s of descent,
    in the default sheared wind with riser 1 venting from t = 0."""
    scen = load_scenario("default")
    setup = calm_setup(system, wind=scen.wind.profile(150.0), pitch_rad=0.05, roll_rad=-0.03)
    sim = fly([setup], actions=1, until=100.0)
    assert sim.t[0] == pytest.approx(100.0)
    sp, env, wtab = kernel_inputs(setup)
    tau = system.control.transition_time_s

    def rhs(t, x):
        lbar = np.array([relative_length(pressure_after(1.0, 0.0, t, tau)), 0.0, 0.0, 0.0])
        return dyn.derivative(x, sp, env, wtab, lbar=lbar)

    sol = solve_ivp(rhs, (0, 100), initial_state(setup), method="DOP853", rtol=1e-10, atol=1e-10)
    assert sol.success
    err = np.linalg.norm(sim.X[0, :3] - sol.y[:3, -1])
    assert err < 0.01
    assert np.linalg.norm(sol.y[:2, -1] - sol.y[:2, 0]) > 200.0  # it did travel


def test_released_body_falls(system):
    sim = fly([calm_setup(system, velocity_u=np.zeros(3))], until=2.0)
    tr = sim.trajectory(0)
    assert tr["vz"][-1] < -5.0
    assert tr["z"][-1] < tr["z"][0] - 5.0


def test_east_wind_carries_east(system):
    sim = fly([calm_setup(system, wind=WindProfile.uniform(5.0, 0.0), velocity_u=np.array([0.0, 0.0, -8.5]))],
              until=60.0)
    tr = sim.trajectory(0)
    assert tr["vx"][-1] == pytest.approx(5.0, abs=0.2)
    assert tr["x"][-1] > 250.0
    assert abs(tr["y"][-1]) < 5.0


def test_positive_yaw_rate_increases_heading(system):
    sim = fly([calm_setup(system, omega_b=np.array([0.0, 0.0, 0.2]))], until=1.0)
    yaw = sim.trajectory(0)["yaw"]
    assert 0.1 < yaw[-1] < 0.2  # turning from north towards east, slowed by the yaw damping
    # and body x then points east of north in ENU
    r = r_ub_batch(sim.X[:, 3:7])[0]
    assert r[0, 0] > 0 and r[1, 0] > 0


def test_frames_roundtrip(rng):
    for _ in range(20):
        e = rng.uniform([-1, -1, -3], [1, 1, 3])
        assert np.allclose(quat_to_euler(euler_to_quat(*e)), e)
    r = r_ub_batch(euler_to_quat(0.0, 0.0, 0.0)[None])[0]
    assert np.allclose(r, [[0, 1, 0], [1, 0, 0], [0, 0, -1]])  # x_b north, y_b east, z_b down


def test_steady_uniform_wind_only_carries_the_system(system):
    """The fluid terms act on nu_r: in a steady uniform wind the motion relative to the air equals calm air."""
    wind = np.array([6.0, -3.0, 0.0])
    common = dict(pitch_rad=0.08, roll_rad=0.04, omega_b=np.array([0.01, -0.02, 0.05]))
    calm = calm_setup(system, velocity_u=np.array([1.0, 0.5, -8.0]), **common)
    windy = calm_setup(system, wind=WindProfile.uniform(*wind[:2]), velocity_u=np.array([1.0, 0.5, -8.0]) + wind,
                       **common)
    sims = fly([calm, windy], actions=lambda t: 1 if t < 40 else 6, until=90.0)
    a, b = sims.trajectory(0), sims.trajectory(1)
    assert np.allclose(a["t"], b["t"])
    for c in ("roll", "pitch", "yaw", "p", "q", "r", "z", "vz"):
        assert np.allclose(a[c], b[c], atol=1e-9), c
    assert np.allclose(b["x"] - a["x"], wind[0] * a["t"], atol=1e-7)
    assert np.allclose(b["y"] - a["y"], wind[1] * a["t"], atol=1e-7)
    assert np.abs(a["pitch"]).max() > 0.05  # the comparison covers real attitude motion


def test_non_finite_state_raises_naming_drop_and_step(system):
    from chute_env.simulator import Simulator

    sim = Simulator()
    sim.reset([calm_setup(system), calm_setup(system)])
    sim.step([0, 0])
    sim.SP[1, dyn.P_M] = float("nan")
    with pytest.raises(SimulationError, match=r"drop 1: state became non-finite .* t = 1\.000 s"):
        sim.step([0, 0])


def test_bad_initial_values_are_rejected(system):
    with pytest.raises(ValueError, match="velocity_u"):
        calm_setup(system, velocity_u=np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="release altitude"):
        calm_setup(system, release_u=np.array([0.0, 0.0, 100.0]))
    with pytest.raises(ValueError, match="turbulence"):
        calm_setup(system, turbulence="strong")


def test_kernel_cache_is_dropped_when_an_inlined_module_changes(tmp_path):
    """The kernels' disk cache is keyed by dynamics.py alone; an edit in a module they inline must drop it."""
    import shutil
    from pathlib import Path

    from chute_env.jit_cache import KERNEL_SOURCES, drop_stale_kernel_cache

    pkg = Path(dyn.__file__).resolve().parent
    for m in KERNEL_SOURCES:
        shutil.copyfile(pkg / f"{m}.py", tmp_path / f"{m}.py")
    cache = tmp_path / "__pycache__"
    drop_stale_kernel_cache(tmp_path)
    (cache / "dynamics.advance_one-1.py311.nbi").write_text("index")
    drop_stale_kernel_cache(tmp_path)  # nothing changed: kept
    assert (cache / "dynamics.advance_one-1.py311.nbi").exists()
    with open(tmp_path / "turbulence.py", "a") as f:
        f.write("\n# an edit\n")
    drop_stale_kernel_cache(tmp_path)
    assert not (cache / "dynamics.advance_one-1.py311.nbi").exists()


def test_euler_rate_matrix_is_the_quaternion_kinematics():
    """d/dt of the Euler angles of q_nb under a body rate omega, q_dot = q (x) (0, omega) / 2, differenced over a
    microsecond, is W omega; level, W is the identity."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        e = rng.uniform([-1.0, -1.2, -3.0], [1.0, 1.2, 3.0])
        omega = rng.normal(0.0, 0.5, 3)
        q = euler_to_quat(*e)
        w0, v = q[0], q[1:]
        q_dot = 0.5 * np.concatenate([[-v @ omega], w0 * omega + np.cross(v, omega)])
        h = 1e-6
        rate = (quat_to_euler(q + h * q_dot) - quat_to_euler(q - h * q_dot)) / (2 * h)
        assert np.allclose(rate, euler_rate_matrix(e[:1], e[1:2])[0] @ omega, atol=1e-6)
    assert np.allclose(euler_rate_matrix(np.zeros(1), np.zeros(1))[0], np.eye(3))
