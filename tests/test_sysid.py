"""chute sysid: the loader's checks, the replay, the IMU clock, and the whole loop on small campaigns."""

import json
import math
import shutil
from dataclasses import replace

import numpy as np
import pytest

from chute_env.agents import make_controller
from chute_env.cli import main
from chute_env.droplog import read_drop_log, write_drop_log
from chute_env.effects import EFFECTS, parse_effect
from chute_env.scenario import load_scenario
from chute_env.synth import SensorConfig, synthesize, write_campaign, write_synthetic_drop
from chute_env.sysid import flight
from chute_env.sysid.compatibility import (
    HOMOGENEITY_P,
    SYSTEMATIC_S,
    TimeShift,
    campaign_imu_offset,
    estimate_gps_latency,
    estimate_gyro_bias,
    estimate_imu_offset,
    gps_against_telemetry,
)
from chute_env.sysid.flight import FlightDataError, load_flight
from chute_env.sysid.pipeline import not_distinguished, run_sysid
from chute_env.sysid.replay import AERO, ReplayOutput, replay
from chute_env.sysid.report import write_report
from chute_env.sysid.residuals import (
    ALTITUDE_PRIOR_M,
    SIGMA,
    channels,
    normalized_parts,
    residual_scales,
    wind_basis,
)

SCENARIO = load_scenario("sysid")


@pytest.fixture(scope="module")
def one_drop(tmp_path_factory):
    out = tmp_path_factory.mktemp("sysid") / "drop"
    write_synthetic_drop(out, SCENARIO, make_controller("excite"), "excite", 21)
    return out


def _corrupt(src, dst, fn):
    shutil.copytree(src, dst)
    log = read_drop_log(dst)
    tr = {k: v.copy() for k, v in log.trajectory.items()}
    fn(tr)
    write_drop_log(dst, tr, log.wind, {k: v for k, v in log.meta.items() if k != "format_version"})
    return dst


def _gps_rows(tr):
    return np.flatnonzero(np.isfinite(tr["x"]))


def _velocity_spike(src, dst, column, fix, mps=25.0):
    """A copy of the drop ``src`` at ``dst`` with GPS fix number ``fix``'s ``column`` off by ``mps``; (path, the
    csv line of that fix)."""
    line = {}

    def spike(tr):
        i = _gps_rows(tr)[fix]
        tr[column][i] += mps
        line["n"] = i + 2

    path = _corrupt(src, dst, spike)
    return path, line["n"]


def test_loader_rejects_velocity_with_the_wrong_sign(one_drop, tmp_path):
    bad = _corrupt(one_drop, tmp_path / "d", lambda tr: tr.__setitem__("vx", -tr["vx"]))
    with pytest.raises(FlightDataError, match=r"trajectory\.csv: column 'vx'.*on average"):
        load_flight(bad)


def test_loader_names_line_and_column_of_a_velocity_outlier(one_drop, tmp_path):
    bad, line = _velocity_spike(one_drop, tmp_path / "d", "vy", 200)
    with pytest.raises(FlightDataError, match=rf"line {line}, column 'vy'"):
        load_flight(bad)


def test_loader_keeps_a_drop_whose_track_was_smoothed_too_little(tmp_path, monkeypatch):
    """Session 22's study refused drop 3 of campaign 7917 (yaw bias and breathing at 0.3): the spline weight, then
    cross-validated on the log's middle, followed the GPS altitude's 3 m noise and its derivative scattered by 2.4
    m/s, one sample 8.3 m/s off the measured vz. With the weight chosen over the whole log the derivative scatters
    by 0.37 m/s (measured) and the drop loads under the fixed 6 m/s limit alone; the limit scaled by the track's
    own scatter still refuses a 25 m/s spike."""
    from chute_env.effects import EFFECTS

    effects = ((EFFECTS["rigging_yaw_bias"], {"cn0": 0.00019982502713361048}),
               (EFFECTS["breathing"], {"amplitude": 0.10739317420740899, "frequency_hz": 0.16264877824873364,
                                       "phase_rad": -0.1559962043285994}))
    drop = tmp_path / "drop_03"
    write_synthetic_drop(drop, SCENARIO, make_controller("excite"), "excite", 79173, effects=effects)
    tr = read_drop_log(drop).trajectory
    fixes = np.isfinite(tr["x"])
    z_spline = flight._splines(tr["t"][fixes], tr["z"][fixes][:, None])[0]
    assert np.std((tr["vz"][fixes] - z_spline.derivative()(tr["t"][fixes]))[4:-4]) < 0.6
    with monkeypatch.context() as m:  # the fixed 6 m/s alone
        m.setattr("chute_env.sysid.flight.VEL_OUTLIER_SIGMAS", 0.0)
        assert load_flight(drop).t.size > 100

    spiked, line = _velocity_spike(drop, tmp_path / "spiked", "vz", 300)
    with pytest.raises(FlightDataError, match=rf"line {line}, column 'vz'.*robust standard deviations"):
        load_flight(spiked)


def test_loader_rejects_incomplete_fixes_and_long_gaps(one_drop, tmp_path):
    def half_fix(tr):
        i = _gps_rows(tr)[50]
        tr["y"][i] = np.nan
        half_fix.line = i + 2

    bad = _corrupt(one_drop, tmp_path / "a", half_fix)
    with pytest.raises(FlightDataError, match=rf"line {half_fix.line}, column 'y': GPS fix incomplete"):
        load_flight(bad)

    def gap(tr):
        cut = (tr["t"] > 60.0) & (tr["t"] < 100.0)
        for c in ("x", "y", "z", "vx", "vy", "vz"):
            tr[c][cut] = np.nan

    with pytest.raises(FlightDataError, match=r"GPS gap of 40\.\d s"):
        load_flight(_corrupt(one_drop, tmp_path / "b", gap))

    def short_gap(tr):  # bridged, and said so
        cut = (tr["t"] > 60.0) & (tr["t"] < 65.0)
        for c in ("x", "y", "z", "vx", "vy", "vz"):
            tr[c][cut] = np.nan

    f = load_flight(_corrupt(one_drop, tmp_path / "c", short_gap))
    assert any("GPS gap of 5." in n and "bridged" in n for n in f.notes)


def test_loader_requires_the_identification_columns(one_drop, tmp_path):
    dst = tmp_path / "d"
    shutil.copytree(one_drop, dst)
    text = (dst / "trajectory.csv").read_text().splitlines()
    header = text[0].split(",")
    j = header.index("action")
    rows = [",".join(c for k, c in enumerate(line.split(",")) if k != j) for line in text]
    (dst / "trajectory.csv").write_text("\n".join(rows) + "\n")
    with pytest.raises(FlightDataError, match=r"line 1: column 'action' is required"):
        load_flight(dst)


def test_smoothing_splines_fitted_together_equal_those_fitted_one_by_one(monkeypatch):
    """Channels that share their times are smoothed in one scipy call per weight where scipy allows it; the splines
    are the ones the column-by-column path (older scipy) gives, so results do not depend on the scipy version."""
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.08, 0.12, 600))
    y = np.stack([np.sin(t / 7.0), np.cos(t / 3.0), 0.01 * t], axis=1) + rng.normal(0.0, 0.05, (600, 3))
    together = flight._splines(t, y)
    monkeypatch.setattr(flight, "_MULTI_COLUMN", False)
    alone = flight._splines(t, y)
    for a, b in zip(together, alone, strict=True):
        np.testing.assert_allclose(a(t), b(t), rtol=0, atol=1e-12)
    assert np.std(together[0](t) - np.sin(t / 7.0)) < 0.03  # smoothed, not interpolated: the noise is 0.05


# The sensor errors of synth-drop; the sensor-error tests switch all off but the one they study.
SENSOR_ERRORS = ("gps_horizontal_std_m", "gps_vertical_std_m", "gps_velocity_std_mps", "attitude_std_rad",
                 "attitude_bias_std_rad", "rate_std_radps", "rate_bias_std_radps", "imu_time_offset_s",
                 "accel_std_mps2", "accel_bias_std_mps2", "riser_length_std", "sonde_std_mps", "sonde_bias_std_mps")


def test_the_vertical_velocity_channel_measures_the_gps_velocity_as_logged(tmp_path):
    """Against a model that flies the true velocity, the vz channel's residual is the GPS velocity's own noise (0.1
    m/s), not a smoothing of the motion: on four excited drops of a calm campaign (each sensor perfect but that one)
    the measured high-passed vz regresses on the truth with slope 1 and its error does not follow the motion. Its
    smoothing spline, measured before (session 35, campaign 93700): slope 0.94, the error's correlation with the
    motion -0.21, which pulled calm-air fits of k_CDalpha from the truth 0.07-0.10 low (1.15-1.18 for 1.25)."""
    sc = load_scenario("sysid", {"turbulence": {"severity": "none"}})
    flights = {}
    for tag, errors in (("truth", ()), ("measured", ("gps_velocity_std_mps",))):
        sensors = SensorConfig(**{k: 0 for k in SENSOR_ERRORS if k not in errors})
        paths = write_campaign(tmp_path / tag, sc, [93700 + k for k in range(4)], uncontrolled=0, sensors=sensors)
        flights[tag] = [load_flight(p) for p in paths]
    truth, measured = [], []
    for a, b in zip(flights["truth"], flights["measured"], strict=True):
        n = min(len(a.t), len(b.t))
        a, b = a.segment(0, n, a.name), b.segment(0, n, b.name)
        e = channels(b, ReplayOutput(b.pos_u, a.vel_u, b.euler, b.rates_b, b.lbar, n), wind_basis(b))["vz_hp"]
        truth.append(flight.highpass(a.vel_u[:, 2]))
        measured.append(e + truth[-1])
    x, y = np.concatenate(truth), np.concatenate(measured)
    assert x.std() > 0.1  # the pulls move the descent rate: there is motion to attenuate
    assert abs(np.polyfit(x, y, 1)[0] - 1.0) < 0.05
    assert abs(np.corrcoef(x, y - x)[0, 1]) < 0.1
    assert (y - x).std() < 1.2 * SensorConfig().gps_velocity_std_mps


