"""Gymnasium environments: registration, API checks, seeding, batching parity, wrappers, bad input."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import chute_env
from chute_env.envs import LEVELS, register_envs
from chute_env.envs.vector import LandingVectorEnv
from chute_env.envs.wrappers import ContinuousDriveAction, nearest_command
from chute_env.observation import OBSERVATION_FIELDS
from chute_env.params import ConfigError


def test_registration_is_idempotent():
    before = {k for k in gym.registry if k.startswith("chute_env/")}
    register_envs()
    register_envs()
    assert {k for k in gym.registry if k.startswith("chute_env/")} == before == set(LEVELS)
    env = gym.make("chute_env:chute_env/Landing-v0")
    assert env.unwrapped.base_scenario.name == "landing"


@pytest.mark.parametrize("env_id", sorted(LEVELS))
def test_gymnasium_check_env(env_id):
    env = gym.make(env_id).unwrapped
    check_env(env, skip_render_check=True)


@pytest.mark.parametrize("env_id", sorted(LEVELS))
def test_sb3_check_env(env_id):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env as sb3_check

    sb3_check(gym.make(env_id).unwrapped, warn=True)


def _episode(env, seed, actions=None, max_steps=2000):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for k in range(max_steps):
        a = 0 if actions is None else actions[k % len(actions)]
        obs, r, term, trunc, info = env.step(a)
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            return np.array(out), np.array(rewards), info
    raise AssertionError("episode did not end")


def test_seeded_determinism_and_variation():
    env = gym.make("chute_env/Landing-v0")
    a = _episode(env, 3, [0, 1, 5])
    b = _episode(env, 3, [0, 1, 5])
    c = _episode(env, 4, [0, 1, 5])
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0][0], c[0][0])
    info = a[2]
    assert {"miss_distance_m", "touchdown_velocity", "actuations", "is_success"} <= set(info)
    assert info["is_success"] == (info["miss_distance_m"] < 50.0)


def test_episode_randomisation_covers_the_ranges():
    env = gym.make("chute_env/Landing-v0").unwrapped
    masses, elevations, alts = [], [], []
    for s in range(30):
        env.reset(seed=s)
        ep = env._core.episodes[0]
        masses.append(ep.setup.system.masses.payload_kg)
        elevations.append(ep.setup.z_ground_msl)
        alts.append(ep.setup.release_u[2] - ep.setup.z_ground_msl)
    assert 700 <= min(masses) and max(masses) <= 1100 and np.std(masses) > 50
    assert 0 <= min(elevations) and max(elevations) <= 1500 and np.std(elevations) > 200
    assert 1200 <= min(alts) and max(alts) <= 1800


def _doc_number(text: str) -> float:
    """'-pi/2', 'pi', '50000' as written in the env docstring's table."""
    t = text.strip().replace("pi", str(np.pi))
    num, _, den = t.partition("/")
    return float(num) / (float(den) if den else 1.0)


def test_documented_tables_match_the_spaces_and_the_riser_commands():
    """Parse the Action and Observation tables of the env docstring (what users read) and compare them with the
    spaces the env really has (v0: the first 21 rows; v1: all 27) and the riser command of every action."""
    from chute_env.actuators import ACTION_PRESSURE
    from chute_env.observation import ESTIMATE_FIELDS

    env = gym.make("chute_env/Landing-v0")
    space = gym.make("chute_env/Landing-v1").observation_space
    fields = OBSERVATION_FIELDS + ESTIMATE_FIELDS
    doc = chute_env.envs.landing.__doc__
    rows = [[c.strip() for c in line.split("|")[1:-1]] for line in doc.splitlines()
            if line.startswith("| ") and line.split("|")[1].strip().isdigit()]
    actions = [r for r in rows if len(r) == 3]
    observations = [r for r in rows if len(r) == 6]
    assert env.action_space.n == len(actions) == 9
    for a, (num, _, vented) in enumerate(actions):
        risers = [] if vented == "none" else [int(k) for k in vented.split(",")]
        assert int(num) == a
        assert [k + 1 for k in range(4) if ACTION_PRESSURE[a, k] == 0.0] == sorted(risers), f"action {a}"
    assert space.shape == (len(observations),) and env.observation_space.shape == (len(OBSERVATION_FIELDS),)
    np.testing.assert_array_equal(env.observation_space.low, space.low[:len(OBSERVATION_FIELDS)])
    for i, (num, name, unit, frame, lo, hi) in enumerate(observations):
        assert int(num) == i
        assert name.split(":")[0] == fields[i][0]
        assert unit == fields[i][1] and frame.split()[0] == fields[i][2].split()[0]
        assert space.low[i] == pytest.approx(_doc_number(lo), rel=1e-6), name
        assert space.high[i] == pytest.approx(_doc_number(hi), rel=1e-6), name


