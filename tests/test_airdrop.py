"""The whole airdrop (chute_env.airdrop, docs/airdrop.md): the report's sample results, the textbook cross-checks,
the physics of each phase, the CARP, the drop log and bad input."""

import dataclasses
import json
import math

import numpy as np
import pytest

from chute_env.airdrop import pointmass as pm
from chute_env.airdrop.carp import solve_carp
from chute_env.airdrop.catalogue import FT, LB, LBF, load_catalogue, rigging
from chute_env.airdrop.drop import AirdropSpec, Weather, fly_airdrop
from chute_env.airdrop.opening import UNFOLDED_DRAG, Air, Reefing, Release, deploy, open_canopy, separate, snatch_force
from chute_env.cli import main
from chute_env.droplog import read_drop_log
from chute_env.eval import airdrop_validation as av
from chute_env.params import ConfigError
from chute_env.wind import WindProfile

CALM = WindProfile.uniform(0.0, 0.0)


@pytest.fixture(scope="module")
def samples():
    return av.sample_results()


def test_heinrich_sample_results_within_15_percent(samples):
    """Sec. IV.C: every figure of the five runs (snatch, filling times, peak forces, time to full open, the G-12D's
    descent period) within 15 % of the report."""
    assert len(samples) == 24
    bad = [(r["case"], r["figure"], r["report"], r["model"]) for r in samples if not r["within"]]
    assert not bad


def test_knacke_filling_time_at_the_sample_cases():
    """Knacke's t_f = 8 D0 / v_s agrees within 15 % for the T-10 and the G-11A; for the G-12D the report's own
    1.65 s (the T-10's value, a suspected transcription) is as far from Knacke as the model."""
    rows = {r["case"][:5]: r for r in av.knacke_check()}
    assert abs(rows["T-10,"]["model_over_knacke"] - 1.0) < 0.15
    assert abs(rows["G-11A"]["model_over_knacke"] - 1.0) < 0.15
    g12 = rows["G-12D"]
    assert abs(g12["model_s"] / g12["report_s"] - 1.0) < 0.05 and g12["model_over_knacke"] < 0.75


def test_infinite_mass_fills_faster_than_knacke():
    """The documented limit: with the inflow following the airspeed (Eq. 40), a canopy that does not slow fills in
    a quarter to a third of Knacke's n = 8 distances."""
    n = av.knacke_fill_constant("g12d")
    assert 1.0 < n < 3.5


def test_pflanz_opening_load_bounds_the_model():
    """The model's peak over q_s (C_D S)_0 lies between Pflanz's X_1 (no added mass, no overshoot) and C_x X_1."""
    rows = av.pflanz_check()
    assert len(rows) == 3 and all(r["between"] for r in rows)
    assert all(r["model_over_x1"] > 0.9 for r in rows)


def test_pflanz_x1_limits():
    """X_1 -> 1 for a heavy load (no slowing) and -> 0 for a light one; j = 1 at A = 1 from the closed form."""
    assert av.pflanz_x1(1e6) == pytest.approx(1.0, abs=1e-5)
    assert av.pflanz_x1(1e-4) < 0.01
    tau = np.linspace(0, 1, 200001)
    assert av.pflanz_x1(1.0) == pytest.approx(np.max(tau / (1 + tau**2 / 2) ** 2), rel=1e-6)


def _air(z_hi=3000.0, wind=CALM):
    return Air.of(wind, z_lo=-100.0, z_hi=z_hi)


