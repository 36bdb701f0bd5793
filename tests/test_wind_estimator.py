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


def test_the_gust_state_is_estimated_apart_from_the_forecast_error():
    """With a gust state, on 2,000 synthetic drops that meet b + r(h) + g(h), the gust drawn as the estimator
    carries it (its sigma and length from the Dryden scales at each height and the descent rate), the estimated
    gust and forecast error each have standardized errors of mean ~0 and variance ~1, the gust is known better
    than its prior, and the forecast error's estimate is not the gust's: without the state (the gust then part of
    the measurement noise, sqrt R = 8 m/s) the forecast error is estimated worse."""
    rng = np.random.default_rng(11)
    m, v, sv = 2000, 7.0, 1.0
    h, e = _synthetic(rng, m, v=v)
    kw = dict(bias_std_mps=SB, random_std_mps=SR, correlation_m=L)
    est = WindEstimator(**kw, measurement_std_mps=sv, gust_severity="moderate")
    plain = WindEstimator(**kw)
    est.reset(m)
    plain.reset(m)
    obs = np.zeros((m, N_OBS))
    obs[:, OBS_INDEX["vz"]] = -v
    g = None
    for k, hk in enumerate(h):
        sigma, length = est._gust_scales(np.array([hk]), np.array([v]))
        if g is None:
            g = sigma[0] * rng.standard_normal((m, 2))
        else:
            a = np.exp(-(h[k - 1] - hk) / length[0])
            g = a * g + sigma[0] * np.sqrt(1 - a * a) * rng.standard_normal((m, 2))
        obs[:, OBS_INDEX["h_agl"]] = hk
        z = e[:, k] + g + sv * rng.standard_normal((m, 2))
        est.update(obs, z=z)
        plain.update(obs, z=z)
        if k in (30, 120):
            mean, std = est.error_now()
            zs = (mean - e[:, k]) / std[:, None]
            assert abs(zs.mean()) < 0.05 and zs.var() == pytest.approx(1.0, rel=0.08)
            zg = (est.x[:, 2] - g) / np.sqrt(est.p[:, 2, 2])[:, None]
            assert abs(zg.mean()) < 0.05 and zg.var() == pytest.approx(1.0, rel=0.08)
            assert np.sqrt(((est.x[:, 2] - g) ** 2).mean()) < 0.6 * sigma[0]
            rms = np.sqrt(((mean - e[:, k]) ** 2).mean())
            assert rms < np.sqrt(((plain.error_now()[0] - e[:, k]) ** 2).mean())
    with pytest.raises(ValueError, match="gust_severity = 'stormy'"):
        WindEstimator(**kw, gust_severity="stormy")
    assert WindEstimator(**kw, gust_severity="none").states == 2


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


def _fly(env, seed, steps=400):
    obs, info = env.reset(seed=seed)
    rows = [obs]
    for k in range(steps):
        obs, _, term, trunc, _ = env.step(5 if k % 60 < 30 else 0)
        rows.append(obs)
        if term or trunc:
            break
    return np.array(rows), info


def test_the_v1_env_is_v0_with_the_estimate_of_its_own_observations_appended():
    """Landing-v1 flies the v0 drop (same seed, same base fields) and appends what WindObservation makes of the v0
    observation rows, so a controller given v0 rows and the reset infos computes exactly the v1 observation."""
    import gymnasium as gym

    from chute_env.observation import ESTIMATE_FIELDS
    from chute_env.wind_estimator import WindObservation

    v1 = gym.make("chute_env/Landing-v1")
    assert v1.observation_space.shape == (N_OBS + len(ESTIMATE_FIELDS),)
    rows1, _ = _fly(v1, 11)
    rows0, info0 = _fly(gym.make("chute_env/Landing-v0"), 11)
    assert rows1.shape[0] == rows0.shape[0] > 100
    np.testing.assert_array_equal(rows1[:, :N_OBS], rows0)
    w = WindObservation.from_infos([info0])
    mine = [w.start([0], rows0[:1])[0]] + [w.advance(r[None])[0] for r in rows0[1:]]
    np.testing.assert_array_equal(np.array(mine), rows1)
    assert all(v1.observation_space.contains(r) for r in rows1)
    # the estimate moves away from the prior as wind is met, and its uncertainty shrinks
    std = rows1[:, OBS_INDEX["wind_error_std"]]
    assert std[-1] < 0.8 * std[0]
    assert np.abs(rows1[-1, [OBS_INDEX["wind_error_x"], OBS_INDEX["wind_error_y"]]]).max() > 0.0


