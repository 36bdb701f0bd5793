"""Controllers: the interface, full episodes on every level, and that guidance beats doing nothing."""

import gymnasium as gym
import numpy as np
import pytest

from chute_env.agents import CONTROLLERS, make_controller
from chute_env.agents.sb3_policy import SB3Policy, UntrustedFileError, sha256_of
from chute_env.envs import LEVELS
from chute_env.eval.benchmark import ControllerEntry, fly_test_set

CLASSICAL = ["none", "random", "pointing", "heuristic", "mpc"]


def test_registry_and_unknown_name():
    make_controller("none")
    assert set(CLASSICAL) | {"sb3"} <= set(CONTROLLERS)
    with pytest.raises(ValueError, match="unknown controller 'x'"):
        make_controller("x")


@pytest.mark.parametrize("env_id", sorted(LEVELS))
@pytest.mark.parametrize("name", CLASSICAL)
def test_full_episode_on_every_level(env_id, name):
    env = gym.make(env_id)
    obs, info = env.reset(seed=5)
    kwargs = {"replan_s": 20.0, "horizons_s": (10.0, float("inf"))} if name == "mpc" else {}
    ctrl = make_controller(name, **kwargs)
    ctrl.reset(seed=5, infos=[info])
    for _ in range(2000):
        a, _ = ctrl.predict(obs)  # SB3's signature
        obs, r, term, trunc, info = env.step(int(a))
        if term or trunc:
            break
    assert term and "miss_distance_m" in info


def test_guidance_beats_no_control():
    """On 16 frozen Landing-v0 drops, the heuristic and the MPC each land closer than `none` in at least 13.
    Under the null hypothesis (no better than `none`, each drop a fair coin) P(>= 13 of 16) = 0.011."""
    seeds = list(range(30000, 30016))
    base = fly_test_set("landing", ControllerEntry(name="none"), seeds, 16)["miss"]
    for entry in (ControllerEntry(name="heuristic"), ControllerEntry(name="mpc", kwargs={"replan_s": 10.0})):
        miss = fly_test_set("landing", entry, seeds, 16)["miss"]
        assert (miss < base).sum() >= 13, entry.name


def test_mpc_rollouts_step_at_the_holds_and_plan_the_same(monkeypatch):
    """The MPC's rollouts command every 5 s (the holds of 5, 10, 20 s all end on it) instead of every decision: on
    6 frozen Landing-v0 drops the miss distances are exactly those of rollouts stepped every 1 s."""
    from chute_env.agents.mpc import MPCControl, rollout_step

    assert rollout_step(1.0, [0.0, 5.0, 10.0, 20.0, float("inf")]) == 5.0
    assert rollout_step(1.0, [5.0, 7.5]) == 1.0 and rollout_step(0.5, [1.5, 3.0]) == 1.5
    seeds = list(range(30100, 30106))
    fast = fly_test_set("landing", ControllerEntry(name="mpc"), seeds, 6)["miss"]
    orig = MPCControl.__init__

    def stepped_every_decision(self, *a, **kw):
        orig(self, *a, **kw)
        self.rollout_dt = self.decision_dt

    monkeypatch.setattr(MPCControl, "__init__", stepped_every_decision)
    slow = fly_test_set("landing", ControllerEntry(name="mpc"), seeds, 6)["miss"]
    assert np.array_equal(fast, slow)


def test_mpc_needs_the_forecast_info():
    env = gym.make("chute_env/LandingCalm-v0")
    obs, _ = env.reset(seed=0)
    ctrl = make_controller("mpc")
    with pytest.raises(ValueError, match="reset\\(infos=...\\)"):
        ctrl.act_batch(obs[None])