def test_batched_env_reproduces_single_envs():
    n, seed = 3, 11
    venv = LandingVectorEnv(num_envs=n, scenario="landing")
    singles = [gym.make("chute_env/Landing-v0").unwrapped for _ in range(n)]
    obs_v, _ = venv.reset(seed=seed)
    obs_s = [e.reset(seed=seed + i)[0] for i, e in enumerate(singles)]
    assert np.allclose(obs_v, np.array(obs_s), atol=1e-9)
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(400):
        acts = rng.integers(0, 9, size=n)
        obs_v, r_v, term_v, trunc_v, info_v = venv.step(acts)
        for i, e in enumerate(singles):
            o, r, term, trunc, info = e.step(int(acts[i]))
            assert r == pytest.approx(r_v[i], abs=1e-9) and term == term_v[i] and trunc == trunc_v[i]
            if term or trunc:
                ended += 1
                assert np.allclose(info_v["final_obs"][i], o, atol=1e-9)
                assert info_v["final_info"]["miss_distance_m"][i] == pytest.approx(info["miss_distance_m"])
                o, _ = e.reset()  # same step autoreset, continuing the generator
            assert np.allclose(obs_v[i], o, atol=1e-9)
    assert ended >= n  # every drop went through at least one autoreset


def test_make_vec_uses_the_native_vector_env():
    venv = gym.make_vec("chute_env/LandingCalm-v0", num_envs=2)
    assert isinstance(venv, LandingVectorEnv)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (2, len(OBSERVATION_FIELDS))
    one = gym.make_vec("chute_env/LandingCalm-v0", num_envs=1)
    o1, _ = one.reset(seed=0)
    assert np.allclose(o1[0], obs[0])


def test_pickling():
    env = gym.make("chute_env/Landing-v0")
    env.reset(seed=2)
    env.step(3)
    clone = pickle.loads(pickle.dumps(env))
    a = env.step(5)
    b = clone.step(5)
    assert np.array_equal(a[0], b[0]) and a[1] == b[1]


def test_overrides_by_make_and_reset_options():
    env = gym.make("chute_env/Landing-v0", wind={"speed_ref_mps": 0.0}, randomize={"wind_speed_ref_mps": None})
    env.reset(seed=0)
    assert env.unwrapped._core.episodes[0].scenario.wind.speed_ref_mps == 0.0
    env.reset(seed=0, options={"drop_zone": {"elevation_m": 1000.0}, "randomize": {"drop_zone_elevation_m": None}})
    assert env.unwrapped._core.episodes[0].setup.z_ground_msl == 1000.0


@pytest.mark.parametrize("kwargs, field", [
    ({"wind": {"speed_ref_mps": -1.0}}, "wind.speed_ref_mps"),
    ({"release": {"altitude": 100}}, "release.altitude"),
    ({"randomize": {"payload_mass_kg": [900, 800]}}, "payload_mass_kg"),
])
def test_bad_overrides_name_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        gym.make("chute_env/Landing-v0", **kwargs)


