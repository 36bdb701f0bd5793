"""The container swing (effect payload_swing, the kernel's swing states): the two-body equations against the
conservation laws, the equivalence principle, the rigid descent they contain, and the kinematics the sensors see."""

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from chute_env import dynamics as dyn
from chute_env.apparent_mass import rigid_body_matrix
from chute_env.effects import EFFECTS
from chute_env.frames import euler_to_quat, quat_to_euler, r_ub_batch
from chute_env.kernel import RIGID_NX, STATE_SLICES, SystemVector
from chute_env.mass_properties import compute_mass_properties
from chute_env.params import SystemParams
from chute_env.simulator import container_attitude, initial_state, payload_state_u
from chute_env.sysid.candidates import NOT_FITTED

from .helpers import calm_setup, fly, kernel_inputs

SWING = EFFECTS["payload_swing"]
SW = STATE_SLICES["swing"]


def _kernel(system, values=None, *, vacuum=False, **setup_kw):
    """Kernel inputs of a swinging system; ``vacuum``: no aerodynamics, no apparent masses (no air at all)."""
    if vacuum:
        setup_kw.update(aerodynamics=False, atmosphere="constant")
    sp, env, wtab = kernel_inputs(calm_setup(system, **setup_kw))
    v = SystemVector(sp)
    SWING.modify_params(v, SWING.values(values))
    if vacuum:
        v.alpha11 = v.alpha33 = v.alpha44 = v.alpha15 = v.alpha66 = 0.0
    return sp, env, wtab


def _integrate(x0, sp, env, wtab, t_end, n=21):
    sol = solve_ivp(lambda t, x: dyn.derivative(x, sp, env, wtab, t=t), (0.0, t_end), x0, method="DOP853",
                    rtol=1e-11, atol=1e-11, t_eval=np.linspace(0.0, t_end, n))
    assert sol.success
    return sol.y.T


def _state(rng=None, *, theta=(0.0, 0.0), theta_dot=(0.0, 0.0), v_b=(0.0, 0.0, 5.0), omega=(0.0, 0.0, 0.0)):
    x = np.zeros(dyn.NX)
    x[2] = 1500.0
    x[3:7] = euler_to_quat(0.05, -0.1, 0.7) if rng is None else rng.normal(size=4) / 2.0
    x[3:7] /= np.linalg.norm(x[3:7])
    x[7:10], x[10:13] = v_b, omega
    x[SW] = [*theta, *theta_dot]
    return x


def _bodies(system, sp, xs):
    """Per state: the rest of the system's c.g. (ENU) and velocity, and the container's, from the mass data and the
    simulator's kinematics (not from the kernel's mass matrix)."""
    mp = compute_mass_properties(system)
    pl = mp.components[3]
    m_c = mp.mass_kg - pl.mass_kg
    z_c = (mp.first_moment_kg_m - pl.mass_kg * pl.z_m) / m_c
    r = r_ub_batch(xs[:, 3:7])
    arm = np.zeros((len(xs), 3))
    arm[:, 2] = z_c
    pos_c = xs[:, :3] + np.einsum("nij,nj->ni", r, arm)
    vel_c = np.einsum("nij,nj->ni", r, xs[:, 7:10] + np.cross(xs[:, 10:13], arm))
    hinge = np.full(len(xs), SystemVector(sp).hinge_z_m)
    pos_p, vel_p = payload_state_u(xs, np.full(len(xs), pl.z_m), hinge)
    return mp, pl, m_c, z_c, pos_c, vel_c, pos_p, vel_p