def test_mpc_plans_only_its_active_drops():
    """With ``active`` the MPC commands only those drops (the others neutral) and plans them exactly as it would
    with every drop active: the drops' rollouts are independent, the inactive ones stopped before they fly."""
    from gymnasium.utils import seeding

    from chute_env.agents.mpc import MPCControl
    from chute_env.envs.core import LandingCore
    from chute_env.scenario import load_scenario

    core = LandingCore(load_scenario("landing"), 3, record=False)
    obs = core.reset_drops(range(3), [seeding.np_random(s)[0] for s in (30300, 30301, 30302)])
    infos = [core.episode_info(i) for i in range(3)]
    masked, full = MPCControl(), MPCControl()
    masked.reset(0, infos)
    full.reset(0, infos)
    active = np.array([True, False, True])
    commanded = 0
    for _ in range(12):
        a_masked, a_full = masked.act_batch(obs, active=active), full.act_batch(obs)
        assert a_masked[1] == 0 and np.array_equal(a_masked[active], a_full[active])
        commanded += int(np.count_nonzero(a_masked))
        obs, *_ = core.step(a_masked)
    assert commanded > 0  # the check compared plans, not two neutral records


def test_handover_is_the_policy_above_and_the_mpc_below():
    """The handover controller flies exactly as its policy when the handover is at the ground, exactly as the MPC
    when it is above the release, and as neither with the shipped 150 m (on 4 frozen Landing-v0 drops)."""
    seeds = list(range(30200, 30204))

    def miss(name, **kwargs):
        return fly_test_set("landing", ControllerEntry(name=name, kwargs=kwargs), seeds, 4)["miss"]

    policy, mpc = miss("sb3", policy="landing_wind"), miss("mpc")
    assert np.array_equal(miss("handover", handover_agl_m=0.0), policy)
    assert np.array_equal(miss("handover", handover_agl_m=15000.0), mpc)
    shipped = miss("handover")
    assert not np.array_equal(shipped, policy) and not np.array_equal(shipped, mpc)
    gusty = {"wind_samples": 1, "gust_state": True, "wind_measurement_std_mps": 3.0}
    assert np.array_equal(miss("handover", handover_agl_m=15000.0, mpc=gusty), miss("mpc", **gusty))
    for bad, says in (({"nope": 1}, "takes no argument 'nope'"), ({"replan_s": -1.0}, "replan_s = -1.0")):
        with pytest.raises(ValueError, match=f"handover: mpc: .*{says}"):
            make_controller("handover", mpc=bad)