def test_unfolding_drag_is_one_and_a_half_percent():
    """Sec. III.D.2c: while the canopy unfolds, the primary's drag area is the load's plus 1.5 % of the canopy's
    full drag area (read back from the trace: mass times deceleration, less gravity and the lines' pull)."""
    rig = rigging("g12d", "extraction")
    air = _air()
    rel = Release(np.array([0.0, 0.0, 2000.0]), 65.0, 0.0)
    _, t, p, v = separate(rig, rel, air)
    rec, *_ = deploy(rig, t, p, v, air)
    tr = rec.trace
    k0 = int(np.argmax(tr[:, 0] > rec.events[0][0] + 0.02))
    k1 = len(tr) - 3
    m1 = rig.m_load_kg + rig.m_lines_kg + rig.m_canopy_kg
    cds = []
    for k in range(k0, k1, 7):
        a = (tr[k + 1, 4:7] - tr[k - 1, 4:7]) / (tr[k + 1, 0] - tr[k - 1, 0])
        vel = tr[k, 4:7]
        s = np.linalg.norm(vel)
        e = vel / s
        drag = m1 * (-9.80665 * e[2]) - tr[k, 7] - m1 * (a @ e)
        cds.append(2.0 * drag / (air.rho(tr[k, 3]) * s * s))
    assert np.allclose(cds, rig.cds_load_m2 + UNFOLDED_DRAG * rig.cds_full_m2, rtol=2e-3)
    assert UNFOLDED_DRAG == 0.015


def test_snatch_force_stores_the_relative_kinetic_energy():
    """Eq. 21 rebuilt: 1/2 mu dv^2 = 1/2 A F^2 (A the compliance); and the snatch speeds the canopy up to the load's
    momentum-weighted speed."""
    f = snatch_force(30.0, 1000.0, 35.0, 7e4)
    mu = 1000.0 * 35.0 / 1035.0
    assert 0.5 * mu * 30.0**2 == pytest.approx(0.5 * f**2 / 7e4, rel=1e-12)


def test_uniform_wind_carries_the_opening_along():
    """In a steady uniform wind the opening is the calm-air one carried with the air: same forces and times, the
    position shifted by w t (the fluid masses act on the air-relative velocity)."""
    rig = rigging("g11a", "extraction", load_mass_kg=3500 * LB)
    w = np.array([7.0, -4.0, 0.0])
    rel_calm = Release(np.array([0.0, 0.0, 900.0]), 67.0, 0.4)
    calm = open_canopy(rig, rel_calm, _air(2000.0))
    windy = open_canopy(rig, rel_calm, _air(2000.0, WindProfile.uniform(w[0], w[1])))
    # equal to the round-off of v - w and the filling-time iteration's tolerance (1e-6 in volume)
    assert windy.t == pytest.approx(calm.t, abs=1e-6)
    assert windy.snatch_force_n == pytest.approx(calm.snatch_force_n, rel=1e-9)
    assert windy.stages[0].peak_force_n == pytest.approx(calm.stages[0].peak_force_n, rel=1e-6)
    assert np.allclose(windy.p, calm.p + w * calm.t, atol=1e-4)
    assert np.allclose(windy.v, calm.v + w, atol=1e-6)


def test_whole_drop_is_planar_and_turns_with_the_heading():
    """Sec. IV.C: the 6-DoF descent with the same coefficients in both planes and no lateral input equals the planar
    result. With no wind the whole drop (opening and 6-DoF descent) stays in the vertical plane of the track, and
    turning the heading turns the trajectory rigidly."""
    base = None
    for heading in (0.0, 33.0, 90.0):
        res = fly_airdrop(AirdropSpec("g12d", "pilot-chute", altitude_agl_m=800.0, heading_deg=heading))
        a = math.radians(heading)
        x, y = res.descent["x"], res.descent["y"]
        along, across = x * math.sin(a) + y * math.cos(a), x * math.cos(a) - y * math.sin(a)
        assert np.abs(across).max() < 1e-6
        if base is None:
            base = (along, res.descent["z"])
        else:
            assert np.allclose(along, base[0], atol=1e-6) and np.allclose(res.descent["z"], base[1], atol=1e-6)


def test_descent_starts_from_the_full_open_state():
    """The 6-DoF descent begins where the opening ends: the load's position and velocity, the body axis along the
    air-relative path, the clock at full open."""
    w = WindProfile.uniform(4.0, 1.0)
    res = fly_airdrop(AirdropSpec("g12d", "pilot-chute", altitude_agl_m=1000.0, heading_deg=120.0),
                      Weather(wind=w))
    d = res.descent
    assert d["t"][0] == pytest.approx(res.opening.t)
    assert np.allclose([d["x"][0], d["y"][0], d["z"][0]], res.opening.p, atol=1e-9)
    assert np.allclose([d["vx"][0], d["vy"][0], d["vz"][0]], res.opening.v, atol=1e-9)
    v_rel = res.opening.v - w(res.opening.p[2])
    assert d["pitch"][0] == pytest.approx(math.acos(-v_rel[2] / np.linalg.norm(v_rel)), abs=1e-9)