def test_the_batched_v1_env_restarts_each_drops_estimate_with_its_episode():
    """Sub-env i of the native batched v1 env equals the single v1 env seeded s + i, across an automatic reset
    (a restarted drop's estimate begins from the prior again, the others fly on)."""
    import gymnasium as gym

    venv = gym.make_vec("chute_env/LandingCalm-v1", num_envs=2, vectorization_mode="vector_entry_point",
                        episode={"time_limit_s": 60.0})
    obs, _ = venv.reset(seed=3)
    single = [gym.make("chute_env/LandingCalm-v1", episode={"time_limit_s": 60.0}) for _ in range(2)]
    ref = [e.reset(seed=3 + i)[0] for i, e in enumerate(single)]
    restarts = 0
    for _ in range(90):  # past the 60 s limit: both drops are truncated and restart
        np.testing.assert_array_equal(obs, np.array(ref))
        obs, _, term, trunc, _ = venv.step(np.array([1, 0]))
        restarts += int(np.sum(term | trunc))
        for i, e in enumerate(single):
            o, _, t, tr, _ = e.step([1, 0][i])
            ref[i] = e.reset()[0] if (t or tr) else o
    assert restarts == 2


def test_the_heading_frame_turns_the_estimate_pairs():
    from chute_env.observation import heading_frame

    rows, _ = _fly(__import__("gymnasium").make("chute_env/Landing-v1"), 4, steps=50)
    h = heading_frame(rows)
    for a, b in (("wind_error_x", "wind_error_y"), ("estimated_drift_x", "estimated_drift_y")):
        i, j = OBS_INDEX[a], OBS_INDEX[b]
        np.testing.assert_allclose(np.hypot(h[:, i], h[:, j]), np.hypot(rows[:, i], rows[:, j]), rtol=1e-5, atol=1e-4)
    np.testing.assert_array_equal(h[:, OBS_INDEX["wind_error_std"]], rows[:, OBS_INDEX["wind_error_std"]])


def test_a_policy_trained_on_v1_flies_the_v0_drops_as_it_would_fly_v1(tmp_path):
    """The sb3 controller of a wind_estimate policy, given v0 rows and reset infos, acts as its model does on the
    v1 observations of the same drops."""
    pytest.importorskip("stable_baselines3")
    import json

    import gymnasium as gym
    from stable_baselines3 import PPO

    from chute_env.agents.sb3_policy import SB3Policy
    from chute_env.observation import heading_frame

    v1 = gym.make("chute_env/Landing-v1")
    model = PPO("MlpPolicy", v1, seed=0, device="cpu", n_steps=64, batch_size=64)
    model.save(tmp_path / "model.zip")
    (tmp_path / "manifest.json").write_text(json.dumps({"algo": "PPO", "observation_frame": "heading",
                                                        "wind_estimate": True}))
    ctrl = SB3Policy(tmp_path, trust=True)
    v0 = gym.make("chute_env/Landing-v0")
    o0, info = v0.reset(seed=21)
    o1, _ = v1.reset(seed=21)
    ctrl.reset(21, infos=[info])
    acts = set()
    for _ in range(150):
        a = int(ctrl.act_batch(o0[None])[0])
        assert a == int(model.predict(heading_frame(o1[None]), deterministic=True)[0][0])
        acts.add(a)
        o0, _, t, tr, _ = v0.step(a)
        o1, *_ = v1.step(a)
        if t or tr:
            break
    assert len(acts) > 1  # the comparison saw the policy choose more than one command
    ctrl.reset(0)  # no infos (make_controller does this): fine until it must act on v0 rows
    with pytest.raises(ValueError, match="reset infos"):
        ctrl.act_batch(o0[None])


def test_an_unknown_shipped_policy_is_named():
    pytest.importorskip("stable_baselines3")
    from chute_env.agents.sb3_policy import SB3Policy

    with pytest.raises(ValueError, match="not a shipped policy; shipped .*landing"):
        SB3Policy(policy="nope")
    with pytest.raises(ValueError, match="either path"):
        SB3Policy("x", policy="landing")


def test_estimate_shaping_changes_only_the_progress_reward():
    """reward.shaping: estimate (v1 only) flies the same drop with the same observations; its progress term is
    that of the estimate-corrected landing point, so the rewards differ."""
    import gymnasium as gym

    a = gym.make("chute_env/Landing-v1")
    b = gym.make("chute_env/Landing-v1", reward={"shaping": "estimate"})
    oa, _ = a.reset(seed=8)
    ob, _ = b.reset(seed=8)
    ra, rb = [], []
    for k in range(400):
        act = 6 if k % 50 < 25 else 0
        oa, r1, t, tr, _ = a.step(act)
        ob, r2, *_ = b.step(act)
        np.testing.assert_array_equal(oa, ob)
        ra.append(r1)
        rb.append(r2)
        if t or tr:
            break
    assert t and not np.allclose(ra, rb)
    assert np.isfinite(rb).all()
    with pytest.raises(Exception, match="needs observation.wind_estimate"):
        gym.make("chute_env/Landing-v0", reward={"shaping": "estimate"})