def test_the_yaw_rate_channel_measures_the_rate_as_logged_not_its_smoothed_spline(tmp_path):
    """Against a model that flies the true yaw rate, the r channel's residual is the gyro's own noise: the measured
    rate regresses on the truth with slope 1 and its residual does not follow the motion. The case found (session
    33): drop 91071 of the sysid scenario at the full MIL-spec level, where the cross-validated smoothing spline of
    the rates kept 0.77 of the motion; compared with the replay's unsmoothed rate, such an attenuation pulled a
    calm-air thermal campaign's k_CD0 4-9 % off."""
    sc = load_scenario("sysid", {"turbulence": {"intensity_scale": 1.0}})
    write_synthetic_drop(tmp_path / "d", sc, make_controller("excite"), "excite", 91071)
    f = load_flight(tmp_path / "d").shift_imu(SensorConfig().imu_time_offset_s)  # the IMU clock, known here
    *_, sim = synthesize(sc, make_controller("excite"), 91071)
    truth = sim.drop_log_columns(0, np.asarray(sc.drop_zone.target_m, dtype=float), 1.0 / sim.physics_dt)
    r_true = np.interp(f.t, truth["t"], truth["r"])
    rates = f.rates_b.copy()
    rates[:, 2] = r_true
    e = channels(f, ReplayOutput(f.pos_u, f.vel_u, f.euler, rates, f.lbar, len(f.t)), wind_basis(f))["r"]
    assert r_true.std() > 2.0 * SensorConfig().rate_std_radps  # the drop turns: there is motion to attenuate
    assert abs(np.polyfit(r_true, e + r_true, 1)[0] - 1.0) < 0.03  # the channel's measurement against the truth
    assert abs(np.corrcoef(e, r_true)[0, 1]) < 0.1
    assert e.std() < 1.2 * SensorConfig().rate_std_radps


def test_a_constant_altitude_error_of_the_replay_is_profiled_out_of_the_altitude_channel(one_drop):
    """A replay that flies the measured descent 1.8 m high throughout (an initial-altitude error, the largest seen
    on a spline's first sample in session 34) leaves the z channel as it was but for the prior's share: the offset
    comes out in ``_altitude_offset``. Without the profiling the whole channel moved by 1.8 m."""
    f = load_flight(one_drop)
    basis = wind_basis(f)

    def res(dz):
        pos = f.pos_u + np.array([0.0, 0.0, dz])
        return channels(f, ReplayOutput(pos, f.vel_u, f.euler, f.rates_b, f.lbar, len(f.t)), basis)

    r0, r1 = res(0.0), res(1.8)
    shrink = (SIGMA["z"] / ALTITUDE_PRIOR_M) ** 2 / (len(f.t) + (SIGMA["z"] / ALTITUDE_PRIOR_M) ** 2)
    assert shrink < 0.05  # a drop's samples outweigh the prior
    np.testing.assert_allclose(r1["z"] - r0["z"], -1.8 * shrink, rtol=0, atol=1e-9)
    assert abs(r0["_altitude_offset"] - r1["_altitude_offset"] - 1.8 * (1.0 - shrink)) < 1e-9
    np.testing.assert_array_equal(r1["vz"], r0["vz"])


def _calm_campaign_fit_from_the_truth(folder, first_seed, start, *, errors, effects=()):
    """Fit a six-drop calm-air campaign (two uncontrolled; only the sensor ``errors`` named on, sonde levels every
    20 m, which resolve the shear near the ground: docs/sysid.md, section 2) from the structure ``start``."""
    from chute_env.sysid.fit import Dataset, fit

    sensors = SensorConfig(sonde_spacing_m=20, **{k: 0 for k in SENSOR_ERRORS if k not in errors})
    sc = load_scenario("sysid", {"turbulence": {"severity": "none"}})
    paths = write_campaign(folder, sc, [first_seed + k for k in range(6)], uncontrolled=2, effects=effects,
                           sensors=sensors)
    data = Dataset([load_flight(p) for p in paths])
    data.scales = residual_scales(data.residual_sets([start])[0])
    return fit(data, start).structure


def test_a_thermal_fit_from_the_truth_stays_there_with_a_noisy_gyro_in_calm_air(tmp_path):
    """Consistency of the output-error estimator, an analytic limit: in calm air, with every sensor perfect but the
    gyro's white noise (0.01 rad/s), a fit of a thermal campaign started at the truth stays there, since the noise is
    white and the model is the one that flew. Compared with the smoothed rate it did not (session 33; the same
    campaign, six drops of campaign 9107 with a +3.5 m/s column: k_CD0 1.208, w 3.47; two more campaigns 1.224 and
    1.232, w 3.42 and 3.39; with the logged rate 1.198-1.200, w 3.50-3.51)."""
    from chute_env.sysid.fit import Structure, Term

    column = EFFECTS["vertical_air"]
    truth = column.values({"w_peak_mps": 3.5, "radius_m": 1050.0, "x_m": 0.0, "y_m": 0.0})
    start = Structure([Term(AERO, AERO.values({}), ("k_cd0", "k_cda", "k_cm")),
                       Term(column, dict(truth), tuple(truth))])
    found = _calm_campaign_fit_from_the_truth(tmp_path / "c", 91070, start, errors=("rate_std_radps",),
                                              effects=((column, truth),))
    assert abs(found.terms[0].values["k_cd0"] - 1.2) < 0.006
    assert abs(found.terms[1].values["w_peak_mps"] - 3.5) < 0.02


def test_a_fit_from_the_truth_stays_there_with_a_noisy_high_rate_sonde_in_calm_air(tmp_path):
    """The same consistency with every sensor perfect but the sonde, at its default error (0.7 m/s, independent at
    each level, and a 0.5 m/s bias) on levels every 20 m: the replay flies in the smoothed profile
    (chute_env.sysid.sounding), so the fit of an effect-free campaign started at the truth stays near it. With the
    levels interpolated as written the level-to-level noise was shear that swung the replays, and the fit lowered
    the pitch stiffness to remove the swing (session 34, campaigns 93400, 93410, 93420: k_CDalpha 0.75-0.78, k_Cm
    0.10-0.16; smoothed 1.249-1.270 and 0.597-0.612; truth 1.25, 0.6)."""
    from chute_env.sysid.fit import Structure, Term

    start = Structure([Term(AERO, AERO.values({}), ("k_cd0", "k_cda", "k_cm"))])
    found = _calm_campaign_fit_from_the_truth(tmp_path / "c", 93400, start,
                                              errors=("sonde_std_mps", "sonde_bias_std_mps")).terms[0].values
    assert abs(found["k_cda"] - 1.25) < 0.05 and abs(found["k_cm"] - 0.6) < 0.03, found


def test_a_fit_from_the_truth_stays_there_with_a_biased_attitude_sensor_in_calm_air(tmp_path):
    """The same consistency with every sensor perfect but the attitude's bias (0.005 rad per axis, constant along a
    drop, as an AHRS's with its mounting error): a constant tilt offset adds to the measured tilt envelope, and the
    fit moved the pitch stiffness to match it. The roll and pitch offset from the replay is profiled out of the
    measured attitude (chute_env.sysid.residuals.attitude_offset). Before (session 35, campaign 93800, and dev
    campaigns 9240, 9250, 9260 with 100 m sonde levels): k_Cm 0.588, and 0.622, 0.630, 0.631; profiled 0.601, and
    0.598, 0.598, 0.597 (standard error 0.001; truth 0.6)."""
    from chute_env.sysid.fit import Structure, Term

    start = Structure([Term(AERO, AERO.values({}), ("k_cd0", "k_cda", "k_cm"))])
    found = _calm_campaign_fit_from_the_truth(tmp_path / "c", 93800, start,
                                              errors=("attitude_bias_std_rad",)).terms[0].values
    assert abs(found["k_cm"] - 0.6) < 0.005 and abs(found["k_cda"] - 1.25) < 0.02, found


def test_a_fit_from_the_truth_stays_there_with_a_noisy_gps_altitude_in_calm_air(tmp_path):
    """The same consistency with every sensor perfect but the GPS altitude's white noise (3 m): the replay starts at
    the altitude spline's first value, in error by up to 2 m, and that error is profiled out of the z channel as a
    constant offset per drop (chute_env.sysid.residuals.altitude_offset). Taken as known, it pulled the fit
    (session 35, effect-free campaigns 93500, 93510, 93520: k_CD0 1.2017, 1.2011, 1.2017 and k_CDalpha 1.244,
    1.285, 1.235; profiled 1.2001, 1.2001, 1.2000 and 1.257, 1.256, 1.255; truth 1.2, 1.25)."""
    from chute_env.sysid.fit import Structure, Term

    start = Structure([Term(AERO, AERO.values({}), ("k_cd0", "k_cda", "k_cm"))])
    found = _calm_campaign_fit_from_the_truth(tmp_path / "c", 93510, start,
                                              errors=("gps_vertical_std_m",)).terms[0].values
    assert abs(found["k_cd0"] - 1.2) < 0.0006 and abs(found["k_cda"] - 1.25) < 0.02, found