def test_free_fall_keeps_the_swing(system):
    """No air, gravity on, the spring slack: both bodies fall alike (the equivalence principle), so a swing angle
    held at release stays as it is."""
    sp, env, wtab = _kernel(system, vacuum=True)
    SystemVector(sp).swing_stiffness_nm_per_rad = 0.0
    x0 = _state(theta=(0.2, -0.1))
    xs = _integrate(x0, sp, env, wtab, 10.0)
    np.testing.assert_allclose(xs[:, SW], np.tile(x0[SW], (len(xs), 1)), atol=1e-9)
    np.testing.assert_allclose(xs[:, 10:13], 0.0, atol=1e-9)
    r = r_ub_batch(xs[:, 3:7])
    v_u = np.einsum("nij,nj->ni", r, xs[:, 7:10])
    t = np.linspace(0.0, 10.0, len(xs))
    np.testing.assert_allclose(v_u[:, 2] - v_u[0, 2], -dyn.G_EARTH * t, atol=1e-8)


def test_two_bodies_in_vacuum_keep_momentum_and_energy(system):
    """No air, no gravity: the hinge's spring and damper are internal, so the linear and angular momentum of the
    two bodies stay put; without the damper the energy does too, with it the energy only falls."""
    x0 = _state(theta=(0.3, -0.2), theta_dot=(0.5, 0.4), v_b=(1.0, -2.0, 3.0), omega=(0.2, -0.1, 0.3))
    for zeta in (0.0, 0.3):
        sp, env, wtab = _kernel(system, {"damping_ratio": zeta, "frequency_hz": 1.2}, vacuum=True, gravity=False)
        xs = _integrate(x0, sp, env, wtab, 20.0)
        mp, pl, m_c, z_c, pos_c, vel_c, pos_p, vel_p = _bodies(system, sp, xs)
        lin = m_c * vel_c + pl.mass_kg * vel_p
        np.testing.assert_allclose(lin, np.tile(lin[0], (len(xs), 1)), rtol=0, atol=1e-7 * np.abs(lin[0]).max())
        # angular momentum about the ENU origin: the bodies' orbital parts and spins
        canopy = dataclasses.replace(mp, mass_kg=m_c, z_g_m=z_c, first_moment_kg_m=m_c * z_c,
                                     i_xx=mp.i_xx - pl.i_xx_o, i_yy=mp.i_yy - pl.i_xx_o, i_zz=mp.i_zz - pl.i_zz_o)
        i_cg = rigid_body_matrix(canopy)[3:, 3:] - m_c * z_c * z_c * np.diag([1.0, 1.0, 0.0])  # about its c.g.
        r = r_ub_batch(xs[:, 3:7])
        q_p, rates_p = container_attitude(xs)
        spin_p = pl.i_cc_centroid * np.einsum("nij,nj->ni", r_ub_batch(q_p), rates_p)
        spin_c = np.einsum("nij,nj->ni", r, xs[:, 10:13] @ i_cg.T)
        ang = (np.cross(pos_c, m_c * vel_c) + np.cross(pos_p, pl.mass_kg * vel_p) + spin_c + spin_p)
        np.testing.assert_allclose(ang, np.tile(ang[0], (len(xs), 1)), rtol=0, atol=1e-7 * np.abs(ang[0]).max())
        k = SystemVector(sp).swing_stiffness_nm_per_rad
        energy = (0.5 * m_c * (vel_c**2).sum(1) + 0.5 * pl.mass_kg * (vel_p**2).sum(1)
                  + 0.5 * np.einsum("ni,ij,nj->n", xs[:, 10:13], i_cg, xs[:, 10:13])
                  + 0.5 * pl.i_cc_centroid * (rates_p**2).sum(1) + 0.5 * k * (xs[:, SW][:, :2] ** 2).sum(1))
        assert np.ptp(xs[:, SW.start]) > 0.2  # it really swings
        if zeta == 0.0:
            assert np.abs(energy / energy[0] - 1.0).max() < 1e-8
        else:
            assert np.all(np.diff(energy) < 0.0) and energy[-1] < 0.9 * energy[0]