def test_the_shipped_wind_policy_flies_the_benchmark_entry():
    """The standard suite's sb3_wind row: the shipped landing_wind policy by name, through the benchmark's own
    controller construction (make_controller, then reset with the drops' infos)."""
    pytest.importorskip("stable_baselines3")
    from chute_env.eval.benchmark import ControllerEntry, fly_test_set, load_suite

    entry = next(c for c in load_suite("standard").controllers if c.label == "sb3_wind")
    assert entry == ControllerEntry(name="sb3", label="sb3_wind", kwargs={"policy": "landing_wind"})
    res = fly_test_set("landing", entry, [10000, 10001], 2)
    assert res["landed"].all() and np.isfinite(res["miss"]).all() and (res["actuations"] > 0).any()


def test_overriding_the_observation_block_keeps_the_version():
    """gym.make merges kwargs at the top level only; a v1 id keeps its wind estimate under a user's observation={...}
    (single and native batched)."""
    import gymnasium as gym

    env = gym.make("chute_env/Landing-v1", observation={"position_noise_m": 1.0})
    assert env.observation_space.shape == (N_OBS + 6,)
    assert env.unwrapped.base_scenario.observation.position_noise_m == 1.0
    venv = gym.make_vec("chute_env/Landing-v1", num_envs=2, vectorization_mode="vector_entry_point",
                        observation={"position_noise_m": 1.0})
    assert venv.single_observation_space.shape == (N_OBS + 6,)


@pytest.mark.slow  # about 15 s: four MPC drops; the default tier stays under 10 minutes
def test_the_wind_knowledge_oracle_flies_the_true_mean_wind():
    """eval.wind_knowledge: with an error-free forecast (no bias, no random error) the oracle's profile is the
    forecast itself, so the arm with the shipped correction lands exactly where the MPC does; with the level's
    forecast error it is another plan. An unknown arm is refused by name."""
    from chute_env.eval.wind_knowledge import fly

    exact = {"forecast": {"bias_std_mps": 0.0, "random_std_mps": 0.0}}
    a = fly("landing", [10000], "forecast", overrides=exact)
    b = fly("landing", [10000], "true_mean_following", overrides=exact)
    assert np.array_equal(a, b)
    c = fly("landing", [10000], "forecast")
    d = fly("landing", [10000], "true_mean_following")
    assert np.isfinite(c).all() and not np.array_equal(c, d)
    with pytest.raises(ValueError, match="arm 'truth'; allowed forecast, true_mean"):
        fly("landing", [10000], "truth")


def test_the_wind_knowledge_study_takes_out_only_the_named_weather():
    """eval.wind_knowledge --without: the turbulence and the thermals can be taken out of a level (the scenario
    then has none), anything else is refused by name before a drop flies."""
    from chute_env.eval.wind_knowledge import WITHOUT, run
    from chute_env.scenario import load_scenario

    calm = load_scenario("landing_gusty", WITHOUT["turbulence"] | WITHOUT["thermals"])
    assert calm.turbulence.severity == "none" and list(calm.thermals.count) == [0, 0]
    with pytest.raises(ValueError, match="without 'gusts'; allowed turbulence, thermals"):
        run("landing_gusty", range(2), ["gusts"])


def test_the_wind_measurement_study_splits_what_a_drop_measures():
    """eval.wind_measurement: in calm air with an exact forecast there is no gust and no forecast error, and what
    the GPS-minus-drive measurement gets wrong is the measurement's own error (the swing, the drive model); in
    Landing-v0's light turbulence the gust is there and outlasts the measurement's error."""
    from chute_env.eval.wind_measurement import run

    calm = run("landing_calm", range(60000, 60002))
    assert calm["gust"]["rms_mps"] == 0.0 and calm["forecast_error"]["rms_mps"] == 0.0
    assert 0.0 < calm["measurement_error"]["rms_mps"] < 2.0
    windy = run("landing", range(60000, 60002))
    assert windy["gust"]["rms_mps"] > 0.5 and windy["forecast_error"]["rms_mps"] > 0.1
    assert windy["gust"]["autocorrelation"]["10s"] > windy["measurement_error"]["autocorrelation"]["10s"]