def test_replay_of_a_clean_drop_reproduces_it(tmp_path):
    """No turbulence, perfect sensors and sonde: the replay from the logged state with the true parameters must
    follow the drop (initial state, payload offset, command timing and riser model all consistent)."""
    sc = load_scenario("sysid", {"turbulence": {"severity": "none"}})
    perfect = SensorConfig(gps_horizontal_std_m=0, gps_vertical_std_m=0, gps_velocity_std_mps=0, attitude_std_rad=0,
                           attitude_bias_std_rad=0, rate_std_radps=0, rate_bias_std_radps=0, imu_time_offset_s=0,
                           riser_length_std=0, sonde_std_mps=0, sonde_bias_std_mps=0, sonde_spacing_m=20)
    write_synthetic_drop(tmp_path / "d", sc, make_controller("excite"), "excite", 5, sensors=perfect)
    f = load_flight(tmp_path / "d")
    o = replay([f], [(0, ((AERO, AERO.values({})),))])[0]
    n = o.n_flying
    assert n >= len(f.t) - 6  # lands within 3 s of the measured touchdown
    assert np.sqrt(np.mean((o.pos_u[:n] - f.pos_u[:n]) ** 2)) < 3.0
    assert np.degrees(np.sqrt(np.mean((o.euler[:n, 2] - f.euler[:n, 2]) ** 2))) < 1.0
    assert np.sqrt(np.mean((o.lbar[:n] - f.lbar[:n]) ** 2)) < 0.02


def test_the_residuals_are_continuous_where_the_replay_lands(one_drop):
    """At a k_CD0 that moves the replay's touchdown across a grid time (bisected to 5e-8), the normalized residuals
    either side agree within 1e-3 and the cost within the slope of its smooth part: no sample appears or vanishes
    (with the contact state frozen and the later samples dropped, the touchdown sample's rate, tilt and riser
    residuals appeared whole there, a jump of 3.3 in one residual and 20 in the cost)."""
    f = load_flight(one_drop)
    basis = wind_basis(f)

    def at(ks):
        outs = replay([f], [(0, ((AERO, AERO.values({"k_cd0": k})),)) for k in ks])
        return outs, [np.concatenate(normalized_parts(channels(f, o, basis))) for o in outs]

    lo, hi = 0.9, 0.95  # below the truth (1.2): the replay descends faster and lands before the drop did
    for _ in range(4):
        ks = np.linspace(lo, hi, 33)
        n = [o.n_flying for o in at(ks)[0]]
        j = next(i for i in range(32) if n[i] != n[i + 1])
        lo, hi = ks[j], ks[j + 1]
    outs, (v0, v1) = at([lo, hi])
    assert outs[1].n_flying == outs[0].n_flying + 1 < len(f.t) and math.isfinite(outs[0].t_touchdown_s)
    assert np.abs(v1 - v0).max() < 1e-3
    assert abs(v1 @ v1 - v0 @ v0) < 1.0


def test_a_replay_that_lands_early_is_carried_on_at_its_touchdown_velocity():
    """From the touchdown sample on (contact at 0.95 s, frozen there), the position moves on at the touchdown velocity;
    a replay that never landed on the grid keeps its positions."""
    pos = np.array([[0.0, 0.0, 10.0], [1.0, 0.0, 5.0], [2.0, 0.0, 0.5], [2.0, 0.0, 0.5]])
    vel = np.array([[2.0, 0.0, -10.0]] * 4)
    z = np.zeros((4, 3))
    out = ReplayOutput(pos, vel, z, z, np.zeros((4, 4)), n_flying=3, t_touchdown_s=0.95)
    carried = out.position_carried_on(np.array([0.0, 0.5, 1.0, 1.5]))
    np.testing.assert_allclose(carried[:2], pos[:2])
    np.testing.assert_allclose(carried[2:], [[2.1, 0.0, 0.0], [3.1, 0.0, -5.0]], atol=1e-12)
    assert ReplayOutput(pos, vel, z, z, np.zeros((4, 4)), n_flying=4).position_carried_on(np.arange(4.0)) is pos


@pytest.mark.parametrize("offset", [0.12, -0.4, 0.0])
def test_imu_clock_offset_is_recovered(tmp_path, offset):
    """On each of nine excited drops (seeds 1-9) the IMU clock offset comes back within 0.08 s, applied only where it
    is more than 3 standard errors from zero, and so on most of them (the larger offset on all). The stated error
    holds: over these 18 estimates the errors' RMS is 1.25 of it (1.5 before the drop's systematic floor), the
    largest 2.9. Judged as one campaign, the nine agree, and their mean, within 0.03 s of the truth, aligns every
    drop; with no offset it is not applied anywhere."""
    estimates = []
    for seed in range(1, 10):
        write_synthetic_drop(tmp_path / f"d{seed}", SCENARIO, make_controller("excite"), "excite", seed,
                             sensors=SensorConfig(imu_time_offset_s=offset))
        f = load_flight(tmp_path / f"d{seed}")
        o = replay([f], [(0, ((AERO, AERO.values({})),))])[0]
        est = estimate_imu_offset(f, o)
        assert est.corr > 0.85 and est.se_s > 0.0
        assert est.value_s == pytest.approx(offset, abs=0.08)
        assert est.applied == (abs(est.value_s) > 3.0 * est.se_s)
        estimates.append(est)
    applied = sum(e.applied for e in estimates)
    if offset:
        assert applied >= (8 if offset == -0.4 else 6)  # measured: 9 and 6 of 9
    pooled, campaign = campaign_imu_offset(estimates)
    assert campaign["drops"] == 9 and campaign["chi2_p"] >= HOMOGENEITY_P
    assert campaign["value_s"] == pytest.approx(offset, abs=0.03)
    assert campaign["applied"] == bool(offset)
    for own, got in zip(estimates, pooled, strict=True):
        if own.applied or not offset:
            assert got == own
        else:
            assert got.applied and got.pooled_from == 9 and got.value_s == campaign["value_s"]
            assert f"its own {own.value_s:+.3f}" in got.reason


def test_a_campaign_imu_clock_is_applied_where_the_drops_agree_unless_a_drop_contradicts_it():
    """The pooling rule on stated estimates: a drop's own significant estimate is kept; an insignificant one, one
    whose alignment is too weak to be pooled and one with none take the campaign's mean, unless its own
    contradicts it; drops that disagree (two clocks, not one) pool nothing; the mean's error never falls below the
    systematic floor."""
    own = TimeShift(0.125, 0.01, 0.99, True)
    weak = TimeShift(0.10, 0.06, 0.95, False, "not significant")
    poor = TimeShift(0.12, 0.02, 0.80, False, "alignment correlation 0.80 < 0.85")
    none = TimeShift(0.0, math.inf, 0.0, False, "no riser activity")
    out, camp = campaign_imu_offset([own, weak, poor, none, own])
    assert camp["drops"] == 3 and camp["applied"]
    assert camp["se_s"] >= SYSTEMATIC_S and camp["value_s"] == pytest.approx(0.1247, abs=1e-4)
    assert out[0] is own and out[4] is own
    for got in out[1:4]:
        assert got.applied and got.value_s == camp["value_s"] and got.pooled_from == 3
    assert out[3].reason.startswith("none of its own (no riser activity)")
    odd = TimeShift(-0.1, 0.02, 0.80, False, "alignment correlation 0.80 < 0.85")  # contradicts: its own stands
    assert campaign_imu_offset([own, weak, odd])[0][2] is odd
    # two clocks: a significant +0.125 and a significant -0.2 cannot be one offset
    out, camp = campaign_imu_offset([own, TimeShift(-0.2, 0.01, 0.99, True), weak])
    assert camp["chi2_p"] < HOMOGENEITY_P and not camp["applied"] and not out[2].applied
    # a campaign mean inside 3 of its errors of zero is not applied
    out, camp = campaign_imu_offset([TimeShift(0.02, 0.01, 0.99, False), TimeShift(0.03, 0.02, 0.99, False)])
    assert not camp["applied"] and not any(e.applied for e in out)
    assert campaign_imu_offset([weak, none]) == ([weak, none], None)


@pytest.mark.parametrize("accelerometers", [True, False])
@pytest.mark.parametrize("latency", [0.0, 0.4])
def test_gps_latency_is_found_against_the_imu_and_applied_only_when_significant(tmp_path, latency, accelerometers):
    """The GPS velocity against what the IMU sees (its accelerometers integrated where it has them, the swing its
    rates give otherwise): a 0.4 s latency is found (within its error) and applied; none is left alone rather than
    applied as a small number. The accelerometers see the whole motion, so their alignment is much the tighter."""
    write_synthetic_drop(tmp_path / "d", SCENARIO, make_controller("excite"), "excite", 8,
                         sensors=SensorConfig(imu_time_offset_s=0.0, gps_latency_s=latency,
                                              accelerometers=accelerometers))
    f = load_flight(tmp_path / "d")
    assert f.has_accelerometers == accelerometers
    o = replay([f], [(0, ((AERO, AERO.values({})),))])[0]
    est = estimate_gps_latency(f, o)
    if accelerometers:
        assert est.reference == "accelerometers" and est.corr > 0.98 and 0.0 < est.se_s < 0.02
        assert abs(est.value_s - latency) < 0.03
    else:
        assert est.reference == "swing and replay glide" and est.corr > 0.85 and 0.0 < est.se_s < 0.15
        assert abs(est.value_s - latency) < max(0.1, 3.0 * est.se_s)
    assert est.applied == (latency > 0)
    if not est.applied:
        assert "not significant" in est.reason


def test_accelerometers_integrate_to_the_gps_velocity(tmp_path):
    """Kinematic consistency, an independent integrator: with perfect sensors the synthesized specific force,
    turned by the attitude and with gravity added back, integrates to the container's velocity (the GPS's, up to
    a constant) within centimetres a second over the descent; hanging in steady descent the accelerometers read
    about G0 upwards, (0, 0, -G0) in {b}."""
    perfect = SensorConfig(gps_horizontal_std_m=0.0, gps_vertical_std_m=0.0, gps_velocity_std_mps=0.0,
                           attitude_std_rad=0.0, attitude_bias_std_rad=0.0, rate_std_radps=0.0,
                           rate_bias_std_radps=0.0, accel_std_mps2=0.0, accel_bias_std_mps2=0.0,
                           imu_time_offset_s=0.0)
    write_synthetic_drop(tmp_path / "d", SCENARIO, make_controller("excite"), "excite", 5, sensors=perfect)
    f = load_flight(tmp_path / "d")
    err = f.inertial_velocity() - f.vel_u
    err -= err[0]
    assert np.abs(err).max() < 0.05  # m/s; the velocity itself swings by metres a second
    assert np.ptp(f.vel_u, axis=0).min() > 1.0
    tr = read_drop_log(tmp_path / "d").trajectory
    f_b = np.stack([tr[c] for c in ("ax", "ay", "az")], axis=1)
    f_b = f_b[np.isfinite(f_b).all(axis=1)]
    assert np.median(f_b[:, 2]) == pytest.approx(-9.80665, abs=0.3)
    assert np.median(np.abs(f_b[:, :2])) < 1.0