def test_energy_with_gravity_and_apparent_masses(system):
    """Gravity and the apparent masses of still air of constant density, no aerodynamic forces: the system is
    conservative (Kirchhoff's fluid kinetic energy 1/2 nu^T A nu), so body + fluid kinetic energy + the weight's
    potential + the spring's is constant."""
    sp, env, wtab = _kernel(system, {"damping_ratio": 0.0}, aerodynamics=False, atmosphere="constant")
    x0 = _state(theta=(0.25, 0.15), theta_dot=(-0.3, 0.2), v_b=(2.0, 1.0, 4.0), omega=(0.1, 0.2, -0.1))
    xs = _integrate(x0, sp, env, wtab, 20.0)
    mp, pl, m_c, z_c, pos_c, vel_c, pos_p, vel_p = _bodies(system, sp, xs)
    v = SystemVector(sp)
    from chute_env.atmosphere import RHO0
    a = RHO0 * np.array([v.alpha11, v.alpha11, v.alpha33, v.alpha44, v.alpha44, v.alpha66])
    a_mat = np.diag(a)
    a_mat[0, 4] = a_mat[4, 0] = RHO0 * v.alpha15
    a_mat[1, 3] = a_mat[3, 1] = -RHO0 * v.alpha15
    canopy = dataclasses.replace(mp, mass_kg=m_c, z_g_m=z_c, first_moment_kg_m=m_c * z_c,
                                 i_xx=mp.i_xx - pl.i_xx_o, i_yy=mp.i_yy - pl.i_xx_o, i_zz=mp.i_zz - pl.i_zz_o)
    nu = xs[:, 7:13]
    _, rates_p = container_attitude(xs)
    energy = (0.5 * np.einsum("ni,ij,nj->n", nu, rigid_body_matrix(canopy) + a_mat, nu)
              + 0.5 * pl.mass_kg * (vel_p**2).sum(1) + 0.5 * pl.i_cc_centroid * (rates_p**2).sum(1)
              + dyn.G_EARTH * (m_c * pos_c[:, 2] + pl.mass_kg * pos_p[:, 2])
              + 0.5 * v.swing_stiffness_nm_per_rad * (xs[:, SW][:, :2] ** 2).sum(1))
    assert np.ptp(xs[:, SW.start]) > 0.1
    assert np.abs(energy - energy[0]).max() < 1e-8 * (0.5 * mp.mass_kg * 25.0 + dyn.G_EARTH * mp.mass_kg * 1500.0)


def test_spring_frequency_with_the_canopy_held(system):
    """A canopy made immovable (its mass and inertia x 1e9), no gravity, no air: the container rocks at
    sqrt(k / I_h), I_h = m_p L^2 + I_p about the hinge: the effect's frequency (its spring carries no gravity
    share here)."""
    values = {"frequency_hz": 1.0, "hinge_above_m": 1.5, "damping_ratio": 0.0}
    sp, env, wtab = _kernel(system, values, vacuum=True, gravity=False)
    v = SystemVector(sp)
    for f in ("mass_kg", "first_moment_kg_m", "i_xx", "i_yy", "i_zz"):
        setattr(v, f, getattr(v, f) * 1e9)
    pl = compute_mass_properties(system).components[3]
    i_h = pl.mass_kg * 1.5**2 + pl.i_cc_centroid
    expect = np.sqrt(v.swing_stiffness_nm_per_rad / i_h) / (2 * np.pi)
    assert expect == pytest.approx(1.0)
    x0 = _state(theta=(0.0, 0.01), v_b=(0.0, 0.0, 0.0))
    xs = _integrate(x0, sp, env, wtab, 10.0, n=4001)
    th = xs[:, SW.start + 1]
    t = np.linspace(0.0, 10.0, len(th))
    up = np.flatnonzero((th[:-1] < 0) & (th[1:] >= 0))
    crossings = t[up] - th[up] * (t[up + 1] - t[up]) / (th[up + 1] - th[up])
    period = np.diff(crossings).mean()
    assert 1.0 / period == pytest.approx(expect, rel=1e-3)