def test_forward_throw_and_height_loss_are_an_airdrop_s():
    """130 kt from a C-130: the load is thrown 150-260 m forward and loses tens of metres before full open."""
    for canopy, dep, mass in (("g12d", "pilot-chute", None), ("g12d", "extraction", None),
                              ("g11a", "extraction", 1588.0), ("t10", "static-line", None)):
        s = fly_airdrop(AirdropSpec(canopy, dep, load_mass_kg=mass, altitude_agl_m=1000.0), record=False).summary
        assert 100.0 < s["forward_throw_m"]["along_track"] < 300.0, (canopy, dep, s["forward_throw_m"])
        assert abs(s["forward_throw_m"]["cross_track"]) < 1e-6
        assert 10.0 < s["altitude_lost_m"] < 150.0
        assert s["peak_opening_force_n"] > 0.0 and s["flight_time_s"] > s["time_to_full_open_s"]


def test_other_canopies_descend_at_their_own_rate():
    """The point-mass descent ends at the steady rate of the canopy's own drag area, mass and air masses."""
    res = fly_airdrop(AirdropSpec("g11a", "extraction", load_mass_kg=1588.0, altitude_agl_m=1500.0), record=True)
    rig = res.rig
    vz = -res.descent["vz"][-1]
    rho = _air().rho(0.0)
    m = rig.m_load_kg + rig.m_lines_kg + rig.m_canopy_kg
    assert vz == pytest.approx(math.sqrt(2 * m * 9.80665 / (rho * (rig.cds_full_m2 + rig.cds_load_m2))), rel=0.01)


@pytest.mark.parametrize("heading", [0.0, 140.0])
def test_carp_over_the_grid(heading):
    """Released at the computed CARP in the true wind (no forecast error, no turbulence), the uncontrolled G-12
    lands within 20 m of the target; the full-open-only CARP misses by about the forward throw through the air."""
    rows = av.carp_grid((300.0, 3000.0), (110.0, 150.0), ((0.0, 0.0), (15.0, 300.0), (8.0, 90.0)),
                        heading_deg=heading)
    assert all(r["miss_at_carp_m"] < 20.0 for r in rows)
    assert all(0.8 * r["forward_throw_air_m"] < r["miss_at_full_open_only_carp_m"] < 1.2 * r["forward_throw_air_m"]
               for r in rows)


def test_carp_is_a_solve_that_moves_with_the_wind():
    spec = AirdropSpec("g12d", "pilot-chute", altitude_agl_m=1200.0, heading_deg=0.0)
    a = solve_carp(spec, Weather(wind=WindProfile.uniform(0.0, 0.0)), (0.0, 0.0))
    b = solve_carp(spec, Weather(wind=WindProfile.uniform(6.0, 0.0)), (0.0, 0.0))
    assert a.predicted_miss_m < 0.5 and b.predicted_miss_m < 0.5
    assert b.release_xy_m[0] < a.release_xy_m[0] - 500.0  # upwind (west) of the calm-air point by the drift
    # in calm air the release is the throw short of the target, less the few metres the descent itself travels
    assert a.release_xy_m[1] == pytest.approx(-a.summary["forward_throw_m"]["along_track"], abs=10.0)


def test_reefed_stages_in_order_and_their_peaks():
    rig = rigging("g11a", "extraction", load_mass_kg=3500 * LB)
    op = open_canopy(rig, Release(np.array([0.0, 0.0, 610.0]), 169 * FT, 0.0), _air(),
                     reefing=av.G11A_REEFING)
    assert [s.r_end for s in op.stages] == [0.159, 0.290, 0.400, 1.0]
    starts = [s.start_s for s in op.stages]
    assert all(b >= a + s.filling_time_s - 1e-9 for a, b, s in zip(starts, starts[1:], op.stages, strict=False))
    t_stretch = op.phases[1].events[0][0]
    for s, cut in zip(op.stages[1:], (2.0, 4.0, 6.0), strict=True):  # each stage waits for its cutter
        assert s.start_s >= t_stretch + cut - 1e-9