def _scale_columns(folder, factors: dict[str, float]) -> None:
    """Multiply trajectory.csv's columns by the given factors (their empty cells kept)."""
    path = folder / "trajectory.csv"
    lines = path.read_text().splitlines()
    head = lines[0].split(",")
    out = [lines[0]]
    for line in lines[1:]:
        cells = line.split(",")
        for c, k in factors.items():
            j = head.index(c)
            if cells[j]:
                cells[j] = repr(float(cells[j]) * k)
        out.append(",".join(cells))
    path.write_text("\n".join(out) + "\n")


def test_accelerometers_in_g_or_z_up_are_refused_by_name(tmp_path):
    """A log whose accelerometers are in g (1 where a descent gives 9.81 m/s^2), or in a z-up frame (+9.81 where
    {b} hangs at -9.81), is refused, naming the columns, the value and the allowed range; a log without them
    loads, with no accelerometers."""
    write_synthetic_drop(tmp_path / "d", SCENARIO, make_controller("excite"), "excite", 5)
    keep = (tmp_path / "d" / "trajectory.csv").read_text()
    _scale_columns(tmp_path / "d", {"ax": 1 / 9.80665, "ay": 1 / 9.80665, "az": 1 / 9.80665})
    with pytest.raises(FlightDataError, match=r"trajectory.csv: columns 'ax', 'ay', 'az': median specific force "
                                              r"0.99\d* m/s\^2; allowed 4.9-14.7 "):
        load_flight(tmp_path / "d")
    (tmp_path / "d" / "trajectory.csv").write_text(keep)
    _scale_columns(tmp_path / "d", {"ay": -1.0, "az": -1.0})
    with pytest.raises(FlightDataError, match=r"trajectory.csv: column 'az': median 9.\d* m/s\^2; allowed below 0"):
        load_flight(tmp_path / "d")
    lines = keep.splitlines()
    cols = [lines[0].split(",").index(c) for c in ("ax", "ay", "az")]
    (tmp_path / "d" / "trajectory.csv").write_text(
        "\n".join(",".join(c for j, c in enumerate(line.split(",")) if j not in cols) for line in lines) + "\n")
    assert not load_flight(tmp_path / "d").has_accelerometers


def test_accelerometers_that_do_not_match_the_gps_leave_the_latency_to_the_swing(tmp_path):
    """x and y swapped (an axis error the gravity check cannot see): the kinematic alignment is weak, so the GPS
    latency comes from the swing, and the reason says why; with no rates to swing by, it is not applied."""
    write_synthetic_drop(tmp_path / "d", SCENARIO, make_controller("excite"), "excite", 8,
                         sensors=SensorConfig(imu_time_offset_s=0.0, gps_latency_s=0.4))
    path = tmp_path / "d" / "trajectory.csv"
    path.write_text(path.read_text().replace("ax,ay,", "ay,ax,", 1))
    f = load_flight(tmp_path / "d")
    o = replay([f], [(0, ((AERO, AERO.values({})),))])[0]
    est = estimate_gps_latency(f, o)
    assert est.reference == "swing and replay glide" and "their axes?" in est.reason
    assert abs(est.value_s - 0.4) < max(0.1, 3.0 * est.se_s)
    # without rates there is no swing to fall back on: the weak kinematic alignment is reported, not applied
    lines = path.read_text().splitlines()
    cols = [lines[0].split(",").index(c) for c in ("p", "q", "r")]
    path.write_text("\n".join(",".join(c for j, c in enumerate(line.split(",")) if j not in cols)
                              for line in lines) + "\n")
    est = estimate_gps_latency(load_flight(tmp_path / "d"))
    assert est.reference == "accelerometers" and est.corr < 0.85 and not est.applied


@pytest.mark.parametrize("bias_std", [0.002, 0.0])
def test_gyro_biases_are_found_against_the_attitude_and_significant_only_where_they_are(tmp_path, bias_std):
    """Kinematic consistency of the IMU's rates with its own attitude: each gyro's bias (synth-drop's draw, std 2e-3
    rad/s) comes back within 4 of its stated errors and 1e-3 rad/s, significant by the rule, and always where it
    is 5 errors from zero; with unbiased gyros none is significant."""
    write_synthetic_drop(tmp_path / "d", SCENARIO, make_controller("excite"), "excite", 11,
                         sensors=SensorConfig(rate_bias_std_radps=bias_std))
    f = load_flight(tmp_path / "d")
    truth = json.loads((tmp_path / "d" / "truth.json").read_text())["rate_bias_radps"]
    est = estimate_gyro_bias(f)
    assert [b.axis for b in est] == ["p", "q", "r"]
    for b, t in zip(est, truth, strict=True):
        assert abs(b.value_radps - t) < min(4.0 * b.se_radps, 1e-3) and b.se_radps >= 2e-4
        assert b.significant == (abs(b.value_radps) > 3.0 * b.se_radps)
        if abs(t) > 5.0 * b.se_radps:  # a bias this clear is never missed
            assert b.significant
    assert any(b.significant for b in est) == bool(bias_std)


def test_the_report_tables_the_sensor_checks_per_drop():
    """report.md's sensor table: each drop's clocks as value +- error and removed or left (the campaign's where it
    came from the campaign), the GPS latency's reference, the gyro biases with the significant ones starred."""
    from chute_env.sysid.report import sensor_lines

    imu = TimeShift(0.118, 0.016, 0.95, True, "its own ...", pooled_from=4).to_json()
    gps = TimeShift(0.402, 0.02, 0.999, True, reference="accelerometers").to_json()
    none = TimeShift(0.0, math.inf, 0.0, False, "no riser activity").to_json()
    rep = {"time_shifts": {"drop_00": {"imu_clock": none, "gps_latency": gps},
                           "drop_01": {"imu_clock": imu, "gps_latency": gps}},
           "gyro_bias": {"drop_00": [{"axis": a, "value_radps": v, "se_radps": 2e-4, "significant": abs(v) > 6e-4,
                                      "reason": ""} for a, v in zip("pqr", (2e-3, 1e-4, -3e-3), strict=True)]}}
    lines = sensor_lines(rep)
    assert lines[2] == ("| drop_00 | not estimated | +0.402 +- 0.020 s, removed (accelerometers) | "
                        "+2.0e-03*, +1.0e-04, -3.0e-03* |")
    assert lines[3] == ("| drop_01 | +0.118 +- 0.016 s, removed, the campaign's (4 drops) | "
                        "+0.402 +- 0.020 s, removed (accelerometers) | - |")


def test_a_gps_latency_is_judged_against_the_telemetry_clock():
    """The alignment measures the GPS behind the IMU; judged against the telemetry, the IMU clock's error is added:
    an applied IMU offset's standard error, an unapplied one's distance from zero with its error, and with no IMU
    estimate at all the latency is reported, not applied."""
    gps = TimeShift(0.05, 0.006, 0.999, True, reference="accelerometers")
    imu_applied = TimeShift(0.12, 0.02, 0.95, True)
    got = gps_against_telemetry(gps, imu_applied)
    assert got.se_s == pytest.approx(math.hypot(0.006, 0.02)) and not got.applied  # 0.05 < 3 x 0.021
    assert got.alignment_se_s == 0.006 and got.reference == "accelerometers"
    assert gps_against_telemetry(replace(gps, value_s=0.4), imu_applied).applied
    left = TimeShift(0.03, 0.02, 0.95, False, "not significant")
    assert gps_against_telemetry(gps, left).se_s == pytest.approx(math.sqrt(0.006**2 + 0.03**2 + 0.02**2))
    none = TimeShift(0.0, math.inf, 0.0, False, "no riser activity")
    got = gps_against_telemetry(replace(gps, value_s=0.4), none)
    assert not got.applied and "no estimate against the telemetry" in got.reason
    assert gps_against_telemetry(TimeShift(0.0, math.inf, 0.0, False, "no body rates"), imu_applied).reason == \
        "no body rates"


def test_list_effects_json_matches_the_library_and_takes_user_modules(capsys):
    assert main(["sysid", "--list-effects", "--json", "--effect-module", "examples/user_effects.py"]) == 0
    lib = json.loads(capsys.readouterr().out)
    names = [e["name"] for e in lib]
    assert set(names) >= {"breathing", "vertical_air", "pma_asymmetry", "rigging_yaw_bias", "temperature_offset",
                          "control_drag", "pendulum_instability", "sluggish_yaw"}
    assert main(["effects", "--json"]) == 0
    assert [e["name"] for e in json.loads(capsys.readouterr().out)] == names
    for e in lib:
        for p in e["params"].values():
            assert p["bounds"][0] <= p["default"] <= p["bounds"][1] and "unit" in p
        for k, v in e["null"].items():
            assert e["params"][k]["bounds"][0] <= v <= e["params"][k]["bounds"][1]


