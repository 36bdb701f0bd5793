"""Clusters (chute_env.cluster): the shipped systems, steady descent, risers that never push, the air frame, the
Orion scissors period (Eq. 31), proximity, breathing, the single-canopy trim glide, and one G-12 canopy against the
6-DoF model (N = 1)."""

import math

import numpy as np
import pytest

from chute_env.atmosphere import air_density
from chute_env.cluster import (
    ClusterSpec,
    Proximity,
    cluster_spec,
    cluster_trim,
    min_flyout,
    simulate_cluster,
    steady_descent_rate,
)
from chute_env.params import ConfigError
from chute_env.simulator import SimulationError
from chute_env.wind import WindProfile

FT, LB, SLUG = 0.3048, 0.45359237, 14.5939029


def _with(spec, **aero):
    c = spec.canopy
    return spec.model_copy(update={"canopy": c.model_copy(update={"aero": c.aero.model_copy(update=aero)})})


def test_orion2_is_table_5():
    s = cluster_spec("orion2")
    assert s.canopies == 2
    assert s.canopy.reference_area_m2 == pytest.approx(10563 * FT**2, rel=1e-4)
    assert s.canopy.riser_length_m == pytest.approx(235 * FT, rel=1e-4)
    assert s.payload_mass_kg == pytest.approx(21906 * LB, rel=1e-4)
    assert s.canopy.dry_mass_kg == pytest.approx(327 * LB, rel=1e-4)
    assert s.canopy.total_mass_kg == pytest.approx(307 * SLUG, rel=1e-4)
    assert (s.canopy.aero.alpha0_rad, s.canopy.aero.cn_alpha_per_rad, s.canopy.aero.cn_alphadot_s) == (0.23, 0.4, 1.5)


@pytest.mark.parametrize("name", ["orion2", "g12x2", "g12x3"])
def test_symmetric_steady_descent(name):
    """Every canopy at the same flyout and tension, every body at one vertical speed that changes only with the
    density, close (10 %) to the rate at which the canopies' drag carries the weights (tilt and proximity move it)."""
    spec = cluster_spec(name)
    d = simulate_cluster(spec, altitude_msl=1000.0, t_end=150.0)
    fo, ten = d.flyout()[-1], d.tension[-1]
    assert np.ptp(fo) < 1e-6 and np.ptp(ten) < 1e-3 * ten.max()
    assert fo[0] >= min_flyout(spec) - 0.02  # canopies side by side, not through each other
    vz = -d.payload_v[-1, 2]
    assert np.allclose(-d.canopy_v[-1, :, 2], vz, rtol=1e-6) and abs(d.payload_v[-1, 2] - d.payload_v[-50, 2]) < 0.05
    rho = air_density(d.canopy_p[-1, 0, 2], 0.0, 0)
    assert vz == pytest.approx(steady_descent_rate(spec, rho), rel=0.10)


def test_risers_never_push():
    """A riser carries tension only when stretched: starting with every riser 5 % short of its length, the
    tensions are zero until the bodies separate, and never negative."""
    spec = cluster_spec("orion2")
    d = simulate_cluster(spec, altitude_msl=1000.0, t_end=20.0, record_every=1,
                         velocity_u=np.array([0.0, 0.0, -10.0]), flyout_rad=0.26)
    assert np.all(d.tension >= 0.0)
    short = simulate_cluster(spec, altitude_msl=1000.0, t_end=0.0, record_every=1, flyout_rad=0.26)
    assert short.tension[0, 0] > 0  # the static stretch
    from chute_env.cluster import canopy_rows, fly_cluster, initial_state

    y0 = initial_state(spec, release_u=np.array([0.0, 0.0, 1000.0]), velocity_u=np.array([0.0, 0.0, -10.0]),
                       flyout_rad=0.26, stretch=-0.05)
    z0, dz, tab = WindProfile.uniform(0, 0).grid(-100.0, 3000.0, 10)
    t, ys, ten = fly_cluster(y0, 0.0, 0.2, 0.01, 1, -1e9, canopy_rows(spec), spec.payload_mass_kg, 0.0, 0.0, 0,
                             z0, dz, tab)
    assert np.all(ten[:5] == 0.0)