@pytest.mark.parametrize("gust", [None, "moderate"])
def test_robust_mpc_draws_the_wind_errors_the_estimator_predicts(gust):
    """The sampled error profiles of the robust MPC (wind_samples) have, node by node, the mean and standard
    deviation of the wind estimator's own prediction below the present altitude (WindEstimator.error_below, in
    closed form), the antithetic draws average to the mean exactly, and their integral over the remaining descent
    (the drift they add) has the mean and spread of WindEstimator.drift_correction, which integrates the
    Gauss-Markov model analytically: the draws are correlated in altitude as the forecast error is. So with the
    gust as a state too (its own, shorter length)."""
    from scipy.integrate import trapezoid

    from chute_env.agents.mpc import MPCControl
    from chute_env.observation import OBS_INDEX
    from chute_env.wind_estimator import WindEstimator

    env = gym.make("chute_env/Landing-v0")
    obs, info = env.reset(seed=1)
    ctrl = MPCControl(wind_samples=4000)  # far more draws than a flight uses (make_controller allows 64)
    ctrl.reset(seed=1, infos=[info])
    est = ctrl._estimator = WindEstimator(**info["forecast_error"], gust_severity=gust)
    est.reset(1)
    for _ in range(100):  # errors measured at one altitude: b + r known there, b and r apart not
        est.update(obs[None], z=np.array([[1.5, -0.5]]))
    h = float(obs[OBS_INDEX["h_agl"]])
    nodes = np.linspace(0.0, h, 301)[None]
    prof = ctrl._error_profiles(np.array([h]), nodes)
    assert prof.shape == (1, 4000, 301, 2)
    mean, std = est.error_below(nodes)
    np.testing.assert_allclose(prof[0].mean(axis=0), mean[0], atol=1e-9)  # antithetic: exact
    np.testing.assert_allclose(prof[0].std(axis=0), np.repeat(std[0][:, None], 2, axis=1), rtol=0.06)
    assert std[0, 0] > 1.5 * std[0, -1]  # the part not yet met grows with depth
    np.testing.assert_allclose(mean[0, -1], est.x[0].sum(axis=0), atol=1e-9)  # here: every state as estimated
    if gust:  # the gust met here is part of it and fades below over its own length
        assert np.abs(est.x[0, 2]).max() > 0.1
        np.testing.assert_allclose(mean[0, 0], est.x[0, 0] + est.x[0, 1] * np.exp(-h / est.length),
                                   atol=1e-3 * np.abs(est.x[0]).max())
    drift = trapezoid(prof[0], nodes[0], axis=1)  # (draws, 2), m at a descent rate of 1 m/s
    d_mean, d_std = est.drift_correction(np.array([1.0]))
    np.testing.assert_allclose(drift.mean(axis=0), d_mean[0], rtol=1e-3, atol=1e-6)
    np.testing.assert_allclose(drift.std(axis=0), d_std[0], rtol=0.06)
    with pytest.raises(ValueError, match="forecast_error"):
        bare = make_controller("mpc", wind_samples=2)
        bare.reset(seed=0, infos=[{k: v for k, v in info.items() if k != "forecast_error"}])
        bare.act_batch(obs[None])
    with pytest.raises(ValueError, match="turbulence_forecast"):
        bare = make_controller("mpc", wind_samples=1, gust_state=True)
        bare.reset(seed=0, infos=[{k: v for k, v in info.items() if k != "turbulence_forecast"}])
        bare.act_batch(obs[None])
    with pytest.raises(ValueError, match="gust_state needs wind_samples"):
        make_controller("mpc", gust_state=True)


def test_sb3_loader_refuses_untrusted_files(tmp_path):
    sb3 = pytest.importorskip("stable_baselines3")
    env = gym.make("chute_env/LandingCalm-v0")
    model = sb3.PPO("MlpPolicy", env, n_steps=64, batch_size=32, seed=0, device="cpu")
    path = tmp_path / "model.zip"
    model.save(path)
    with pytest.raises(UntrustedFileError, match="unpickles"):
        SB3Policy(path)
    ctrl = SB3Policy(path, trust=True)
    obs, _ = env.reset(seed=0)
    assert 0 <= ctrl.act(obs) < 9
    # a manifest beside the file is no trust anchor: whoever made the file wrote its checksum too
    import json

    (tmp_path / "manifest.json").write_text(json.dumps({"algo": "PPO", "sha256": {"model.zip": sha256_of(path)}}))
    with pytest.raises(UntrustedFileError, match="manifest beside a file does not count"):
        SB3Policy(tmp_path)
    # a checksum the caller pinned on purpose is
    assert 0 <= SB3Policy(tmp_path, pinned_sha256=[sha256_of(path)]).act(obs) < 9
    with pytest.raises(ValueError, match="64 hexadecimal"):
        SB3Policy(tmp_path, pinned_sha256=["abc"])


def test_random_controller_is_seeded():
    a, b = make_controller("random"), make_controller("random")
    a.reset(seed=1)
    b.reset(seed=1)
    obs = np.zeros((4, 21))
    assert np.array_equal(a.act_batch(obs), b.act_batch(obs))


def test_shipped_policy_loads_verified_and_flies():
    pytest.importorskip("stable_baselines3")
    from chute_env.agents.sb3_policy import SHIPPED_POLICY_DIR

    if not (SHIPPED_POLICY_DIR / "manifest.json").is_file():
        pytest.skip("no shipped policy in this checkout")
    ctrl = make_controller("sb3")  # no trust needed: the checksums in manifest.json match
    res = fly_test_set("landing", lambda: ctrl, [1, 2, 3], 3)
    assert res["landed"].all() and np.all(np.isfinite(res["miss"]))