def test_every_library_effect_does_nothing_at_its_null_values(one_drop):
    """``Effect.null`` is what the significance rule tests against: at those values the replay must be the bare
    model's, sample for sample (the other parameters at their defaults)."""
    f = load_flight(one_drop)
    with_null = [name for name, e in EFFECTS.items() if e.null]
    assert {"breathing", "vertical_air", "pma_asymmetry", "rigging_yaw_bias", "temperature_offset", "control_drag",
            "pendulum_instability"} <= set(with_null)
    base = (AERO, AERO.values({}))
    outs = replay([f], [(0, (base,))] + [(0, (base, (EFFECTS[n], EFFECTS[n].values(EFFECTS[n].null))))
                                        for n in with_null])
    for name, o in zip(with_null, outs[1:], strict=True):
        np.testing.assert_allclose(o.pos_u, outs[0].pos_u, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(o.euler, outs[0].euler, atol=1e-9, err_msg=name)


def test_an_effect_whose_intervals_hold_its_null_is_not_distinguished():
    def kept(name, **params):
        return {"name": name, "params": {k: {"value": v, "ci95": ci, "fitted": fitted}
                                         for k, (v, ci, fitted) in params.items()}}
    drag_7901 = kept("control_drag", d1=(-0.041, [-0.114, 0.031], True), d2=(-0.032, [-0.069, 0.005], True))
    drag_real = kept("control_drag", d1=(-0.09, [-0.16, 0.01], True), d2=(-0.2, [-0.26, -0.14], True))
    thermal = kept("vertical_air", w_peak_mps=(1.6, [-2.7, 5.9], True), radius_m=(900.0, [300.0, 1500.0], True))
    pma_fixed = kept("pma_asymmetry", riser=(2.0, [2.0, 2.0], False), tau_factor=(1.1, [0.9, 1.3], False),
                     drive_factor=(0.9, [0.7, 1.1], False))
    assert not_distinguished([drag_7901, drag_real, thermal, pma_fixed]) == ["control_drag", "vertical_air"]
    assert not_distinguished([drag_real]) == []
    # An effect with a signature test is judged by it alone, whatever the final fit's intervals hold.
    steps = {"channels": ["vz_hp"], "params": {"d1": {"value": -0.08, "ci95": [-0.12, -0.04]},
                                               "d2": {"value": -0.01, "ci95": [-0.05, 0.03]}}}
    flat = {"channels": ["vz_hp"], "params": {"d1": {"value": 0.01, "ci95": [-0.03, 0.05]},
                                              "d2": {"value": -0.01, "ci95": [-0.05, 0.03]}}}
    assert not_distinguished([drag_7901 | {"signature_test": steps}]) == []
    assert not_distinguished([drag_real | {"signature_test": flat}]) == ["control_drag"]
    # ... and the report says which intervals decided
    from chute_env.sysid.report import effect_lines

    text = "\n".join(effect_lines({"effects": [drag_7901 | {"signature_test": steps}],
                                   "not_significant": [drag_real | {"signature_test": flat}, thermal]}))
    assert "| control_drag | d1 | -0.041 | [-0.114, 0.031] |" in text
    assert "control_drag is told from no effect in vz_hp alone (a test; the table holds the estimates): d1 -0.08 " \
           "[-0.12, -0.04], d2 -0.01 [-0.05, 0.03]." in text
    assert "every 95 % interval of its fit in vz_hp alone that tests it (d1 0.01 [-0.03, 0.05]" in text
    assert "vertical_air passed the held-out tests but is not claimed: its no-effect value lies inside every 95 % " \
           "interval that tests it (w_peak_mps 1.6 [-2.7, 5.9], radius_m 900 [300, 1500])." in text


@pytest.mark.parametrize("injected", [True, False])
def test_the_signature_test_sees_a_vented_drag_in_the_descent_rate_steps(tmp_path, injected):
    """signature_test on two excited drops (the declared system otherwise): with a drag of d1 = -0.1, d2 = -0.2
    both intervals hold the truth and d2's excludes 0 (d1's did not on these two drops), so the effect is told
    from none; without it, 0 is inside both and it is not. Effect-free pairs 101-120 gave |t| <= 0.85."""
    from chute_env.sysid.fit import Dataset, Structure, Term
    from chute_env.sysid.pipeline import signature_test

    drag = EFFECTS["control_drag"]
    truth = {"d1": -0.1, "d2": -0.2}
    write_campaign(tmp_path, SCENARIO, [61, 62], uncontrolled=0,
                   effects=((drag, drag.values(truth)),) if injected else ())
    flights = [load_flight(d) for d in sorted(tmp_path.glob("drop_*"))]
    declared = {k: getattr(SCENARIO.system.aero, k) for k in ("k_cd0", "k_cda", "k_cm")}
    start = Structure.base(declared).with_term(Term(drag, drag.values({"d1": -0.05, "d2": -0.05}), ("d1", "d2")))
    test = signature_test(Dataset(flights), start, "control_drag")
    assert test["channels"] == ["vz_hp"] and set(test["params"]) == {"d1", "d2"}
    for k, p in test["params"].items():
        lo, hi = p["ci95"]
        assert lo <= (truth[k] if injected else 0.0) <= hi, (k, p)
    assert not_distinguished([{"name": "control_drag", "params": {}, "signature_test": test}]) == \
        ([] if injected else ["control_drag"])
    assert signature_test(Dataset(flights), start.freeze(), "control_drag") is None  # nothing fitted: no test


def test_sysid_cli_rejects_a_folder_that_is_no_log(tmp_path, capsys):
    assert main(["sysid", str(tmp_path), "--out", str(tmp_path / "r")]) == 2
    assert "not a drop-log folder" in capsys.readouterr().err


@pytest.fixture(scope="module")
def yaw_bias_campaign(tmp_path_factory):
    folder = tmp_path_factory.mktemp("campaign_yaw")
    write_campaign(folder, SCENARIO, [700 + k for k in range(6)], effects=(parse_effect("rigging_yaw_bias:cn0=4e-4"),))
    for truth in folder.glob("*/truth.json"):  # what the pipeline must do without
        truth.unlink()
    return folder


@pytest.mark.slow  # about 2.5 minutes on the whole pipeline: the default tier stays under 10
def test_sysid_names_an_undeclared_yaw_bias_and_cuts_the_heading_error(yaw_bias_campaign, tmp_path):
    result = run_sysid([yaw_bias_campaign])
    rep = write_report(result, tmp_path / "report")
    assert [e["name"] for e in rep["effects"]] == ["rigging_yaw_bias"]
    cn0 = rep["effects"][0]["params"]["cn0"]
    assert cn0["value"] == pytest.approx(4e-4, rel=0.1)
    m = rep["metrics"]
    for block in ("fit", "heldout"):
        assert m["after"][block]["heading_rms_deg"] < 0.5 * m["before"][block]["heading_rms_deg"]
        assert set(m["after"][block]) == {"position_rms_m", "descent_rate_rms_mps", "heading_rms_deg",
                                          "touchdown_miss_m", "innovation_rms"}
    # the bias is a yaw moment: the vertical innovations, whitened by the final structure's noise, stay near 1
    assert 0.7 < m["after"]["heldout"]["innovation_rms"] < 1.5 and rep["method"] == "output-error"
    assert rep["metric_noise_model"]["vertical"]["intensity"] > 0
    on_disk = json.loads((tmp_path / "report" / "report.json").read_text())
    assert on_disk["effects"] == rep["effects"] and isinstance(on_disk["unexplained"], bool)
    for name in ("report.md", "residuals.png", "sysid.rrd"):
        assert (tmp_path / "report" / name).stat().st_size > 0
    assert "rigging_yaw_bias" in (tmp_path / "report" / "report.md").read_text()


@pytest.mark.slow  # about 1.5 minutes: the default tier stays under 10
def test_filter_error_sysid_names_the_yaw_bias_and_writes_the_wind_it_met(yaw_bias_campaign, tmp_path, capsys):
    """`--method filter-error` on three drops of the campaign: the bias named from the yaw channel, k_CD0 of the
    effect-free drag within 2.5 % (two fitting drops: no jackknife, and the asymptotic interval missed the truth
    by 0.002 here), the noise model reported (the vertical gust intensity near the scenario's 0.3), held-out
    innovations near unit RMS, and the smoothed wind of every drop written."""
    logs = [str(yaw_bias_campaign / f"drop_0{k}") for k in (0, 2, 3)]
    out = tmp_path / "fe"
    assert main(["sysid", *logs, "--out", str(out), "--method", "filter-error", "--no-rrd", "--no-plots",
                 "--quiet"]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["method"] == "filter-error"
    assert [e["name"] for e in rep["effects"]] == ["rigging_yaw_bias"]
    assert rep["effects"][0]["params"]["cn0"]["value"] == pytest.approx(4e-4, rel=0.15)
    assert rep["factors"]["k_cd0"]["value"] == pytest.approx(SCENARIO.system.aero.k_cd0, rel=0.025)
    assert 0.1 < rep["noise_model"]["vertical"]["intensity"] < 0.9
    assert 0.7 < rep["metrics"]["after"]["heldout"]["innovation_rms"] < 1.5
    for k in (0, 2, 3):
        text = (out / "wind_estimate" / f"drop_0{k}.csv").read_text().splitlines()
        assert text[0] == "t,z,wx,wy,w_up,sd_wx,sd_wy,sd_w_up" and len(text) > 200
    with pytest.raises(SystemExit) as exc:
        main(["sysid", *logs, "--out", str(tmp_path / "x"), "--method", "kalman"])
    assert exc.value.code == 2 and "invalid choice: 'kalman'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@pytest.mark.slow  # about 2 minutes: a whole six-drop campaign
def test_sysid_claims_nothing_without_an_effect(tmp_path):
    write_campaign(tmp_path, SCENARIO, [800 + k for k in range(6)])
    rep = run_sysid([tmp_path])
    assert rep["effects"] == []
    assert rep["unexplained"] is False
    assert set(EFFECTS) >= {c["name"] for c in rep["attribution"][0]}
    assert "temperature_offset" not in {c["name"] for c in rep["attribution"][0]}
    assert rep["temperature"]["identifiable"] is False and "not identifiable" in rep["temperature"]["note"]
    assert {d["source"] for d in rep["temperature"]["per_drop"].values()} == {"declared"}


def test_single_drop_is_split_in_time_and_the_bias_found(yaw_bias_campaign):
    rep = run_sysid([yaw_bias_campaign / "drop_03"])
    assert rep["drops"]["heldout_by_time"] and rep["drops"]["heldout"][0].startswith("drop_03_t")
    assert [e["name"] for e in rep["effects"]] == ["rigging_yaw_bias"]
    # one drop in the path-crossed turbulence: 3.26e-4, its interval [3.13, 3.39]e-4 too narrow (issue 16)
    assert rep["effects"][0]["params"]["cn0"]["value"] == pytest.approx(4e-4, rel=0.25)
    m = rep["metrics"]
    assert m["after"]["heldout"]["heading_rms_deg"] < 0.5 * m["before"]["heldout"]["heading_rms_deg"]


@pytest.mark.slow  # about 45 s: the pipeline twice, and two spawned workers
def test_sysid_on_worker_processes_gives_the_serial_report(yaw_bias_campaign):
    """The drops read and the candidates fitted on two worker processes (a user module's effect among them, which
    a spawned worker knows only after importing the module): the report equals the serial one, value for value."""
    from chute_env.executor import make_executor
    from chute_env.sysid.report import public

    kw = dict(effect_modules=["examples/user_effects.py"], candidates=["rigging_yaw_bias", "sluggish_yaw"])
    logs = [yaw_bias_campaign / "drop_03", yaw_bias_campaign / "drop_04"]
    serial = public(run_sysid(logs, **kw))
    with make_executor("processes", workers=2) as ex:
        parallel = public(run_sysid(logs, executor=ex, **kw))
    assert {c["name"] for c in serial["attribution"][0]} == {"rigging_yaw_bias", "sluggish_yaw"}
    assert json.dumps(parallel, sort_keys=True) == json.dumps(serial, sort_keys=True)


def test_sysid_rejects_unknown_candidates(one_drop, capsys):
    assert main(["sysid", str(one_drop), "--out", "unused", "--candidates", "breathing,wobble"]) == 2
    assert "unknown candidate effect(s) ['wobble']" in capsys.readouterr().err


def test_the_sondes_temperature_interval_holds_the_truth_95_percent_of_the_time():
    """The reported interval of a sounding's temperature offset (16 levels with 0.5 K noise, as synth-drop writes
    for the sysid scenario's 100 m spacing) holds the truth in 95 % of 4,000 soundings; +-1.96 standard errors,
    the interval before session 15, holds it in about 93 %, below 0.94."""
    from chute_env.atmosphere import isa_temperature_pressure, measured_temperature_offset
    from chute_env.sysid.pipeline import mean_interval

    rng = np.random.default_rng(3)
    z = np.arange(150.0, 1750.0, 100.0)
    t_isa = np.array([isa_temperature_pressure(h)[0] for h in z])
    held = held_196 = 0
    for _ in range(4000):
        mean, se, n = measured_temperature_offset(z, t_isa + 12.0 + rng.normal(0.0, 0.5, z.size))
        lo, hi = mean_interval(mean, se, n)
        held += lo <= 12.0 <= hi
        held_196 += abs(mean - 12.0) <= 1.96 * se
    assert n == 16 and 0.94 <= held / 4000 <= 0.96
    assert held_196 / 4000 < 0.94


def test_the_sondes_temperature_gives_the_offset_and_without_it_none_is_claimed(one_drop, tmp_path):
    """A sonde that measures temperature (synth-drop sonde_temperature) gives the day's offset, a hidden +12 K, to
    within its error, and the loader uses it instead of the declared one; the pipeline never fits the offset
    (it is the k_CD0 direction), and says so."""
    from chute_env.sysid.candidates import NOT_FITTED, library_candidates

    hot = (EFFECTS["temperature_offset"], {"delta_t_k": 12.0})
    write_synthetic_drop(tmp_path / "d", SCENARIO, make_controller("none"), "none", 31, effects=[hot],
                         sensors=SensorConfig(sonde_temperature=True))
    truth = json.loads((tmp_path / "d" / "truth.json").read_text())["temperature_offset_k"]
    assert "temperature_k" in read_drop_log(tmp_path / "d").wind
    f = load_flight(tmp_path / "d")
    assert f.temperature_source == "sonde" and 0.0 < f.temperature_offset_se_k < 0.3
    assert abs(f.temperature_offset_k - truth) < 3.0 * f.temperature_offset_se_k
    assert any("the sonde measures ISA" in n for n in f.notes)
    plain = load_flight(one_drop)
    assert plain.temperature_source == "declared" and plain.temperature_offset_se_k is None
    assert "temperature_offset" in NOT_FITTED
    names = {c.effect.name for c in library_candidates([plain], [], [], names=["temperature_offset"])}
    assert names == set()


def test_an_effect_can_act_on_the_sensors(tmp_path):
    """Effect.modify_sensors: the user example's GPS velocity scale changes what synth-drop logs (the velocities
    1.1 x the truth), not the flight; truth.json records the sensors as flown, meta.json the declared data sheet."""
    from chute_env.effects import load_effect_module
    from chute_env.sysid.candidates import library_candidates

    before = dict(EFFECTS)
    try:
        load_effect_module("examples/user_effects.py")
        eff = EFFECTS["gps_velocity_scale"]
        # a replay cannot see a sensor-only effect: it is never a candidate
        assert not library_candidates([], [], [], names=["gps_velocity_scale"])
    finally:
        EFFECTS.clear()
        EFFECTS.update(before)
    quiet = SensorConfig(gps_velocity_std_mps=0.0, gps_latency_s=0.0)
    write_synthetic_drop(tmp_path / "d", SCENARIO, make_controller("none"), "none", 41,
                         effects=[(eff, eff.values({"scale": 1.1}))], sensors=quiet)
    write_synthetic_drop(tmp_path / "ref", SCENARIO, make_controller("none"), "none", 41, sensors=quiet)
    a, b = read_drop_log(tmp_path / "d"), read_drop_log(tmp_path / "ref")
    ok = np.isfinite(a.trajectory["vz"])
    np.testing.assert_allclose(a.trajectory["vz"][ok], 1.1 * b.trajectory["vz"][ok], rtol=1e-6, atol=1e-6)  # CSV digits
    np.testing.assert_array_equal(a.trajectory["z"][ok], b.trajectory["z"][ok])  # the same flight, the same noise
    truth = json.loads((tmp_path / "d" / "truth.json").read_text())
    assert truth["sensors"]["gps_velocity_scale"] == pytest.approx(1.1)
    assert a.meta["sensors"]["gps_velocity_scale"] == 1.0
    with pytest.raises(ValueError, match="gps_velocity_scale"):
        eff.modify_sensors(SensorConfig(gps_velocity_scale=1.4), {"scale": 1.2})


def test_power_sizes_scale_from_no_effect_to_full_and_the_detectable_size_is_the_lowest_that_holds():
    """eval.sysid_power: size 0 is the effect's null, 1 its full size, 2 twice as far (clipped to the bounds); the
    detectable size is the smallest from which every larger size tried is named often enough."""
    from chute_env.eval.sysid_power import FULL, NULL, markdown, sized_values, summarize

    for name in FULL:
        assert EFFECTS[name].values(NULL[name] | {k: v for k, v in FULL[name].items() if k not in NULL[name]}) \
            == sized_values(name, 0.0)
        assert sized_values(name, 1.0) == EFFECTS[name].values(FULL[name])
    assert sized_values("rigging_yaw_bias", 2.0)["cn0"] == pytest.approx(6e-4)
    assert sized_values("breathing", 10.0)["amplitude"] == EFFECTS["breathing"].params["amplitude"].bounds[1]
    with pytest.raises(ValueError, match="'wobble' has no full size"):
        sized_values("wobble", 1.0)
    with pytest.raises(ValueError, match="size -1.0"):
        sized_values("breathing", -1.0)
    rows = [{"case": "breathing", "size": s, "named": n, "claimed": []}
            for s, named in ((0.25, [1, 0, 0]), (0.5, [1, 1, 1]), (1.0, [1, 1, 0]), (2.0, [1, 1, 1])) for n in named]
    assert summarize(rows, 0.6)["breathing"]["detectable_size"] == 0.5
    assert summarize(rows, 0.9)["breathing"]["detectable_size"] == 2.0
    assert summarize(rows[:3], 0.9)["breathing"]["detectable_size"] is None
    # several drop counts: a detectable size per design, and the fewest drops that detect a given size
    rows = [{"case": "breathing", "size": s, "named": n, "claimed": [], "drops": d}
            for d, per in ((3, {0.5: [0, 0, 1], 1.0: [1, 1, 1]}), (6, {0.5: [1, 1, 1], 1.0: [1, 1, 1]}))
            for s, named in per.items() for n in named]
    summary = summarize(rows, 0.8, detect=0.5)["breathing"]
    assert [(d["drops"], d["detectable_size"]) for d in summary["designs"]] == [(3, 1.0), (6, 0.5)]
    assert summary["recommended_drops"] == 6
    assert summarize(rows, 0.8, detect=1.0)["breathing"]["recommended_drops"] == 3
    assert summarize(rows, 0.8, detect=0.25)["breathing"]["recommended_drops"] is None
    assert "breathing at size 0.5: fly 6 drops" in markdown(summarize(rows, 0.8, detect=0.5), 0.8, 0.5)
    # what else was claimed, and how often the truth fell inside the intervals
    rows = [{"case": "breathing", "size": 0.0, "named": True, "claimed": ["breathing"]},
            {"case": "breathing", "size": 1.0, "named": True, "claimed": ["breathing", "vertical_air"],
             "params": [{"inside": True}, {"inside": False}]},
            {"case": "breathing", "size": 1.0, "named": True, "claimed": ["breathing"], "params": [{"inside": True}]}]
    sizes = summarize(rows, 0.8)["breathing"]["sizes"]
    assert [(p["other_claims"], p["params_inside"]) for p in sizes] == [(1, [0, 0]), (1, [2, 3])]
    assert "| breathing | 6 | 1 | amplitude=0.1, frequency_hz=0.19, phase_rad=0 | 2/2 | 1 | 2/3 |" in markdown(
        summarize(rows, 0.8), 0.8)


def test_the_study_refuses_an_unknown_case_or_design_in_one_line_and_writes_nothing(tmp_path, capsys):
    """eval.sysid_study: a case it cannot fly, or a campaign design outside 2-10 drops, is a usage error naming the
    value and what is allowed, before any campaign runs or any folder is made."""
    from chute_env.eval.sysid_study import check_case, main

    for case in ("none", "rigging_yaw_bias+breathing", "user:sluggish_yaw"):  # the study's own cases pass
        check_case(case)
    out = tmp_path / "study"
    for argv, said in ((["--cases", "none,wobble"], "unknown effect 'wobble'; allowed none, user:NAME"),
                       (["--cases", "breathing+wobble"], "'breathing+wobble': unknown effect 'wobble'"),
                       (["--cases", "user:breathing"], "no user effect 'breathing'"),
                       (["--drops", "11"], "--drops 11 with --uncontrolled 2: allowed 2-10 drops"),
                       (["--drops", "4", "--uncontrolled", "4"], "--drops 4 with --uncontrolled 4"),
                       (["--seeds", "0"], "argument --seeds: 0: must be >= 1"),
                       (["--turbulence", "nan"], "argument --turbulence: nan: must be in [0.0, 5.0]")):
        with pytest.raises(SystemExit) as exc:
            main([*argv, "--out", str(out)])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and said in err and err.count("\n") == 1, err
        assert not out.exists()


def test_the_split_holds_out_drops_of_each_input_kind(monkeypatch):
    """An effect may show under one input only (an unstable canopy's trim swing, in uncontrolled drops), so each
    kind flown twice or more is judged on held-out drops of its own: every third of a kind, else its last."""
    from types import SimpleNamespace

    from chute_env.sysid import fit as fitmod
    from chute_env.sysid.pipeline import split

    monkeypatch.setattr(fitmod, "wind_basis", lambda f: None)

    def held(kinds):
        flights = [SimpleNamespace(name=f"drop_{k:02d}", controlled=c == "x") for k, c in enumerate(kinds)]
        return split(flights).heldout_names

    assert held("uuxxxx") == ["drop_01", "drop_04"]  # the study's design: one of each kind, not two excited
    assert held("uxxxxxx") == ["drop_03", "drop_06"]  # a single uncontrolled drop stays in the fit
    assert held("uuuxxx") == ["drop_02", "drop_05"]
    assert held("ux") == ["drop_01"] and held("uu") == ["drop_01"]


def test_a_channel_or_drop_made_significantly_worse_vetoes_a_claim():
    """The variance-ratio test on held-out costs: a tenfold rise of a channel on 100 effective samples is
    significant, a 40 % rise on 10 is not; a drop is tested at its Welch-Satterthwaite count. A significant rise
    makes an otherwise sufficient candidate no claim, and so does an effect that makes worse a drop it acts on, or
    whose held-out gain is mostly the other parameters' refit; a drop it does not act on (a control effect, an
    uncontrolled drop) neither counts for nor against it."""
    from chute_env.sysid.pipeline import WORSE_P, claimable, worse_p

    def costs(r, x, tilt, drops):
        return {"r": r, "x": x, "tilt": tilt, "_n_eff": {"r": 100.0, "x": 10.0, "tilt": 5.0},
                "_per_drop": drops, "_per_drop_n_eff": [400.0, 400.0], "_names": ["drop_01", "drop_04"]}

    ref = costs(1.0, 1.0, 1.0, [1.0, 1.0])
    assert worse_p(costs(0.5, 1.0, 0.1, [0.9, 0.9]), ref) == (1.0, None)
    p, where = worse_p(costs(10.0, 1.4, 0.1, [0.9, 0.9]), ref)
    assert where == "r" and p < 1e-6
    p, where = worse_p(costs(1.0, 1.4, 0.1, [0.9, 0.9]), ref)
    assert where == "x" and 0.1 < p < 0.5
    p, where = worse_p(costs(1.0, 1.0, 0.1, [1.5, 0.9]), ref)
    assert where == "drop_01" and p < 1e-4
    good = {"err_channel_max": 0.9, "err_heldout": 0.4, "err_direct_by_drop": [0.2, 0.4], "f_p": 1e-9,
            "worse_p": 0.3, "direct_share": 1.1}
    assert claimable(good) and not claimable(good | {"worse_p": WORSE_P / 2})
    assert claimable(good | {"err_direct_by_drop": [0.0, 0.4]})
    assert not claimable(good | {"err_direct_by_drop": [-0.01, 0.4]})
    assert not claimable(good | {"err_direct_by_drop": [0.0, 0.0]})
    assert not claimable(good | {"direct_share": 0.2})  # the gain is the refit's, not the effect's
    small = good | {"err_channel_max": 0.2, "err_heldout": -0.01}  # under the fixed thresholds ...
    assert not claimable(small) and not claimable(small | {"gain_p": 0.01})
    assert claimable(small | {"gain_p": 1e-4})  # ... but significant in one channel's whitened power


def test_an_effects_own_gain_is_measured_in_its_signature_channels():
    """direct_channels: the effect's signature where the held-out costs have it, else every channel (the filter-error
    method leaves vz_hp out of its cost; an effect without a signature); _drop_sums adds a drop's channels."""
    from chute_env.sysid.pipeline import _drop_sums, direct_channels

    ho = {"z": 500.0, "vz_hp": 200.0, "r": 70.0, "_per_drop": [770.0],
          "_per_drop_channels": [{"z": 500.0, "vz_hp": 200.0, "r": 70.0}]}
    assert direct_channels(EFFECTS["control_drag"], ho) == ["vz_hp"]
    assert direct_channels(EFFECTS["pendulum_instability"], ho) == ["z", "vz_hp", "r"]
    no_hp = {"nu_z": 1.0, "r": 2.0, "_per_drop_channels": [{"nu_z": 1.0, "r": 2.0}]}
    assert direct_channels(EFFECTS["control_drag"], no_hp) == ["nu_z", "r"]
    assert _drop_sums(ho, ["vz_hp"]) == [200.0] and _drop_sums(ho, ["z", "r"]) == [570.0]


def test_a_drag_factor_far_from_the_declared_one_is_reported_as_remaining():
    """k_CD0 more than 25 % off the declared value is a finding in itself (what a broad column reads as), with its
    direction; within that, nothing is said."""
    from chute_env.sysid.pipeline import K_CD0_FAR, drag_far_from_declared

    assert drag_far_from_declared(1.2 * (1 + 0.9 * K_CD0_FAR), 1.2) is None
    assert drag_far_from_declared(1.2 * (1 - 0.9 * K_CD0_FAR), 1.2) is None
    low = drag_far_from_declared(0.66, 1.2)
    assert low.startswith("k_CD0 0.66 is 45% below the declared 1.20") and "vertical air" in low
    assert "above" in drag_far_from_declared(1.96, 1.2)


def test_held_out_costs_are_compared_on_the_reference_samples():
    """A replay that flies longer (its rate and riser channels live to a later touchdown) sums more samples:
    at the same mean square it is no worse, and the veto must not see a rise; a larger mean square still is one."""
    from chute_env.sysid.pipeline import on_reference_samples, worse_p

    def costs(l1, n_l1, x=100.0):
        per = [{"x": x, "l1": l1}]
        return {"x": x, "l1": l1, "_per_drop": [x + l1], "_per_drop_channels": per,
                "_n_live": [{"x": 500, "l1": n_l1}], "_n_eff": {"x": 20.0, "l1": 250.0},
                "_per_drop_n_eff": [200.0], "_names": ["drop_01"]}

    ref = costs(40.0, 400)
    longer = costs(50.0, 500)  # 25 % more samples, the same mean square
    assert worse_p(longer, ref)[1] == "l1"  # the sums as they are: a rise
    seen = on_reference_samples(longer, ref)
    assert seen["l1"] == pytest.approx(40.0) and seen["_per_drop"] == [pytest.approx(140.0)]
    assert worse_p(seen, ref) == (1.0, None)
    worse = on_reference_samples(costs(75.0, 500), ref)  # 50 % more per sample
    assert worse["l1"] == pytest.approx(60.0) and worse_p(worse, ref)[1] == "l1"
    assert on_reference_samples({"x": 1.0}, ref) == {"x": 1.0}  # constructed costs without counts


def test_a_phase_is_fitted_across_its_seam_and_its_interval_is_an_arc(monkeypatch):
    """A breathing phase whose truth is -3.10 rad, started at +3.0 rad: the search crosses +-pi (the bounds alone
    pinned it at pi) and returns the truth wrapped into [-pi, pi); its interval is an arc about the value, not
    clipped at pi; a jackknife whose refits fall on both sides of the seam gives the spread of the angles, not of
    the numbers (about 6 rad)."""
    from chute_env.sysid import fit as fitmod

    monkeypatch.setattr(fitmod, "wind_basis", lambda f: None)
    eff, truth = EFFECTS["breathing"], -3.10

    class PhaseOnly(fitmod.Dataset):
        def vectors(self, structures):
            phases = [s.terms[1].values["phase_rad"] for s in structures]
            return [np.tile([np.sin(p) - np.sin(truth), np.cos(p) - np.cos(truth)], 50) for p in phases]

        def n_eff(self, v):
            return float(len(v))

    s = fitmod.Structure.base(free=()).with_term(fitmod.Term(eff, eff.values({"phase_rad": 3.0}), ("phase_rad",)))
    assert fitmod.fit(PhaseOnly([object()] * 3), s).structure.theta()[0] == pytest.approx(truth, abs=1e-4)
    at_seam = s.with_theta([3.1])
    lo, hi = fitmod.FitResult(at_seam, 1.0, np.array([0.1]), 100.0).ci95()[0]
    assert (lo, hi) == (pytest.approx(3.1 - 0.196, abs=1e-3), pytest.approx(3.1 + 0.196, abs=1e-3))
    refits = iter([3.13, -3.13, 3.12])
    monkeypatch.setattr(fitmod, "_refit_theta", lambda data, structure: np.array([next(refits)]))
    se = fitmod.jackknife_se(fitmod.Dataset([object()] * 3), s.with_theta([3.14]))
    spread = np.array([3.13, -3.13 + 2 * np.pi, 3.12])
    assert se[0] == pytest.approx(np.sqrt(2 / 3 * np.sum((spread - spread.mean()) ** 2)))


def test_jackknife_intervals_take_students_t_at_n_minus_one():
    """Four fitting drops give a jackknife of 3 degrees of freedom: the 95 % half-width is 3.18 standard errors,
    not 1.96; asymptotic errors (infinite dof) keep 1.96; the interval is clipped to the bounds."""
    from chute_env.sysid.fit import FitResult, Structure

    s = Structure.base({"k_cd0": 1.2, "k_cda": 1.0, "k_cm": 0.5}, free=("k_cd0", "k_cda"))
    r = FitResult(s, 1.0, np.array([0.01, 10.0]), 100.0, dof=np.array([3.0, np.inf]))
    (lo, hi), (lo2, hi2) = r.ci95()
    assert (hi - lo) / 2 == pytest.approx(3.182 * 0.01, rel=1e-3)
    bounds_lo, bounds_hi = s.bounds()
    assert (lo2, hi2) == (max(bounds_lo[1], 1.0 - 19.6), min(bounds_hi[1], 1.0 + 19.6))
    assert FitResult(s, 1.0, np.array([0.01, 0.01]), 100.0).ci95()[0][1] == pytest.approx(1.2 + 0.0196)


def test_a_column_every_drop_is_inside_is_found_from_the_equation_error():
    """The vertical-air start read off the equation error at the declared drag: drops drifting through a broad
    downdraft (every one inside it, as in the study's missed thermals), their needed vertical air noisy, give back
    the column's peak, radius and centre; the last 150 m, where a column tapers, are left out."""
    from types import SimpleNamespace

    from chute_env.sysid.candidates import column_from_equation_error
    from chute_env.sysid.flight import GRID_DT

    rng = np.random.default_rng(5)
    truth = np.array([-4.0, 1400.0, -150.0, 250.0])
    flights, needed = [], []
    for _ in range(4):
        t = np.arange(0.0, 300.0, GRID_DT)
        start = rng.uniform(-1000.0, 600.0, 2)
        pos = np.column_stack([start[0] + 2.0 * t, start[1] + 1.5 * t, 1800.0 - 6.0 * t])
        w = truth[0] * np.exp(-np.sum((pos[:, :2] - truth[2:]) ** 2, axis=1) / truth[1] ** 2)
        w = np.where(pos[:, 2] > 150.0, w, 0.0) + rng.normal(0.0, 0.3, len(t))
        flights.append(SimpleNamespace(pos_u=pos, z_ground_msl=0.0))
        needed.append(w)
    got = column_from_equation_error(flights, needed, EFFECTS["vertical_air"])
    assert got["w_peak_mps"] == pytest.approx(truth[0], abs=0.3)
    assert got["radius_m"] == pytest.approx(truth[1], rel=0.15)
    assert np.hypot(got["x_m"] - truth[2], got["y_m"] - truth[3]) < 200.0


def test_study_counts_a_campaign_the_loader_refused_as_a_run_that_named_nothing():
    """A campaign whose drops the loader refuses (a hover in a strong thermal reads as a unit error) stays in the
    study's table: a run, not named, in the 'not identified' column; the medians are over the others."""
    from chute_env.eval.sysid_study import summarize

    m = {"position_rms_m": 40.0, "descent_rate_rms_mps": 0.6, "heading_rms_deg": 2.0, "touchdown_miss_m": 3.0}
    done = {"case": "vertical_air", "named": True, "unexplained": False, "params": [], "injected": {"vertical_air": {}},
            "k_cd0": {"inside": True}, "heldout_before": m, "heldout_after": m}
    refused = {"case": "vertical_air", "named": False, "unexplained": False, "params": [], "injected": {},
               "rejected": "drop_00/trajectory.csv: column 'z': ..."}
    row = summarize([done, refused]).splitlines()[2].split("|")
    assert [c.strip() for c in row[1:4]] == ["vertical_air", "2", "1"] and row[-2].strip() == "1"
    assert summarize([refused]).splitlines()[2].split("|")[-2].strip() == "1"


def test_clock_study_counts_applications_against_the_truth():
    """eval.clock_study on one small campaign (one uncontrolled drop, two excited): every drop is counted once per
    clock and kind, the uncontrolled drop (no estimate of its own) takes the campaign's offset, an applied value's
    error is measured against the truth, and a bad argument is refused."""
    from chute_env.eval.clock_study import campaign_clocks, main, summarize

    rows = campaign_clocks(8032, 0.3, 0.12, 0.0, drops=3, uncontrolled=1)
    assert [r["controlled"] for r in rows] == [False, True, True]
    s = summarize(rows, {"imu_clock": 0.12, "gps_latency": 0.0})
    assert s["imu_clock_excited"]["drops"] == 2 and s["imu_clock_uncontrolled"]["drops"] == 1
    unc = rows[0]["imu_clock"]
    assert unc["applied"] and unc["pooled_from"] == 2 and unc["value_s"] == pytest.approx(0.12, abs=0.05)
    assert s["imu_clock_uncontrolled"]["applied"] == 1
    applied = [r["imu_clock"]["value_s"] for r in rows if r["imu_clock"]["applied"]]
    assert s["imu_clock_excited"]["applied"] + 1 == len(applied)
    assert max(s[k]["error_max_s"] for k in ("imu_clock_excited", "imu_clock_uncontrolled")) == pytest.approx(
        max(abs(v - 0.12) for v in applied))
    g = s["gyro_bias"]
    assert g["axes"] == 9 and 0 < g["significant"] <= 9 and g["inside_95"] >= 7
    err = [b["value_radps"] - b["truth_radps"] for r in rows for b in r["gyro_bias"]]
    assert g["error_max_radps"] == pytest.approx(max(abs(x) for x in err)) and g["error_max_radps"] < 1e-3
    with pytest.raises(SystemExit):
        main(["--gps-latency", "-1"])
    with pytest.raises(SystemExit):
        main(["--gyro-bias-std", "1"])


def _null_pairs_p(make_residual, make_change, trials: int, seed: int) -> np.ndarray:
    """One-sided p of the Whittle gain (summed over two held-out drops of 350 samples, over its null deviation) of
    ``trials`` simulated candidates whose change explains nothing of the residual."""
    from scipy import stats

    from chute_env.sysid.residuals import whittle_gain

    rng = np.random.default_rng(seed)
    out = []
    for _ in range(trials):
        parts = [whittle_gain(r, r - make_change(rng, r)) for r in (make_residual(rng) for _ in range(2))]
        gain, var = sum(p[0] for p in parts), sum(p[1] for p in parts)
        out.append(stats.norm.sf(gain / math.sqrt(var)))
    return np.array(out)


def test_the_held_out_whittle_gain_is_calibrated_on_drifting_residuals_and_finds_a_line():
    """whittle_gain: a candidate's change that explains nothing is rarely significant, whether the residual is a
    random walk (the altitude's gust drift) and the change smooth (a drag factor), or the residual coloured and the
    change an oscillation; gain_p finds a line the candidate removes where the channel's summed cost falls by only
    21 +- 3 % (under ERR_MIN's 30 %; the line holds 31 +- 7 % of the whitened power, over WHITENED_ERR_MIN)."""
    from scipy import signal

    from chute_env.sysid.pipeline import GAIN_P, gain_p, whittle_channels

    n, t = 350, np.arange(350) * 0.5

    def walk(rng):
        return np.cumsum(rng.standard_normal(n))

    def coloured(rng):
        return signal.lfilter([math.sqrt(1 - 0.9**2)], [1, -0.9], rng.standard_normal(n))

    def smooth(rng, r):
        return 0.1 * r.std() * (rng.standard_normal() + rng.standard_normal() * t / t[-1])

    def wave(rng, r):
        return 0.1 * r.std() * np.sin(2 * np.pi * 0.2 * t + rng.uniform(0, 2 * np.pi))

    assert np.mean(_null_pairs_p(walk, smooth, 300, 1) < 0.01) <= 0.02
    assert np.mean(_null_pairs_p(coloured, smooth, 300, 2) < 0.01) <= 0.02
    assert np.mean(_null_pairs_p(coloured, wave, 300, 3) < 0.01) <= 0.03
    rng = np.random.default_rng(4)
    ps = []
    for _ in range(100):
        lines = [0.7 * np.sin(2 * np.pi * 0.2 * t + rng.uniform(0, 2 * np.pi)) for _ in range(2)]
        r1 = [coloured(rng) for _ in range(2)]
        ho0 = {"vz_hp": 1.0, "_scaled": [{"vz_hp": a + b} for a, b in zip(r1, lines, strict=True)]}
        ps.append(gain_p(whittle_channels({"_scaled": [{"vz_hp": r} for r in r1]}, ho0)))
    assert all(c in ("vz_hp", None) for _, c in ps)
    assert np.mean([p <= GAIN_P for p, _ in ps]) >= 0.9
