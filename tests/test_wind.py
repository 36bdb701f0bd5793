"""Mean wind profiles and Dryden turbulence statistics."""

import math

import numpy as np
import pytest
from numba import njit

from chute_env.turbulence import FT, dryden_scales, dryden_step, dryden_step_path, stationary_state
from chute_env.wind import WindProfile, mean_wind_at


def test_table_interpolation_and_clamping():
    w = WindProfile(np.array([100.0, 200.0]), np.array([[0.0, 2.0], [4.0, -2.0]]))
    assert np.allclose(w(150.0), [2.0, 0.0, 0.0])
    assert np.allclose(w(0.0), [0.0, 2.0, 0.0]) and np.allclose(w(1e4), [4.0, -2.0, 0.0])
    z0, dz, tab = w.grid(50.0, 250.0, 21)
    for z in (55.0, 123.4, 199.0, 240.0):
        assert np.allclose(mean_wind_at(z, z0, dz, tab), w(z)[:2])


def test_power_law_profile():
    w = WindProfile.power_law(z_ground_msl=150.0, speed_ref_mps=10.0, ref_height_agl_m=1500.0, shear_exponent=0.25,
                              direction_ground_deg=270.0, veer_deg=30.0)
    top = w(1650.0)
    assert np.linalg.norm(top) == pytest.approx(10.0, rel=1e-3)
    assert math.degrees(math.atan2(-top[0], -top[1])) % 360 == pytest.approx(300.0, abs=0.5)  # FROM 300 deg
    low = w(160.0)
    assert np.linalg.norm(low) == pytest.approx(10.0 * (10 / 1500) ** 0.25, rel=0.02)
    assert low[0] > 0  # from the west: towards the east


@pytest.mark.parametrize("bad", [
    (np.array([0.0, 0.0]), np.zeros((2, 2))),
    (np.array([0.0, 1.0]), np.full((2, 2), np.nan)),
    (np.array([0.0, 1.0]), np.zeros((3, 2))),
])
def test_bad_profiles(bad):
    with pytest.raises(ValueError, match="wind profile"):
        WindProfile(*bad)


def test_dryden_scales_follow_the_specification():
    su, sv, sw, lu, lv, lw = dryden_scales(500 * FT, 1)  # moderate, 500 ft
    assert lw == pytest.approx(500 * FT)
    assert sw == pytest.approx(0.1 * 30 * 0.514444, rel=1e-6)
    d = 0.177 + 0.000823 * 500
    assert lu == pytest.approx(500 * FT / d**1.2) and su == pytest.approx(sw / d**0.4)
    _, _, sw_hi, _, _, lw_hi = dryden_scales(3750 * FT, 0)
    assert lw_hi == pytest.approx(1750 * FT) and sw_hi == pytest.approx(7.4 * FT)
    low = dryden_scales(1000 * FT, 0)
    mid = dryden_scales(1500 * FT, 0)
    high = dryden_scales(2000 * FT, 0)
    assert mid[5] == pytest.approx(0.5 * (low[5] + high[5]))


def test_generated_gusts_have_specified_variance_and_correlation_length():
    """Long sample: std within 10 % of sigma; u's autocorrelation at lag L is exp(-1) and its integral scale L,
    v/w's correlation at lag L is exp(-1)/2 (Dryden), each within 10 %."""
    rng = np.random.default_rng(7)
    h, v_air, dt = 600.0, 8.0, 0.5
    su, sv, sw, lu, lv, lw = dryden_scales(h, 0)
    n = 400_000
    noise = rng.standard_normal((n, 5))
    state, gust = stationary_state(rng), np.zeros(3)
    out = np.empty((n, 3))
    for i in range(n):
        dryden_step(state, noise[i], h, v_air, 0, dt, 0.0, gust)  # u axis north
        out[i] = gust
    u, v, w = out[:, 1], -out[:, 0], out[:, 2]
    for x, s in ((u, su), (v, sv), (w, sw)):
        assert x.std() == pytest.approx(s, rel=0.10)

    def acf(x, lag):
        return np.mean((x[:-lag] - x.mean()) * (x[lag:] - x.mean())) / x.var()

    lag_u = int(round(lu / v_air / dt))
    assert acf(u, lag_u) == pytest.approx(math.exp(-1), rel=0.10)
    lags = np.arange(1, 8 * lag_u)
    integral = dt * v_air * (0.5 + sum(acf(u, k) for k in lags[::4]) * 4)
    assert integral == pytest.approx(lu, rel=0.10)
    lag_w = int(round(lw / v_air / dt))
    assert acf(w, lag_w) == pytest.approx(0.5 * math.exp(-1), rel=0.10)
    assert acf(v, lag_w) == pytest.approx(0.5 * math.exp(-1), rel=0.10)


def test_turbulence_is_seeded():
    def draw(seed):
        rng = np.random.default_rng(seed)
        st, g = stationary_state(rng), np.zeros(3)
        noise = rng.standard_normal((100, 5))
        for i in range(100):
            dryden_step(st, noise[i], 300.0, 8.0, 1, 0.05, 1.0, g)
        return g.copy()

    assert np.array_equal(draw(3), draw(3))
    assert not np.array_equal(draw(3), draw(4))


