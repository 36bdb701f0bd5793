"""Episode sampling: forecast error, thermals, sensor noise and latency, each checked for what it claims."""

import gymnasium as gym
import numpy as np
import pytest

from chute_env.episodes import forecast_profile, sample_episode
from chute_env.observation import OBS_INDEX, observe
from chute_env.scenario import ForecastConfig, load_scenario
from chute_env.wind import WindProfile, thermal_vertical_wind

from .helpers import calm_setup, fly


def test_forecast_error_statistics():
    truth = WindProfile.uniform(5.0, -2.0)
    cfg = ForecastConfig(bias_std_mps=1.5, random_std_mps=0.0, correlation_m=500.0)
    bias = np.array([forecast_profile(truth, cfg, np.random.default_rng(s), z_lo=0.0, z_hi=1000.0).w_xy[0]
                     for s in range(2000)]) - [5.0, -2.0]
    assert np.abs(bias.mean(axis=0)).max() < 0.1
    assert bias.std(axis=0) == pytest.approx([1.5, 1.5], rel=0.06)
    cfg = ForecastConfig(bias_std_mps=0.0, random_std_mps=1.0, correlation_m=500.0, spacing_m=50.0)
    f = forecast_profile(truth, cfg, np.random.default_rng(1), z_lo=0.0, z_hi=500_000.0)
    err = f.w_xy[:, 0] - 5.0
    assert abs(err.mean()) < 0.1 and err.std() == pytest.approx(1.0, rel=0.1)
    lag = 10  # 500 m at 50 m spacing: correlation exp(-1)
    assert np.corrcoef(err[:-lag], err[lag:])[0, 1] == pytest.approx(np.exp(-1), abs=0.05)


def test_release_is_planned_with_the_forecast_not_the_truth():
    scen = load_scenario("landing", {"randomize": {"release_offset_radius_m": None}, "release": {"offset_m": [0, 0]},
                                     "forecast": {"bias_std_mps": 3.0}})
    ep = sample_episode(scen, np.random.default_rng(0))
    from chute_env.episodes import carp_offset

    kw = dict(z_ground_msl=ep.setup.z_ground_msl, altitude_agl_m=ep.setup.release_u[2] - ep.setup.z_ground_msl,
              temperature_offset_k=ep.setup.temperature_offset_k)
    plan_f = ep.target_xy - carp_offset(ep.setup.system, ep.forecast, **kw)
    plan_t = ep.target_xy - carp_offset(ep.setup.system, ep.setup.wind, **kw)
    assert np.allclose(ep.setup.release_u[:2], plan_f)
    assert np.linalg.norm(plan_f - plan_t) > 50.0


def test_thermal_column_slows_the_descent(system):
    th = np.array([[0.0, 0.0, 300.0, 3.0]])
    assert thermal_vertical_wind(0.0, 0.0, 500.0, th) == pytest.approx(3.0)
    assert thermal_vertical_wind(300.0, 0.0, 500.0, th) == pytest.approx(3.0 * np.exp(-1))
    assert thermal_vertical_wind(0.0, 0.0, 50.0, th) == pytest.approx(1.5)  # tapering near the ground
    calm = fly([calm_setup(system)], until=60.0)
    warm = fly([calm_setup(system, thermals=th)], until=60.0)
    v_calm = -calm.trajectory(0)["vz"][-200:].mean()
    v_warm = -warm.trajectory(0)["vz"][-200:].mean()
    assert v_calm - v_warm == pytest.approx(3.0, rel=0.05)


def test_sensor_noise_mean_and_std():
    env = gym.make("chute_env/LandingCalm-v0", observation={"position_noise_m": 5.0, "rate_noise_radps": 0.01})
    core = None
    errs_p, errs_r = [], []
    for s in range(400):
        obs, _ = env.reset(seed=s)
        core = env.unwrapped._core
        clean = observe(core.sim, core.forecasts, core.target)[0]
        errs_p.append(obs[[OBS_INDEX["dx"], OBS_INDEX["dy"]]] - clean[[OBS_INDEX["dx"], OBS_INDEX["dy"]]])
        errs_r.append(obs[OBS_INDEX["q"]] - clean[OBS_INDEX["q"]])
    errs_p, errs_r = np.array(errs_p), np.array(errs_r)
    assert np.abs(errs_p.mean(axis=0)).max() < 0.75
    assert errs_p.std(axis=0) == pytest.approx([5.0, 5.0], rel=0.1)
    assert np.std(errs_r) == pytest.approx(0.01, rel=0.1)
    assert obs[OBS_INDEX["l1"]] == clean[OBS_INDEX["l1"]]  # riser lengths carry no noise


def test_latency_delays_observations():
    a = gym.make("chute_env/LandingCalm-v0")
    b = gym.make("chute_env/LandingCalm-v0", observation={"latency_steps": 2})
    oa, _ = a.reset(seed=1)
    ob, _ = b.reset(seed=1)
    hist = [oa]
    for k in range(6):
        oa = a.step(1)[0]
        ob = b.step(1)[0]
        hist.append(oa)
        if k >= 1:
            assert np.array_equal(ob, hist[-3])