def test_uniform_wind_carries_the_cluster():
    """In a steady uniform wind the cluster moves through the air exactly as in calm air, carried along."""
    spec = cluster_spec("g12x3")
    w = np.array([6.0, -3.0, 0.0])
    calm = simulate_cluster(spec, altitude_msl=1000.0, t_end=30.0)
    windy = simulate_cluster(spec, altitude_msl=1000.0, t_end=30.0, wind=WindProfile.uniform(w[0], w[1]))
    assert np.allclose(windy.payload_p, calm.payload_p + np.outer(calm.t, w), atol=1e-7)
    assert np.allclose(windy.canopy_p, calm.canopy_p + calm.t[:, None, None] * w, atol=1e-7)


def _scissors(spec, slope, *, alpha0=0.23):
    """Period (s) of the symmetric flyout of a two-canopy Orion cluster from 0.03 rad off trim, and Eq. 31's,
    with the slope of Eq. 6 at the trim the cluster finds set to ``slope`` (Orion's alpha' = theta', no damping)."""
    cna = slope
    for _ in range(3):  # Eq. 6's slope at alpha is C_Na (3 a^2 - a0^2) / (2 a0^2): match it at the found trim
        s = _with(spec, cn_alpha_per_rad=cna, cn_alphadot_s=0.0)
        d = simulate_cluster(s, altitude_msl=1500.0, t_end=150.0, proximity=False, flyout_rad=alpha0 + 0.03,
                             record_every=1, alpha_from_system=True)
        th, t = d.flyout()[:, 0], d.t
        late = t > 10.0
        trim = 0.5 * (th[late].max() + th[late].min())
        cna = slope * 2 * alpha0**2 / (3 * trim**2 - alpha0**2)
    x = th - trim
    k = np.flatnonzero((x[:-1] > 0) != (x[1:] > 0))
    tz = t[k] - x[k] * (t[k + 1] - t[k]) / (x[k + 1] - x[k])
    period = 2 * np.mean(np.diff(tz[tz > 5.0]))
    c = s.canopy
    v = -d.payload_v[late, 2].mean()
    q = 0.5 * air_density(d.canopy_p[late, 0, 2].mean(), 0.0, 0) * v * v
    ell = np.linalg.norm(d.canopy_p[-1, 0] - d.payload_p[-1])
    eq31 = 2 * math.pi * math.sqrt(c.total_mass_kg * ell / (q * c.reference_area_m2 * slope - c.dry_mass_kg * 9.80665))
    return period, eq31


@pytest.mark.parametrize("slope", [0.225, 1.9])
def test_scissors_period_is_orion_eq_31(slope):
    """Sec. III: the nonlinear cluster (elastic risers, the payload's heave coupled in) swings its two canopies
    symmetrically with the period of Eq. 31 within 10 %, for (C_N_alpha)_tot = 0.225 and 1.9 /rad."""
    period, eq31 = _scissors(cluster_spec("orion2"), slope)
    assert period == pytest.approx(eq31, rel=0.10)


def test_proximity_pushes_the_canopies_apart():
    """The interference term moves the trim flyout beyond the free-stream trim (Orion: 0.26 rad against 0.23)."""
    spec = cluster_spec("orion2")
    free = simulate_cluster(spec, altitude_msl=1000.0, t_end=150.0, proximity=False).flyout()[-1, 0]
    prox = simulate_cluster(spec, altitude_msl=1000.0, t_end=150.0, proximity=True).flyout()[-1, 0]
    stronger = simulate_cluster(spec.model_copy(update={"proximity": Proximity(cn_prox=0.2, distance_m=22.9)}),
                                altitude_msl=1000.0, t_end=150.0).flyout()[-1, 0]
    assert 0.23 <= free < prox < stronger
    assert prox == pytest.approx(0.26, abs=0.01)


def test_breathing_contracted_canopies_fall_faster():
    """Sec. V: a 7 s breathing of the canopies' axial force (C_A_eta eta) makes the system fall faster while they
    contract (eta < 0) and slower while they open up, eta leading the descent rate."""
    spec = cluster_spec("orion2")
    d = simulate_cluster(spec, altitude_msl=1500.0, t_end=90.0, breathing_amplitude=1.0, breathing_period_s=7.0,
                         ca_eta=0.098, record_every=1)
    t = d.t
    m = t > 30.0
    eta = np.sin(2 * np.pi * t / 7.0)[m]
    v = -d.payload_v[m, 2]
    assert np.corrcoef(eta, v)[0, 1] < -0.5
    lags = np.arange(0, 150)
    lead = lags[int(np.argmax([np.corrcoef(eta[:len(eta) - 200], -v[k:len(eta) - 200 + k])[0, 1] for k in lags]))]
    assert 0 < lead * 0.02 < 7.0 / 4  # eta leads by less than a quarter period
    assert 0.05 < (v.max() - v.min()) / v.mean() < 0.25


