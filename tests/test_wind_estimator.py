"""The in-flight wind estimator (chute_env.wind_estimator): on data drawn from its own error model its estimates are
unbiased and its stated uncertainty is right; on a simulated drop it measures the wind the drop is in."""

import numpy as np
import pytest

from chute_env.observation import N_OBS, OBS_INDEX
from chute_env.wind_estimator import WindEstimator, integrated_gauss_markov_variance

SB, SR, L, SV = 1.0, 1.0, 500.0, 2.0  # bias, random part, correlation length, measurement noise


def _synthetic(rng, m: int, h0: float = 1500.0, v: float = 8.0):
    """m drops descending at v from h0 at 1 Hz through a forecast error b + r(h) drawn as the estimator assumes."""
    h = np.arange(h0, -v, -v)
    h[-1] = 0.0
    b = rng.normal(0.0, SB, (m, 2))
    r = np.empty((m, len(h), 2))
    r[:, 0] = rng.normal(0.0, SR, (m, 2))
    for k in range(1, len(h)):
        a = np.exp(-(h[k - 1] - h[k]) / L)
        r[:, k] = a * r[:, k - 1] + SR * np.sqrt(1 - a * a) * rng.standard_normal((m, 2))
    return h, b[:, None, :] + r


def test_integrated_gauss_markov_variance_is_the_monte_carlo_one():
    rng = np.random.default_rng(1)
    m, dz, length = 20000, 5.0, 300.0
    z = np.arange(0.0, 900.0, dz)
    r = np.zeros((m, len(z)))
    a = np.exp(-dz / length)
    for k in range(1, len(z)):
        r[:, k] = a * r[:, k - 1] + 1.3 * np.sqrt(1 - a * a) * rng.standard_normal(m)
    integral = (0.5 * (r[:, 1:] + r[:, :-1])).sum(axis=1) * dz
    assert integral.var() == pytest.approx(float(integrated_gauss_markov_variance(1.3, length, z[-1])), rel=0.05)


def test_estimates_are_unbiased_and_their_uncertainty_is_right():
    """2,000 synthetic drops from the estimator's own model: at several altitudes the error at the present altitude,
    the error predicted at the ground, and the drift correction to the ground each have standardized errors of
    mean ~0 and variance ~1 (the Kalman filter's covariance is the true one), and the estimate beats the prior."""
    rng = np.random.default_rng(7)
    m, v = 2000, 8.0
    h, e = _synthetic(rng, m, v=v)
    est = WindEstimator(bias_std_mps=SB, random_std_mps=SR, correlation_m=L, measurement_std_mps=SV)
    est.reset(m)
    obs = np.zeros((m, N_OBS))
    for k, hk in enumerate(h):
        obs[:, OBS_INDEX["h_agl"]] = hk
        est.update(obs, z=e[:, k] + SV * rng.standard_normal((m, 2)))
        if k in (10, 60, 120):
            mean, std = est.error_now()
            zs = (mean - e[:, k]) / std[:, None]
            assert abs(zs.mean()) < 0.05 and zs.var() == pytest.approx(1.0, rel=0.08)
            assert np.sqrt(((mean - e[:, k]) ** 2).mean()) < np.sqrt(SB**2 + SR**2)
            below, std_b = est.error_below(np.zeros((m, 1)))
            zb = (below[:, 0] - e[:, -1]) / std_b
            assert abs(zb.mean()) < 0.05 and zb.var() == pytest.approx(1.0, rel=0.08)
            corr, std_d = est.drift_correction(np.full(m, v))
            seg = 0.5 * (e[:, k:-1] + e[:, k + 1:]) * (h[k:-1] - h[k + 1:])[None, :, None]
            zd = (corr - seg.sum(axis=1) / v) / std_d[:, None]
            assert abs(zd.mean()) < 0.06 and zd.var() == pytest.approx(1.0, rel=0.1)


def test_bad_settings_and_shapes_are_named():
    with pytest.raises(ValueError, match="correlation_m = 0"):
        WindEstimator(bias_std_mps=1.0, random_std_mps=1.0, correlation_m=0.0)
    est = WindEstimator(bias_std_mps=1.0, random_std_mps=1.0, correlation_m=500.0)
    est.reset(2)
    with pytest.raises(ValueError, match="3 observations for 2 drops"):
        est.update(np.zeros((3, N_OBS)))


def test_it_measures_the_wind_of_a_simulated_drop():
    """Uncontrolled Landing-v0 drops: below 1,000 m the estimate of the mean wind is closer to the truth than the
    forecast is, on 16 drops together."""
    from gymnasium.utils import seeding

    from chute_env.envs.core import LandingCore
    from chute_env.scenario import load_scenario

    sc = load_scenario("landing")
    n = 16
    core = LandingCore(sc, n)
    obs = core.reset_drops(range(n), [seeding.np_random(s)[0] for s in range(70000, 70000 + n)])
    est = WindEstimator.for_forecast(sc.forecast)
    est.reset(n)
    errs, fcs = [], []
    flying = np.ones(n, dtype=bool)
    while flying.any():
        est.update(obs)
        mean, _ = est.error_now()
        for i in np.flatnonzero(flying & (obs[:, OBS_INDEX["h_agl"]] < 1000.0)):
            ep = core.episodes[i]
            h = obs[i, OBS_INDEX["h_agl"]]
            true_err = ep.setup.wind(np.array([ep.setup.z_ground_msl + h]))[0, :2] - obs[i, [
                OBS_INDEX["forecast_wx"], OBS_INDEX["forecast_wy"]]]
            errs.append(mean[i] - true_err)
            fcs.append(true_err)
        obs, _, term, trunc, _ = core.step(np.zeros(n, dtype=int))
        flying &= ~(term | trunc)
    assert np.sqrt(np.mean(np.square(errs))) < 0.85 * np.sqrt(np.mean(np.square(fcs)))
