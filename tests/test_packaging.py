"""The package as a user installs it: a wheel that works from any folder, light imports, Gymnasium's own vector
modes and RL Zoo."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import chute_env  # noqa: F401  (registers the envs)
from chute_env.envs import LEVELS

ROOT = Path(__file__).resolve().parent.parent
HEAVY = ("pysindy", "statsmodels", "torch", "rerun", "stable_baselines3", "matplotlib")


def _run(args, **kw):
    return subprocess.run(args, capture_output=True, text=True, timeout=900, **kw)


def test_import_and_help_stay_light():
    code = ("import sys, contextlib, io\n"
            "import chute_env\n"
            "from chute_env import cli\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    try:\n"
            "        cli.main(['--help'])\n"
            "    except SystemExit:\n"
            "        pass\n"
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))\n")
    r = _run([sys.executable, "-c", code])
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


@pytest.fixture(scope="module")
def wheel_site(tmp_path_factory):
    """The project built as a wheel and installed (without dependencies) into a folder of its own."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"  # a copy, so the build leaves no build/ or egg-info in the checkout
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".git", "build", "*.egg-info", "__pycache__", ".venv",
                                                             "runs", "results*", "demo-drop"))
    r = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp / "dist"),
              str(src)])
    assert r.returncode == 0, r.stderr[-2000:]
    wheels = list((tmp / "dist").glob("chute_env-*.whl"))
    assert len(wheels) == 1
    site = tmp / "site"
    r = _run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheels[0])])
    assert r.returncode == 0, r.stderr[-2000:]
    return site


@pytest.mark.slow  # about 2 minutes: every kernel compiles afresh for the wheel's own copy of the package
def test_wheel_works_from_an_empty_folder(wheel_site, tmp_path):
    cwd = tmp_path / "empty"
    (cwd / "configs" / "scenarios").mkdir(parents=True)
    (cwd / "configs" / "scenarios" / "landing.yaml").write_text("not: [a scenario\n")  # must not shadow anything
    env = dict(os.environ, PYTHONPATH=str(wheel_site))
    code = ("import json, gymnasium as gym, chute_env\n"
            "from chute_env.agents import make_controller\n"
            "from chute_env.scenario import available_scenarios\n"
            "import chute_env.importers.ulog, chute_env.importers.dataflash, chute_env.importers.textlogs\n"
            f"ids = {sorted(LEVELS)!r}\n"
            "for i in ids:\n"
            "    e = gym.make(i); e.reset(seed=0); e.step(0)\n"
            "make_controller('sb3')\n"
            "print(json.dumps({'file': chute_env.__file__, 'scenarios': available_scenarios()}))\n")
    r = _run([sys.executable, "-c", code], cwd=cwd, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["file"].startswith(str(wheel_site))
    assert {"default", "landing", "landing_calm", "landing_gusty", "calm", "sysid"} <= set(out["scenarios"])
    cli = [sys.executable, "-m", "chute_env.cli"]
    r = _run(cli + ["demo", "--out", "d"], cwd=cwd, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    assert (cwd / "d" / "trajectory.csv").is_file() and (cwd / "d" / "drop.rrd").is_file()
    r = _run(cli + ["eval", "--suite", "smoke", "--drops", "2", "--out", "res", "--quiet"], cwd=cwd, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    assert len(json.loads((cwd / "res" / "results.json").read_text())["results"]) == 9


def test_every_package_folder_is_declared():
    """A sub-package missing from pyproject's list works from a checkout and is silently absent from a wheel."""
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    declared = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "chute_env").rglob("__init__.py")
             if "__pycache__" not in p.parts}
    assert found <= declared


def test_user_configs_come_only_from_an_explicit_path(tmp_path, monkeypatch):
    from chute_env.config_files import ENV_VAR
    from chute_env.scenario import available_scenarios, load_scenario

    monkeypatch.chdir(tmp_path)
    (tmp_path / "configs" / "scenarios").mkdir(parents=True)
    (tmp_path / "configs" / "scenarios" / "mine.yaml").write_text("release: {altitude_agl_m: 700}\n")
    assert "mine" not in available_scenarios()
    monkeypatch.setenv(ENV_VAR, str(tmp_path / "configs"))
    assert "mine" in available_scenarios()
    assert load_scenario("mine").release.altitude_agl_m == 700
    assert load_scenario(tmp_path / "configs" / "scenarios" / "mine.yaml").name == "mine"


@pytest.mark.parametrize("mode", ["sync", "async", "vector_entry_point"])
def test_make_vec_matches_single_envs(mode):
    n, seed = 3, 5
    venv = gym.make_vec("chute_env/Landing-v0", num_envs=n, vectorization_mode=mode)
    singles = [gym.make("chute_env/Landing-v0") for _ in range(n)]
    obs, info = venv.reset(seed=seed)
    for i, env in enumerate(singles):
        o, inf = env.reset(seed=seed + i)
        assert np.array_equal(obs[i], o)
        assert np.array_equal(info["forecast_wind"]["w_xy"][i], inf["forecast_wind"]["w_xy"])
        assert info["z_ground_msl"][i] == inf["z_ground_msl"]
    rng = np.random.default_rng(0)
    for _ in range(25):
        a = rng.integers(0, 9, size=n)
        obs, rew, term, trunc, _ = venv.step(a)
        for i, env in enumerate(singles):
            o, r, te, tr, _ = env.step(int(a[i]))
            assert np.array_equal(obs[i], o) and rew[i] == r and term[i] == te and trunc[i] == tr
    venv.close()


def test_reset_info_stacks_for_every_level():
    for env_id in LEVELS:
        venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="sync")
        for seed in (0, 11):
            _, info = venv.reset(seed=seed)
            w = info["forecast_wind"]["w_xy"]
            assert w.shape[0] == 2 and np.all(np.isfinite(w))
        venv.close()


@pytest.mark.slow  # about a minute: RL Zoo's own process, its imports and a short training
def test_rl_zoo_trains_with_the_shipped_hyperparameters(tmp_path):
    pytest.importorskip("rl_zoo3")
    conf = ROOT / "configs" / "rl_zoo" / "ppo.yml"
    import yaml

    entries = yaml.safe_load(conf.read_text())
    assert set(entries) == set(LEVELS)
    r = _run([sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "chute_env/LandingCalm-v0",
              "--gym-packages", "chute_env", "--conf-file", str(conf), "-n", "2048", "--seed", "0",
              "--log-folder", str(tmp_path / "logs"), "--eval-freq", "-1", "--n-eval-envs", "1"],
             cwd=tmp_path, env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert r.returncode == 0, (r.stdout[-2000:], r.stderr[-3000:])
    assert list((tmp_path / "logs" / "ppo").glob("chute_env-LandingCalm-v0_1/*.zip"))