def _orion_dumbbell(spec, th0: float, t_end: float, h0: float):
    """Orion Sec. II's planar dumbbell (Eqs. 1-6 with Table 1's C_N_alphadot alpha_dot), written here apart from
    chute_env.cluster: a rigid body of two particles (the canopy with its trapped air at one end, the capsule at the
    other, L apart), n_1 horizontal and n_3 down, alpha the angle between the canopy's velocity and b_1, the
    alpha_dot of the damping term solved from the rates (they are linear in it). Returns (t, theta)."""
    from scipy.integrate import solve_ivp

    from chute_env.cluster import STATIC_STRETCH, G

    c, a = spec.canopy, spec.canopy.aero
    m_c, w_c, m_l, s_ref = c.total_mass_kg, c.dry_mass_kg * G, spec.payload_mass_kg, c.reference_area_m2
    ell = c.riser_length_m * (1.0 + STATIC_STRETCH)
    m = m_c + m_l
    inertia = m_c * m_l / m * ell**2

    def parts(s, adot):
        th, vx, vz, w = s[2], s[3], s[4], s[5]
        b1 = np.array([math.sin(th), math.cos(th)])
        b3 = np.array([-math.cos(th), math.sin(th)])
        v_c = np.array([vx, vz]) + m_l / m * ell * w * b3
        alpha = math.atan2(v_c @ b3, v_c @ b1)
        qs = 0.5 * air_density(h0 - s[1] - m_l / m * ell * math.cos(th), 0.0, 0) * (v_c @ v_c) * s_ref
        cn = a.cn_alpha_per_rad / (2 * a.alpha0_rad**2) * (alpha**3 - a.alpha0_rad**2 * alpha) + a.cn_alphadot_s * adot
        f_c = -qs * a.ca0 * b1 - qs * cn * b3 + np.array([0.0, w_c])
        f_l = np.array([0.0, m_l * G])
        r_c, r_l = -m_l / m * ell * b1, m_c / m * ell * b1
        moment = (r_c[1] * f_c[0] - r_c[0] * f_c[1]) + (r_l[1] * f_l[0] - r_l[0] * f_l[1])
        return alpha, (f_c + f_l) / m, moment / inertia

    def rates(t, s):
        def implied(adot):
            alpha, acc, wd = parts(s, adot)
            return (parts(s + 1e-6 * np.array([s[3], s[4], s[5], acc[0], acc[1], wd]), adot)[0] - alpha) / 1e-6

        f0 = implied(0.0)
        _, acc, wd = parts(s, f0 / (1.0 - (implied(1.0) - f0)))
        return [s[3], s[4], s[5], acc[0], acc[1], wd]

    v0 = math.sqrt((m_l * G + w_c) / (0.5 * air_density(h0, 0.0, 0) * s_ref * a.ca0))
    t = np.arange(0.0, t_end, 0.5)
    return t, solve_ivp(rates, (0.0, t_end), [0.0, 0.0, th0, 0.0, v0, 0.0], t_eval=t, rtol=1e-9, atol=1e-9).y[2]


@pytest.mark.parametrize("cn_alphadot", [0.0, 1.5])
def test_one_canopy_cluster_is_orion_sec_2_dumbbell(cn_alphadot):
    """Orion's two mains lumped into one particle (Sec. II, Fig. 2) and released 0.3 rad off the vertical: the
    cluster model (elastic risers, compiled RK4) swings as an independent integration of the paper's planar dumbbell
    (Eqs. 1-6, Table 1), within 0.01 rad over 80 s, with and without the C_N_alphadot damping."""
    o = cluster_spec("orion2")
    c = o.canopy
    lump = o.model_copy(update={"canopies": 1, "canopy": c.model_copy(update={
        "reference_area_m2": 2 * c.reference_area_m2, "dry_mass_kg": 2 * c.dry_mass_kg,
        "total_mass_kg": 2 * c.total_mass_kg, "aero": c.aero.model_copy(update={"cn_alphadot_s": cn_alphadot})})})
    t, th_ref = _orion_dumbbell(lump, 0.3, 80.0, 3000.0)
    d = simulate_cluster(lump, altitude_msl=3000.0, t_end=80.0, flyout_rad=0.3, dt=0.01, record_every=50)
    ax = d.canopy_p[:, 0] - d.payload_p
    th = np.arctan2(ax[:, 1], ax[:, 2])  # the canopy starts north of the payload
    n = min(len(th), len(th_ref))
    assert n >= 150 and np.abs(th[:n] - th_ref[:n]).max() < 0.01
    assert np.ptp(th_ref[:n]) > 0.4  # it did swing