def test_descent_from_rest_is_the_rigid_one(system):
    """Steady vertical descent in calm air: nothing turns the container, so with the swing switched on the canopy
    descends exactly as the one rigid body (the mass split adds up), and the swing stays at rest."""
    setup = calm_setup(system)
    sp_r, env, wtab = kernel_inputs(setup)
    sp_s, _, _ = _kernel(system)
    x0 = initial_state(setup)
    rigid = _integrate(x0, sp_r, env, wtab, 30.0)
    swing = _integrate(x0, sp_s, env, wtab, 30.0)
    np.testing.assert_allclose(swing[:, :RIGID_NX], rigid[:, :RIGID_NX], rtol=0, atol=1e-7)
    np.testing.assert_allclose(swing[:, SW], 0.0, atol=1e-12)


def test_swing_kinematics_the_sensors_see(system):
    """Along a swinging descent the container's reported velocity is the rate of its reported position, its
    attitude is the canopy's turned by the swing, and its bottom (ground contact) lies half an edge below its
    centroid along its own axis."""
    sp, env, wtab = _kernel(system, {"damping_ratio": 0.05})
    x0 = initial_state(calm_setup(system))
    x0[SW] = [0.3, -0.2, 0.0, 0.1]
    xs = _integrate(x0, sp, env, wtab, 10.0, n=10001)
    _, _, _, _, _, _, pos_p, vel_p = _bodies(system, sp, xs)
    dt = 10.0 / 10000
    np.testing.assert_allclose((pos_p[2:] - pos_p[:-2]) / (2 * dt), vel_p[1:-1], atol=2e-4)
    q_p, rates = container_attitude(xs)
    expect = Rotation.from_quat(xs[:, [4, 5, 6, 3]]) * Rotation.from_euler("XY", xs[:, SW][:, :2])
    assert np.allclose(np.abs(np.einsum("ni,ni->n", q_p, expect.as_quat()[:, [3, 0, 1, 2]])), 1.0)
    # the rates are those whose integral is the attitude: R_np^T dR_np/dt = [w]x
    r_np = expect.as_matrix()
    d = np.einsum("nji,njk->nik", r_np[1:-1], (r_np[2:] - r_np[:-2]) / (2 * dt))
    np.testing.assert_allclose(np.stack([d[:, 2, 1], d[:, 0, 2], d[:, 1, 0]], 1), rates[1:-1], atol=2e-4)
    a = system.geometry.payload_size_m
    bottom = pos_p + (Rotation.from_quat(q_p[:, [1, 2, 3, 0]]).apply(np.tile([0.0, 0.0, a / 2], (len(xs), 1))
                                                                          ) * [1, 1, -1])[:, [1, 0, 2]]
    heights = np.array([dyn.payload_bottom_height(x, sp, 150.0) for x in xs])
    np.testing.assert_allclose(heights, bottom[:, 2] - 150.0, atol=1e-9)
    assert np.ptp(quat_to_euler(q_p)[:, 0] - quat_to_euler(xs[:, 3:7])[:, 0]) > 0.3  # the IMU sees the swing


def _swinging_sim(values, x_swing, **sim_kw):
    from chute_env.simulator import Simulator

    setup = calm_setup(SystemParams(), effects=((SWING, SWING.values(values)),))
    sim = Simulator(record=True, **sim_kw)
    sim.reset([setup])
    x0 = initial_state(setup)
    x0[SW] = x_swing
    sim.restart_drops([0], x0[None], np.ones((1, 4)))
    return sim, x0


def test_rk4_follows_a_fast_swing(system):
    """Near the step's limit (1 Hz, hinge 1 m: the coupled mode at 2.25 Hz, omega_c h = 0.7) the production RK4 at
    its default step stays within 1 mrad of the swing angles and 1 cm of the position DOP853 gives over 20 s of
    a swinging descent."""
    sim, x0 = _swinging_sim({"frequency_hz": 1.0, "hinge_above_m": 1.0}, [0.2, -0.1, 0.0, 0.0])
    assert dyn.swing_mode_rate(sim.SP[0]) * sim.physics_dt == pytest.approx(0.70, abs=0.01)
    for _ in range(20):
        sim.step(np.zeros(1, dtype=int))
    xs = _integrate(x0, sim.SP[0], sim.ENV[0], sim.WTAB[0], 20.0, n=2)
    assert np.abs(sim.X[0, SW][:2] - xs[-1, SW][:2]).max() < 1e-3
    assert np.abs(sim.X[0, :3] - xs[-1, :3]).max() < 0.01