def test_catalogue_transcribes_the_tables():
    cat = load_catalogue()
    g12, g11 = cat.canopies["g12d"], cat.canopies["g11a"]
    assert (g12.d0_ft, g12.cd0, g12.spring_constant_lb_per_ft, g12.volume_ft3) == (64.0, 0.75, 4777.0, 17301.5)
    assert (g11.d0_ft, g11.spring_constant_lb_per_ft) == (100.0, 910.7)
    assert cat.aids["ringslot_15ft_reefed_12ft"].cds_ft2 == pytest.approx(0.55 * math.pi / 4 * 12**2, abs=0.05)
    assert cat.loads["platform_8x8"].cds_ft2 == 76.8 and cat.loads["a22"].weight_lb == 2200.0
    assert g12.cd0 / g12.projected_diameter_ratio**2 == pytest.approx(1.786, abs=1e-3)  # Appendix C_D
    rig = rigging("g12d", "extraction")
    assert rig.cds_aid_m2 == pytest.approx(63.98 * FT**2, rel=1e-4)  # (C_D S)_II of Table VI
    assert rig.spring_n_per_m == pytest.approx(4777.0 * LBF / FT)


@pytest.mark.parametrize("args, needle", [
    (["--canopy", "t10", "--deployment", "extraction"], "deployment 'extraction' for canopy 't10'"),
    (["--reefing", "0.4,0.2", "--cutter-delays", "2,4"], "reefing ratios"),
    (["--reefing", "0.2,0.4", "--cutter-delays", "4,2"], "cutter delays"),
    (["--reefing", "0.2,0.4"], "--reefing and --cutter-delays"),
    (["--airspeed-kt", "200"], "airspeed_kt = 200.0: allowed [90, 160]"),
    (["--altitude-m", "20"], "altitude_agl_m = 20.0"),
    (["--altitude-m", "nan"], "--altitude-m nan"),
    (["--load-mass-kg", "3000"], "load mass 3000.0 kg for canopy 'g12d'"),
    (["--canopy", "x99"], "--canopy 'x99'"),
])
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, args, needle):
    out = tmp_path / "drop"
    assert main(["airdrop", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_cli_airdrop_json_and_whole_drop_log(tmp_path, capsys):
    out = tmp_path / "drop"
    assert main(["airdrop", "--canopy", "g12d", "--deployment", "pilot-chute", "--altitude-m", "600",
                 "--airspeed-kt", "130", "--scenario", "calm", "--json", "--out", str(out)]) == 0
    s = json.loads(capsys.readouterr().out)
    for key in ("snatch_force_n", "snatch_velocity_mps", "stages", "peak_opening_force_n", "time_to_full_open_s",
                "altitude_lost_m", "forward_throw_m", "miss_distance_m", "flight_time_s"):
        assert key in s
    assert {"filling_time_s", "peak_force_n"} <= set(s["stages"][0])
    log = read_drop_log(out)
    tr = log.trajectory
    phase = tr["phase"]
    assert list(np.unique(phase)) == [0, 1, 2, 3] and np.all(np.diff(phase) >= 0)  # in order, every phase
    assert tr["t"][0] == 0.0 and tr["t"][-1] == pytest.approx(s["flight_time_s"])
    assert np.nanmax(tr["force_n"]) == pytest.approx(s["peak_opening_force_n"], rel=0.03)
    assert np.all(np.diff(tr["canopy_diameter_m"][phase == 2]) >= -1e-9)  # the canopy grows
    names = [e["event"] for e in log.meta["events"]]
    assert "snatch" in names and "full open" in names and log.meta["phases"]["3"] == "descent"


def test_cli_carp_and_validate(capsys):
    assert main(["carp", "--scenario", "landing", "--altitude-m", "900", "--json"]) == 0
    c = json.loads(capsys.readouterr().out)
    assert c["predicted_miss_m"] < 0.5 and c["difference_to_full_open_only_m"] > 100.0
    assert main(["validate-airdrop"]) == 0
    assert "| G-11A" in capsys.readouterr().out


def test_too_low_to_open_is_an_error():
    with pytest.raises(ValueError, match="reaches the ground before"):
        fly_airdrop(AirdropSpec("g11a", "extraction", load_mass_kg=1588.0, altitude_agl_m=60.0))


def test_spec_errors_name_the_field():
    with pytest.raises(ConfigError, match="airspeed_kt"):
        fly_airdrop(AirdropSpec(airspeed_kt=float("nan")))
    with pytest.raises(ValueError, match="stages in order"):
        Reefing((0.3, 0.3), (1.0, 2.0))
    assert dataclasses.replace(AirdropSpec(), canopy="g11a", deployment="reefed-main").rigging().reefing_ratio \
        == pytest.approx(20 * FT / math.pi / (0.648 * 100 * FT))


def test_point_mass_kernels_agree_with_scipy():
    """The compiled ballistic RK4 against scipy's DOP853 on the same point mass (drag in a sheared wind)."""
    from scipy.integrate import solve_ivp

    wind = WindProfile(np.array([0.0, 3000.0]), np.array([[0.0, 0.0], [15.0, -6.0]]))
    air = _air(3000.0, wind)
    m, cds = 500.0, 30.0
    p0, v0 = np.array([0.0, 0.0, 2000.0]), np.array([60.0, 5.0, 0.0])
    t, p, v, _ = pm.coast(0.0, p0, v0, m, 0.0, cds, m, 0.0, 8.0, p0, v0, 0.0, -math.inf, *air.args, 0.002)

    def rhs(_, y):
        w = wind(y[2])
        vr = y[3:] - w
        rho = air.rho(y[2])
        return np.concatenate([y[3:], -0.5 * rho * np.linalg.norm(vr) * vr * cds / m + [0, 0, -9.80665]])

    ref = solve_ivp(rhs, (0.0, 8.0), np.concatenate([p0, v0]), method="DOP853", rtol=1e-11, atol=1e-9).y[:, -1]
    assert t == pytest.approx(8.0)
    assert np.allclose(p, ref[:3], atol=1e-3) and np.allclose(v, ref[3:], atol=1e-4)


def test_aircraft_scenario_episodes_start_at_full_open():
    """release.phase aircraft: the episode's first observation is the full-open state of an opening flown from the
    CARP of the whole drop; the same seed gives the same episode; the clock starts at full open."""
    import gymnasium as gym

    from chute_env.episodes import sample_episode
    from chute_env.scenario import load_scenario

    env = gym.make("chute_env/Aircraft-v0")
    obs, info = env.reset(seed=11)
    a = info["airdrop"]
    assert 3.0 < a["time_to_full_open_s"] < 8.0 and 20.0 < a["altitude_lost_m"] < 150.0
    obs2, info2 = env.reset(seed=11)
    assert np.array_equal(obs, obs2) and info2["airdrop"]["release_point_m"].tolist() == a["release_point_m"].tolist()
    env.close()
    ep = sample_episode(load_scenario("aircraft"), np.random.default_rng(4))
    assert ep.setup.t0_s == pytest.approx(ep.airdrop["time_to_full_open_s"])
    assert np.allclose(ep.setup.velocity_u, ep.airdrop["full_open"]["velocity_mps"])
    assert np.linalg.norm(ep.setup.velocity_u[:2] - ep.setup.wind(ep.setup.release_u[2])[:2]) > 3.0  # still moving


def test_the_descent_flies_the_spec_s_system():
    """AirdropSpec.system is the 6-DoF system of the descent and of the CARP's planning flights (an aircraft
    scenario passes its own): more drag area, a slower descent, a longer flight."""
    from chute_env.params import SystemParams

    base = SystemParams.default().with_payload(mass_kg=998.0)
    draggy = base.model_copy(update={"aero": base.aero.model_copy(update={"k_cd0": 1.5})})
    a = fly_airdrop(AirdropSpec("g12d", "pilot-chute", altitude_agl_m=800.0, system=base), record=False)
    b = fly_airdrop(AirdropSpec("g12d", "pilot-chute", altitude_agl_m=800.0, system=draggy), record=False)
    assert b.summary["flight_time_s"] > 1.05 * a.summary["flight_time_s"]
    assert b.summary["time_to_full_open_s"] == a.summary["time_to_full_open_s"]  # the opening is the catalogue's