def test_bad_reset_option_and_action():
    env = gym.make("chute_env/Landing-v0").unwrapped
    with pytest.raises(ConfigError, match="bogus"):
        env.reset(seed=0, options={"bogus": 1})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="0..8"):
        env.step(9)


def test_continuous_wrapper_maps_to_nearest_command():
    # heading north (cos 1, sin 0): pair (1, 2) drives towards -y_b = west
    assert nearest_command(np.array([-1.0, 0.0]), 1.0, 0.0) == 5
    assert nearest_command(np.array([0.0, 0.0]), 1.0, 0.0) == 0
    # one riser (1) drives towards 225 deg (south-west) at strength 0.71
    assert nearest_command(np.array([-0.5, -0.5]), 1.0, 0.0) == 1
    env = ContinuousDriveAction(gym.make("chute_env/LandingCalm-v0"))
    assert env.action_space.shape == (2,)
    env.reset(seed=0)
    obs, r, term, trunc, info = env.step(np.array([0.7, -0.7], dtype=np.float32))
    assert info["actuations"] == 1


def test_rgb_render():
    env = gym.make("chute_env/LandingCalm-v0", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(5):
        env.step(1)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3 and img.shape[0] > 100
    assert img.std() > 5  # something is drawn


def test_reward_terms_follow_config():
    """Turning off shaping and actuation cost leaves only the end term: -miss/scale (+ bonus on success)."""
    env = gym.make("chute_env/LandingCalm-v0", reward={"progress_weight": 0.0, "actuation_cost": 0.0,
                                                       "success_bonus": 0.0, "miss_weight": 2.0})
    _, rewards, info = _episode(env, 0, [1])
    assert np.all(rewards[:-1] == 0.0)
    assert rewards[-1] == pytest.approx(-2.0 * info["miss_distance_m"] / 100.0)


@pytest.mark.parametrize("n", [1, 3])
def test_sb3_vecenv_adapter(n):
    pytest.importorskip("stable_baselines3")
    from chute_env.envs.sb3_vec import SB3LandingVecEnv

    venv = SB3LandingVecEnv(num_envs=n, scenario="landing_calm", seed=0, episode={"time_limit_s": 30.0})
    obs = venv.reset()
    assert obs.shape == (n, len(OBSERVATION_FIELDS))
    done_seen = False
    for _ in range(35):
        obs, rew, dones, infos = venv.step(np.zeros(n, dtype=np.int64))
        for i in np.flatnonzero(dones):
            done_seen = True
            assert infos[i]["TimeLimit.truncated"] is True
            assert infos[i]["terminal_observation"].shape == (len(OBSERVATION_FIELDS),)
            assert not np.array_equal(infos[i]["terminal_observation"], obs[i])  # obs is already the next episode
    assert done_seen


def test_heading_frame_turns_horizontal_pairs():
    from chute_env.observation import OBS_INDEX, heading_frame

    o = np.zeros(len(OBSERVATION_FIELDS), dtype=np.float32)
    o[OBS_INDEX["dx"]], o[OBS_INDEX["dy"]] = 100.0, 0.0  # the canopy is 100 m east of the target
    o[OBS_INDEX["cos_yaw"]], o[OBS_INDEX["sin_yaw"]] = 0.0, 1.0  # heading east
    h = heading_frame(o)
    assert h[OBS_INDEX["dx"]] == pytest.approx(100.0) and h[OBS_INDEX["dy"]] == pytest.approx(0.0)  # all forward
    o[OBS_INDEX["cos_yaw"]], o[OBS_INDEX["sin_yaw"]] = 1.0, 0.0  # heading north: east is to the right
    h = heading_frame(o)
    assert h[OBS_INDEX["dx"]] == pytest.approx(0.0) and h[OBS_INDEX["dy"]] == pytest.approx(100.0)
    assert np.linalg.norm(heading_frame(np.tile(o, (3, 1)))[:, :2], axis=1) == pytest.approx(100.0)