def test_single_orion_canopy_glides_at_its_trim():
    """Table 1's canopy alone (alpha_0 0.23, C_N_alpha 0.4, C_N_alphadot 1.5): the swing from near vertical settles,
    and the system glides with the air meeting the canopy at the trim angle; so does the paper's own dumbbell
    (Sec. II) from a 0.3 rad swing."""
    spec0 = cluster_spec("orion2")
    one = spec0.model_copy(update={"canopies": 1, "payload_mass_kg": spec0.payload_mass_kg / 2})
    d = simulate_cluster(one, altitude_msl=4000.0, t_end=300.0, flyout_rad=0.05)
    v = d.payload_v[d.t > 150]
    glide = np.arctan2(np.hypot(v[:, 0], v[:, 1]), -v[:, 2])
    assert glide.mean() == pytest.approx(0.23, abs=0.01) and np.ptp(glide) < 0.01
    # the paper's own dumbbell, released 0.3 rad off the vertical, ends the same way: no limit cycle, its body
    # vertical and gliding
    t, th = _orion_dumbbell(one, 0.3, 200.0, 4000.0)
    assert np.abs(th[t > 150]).max() < 0.01


@pytest.mark.parametrize("wind", ["calm", "uniform", "shear"])
def test_one_canopy_cluster_reproduces_the_6dof_drop(wind):
    """N = 1: the 6-DoF G-12/A-22 as one canopy (g12x1, same mass, mass centre, drag and lateral air mass) flies an
    uncontrolled drop from 1,500 m like the 6-DoF model: the flight time within 0.1 % (the 6-DoF drop ends when the
    container's bottom, 0.6 m below its centroid, touches) and the touchdown within 0.25 % of the drift, in calm
    air, a uniform wind and a sheared, veering profile."""
    from chute_env.mass_properties import compute_mass_properties
    from chute_env.params import SystemParams
    from chute_env.simulator import DropSetup, Simulator

    winds = {"calm": WindProfile.uniform(0.0, 0.0), "uniform": WindProfile.uniform(6.0, 2.0),
             "shear": WindProfile.power_law(z_ground_msl=0.0, speed_ref_mps=8.0, ref_height_agl_m=10.0,
                                            shear_exponent=0.14, direction_ground_deg=270.0, veer_deg=20.0)}
    w, h, system = winds[wind], 1500.0, SystemParams()
    sim = Simulator(record=False)
    sim.reset([DropSetup(system=system, wind=w, release_u=np.array([0.0, 0.0, h]))])
    while sim.status[0] == 0:
        sim.step(np.zeros(1, dtype=int))
    ref = sim.summary(0)
    spec = cluster_spec("g12x1", system=system, rho=air_density(h, 0.0, 0))
    assert spec.canopies == 1
    z_payload = next(c.z_m for c in compute_mass_properties(system).components if c.name == "payload")
    d = simulate_cluster(spec, altitude_msl=h - z_payload, wind=w, dt=0.02)
    assert d.t[-1] == pytest.approx(ref["flight_time_s"], rel=1e-3)
    drift = max(np.hypot(*ref["touchdown_point_m"]), 1.0)
    assert np.hypot(*(d.payload_p[-1, :2] - ref["touchdown_point_m"])) < 2.5e-3 * drift
    assert d.payload_v[-1, 2] == pytest.approx(ref["touchdown_velocity_mps"][2], rel=2e-3)