def test_a_swing_faster_than_the_step_is_refused():
    """At 1.5 Hz about a hinge 2 m up the coupled mode is near 5.4 Hz (6.2 Hz by swing_mode_rate): refused at the
    default step, with the step that would follow it, and flown at that step."""
    with pytest.raises(ValueError, match=r"payload_swing.*6\.\d+ Hz mode.*physics_dt <= 0\.019"):
        _swinging_sim({"frequency_hz": 1.5, "hinge_above_m": 2.0}, [0.0, 0.0, 0.0, 0.0])
    sim, _ = _swinging_sim({"frequency_hz": 1.5, "hinge_above_m": 2.0}, [0.1, 0.0, 0.0, 0.0], physics_dt=0.0125)
    sim.step(np.zeros(1, dtype=int))
    assert np.isfinite(sim.X).all()


@pytest.mark.parametrize("values", [{"frequency_hz": 0.8, "hinge_above_m": 1.0},
                                    {"frequency_hz": 0.5, "hinge_above_m": 2.0},
                                    {"frequency_hz": 1.0, "hinge_above_m": 0.1}])
def test_the_coupled_mode_rate_against_the_linearized_kernel(system, values):
    """swing_mode_rate against the fastest eigenvalue of the kernel's Jacobian in steady descent (undamped hinge)."""
    setup = calm_setup(system)
    sp, env, wtab = _kernel(system, {**values, "damping_ratio": 0.0})
    x0 = initial_state(setup)
    for _ in range(3000):  # settle the descent
        x0 = x0 + 0.01 * dyn.derivative(x0, sp, env, wtab)
    idx = list(range(7, dyn.NX))

    def f(z):
        x = x0.copy()
        x[4:6] += z[:2] / 2.0
        x[idx] += z[2:]
        d = dyn.derivative(x, sp, env, wtab)
        return np.concatenate([2.0 * d[4:6], d[idx]])

    n = 2 + len(idx)
    jac = np.column_stack([(f(e) - f(-e)) / 2e-6 for e in 1e-6 * np.eye(n)])
    fastest = np.abs(np.linalg.eigvals(jac).imag).max()
    assert dyn.swing_mode_rate(sp) / fastest == pytest.approx(1.03, abs=0.05)


def test_a_swinging_drop_flies_the_same_alone_and_in_a_batch(system):
    """The simulator runs the swing states like any other: a swinging drop beside a rigid one gives the same
    trajectory as flown alone, lands, and swings (its recorded container roll differs from the canopy's)."""
    eff = ((SWING, SWING.values({"frequency_hz": 0.7})),)
    setups = [calm_setup(system, effects=eff, roll_rad=0.2), calm_setup(system, roll_rad=0.2)]
    both = fly(setups, actions=1, until=60.0)
    alone = fly(setups[:1], actions=1, until=60.0)
    np.testing.assert_array_equal(both.trajectory(0)["state"], alone.trajectory(0)["state"])
    tr = both.trajectory(0)
    assert np.ptp(tr["state"][:, SW.start]) > 1e-3
    assert not np.allclose(tr["roll"], quat_to_euler(tr["state"][:, 3:7])[:, 0])
    np.testing.assert_array_equal(both.trajectory(1)["state"][:, SW], 0.0)