def test_path_model_gusts_along_a_vertical_path():
    """The ``path`` model on a vertical descent at V: the vertical gust is the path's longitudinal component
    (sigma_w, first-order, correlation exp(-(V + sigma_w) tau / L_w)), the horizontal ones are transverse (sigma_u,
    correlation 1/2 exp(-1) at tau = L_u / (V + sigma_u)); std within 10 %, correlations within 10 %."""
    rng = np.random.default_rng(11)
    h, v_air, dt = 600.0, 8.0, 0.5
    su, sv, sw, lu, lv, lw = dryden_scales(h, 0)
    n = 400_000
    noise = rng.standard_normal((n, 5))
    state, gust, v_rel = stationary_state(rng), np.zeros(3), np.array([0.0, 0.0, -v_air])
    out = np.empty((n, 3))
    for i in range(n):
        dryden_step_path(state, noise[i], h, v_rel, 0, dt, gust)
        out[i] = gust
    east, north, up = out[:, 0], out[:, 1], out[:, 2]
    for x, s in ((east, su), (north, su), (up, sw)):
        assert x.std() == pytest.approx(s, rel=0.10)

    def acf(x, lag):
        return np.mean((x[:-lag] - x.mean()) * (x[lag:] - x.mean())) / x.var()

    lag_w = int(round(lw / (v_air + sw) / dt))
    assert acf(up, lag_w) == pytest.approx(math.exp(-1), rel=0.10)
    lag_u = int(round(lu / (v_air + su) / dt))
    for x in (east, north):
        assert acf(x, lag_u) == pytest.approx(0.5 * math.exp(-1), rel=0.10)


def test_path_model_axes_do_not_swing_with_the_pendulum():
    """Across a near-vertical path the transverse axes stay put when the path tilts by a few degrees (a basis
    tied to the path's small horizontal component would turn with every swing and modulate the gust)."""
    gusts = []
    for tilt_deg, az_deg in ((0.0, 0.0), (4.0, 0.0), (4.0, 90.0), (4.0, 200.0)):
        t, a = math.radians(tilt_deg), math.radians(az_deg)
        v_rel = 8.0 * np.array([math.sin(t) * math.sin(a), math.sin(t) * math.cos(a), -math.cos(t)])
        state, g = np.array([0.0, 1.0, 0.0, 0.0, 0.0]), np.zeros(3)  # a unit state on the first transverse axis
        dryden_step_path(state, np.zeros(5), 3000.0, v_rel, 0, 1e-9, g)
        gusts.append(g / np.linalg.norm(g))
    for g in gusts[1:]:
        assert np.degrees(np.arccos(np.clip(np.dot(g, gusts[0]), -1, 1))) < 5.0


def test_a_hovering_canopy_keeps_its_gust():
    """At a hover the gust does not turn with the few tenths of a m/s the pendulum gives the path: with the noise
    off and a short step, a 9 m/s vertical gust stays vertical while the velocity relative to the air circles at
    0.3 m/s and passes up through zero (with the forms laid along the path's direction, until session 14, it turned
    into a downdraft within 0.05 s, and a study drop diverged)."""
    state = np.zeros(5)
    state[0] = -4.0  # 4 sigma along the downward axis: an updraft of 4 sigma_w
    g = np.zeros(3)
    ups = []
    for k in range(200):
        a = 0.2 * k
        v_rel = np.array([0.3 * math.cos(a), 0.3 * math.sin(a), -0.2 + 0.002 * k])
        dryden_step_path(state, np.zeros(5), 1500.0, v_rel, 0, 1e-6, g)
        ups.append(g[2] / np.linalg.norm(g))
    assert min(ups) > 0.95


@njit
def _mean_vertical_gust(v_descent, h, dt, noise, state, drift):
    """The path model's mean vertical gust met by a kinematic canopy descending at v_descent (m/s) through the air
    at height h (m), moving with the horizontal gust when drift is 1 (as a canopy does) or not at all when 0."""
    g, v, acc = np.zeros(3), np.zeros(3), 0.0
    for k in range(noise.shape[0]):
        v[0], v[1], v[2] = drift * g[0], drift * g[1], -v_descent + g[2]
        dryden_step_path(state, noise[k], h, v, 0, dt, g)
        acc += g[2]
    return acc / noise.shape[0]


def test_path_model_mean_updraft_is_the_loitering_of_a_settling_body():
    """A canopy sinking at V through the frozen field crosses updrafts more slowly than downdrafts, so it meets a
    mean updraft; at rate (V - g + sigma_w) / L_w the time spent at gust g goes as 1 / rate, and the mean is
    sigma_w E[z / a(z)] / E[1 / a(z)] over the unit normal z (0.48 m/s at V = 9 m/s, 1,200 m). Drifting with the
    horizontal gust must not add to it: with the forms laid along the path's own direction (until session 14) the
    drift leaned the axes with the gust and raised the mean updraft to 1.4 m/s. 2,000,000 steps of 0.05 s (about
    2,000 correlation times) per case; the mean's standard error is about 0.07 m/s."""
    h, v_d, dt, n = 1200.0, 9.0, 0.05, 2_000_000
    su, sv, sw, lu, lv, lw = dryden_scales(h, 0)
    z = np.linspace(-8.0, 8.0, 20001)
    wgt = np.exp(-0.5 * z * z) / (np.maximum(v_d - sw * z, 0.5) + sw)
    expected = sw * np.sum(z * wgt) / np.sum(wgt)
    rng = np.random.default_rng(5)
    still = _mean_vertical_gust(v_d, h, dt, rng.standard_normal((n, 5)), stationary_state(rng), 0.0)
    drifting = _mean_vertical_gust(v_d, h, dt, rng.standard_normal((n, 5)), stationary_state(rng), 1.0)
    assert still == pytest.approx(expected, abs=0.25)
    assert drifting < expected + 0.25