def test_batched_cluster_drops_equal_single_ones():
    """cluster_touchdowns flies many drops at once, each in its own wind from its own point, in parallel: each ends
    exactly (bit for bit) where and when simulate_cluster's drop of it ends."""
    from chute_env.cluster import cluster_touchdowns

    spec = cluster_spec("g12x2")
    winds = [WindProfile.uniform(0.0, 0.0), WindProfile.uniform(5.0, -3.0),
             WindProfile.power_law(z_ground_msl=0.0, speed_ref_mps=9.0, ref_height_agl_m=10.0, shear_exponent=0.2,
                                   direction_ground_deg=200.0, veer_deg=30.0)]
    xy = np.array([[0.0, 0.0], [300.0, -50.0], [-120.0, 80.0]])
    r = cluster_touchdowns(spec, winds, xy, altitude_msl=800.0)
    assert r["landed"].all()
    for k in range(3):
        d = simulate_cluster(spec, altitude_msl=800.0, wind=winds[k], release_xy=tuple(xy[k]), t_end=1200.0)
        assert np.array_equal(d.payload_p[-1, :2], r["touchdown_m"][k]) and d.t[-1] == r["flight_time_s"][k]
        assert np.array_equal(d.payload_v[-1], r["velocity_mps"][k])
    with pytest.raises(ConfigError, match="2 winds for 3 release points"):
        cluster_touchdowns(spec, winds[:2], xy)


def test_bad_clusters_name_the_cause():
    spec = cluster_spec("g12x3")
    with pytest.raises(ConfigError, match="cannot reach"):
        simulate_cluster(spec, flyout_rad=0.1)
    short = spec.model_copy(update={"canopy": spec.canopy.model_copy(update={"riser_length_m": 5.0})})
    with pytest.raises(ConfigError, match="overlap at every flyout"):
        min_flyout(short)
    with pytest.raises(ConfigError, match="cluster system 'g12x9'"):
        cluster_spec("g12x9")
    und = _with(cluster_spec("orion2"), cn_alphadot_s=0.0)
    with pytest.raises(ConfigError, match="no steady descent .* still swing by"):
        cluster_trim(und, 1000.0, proximity=False, alpha_from_system=True)
    with pytest.raises(SimulationError, match="diverged by t = .* small motions only"):
        simulate_cluster(cluster_spec("orion2"), t_end=60.0, flyout_rad=0.6, alpha_from_system=True,
                         velocity_u=np.array([3.0, 0.0, -12.0]))
    for n in (0, 9):
        with pytest.raises(ValueError, match="canopies"):
            ClusterSpec.model_validate({**spec.model_dump(), "canopies": n})