def test_frequency_below_the_pendulum_is_refused(system):
    """The spring is what the frequency asks for beyond the container's own pendulum, I_h w^2 - m_p g L; below that
    pendulum's frequency it would have to push, and the value is refused with the range."""
    sp, _, _ = _kernel(system, {"frequency_hz": 0.9, "hinge_above_m": 2.0})
    pl = compute_mass_properties(system).components[3]
    i_h = pl.mass_kg * 4.0 + pl.i_cc_centroid
    assert SystemVector(sp).swing_stiffness_nm_per_rad == pytest.approx(
        i_h * (2 * np.pi * 0.9) ** 2 - pl.mass_kg * dyn.G_EARTH * 2.0)
    assert SystemVector(sp).hinge_z_m == pytest.approx(pl.z_m - 2.0)
    with pytest.raises(ValueError, match=r"payload_swing.*frequency_hz = 0.1 .*allowed \[0\.4"):
        SWING.modify_params(SystemVector(sp), SWING.values({"frequency_hz": 0.1, "hinge_above_m": 1.0}))


def test_rigid_states_are_accepted_where_rigid(system):
    """A 13-state x is the rigid body's (the swing at rest) for a rigid system; a swinging one needs them all."""
    sp, env, wtab = kernel_inputs(calm_setup(system))
    x = _state()
    np.testing.assert_array_equal(dyn.derivative(x[:RIGID_NX], sp, env, wtab), dyn.derivative(x, sp, env, wtab)[:13])
    sp_s, _, _ = _kernel(system)
    with pytest.raises(ValueError, match="swings"):
        dyn.derivative(x[:RIGID_NX], sp_s, env, wtab)


def test_identification_does_not_fit_the_swing():
    assert "payload_swing" in NOT_FITTED


def test_modes_name_the_container_swing(system):
    """The modal analysis carries the swing coordinates where the container swings: its rocking mode appears at the
    rate swing_mode_rate predicts, damped by the hinge, and the rigid system's pendulum stays where it was."""
    from chute_env.modes import SWING_COORDS, system_modes

    _, rigid = system_modes(system, 1000.0)
    trim, swinging = system_modes(system, 1000.0, effects=((SWING, SWING.values({})),))
    rocking = [m for m in swinging if m.name.startswith("container swing")]
    assert len(rocking) == 2 and not any(m.name.startswith("container") for m in rigid)
    assert set(SWING_COORDS) & set(rocking[0].shape)
    assert 2 * np.pi * rocking[0].frequency_hz == pytest.approx(dyn.swing_mode_rate(trim.sp), rel=0.05)
    assert rocking[0].damping_ratio > 0.1
    pend = [m.frequency_hz for m in rigid if m.name.startswith("pendulum")]
    pend_s = [m.frequency_hz for m in swinging if m.name.startswith("pendulum")]
    assert pend_s == pytest.approx(pend, rel=0.02)


def test_the_environment_observes_the_container(system):
    """A landing environment flown with the swing: its observation's attitude and rates are the container's (where
    the IMU rides), which differ from the canopy's once the risers have set it swinging."""
    from chute_env.envs.core import LandingCore
    from chute_env.observation import observe
    from chute_env.scenario import load_scenario

    core = LandingCore(load_scenario("landing"), 1, effects=((SWING, SWING.values({"damping_ratio": 0.0})),))
    core.reset_drops([0], [np.random.default_rng(3)])
    for a in (1, 1, 5, 5, 3, 0, 0):
        core.sim.step(np.array([a]))
    obs = observe(core.sim, core.forecasts, core.target)
    q_np, rates = container_attitude(core.sim.X)
    assert np.abs(core.sim.X[0, SW][:2]).max() > 1e-3
    np.testing.assert_allclose(obs[0, 10:13], rates[0])
    np.testing.assert_allclose(obs[0, 6:8], quat_to_euler(q_np)[0, :2])
    assert np.abs(obs[0, 10:13] - core.sim.X[0, 10:13]).max() > 1e-3


def test_solve_in_place_against_numpy():
    rng = np.random.default_rng(2)
    m = rng.normal(size=(8, 8))
    spd = m @ m.T + 8 * np.eye(8)
    b = rng.normal(size=8)
    aug = np.column_stack([spd, b])
    dyn.solve_in_place(aug)
    np.testing.assert_allclose(aug[:, 8], np.linalg.solve(spd, b), rtol=1e-12)
