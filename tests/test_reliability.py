"""Reliability: every crash, accepted nonsense and partial output of issue 13, each as a test.

Command-line cases run through :func:`chute_env.cli.main` and check the contract: exit code 2 (bad input) or 1
(the system failed), one line on stderr naming the option, file or field, and output folders that are whole or
absent.
"""

import errno
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import chute_env  # noqa: F401  (registers the envs)
from chute_env import fileio
from chute_env.cli import main
from chute_env.droplog import DropLogError, read_drop_log, write_drop_log
from chute_env.envs.wrappers import ContinuousDriveAction
from chute_env.params import ConfigError
from chute_env.scenario import load_scenario
from chute_env.sysid.flight import FlightDataError, load_flight

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
SMOKE_SUITE = CONFIGS / "eval" / "smoke.yaml"


def _err_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def _tree(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def synth_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth") / "drop"
    assert main(["synth-drop", "--scenario", "calm", "--controller", "none", "--seed", "3", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def sim_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "drop"
    assert main(["simulate", "--scenario", "calm", "--seed", "2", "--out", str(out)]) == 0
    return out


def _copy_log(src: Path, dst: Path, meta_update: dict | None = None) -> Path:
    dst.mkdir(parents=True)
    for name in ("trajectory.csv", "wind.csv", "meta.json"):
        (dst / name).write_bytes((src / name).read_bytes())
    if meta_update is not None:
        meta = json.loads((src / "meta.json").read_text()) | meta_update
        (dst / "meta.json").write_text(json.dumps(meta))
    return dst


# -- crashes ---------------------------------------------------------------------------------------------------

def test_replay_of_a_synth_drop_log_as_measured_data(synth_dir, tmp_path, capsys):
    out = tmp_path / "synth.rrd"
    assert main(["replay", str(synth_dir), "--out", str(out), "--no-viewer"]) == 0
    assert out.stat().st_size > 10_000  # GPS track, attitude at the IMU's times, telemetry


def test_replay_of_a_log_with_only_time(tmp_path, capsys):
    d = tmp_path / "t_only"
    d.mkdir()
    (d / "trajectory.csv").write_text("t\n0\n0.5\n1.0\n")
    (d / "wind.csv").write_text("z,wx,wy\n0,1,2\n1000,3,4\n")
    (d / "meta.json").write_text(json.dumps({"format_version": 1, "kind": "measured"}))
    assert main(["replay", str(d), "--no-viewer"]) == 0
    assert (d / "replay.rrd").is_file()


@pytest.mark.parametrize("meta, msg", [
    ({"drop_zone_elevation_m": None}, "drop_zone_elevation_m"),
    ({"drop_zone_elevation_m": "150"}, "drop_zone_elevation_m"),
    ({"target_m": [0]}, "target_m"),
    ({"format_version": 2}, "format_version = 2"),
    ({"format_version": "1"}, "format_version"),
    ({"kind": "forecast"}, "kind = 'forecast'"),
    ({"system": {"masses": {"payload_kg": -5}}}, "masses.payload_kg"),
    ({"atmosphere": {"model": "mars"}}, "atmosphere.model"),
])
def test_bad_meta_is_named(sim_dir, tmp_path, capsys, meta, msg):
    d = _copy_log(sim_dir, tmp_path / "d", meta)
    with pytest.raises(DropLogError, match=msg):
        read_drop_log(d)
    assert main(["replay", str(d), "--no-viewer"]) == 2
    err = _err_line(capsys)
    assert "meta.json" in err and msg.split(" ")[0] in err


def test_deeply_nested_meta_json(sim_dir, tmp_path, capsys):
    d = _copy_log(sim_dir, tmp_path / "d")
    (d / "meta.json").write_text("[" * 100_000 + "]" * 100_000)
    assert main(["replay", str(d), "--no-viewer"]) == 2
    assert "meta.json" in _err_line(capsys)


@pytest.mark.parametrize("argv, names", [
    (["simulate", "--seed", "-1", "--out", "x"], "--seed"),
    (["demo", "--seed", "x"], "--seed"),
    (["eval", "--drops", "-1", "--out", "x"], "--drops"),
    (["bench", "--seconds", "-1"], "--seconds"),
    (["bench", "--seconds", "nan"], "--seconds"),
    (["bench", "--repeats", "0"], "--repeats"),
    (["bench", "--batch", "0"], "--batch"),
    (["validate", "--drops", "0"], "--drops"),
])
def test_bad_numbers_on_the_command_line(argv, names, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert names in _err_line(capsys)
    assert not any(tmp_path.iterdir())


def test_out_is_an_existing_file_or_a_foreign_folder(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("mine")
    assert main(["simulate", "--scenario", "calm", "--out", str(f)]) == 2
    assert "is not a folder" in _err_line(capsys) and f.read_text() == "mine"
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    assert main(["simulate", "--scenario", "calm", "--out", str(mine)]) == 2
    assert "is not a drop-log folder" in _err_line(capsys)
    assert main(["eval", "--suite", str(SMOKE_SUITE), "--out", str(mine), "--quiet"]) == 2
    assert "benchmark result folder" in _err_line(capsys)
    assert _tree(mine) == {"thesis.tex": b"precious"}


def test_unwritable_folder_and_disk_full(tmp_path, capsys, monkeypatch, sim_dir):
    def refuse(*a, **k):
        raise PermissionError(errno.EACCES, "Permission denied", str(tmp_path))

    monkeypatch.setattr(fileio.tempfile, "mkdtemp", refuse)
    assert main(["simulate", "--scenario", "calm", "--out", str(tmp_path / "a")]) == 1
    assert "Permission denied" in _err_line(capsys)
    monkeypatch.undo()

    old = _copy_log(sim_dir, tmp_path / "b")
    before = _tree(old)
    calls = []

    def full(path, data):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(path, data)

    real = fileio.write_file
    monkeypatch.setattr("chute_env.droplog.write_file", full)
    assert main(["simulate", "--scenario", "calm", "--seed", "5", "--out", str(old)]) == 1
    assert "No space left on device" in _err_line(capsys)
    assert _tree(old) == before  # the earlier log, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b"]  # no temporary folders beside it


def test_suite_controller_with_unknown_kwargs(tmp_path, capsys):
    suite = tmp_path / "s.yaml"
    suite.write_text(yaml.safe_dump({"controllers": [{"name": "mpc", "kwargs": {"replan_seconds": 3}}]}))
    assert main(["eval", "--suite", str(suite), "--out", str(tmp_path / "o")]) == 2
    err = _err_line(capsys)
    assert "s.yaml" in err and "controllers.0" in err and "replan_seconds" in err and "replan_s" in err


@pytest.mark.parametrize("source, msg", [
    ("raise RuntimeError('boom')\n", "raised RuntimeError while importing (line 1): boom"),
    ("def broken(:\n", "syntax error at line 1"),
    ("import no_such_module_anywhere\n", "cannot be imported"),
])
def test_effect_modules_that_fail(tmp_path, capsys, source, msg):
    mod = tmp_path / "fx.py"
    mod.write_text(source)
    assert main(["effects", "--effect-module", str(mod)]) == 2
    err = _err_line(capsys)
    assert "fx.py" in err and msg in err


def test_ctrl_c_in_eval_leaves_nothing(tmp_path, capsys, monkeypatch):
    from chute_env.eval import benchmark

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(benchmark, "fly_test_set", interrupt)
    out = tmp_path / "res"
    assert main(["eval", "--suite", str(SMOKE_SUITE), "--out", str(out), "--quiet", "--rrd",
                 str(tmp_path / "e.rrd")]) == 130
    assert "interrupted" in _err_line(capsys)
    assert not any(tmp_path.iterdir())


def test_nan_hyperparameter_is_named_before_anything_is_written(tmp_path, capsys):
    for value in ("nan", ".nan", "-1", "fast"):
        assert main(["train", "--config", str(CONFIGS / "train" / "smoke.yaml"), f"hyperparams.learning_rate={value}",
                     "--runs", str(tmp_path / "runs")]) == 2
        assert "hyperparams.learning_rate" in _err_line(capsys)
    assert not (tmp_path / "runs").exists()


def test_debug_shows_the_traceback_and_plain_runs_do_not(tmp_path):
    base = [sys.executable, "-m", "chute_env.cli"]
    r = subprocess.run(base + ["simulate", "--scenario", "nope", "--out", str(tmp_path / "o")], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 2 and "Traceback" not in r.stderr and r.stderr.count("\n") == 1
    r = subprocess.run(base + ["--debug", "simulate", "--scenario", "nope", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode != 0 and "Traceback" in r.stderr


# -- nonsense accepted -----------------------------------------------------------------------------------------

def _to_feet(src: Path, dst: Path) -> Path:
    log = read_drop_log(src)
    ft = 3.28084
    tr = {k: (v * ft if k in ("x", "y", "z", "vx", "vy", "vz") else v) for k, v in log.trajectory.items()}
    wind = dict(log.wind, z=log.wind["z"] * ft)
    meta = {k: v for k, v in log.meta.items() if k != "format_version"}
    meta["drop_zone_elevation_m"] = meta["drop_zone_elevation_m"] * ft
    write_drop_log(dst, tr, wind, meta)
    return dst


def test_sysid_refuses_a_log_in_feet(synth_dir, tmp_path, capsys):
    feet = _to_feet(synth_dir, tmp_path / "feet")
    with pytest.raises(FlightDataError, match="column 'z'.*3.3 x"):
        load_flight(feet)
    assert main(["sysid", str(feet), "--out", str(tmp_path / "rep"), "--no-plots", "--no-rrd", "--quiet"]) == 2
    err = _err_line(capsys)
    assert "trajectory.csv" in err and "feet" in err and not (tmp_path / "rep").exists()
    load_flight(synth_dir)  # the same log in metres is fine


def test_sysid_refuses_rates_in_degrees(synth_dir, tmp_path):
    log = read_drop_log(synth_dir)
    tr = {k: (np.degrees(v) if k in ("p", "q", "r") else v) for k, v in log.trajectory.items()}
    tr = {k: np.clip(v, -50, 50) if k in ("p", "q", "r") else v for k, v in tr.items()}
    write_drop_log(tmp_path / "deg", tr, log.wind, {k: v for k, v in log.meta.items() if k != "format_version"})
    with pytest.raises(FlightDataError, match=r"column '[pqr]'.*57 x"):
        load_flight(tmp_path / "deg")


def test_sysid_reads_noisy_rates_in_radians_and_refuses_negated_ones(tmp_path):
    """The rate check brackets the slope between the two regressions (slope_bracket): a body rate whose implied
    rate is twice as noisy as its signal regresses at about 0.2 on it, yet the bracket holds the true 1 (a
    radian log is read); rates in degrees or negated are refused, naming the column."""
    from chute_env.sysid.flight import RATE_SLOPE, slope_bracket

    rng = np.random.default_rng(5)
    true = np.sin(np.linspace(0.0, 60.0, 3000)) * 0.02
    implied = true + rng.normal(0.0, 0.03, true.size)
    measured = true + rng.normal(0.0, 0.01, true.size)
    lo, hi = slope_bracket(implied, measured)
    assert lo < RATE_SLOPE[0] and lo < 1.0 < hi <= RATE_SLOPE[1] * 3
    assert slope_bracket(implied, np.degrees(measured))[0] > RATE_SLOPE[1]
    assert slope_bracket(implied, -measured) == (0.0, 0.0)
    turning = tmp_path / "excite"  # riser pulls turn it: rates well above the check's floor
    assert main(["synth-drop", "--scenario", "sysid", "--controller", "excite", "--seed", "4", "--out",
                 str(turning)]) == 0
    load_flight(turning)
    log = read_drop_log(turning)
    tr = {k: (-v if k in ("p", "q", "r") else v) for k, v in log.trajectory.items()}
    write_drop_log(tmp_path / "neg", tr, log.wind, {k: v for k, v in log.meta.items() if k != "format_version"})
    with pytest.raises(FlightDataError, match=r"column '[pqr]'.*0.00-0.00 x the rate implied"):
        load_flight(tmp_path / "neg")


@pytest.mark.parametrize("overrides, msg", [
    ({"wind": {"type": "uniform", "uniform_mps": [80, 0]}}, "uniform_mps"),
    ({"wind": {"type": "table", "z_agl_m": [0, 100], "wx_mps": [1, 90], "wy_mps": [0, 0]}}, "wind speed 90.0"),
    ({"wind": {"type": "table", "z_agl_m": [100, 0], "wx_mps": [1, 1], "wy_mps": [0, 0]}}, "increasing"),
    ({"release": {"offset_m": [1e12, 0]}}, "offset_m"),
    ({"release": {"offset_m": [float("nan"), 0]}}, "offset_m"),
    ({"drop_zone": {"target_m": [0, -1e9]}}, "target_m"),
    ({"release": {"altitude_agl_m": float("inf")}}, "altitude_agl_m"),
])
def test_scenario_limits(overrides, msg):
    with pytest.raises(ConfigError, match=msg):
        load_scenario("default", overrides)


def test_writer_refuses_what_its_reader_rejects(sim_dir, tmp_path):
    log = read_drop_log(sim_dir)
    tr = dict(log.trajectory, x=log.trajectory["x"] + 1e12)
    with pytest.raises(DropLogError, match="column 'x'.*outside the range"):
        write_drop_log(tmp_path / "far", tr, log.wind, {"kind": "simulated"})
    assert not (tmp_path / "far").exists()
    write_drop_log(tmp_path / "near", log.trajectory, log.wind, {"kind": "simulated"})
    back = read_drop_log(tmp_path / "near")
    assert np.allclose(back.trajectory["x"], log.trajectory["x"], rtol=1e-8, atol=1e-6)


def test_explicit_overrides_win_over_the_randomisation():
    env = gym.make("chute_env/Landing-v0", release={"altitude_agl_m": 3000.0}, system={"masses": {"payload_kg": 700}})
    for seed in (0, 1):
        env.reset(seed=seed)
        setup = env.unwrapped._core.episodes[0].setup
        assert setup.release_u[2] - setup.z_ground_msl == pytest.approx(3000.0)
        assert setup.system.masses.payload_kg == 700
    env.reset(seed=2, options={"release": {"heading_deg": 33.0}})
    assert env.unwrapped._core.episodes[0].setup.heading_rad == pytest.approx(np.radians(33.0))
    with pytest.raises(ConfigError, match="both release.altitude_agl_m and randomize.release_altitude_agl_m"):
        gym.make("chute_env/Landing-v0", release={"altitude_agl_m": 3000.0},
                 randomize={"release_altitude_agl_m": [1000, 2000]})


def test_bench_python_api_limits():
    from chute_env.eval.bench import run_bench

    for kw in ({"batch_size": 0}, {"batch_seconds": 0.5}, {"repeats": 0}):
        with pytest.raises(ValueError):
            run_bench(**kw)


def test_step_after_the_episode_ended_is_an_error():
    env = gym.make("chute_env/LandingCalm-v0", release={"altitude_agl_m": 60.0})
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(0)
        done = term or trunc
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(0)
    env.reset(seed=1)
    env.step(0)


@pytest.mark.parametrize("action", [[np.nan, 0.0], [np.inf, 0.0], [1.5, 0.0], [0.1]])
def test_continuous_drive_rejects_non_finite_and_out_of_box(action):
    env = ContinuousDriveAction(gym.make("chute_env/LandingCalm-v0"))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="ContinuousDriveAction"):
        env.step(np.array(action, dtype=np.float32))
    env.step(np.array([1.0, -1.0], dtype=np.float32))


# -- partial or inconsistent outputs ---------------------------------------------------------------------------

def test_eval_disk_full_keeps_the_earlier_result_folder_whole(tmp_path, capsys, monkeypatch):
    from chute_env.eval import benchmark

    suite = tmp_path / "s.yaml"
    suite.write_text(yaml.safe_dump({"levels": ["landing_calm"], "controllers": [{"name": "none"}], "drops": 2,
                                     "batch_size": 2}))
    out = tmp_path / "res"
    assert main(["eval", "--suite", str(suite), "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    before = _tree(out)
    calls = []

    def full(path, data):
        calls.append(path)
        if path.name == "landing.png":
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return fileio.write_file(path, data)

    monkeypatch.setattr(benchmark, "write_file", full)
    assert main(["eval", "--suite", str(suite), "--out", str(out), "--quiet", "--drops", "1"]) == 1
    assert "No space left" in _err_line(capsys) and len(calls) == 4
    assert _tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res", "s.yaml"]


def test_failed_swap_leaves_the_old_drop_log(sim_dir, tmp_path, monkeypatch):
    old = _copy_log(sim_dir, tmp_path / "d")
    before = _tree(old)
    log = read_drop_log(sim_dir)
    real = os.rename
    calls = []

    def flaky(a, b):
        calls.append((a, b))
        if len(calls) == 2:  # the new folder into place
            raise OSError(errno.EIO, "Input/output error", str(b))
        return real(a, b)

    monkeypatch.setattr(fileio.os, "rename", flaky)
    tr = dict(log.trajectory, x=log.trajectory["x"] + 1.0)
    with pytest.raises(OSError):
        write_drop_log(old, tr, log.wind, {"kind": "simulated"})
    monkeypatch.undo()
    assert _tree(old) == before and read_drop_log(old).meta == json.loads(before["meta.json"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]


def test_sigterm_during_simulate_leaves_no_temporary_files(tmp_path, capsys, monkeypatch):
    import chute_env.droplog as droplog

    real = droplog.write_file

    def write_then_term(path, data):
        real(path, data)
        os.kill(os.getpid(), signal.SIGTERM)  # delivered here, in the middle of writing the folder

    monkeypatch.setattr(droplog, "write_file", write_then_term)
    assert main(["simulate", "--scenario", "calm", "--out", str(tmp_path / "d")]) == 143
    assert "terminated" in _err_line(capsys)
    assert not any(tmp_path.iterdir())


def test_ship_checks_the_run_before_writing(tmp_path, capsys):
    from chute_env.agents.sb3_policy import SHIPPED_POLICY_DIR

    dest = tmp_path / "policy"
    import shutil

    shutil.copytree(SHIPPED_POLICY_DIR, dest)
    before = _tree(dest)
    run = tmp_path / "run"
    run.mkdir()
    (run / "best_model.zip").write_bytes(b"new model")
    (run / "run.json").write_text("{}")
    (run / "monitor.csv").write_text("")
    assert main(["train", "--ship", str(run), "--dest", str(dest)]) == 2
    assert "config.yaml" in _err_line(capsys)
    assert _tree(dest) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["policy", "run"]


@pytest.mark.parametrize("field, value, msg", [
    ("temperature_offset_k", -300.0, "DropSetup.temperature_offset_k = -300.0"),
    ("temperature_offset_k", float("nan"), "DropSetup.temperature_offset_k = nan"),
    ("release_u", np.array([0.0, 0.0, 30000.0]), "outside the atmosphere model's range"),
    ("z_ground_msl", float("inf"), "DropSetup.z_ground_msl"),
    ("heading_rad", float("nan"), "DropSetup.heading_rad"),
])
def test_the_simulator_api_names_a_bad_field(field, value, msg):
    """What MPC, sysid and users' scripts call is validated too: an error naming the field, never a clamp."""
    from chute_env.params import SystemParams
    from chute_env.simulator import DropSetup, Simulator
    from chute_env.wind import WindProfile

    args = dict(system=SystemParams.default(), wind=WindProfile.uniform(0.0, 0.0),
                release_u=np.array([0.0, 0.0, 1650.0]), z_ground_msl=150.0) | {field: value}
    with pytest.raises(ValueError, match=msg.replace("(", r"\(").replace(")", r"\)")):
        DropSetup(**args)
    with pytest.raises(ValueError, match="physics_dt"):
        Simulator(physics_dt=float("nan"))


def test_a_failed_output_leaves_no_parent_folders_it_made(tmp_path, capsys, monkeypatch):
    import chute_env.droplog as droplog

    def full(path, data):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(droplog, "write_file", full)
    assert main(["simulate", "--scenario", "calm", "--out", str(tmp_path / "a" / "b" / "drop")]) == 1
    assert "No space left" in _err_line(capsys)
    assert not any(tmp_path.iterdir())