def test_cli_simulate_a_cluster_writes_every_canopy(tmp_path, capsys):
    """chute simulate --system: the usual drop log of the payload plus each canopy's centre and riser tension, and
    a recording with every canopy and riser and the close-up's follow point."""
    import json

    from chute_env.cli import main
    from chute_env.droplog import read_drop_log

    out = tmp_path / "drop"
    assert main(["simulate", "--system", "g12x3", "--scenario", "calm", "--out", str(out),
                 "--rrd", str(out / "drop.rrd")]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["landed"] and s["canopies"] == 3 and s["max_riser_tension_n"] > 0
    tr = read_drop_log(out).trajectory
    for k in (1, 2, 3):
        assert np.all(np.isfinite(tr[f"canopy{k}_z"])) and np.all(tr[f"canopy{k}_z"] > tr["z"])  # above the payload
        assert np.all(tr[f"canopy{k}_tension_n"] >= 0)
    assert "canopy4_x" not in tr
    rr = pytest.importorskip("rerun")  # noqa: F841
    from tests.test_rerun import read_entities

    ents = read_entities(out / "drop.rrd")
    assert {"/drop/cluster/canopies", "/drop/cluster/risers", "/drop/follow"} <= set(ents)
    assert main(["simulate", "--system", "g12x3", "--controller", "heuristic", "--out", str(tmp_path / "x")]) == 2
    assert "no steerable risers" in capsys.readouterr().err and not (tmp_path / "x").exists()


def test_maypole_orbit_holds_at_orion_eq_47():
    """Sec. IV: two canopies circling at the flights' 0.26 rad flyout (a 60 ft orbit) are held by C_N = 0.03
    (Eq. 47) at the rate of Eq. 48 and the descent of Eq. 51: flown from that state for three revolutions (Orion's
    alpha' = theta', no damping), the orbit keeps its radius within 2 % and its rate within 1 %."""
    from chute_env.cluster import canopy_rows, fly_cluster, maypole, maypole_state

    spec0 = cluster_spec("orion2")
    a0, phi, cn = 0.23, 0.26, 0.03
    spec = _with(spec0, cn_alpha_per_rad=cn * 2 * a0**2 / (phi**3 - a0**2 * phi), cn_alphadot_s=0.0)
    orbit = maypole(spec, phi, cn, rho=air_density(1500.0, 0.0, 0))
    assert orbit.radius_m / FT == pytest.approx(60.0, rel=0.03)
    y0 = maypole_state(spec, orbit, 1500.0)
    z0, dz, tab = WindProfile.uniform(0.0, 0.0).grid(-100.0, 3000.0, 10)
    t_end = 3 * 2 * math.pi / orbit.omega_rps
    t, ys, _ = fly_cluster(y0, 0.0, t_end, 0.02, 5, -1e9, canopy_rows(spec, proximity=False, alpha_from_system=True),
                           spec.payload_mass_kg, 0.0, 0.0, 0, z0, dz, tab)
    rel = ys[:, 6:8] - ys[:, 0:2]
    r = np.hypot(rel[:, 0], rel[:, 1])
    assert np.all(np.abs(r / orbit.radius_m - 1.0) < 0.02)
    turns = abs(np.unwrap(np.arctan2(rel[:, 0], rel[:, 1]))[-1]) / (2 * math.pi)
    assert turns == pytest.approx(3.0, rel=0.01)
    with pytest.raises(ConfigError, match="no maypole"):
        maypole(spec, phi, 0.0001, rho=1.0)


def test_orion2_pendulum_decays_as_its_linear_mode():
    """The two mains swinging together out of their plane (pendulum) from 0.02 rad: the nonlinear flight, held at
    1,000 m (re-lifted
    every 20 s so the density stays), has the period of the lightly damped pendulum mode of the linearization within
    2 %, and its amplitude after 300 s is the mode's decay within 15 %. No limit cycle: it dies out."""
    from chute_env.cluster import canopy_rows, cluster_modes, fly_cluster

    spec = cluster_spec("orion2")
    y, modes = cluster_modes(spec, 1000.0)
    mode = min((m for m in modes if m.name == "pendulum"), key=lambda m: m.damping_ratio)
    assert 0.0 < mode.damping_ratio < 0.05
    c, s_ = math.cos(0.02), math.sin(0.02)
    assert abs(y[6] - y[0]) < 1e-6  # the canopies trim north and south of the payload
    for k in range(2):  # tilt both out of their plane, about the north axis through the payload
        r = y[6 + 6 * k:9 + 6 * k] - y[0:3]
        y[6 + 6 * k:9 + 6 * k] = y[0:3] + np.array([c * r[0] + s_ * r[2], r[1], -s_ * r[0] + c * r[2]])
    z0, dz, tab = WindProfile.uniform(0.0, 0.0).grid(-100.0, 3000.0, 50)
    cp = canopy_rows(spec)
    ts, swing = [], []
    t0 = 0.0
    for _ in range(15):
        t, ys, _ = fly_cluster(y, t0, t0 + 20.0, 0.02, 5, -1e9, cp, spec.payload_mass_kg, 0.0, 0.0, 0, z0, dz, tab)
        cen = (ys[:-1, 6:9] + ys[:-1, 12:15]) / 2 - ys[:-1, 0:3]
        ts.append(t[:-1])
        swing.append(np.arctan2(cen[:, 0], cen[:, 2]))
        y, t0 = ys[-1].copy(), t[-1]
        y[2::6] += 1000.0 - y[2]
    t, th = np.concatenate(ts), np.concatenate(swing)
    up = t[1:][(th[:-1] < 0) & (th[1:] >= 0)]
    assert np.mean(np.diff(up)) == pytest.approx(mode.period_s, rel=0.02)
    decay = math.exp(mode.eigenvalue.real * 280.0)
    assert np.abs(th[t > 280]).max() / np.abs(th[t < 20]).max() == pytest.approx(decay, rel=0.15)


def test_chute_modes_names_the_cluster_modes(capsys):
    """chute modes --system orion2: the Jacobian of the compiled cluster rates at the settled descent, its modes
    named from the eigenvectors: scissors, pendulum, maypole (a neutral rotation about the vertical), riser
    stretch. (The payload's heave couples with the flyout here, as Orion's Fig. 4 shows, and is named by the
    larger part.)"""
    import json

    from chute_env.cli import main

    assert main(["modes", "--system", "orion2", "--json"]) == 0
    names = [m["name"] for m in json.loads(capsys.readouterr().out)["modes"]]
    for word in ("scissors", "pendulum", "maypole", "riser stretch"):
        assert any(word in n for n in names), (word, names)
    assert main(["modes", "--system", "orion2", "--plot", "x.png"]) == 2
    assert "single canopies" in capsys.readouterr().err
