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
