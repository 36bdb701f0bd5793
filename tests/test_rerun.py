"""Rerun logging: files written into a temporary folder and read back with Rerun's own reader."""

import gymnasium as gym
import numpy as np
import pytest

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

from chute_env.agents import make_controller  # noqa: E402
from chute_env.cli import main  # noqa: E402
from chute_env.envs.wrappers import RerunEpisodes  # noqa: E402
from chute_env.rerun_log import RrdFile, log_drop  # noqa: E402
from chute_env.rollout import run_scenario  # noqa: E402
from chute_env.scenario import load_scenario  # noqa: E402


def read_entities(path):
    """{entity path: (rows, record batches)} of the recording in an .rrd file."""
    out = {}
    for ch in RrdReader(path).stream().to_chunks():
        rows, batches = out.get(ch.entity_path, (0, []))
        out[ch.entity_path] = (rows + ch.num_rows, batches + [ch.to_record_batch()])
    return out


def _column(batches, suffix):
    vals = []
    for b in batches:
        name = next(n for n in b.schema.names if n.endswith(suffix))
        vals += b.column(name).to_pylist()
    return vals


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    scen = load_scenario("default")
    sim = run_scenario(scen, make_controller("heuristic"), [0])
    tr = sim.trajectory(0)
    cols = {k: v for k, v in tr.items() if k != "state"}
    path = tmp_path_factory.mktemp("rrd") / "drop.rrd"
    with RrdFile(path) as f:
        log_drop(f.rec, cols, z_ground=150.0, miss_m=sim.summary(0)["miss_distance_m"])
    return path, sim, tr


def test_entity_layout(logged):
    path, _, _ = logged
    ents = read_entities(path)
    for e in ("/world/ground", "/world/target", "/world/target/ring_50", "/world/target/ring_100", "/drop/trail",
              "/drop/system", "/drop/system/canopy", "/drop/system/lines", "/drop/system/risers",
              "/drop/system/payload", "/drop/follow", "/drop/air_velocity", "/drop/wind", "/drop/events",
              "/drop/plots/altitude_agl", "/drop/plots/descent_rate", "/drop/plots/distance_to_target",
              "/drop/plots/l1", "/drop/plots/action", "/drop/plots/alpha_sp_deg", "/drop/plots/roll_deg",
              "/drop/plots/wind_x"):
        assert e in ents, e


def test_sample_count_equals_simulated_steps(logged):
    path, sim, tr = logged
    ents = read_entities(path)
    steps = len(sim.history[0]) - 1  # the first row is the release state
    assert steps == int(np.ceil(sim.t[0] / sim.physics_dt - 1e-9))
    assert ents["/drop/system"][0] == steps + 1
    assert ents["/drop/plots/altitude_agl"][0] == steps + 1


def test_logged_positions_equal_the_trajectory(logged):
    path, sim, tr = logged
    ents = read_entities(path)
    trans = np.array(_column(ents["/drop/system"][1], "translation"), dtype=float).reshape(-1, 3)
    o = tr["state"][:, :3] - np.array([0.0, 0.0, 150.0])
    assert np.allclose(trans, o, atol=2e-3)  # float32 storage of ~1e3 m values
    alt = np.array(_column(ents["/drop/plots/altitude_agl"][1], "scalars"), dtype=float).ravel()
    assert np.allclose(alt, tr["z"] - 150.0, atol=1e-9)
    texts = _column(ents["/drop/events"][1], "text")
    assert str(texts[0]).startswith("['release") or "release" in str(texts[0])
    assert "touchdown, miss" in str(texts[-1])


def test_drop_log_conversion_and_replay_need_no_display(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    folders = []
    for ctrl in ("none", "heuristic"):
        out = tmp_path / ctrl
        assert main(["simulate", "--scenario", "calm", "--controller", ctrl, "--out", str(out)]) == 0
        folders.append(str(out))
    capsys.readouterr()
    assert main(["replay", *folders, "--out", str(tmp_path / "overlay.rrd")]) == 0
    msg = capsys.readouterr().out
    assert "No display here" in msg and "rerun --web-viewer" in msg
    ents = read_entities(tmp_path / "overlay.rrd")
    assert "/drops/none/system" in ents and "/drops/heuristic/system" in ents  # overlay, one prefix each
    assert main(["replay", str(tmp_path / "overlay.rrd")]) == 0


def test_simulate_rrd_beside_drop_log(tmp_path, capsys):
    assert main(["simulate", "--scenario", "calm", "--out", str(tmp_path / "d"), "--rrd",
                 str(tmp_path / "d" / "drop.rrd")]) == 0
    assert "/drop/system" in read_entities(tmp_path / "d" / "drop.rrd")


def test_wrapper_records_every_nth_episode(tmp_path):
    env = RerunEpisodes(gym.make("chute_env/LandingCalm-v0", episode={"time_limit_s": 20.0}),
                        folder=str(tmp_path / "eps"), every=2)
    for ep in range(5):
        env.reset(seed=ep)
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(0)
            done = term or trunc
        assert len(env.unwrapped._core.sim.history[0]) <= 20 / 0.05 + 2  # only the running episode is kept
    files = sorted((tmp_path / "eps").glob("*.rrd"))
    assert [f.name for f in files] == ["episode_000001.rrd", "episode_000003.rrd", "episode_000005.rrd"]
    assert "/drop/system" in read_entities(files[0])


def test_render_mode_rerun(tmp_path):
    env = gym.make("chute_env/LandingCalm-v0", render_mode="rerun", rerun_dir=str(tmp_path),
                   episode={"time_limit_s": 10.0})
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(1)
        done = term or trunc
    assert len(list(tmp_path.glob("*.rrd"))) == 1


def test_eval_rrd(tmp_path):
    from chute_env.eval.benchmark import Suite, run_suite

    suite = Suite.model_validate({"levels": ["landing_calm"], "controllers": [{"name": "heuristic"}], "drops": 2,
                                  "seed": 3, "batch_size": 2})
    run_suite(suite, tmp_path / "r", quiet=True, rrd=tmp_path / "eval.rrd")
    ents = read_entities(tmp_path / "eval.rrd")
    assert "/eval/landing_calm/heuristic/seed_3/system" in ents
    assert "/eval/landing_calm/heuristic/seed_4/trail" in ents
    assert ents["/eval/landing_calm/heuristic/touchdowns"][0] == 1


def test_airdrop_recording_shows_the_phases(tmp_path, capsys):
    """chute airdrop --rrd: the opening force plot, the phase plot, the canopy scaled through inflation, and the
    phases, the snatch and full open as events, in time order."""
    out = tmp_path / "drop"
    assert main(["airdrop", "--altitude-m", "400", "--out", str(out), "--rrd", "drop.rrd", "--json"]) == 0
    capsys.readouterr()
    ents = read_entities(out / "drop.rrd")
    assert "/drop/plots/opening_force_kn" in ents and "/drop/plots/phase" in ents
    force = np.array(_column(ents["/drop/plots/opening_force_kn"][1], "scalars"), dtype=float).ravel()
    assert 30.0 < force.max() < 80.0  # kN: a G-12D's opening
    batches = [b for b in ents["/drop/system/canopy"][1] if any(n.endswith("scale") for n in b.schema.names)]
    scale = np.array(_column(batches, "scale"), dtype=float).reshape(-1, 3)
    assert scale[:, 0].min() < 0.1 and scale[-1, 0] == pytest.approx(scale[:, 0].max())
    texts = [str(x) for x in _column(ents["/drop/events"][1], "text")]
    joined = " ".join(texts)
    assert "release from the aircraft" in texts[0]
    for word in ("phase: deployment", "snatch", "phase: inflation", "peak opening force", "full open",
                 "phase: descent", "touchdown"):
        assert word in joined, word
    assert joined.index("snatch") < joined.index("full open") < joined.index("touchdown")


def test_close_up_follows_the_payload(logged):
    """The close-up view's origin, /drop/follow, is the container centroid (translation only), so the view keeps the
    system in frame while it swings."""
    path, _, tr = logged
    ents = read_entities(path)
    batches = [b for b in ents["/drop/follow"][1] if any(n.endswith("translation") for n in b.schema.names)]
    trans = np.array(_column(batches, "translation"), dtype=float).reshape(-1, 3)
    assert np.allclose(trans, np.stack([tr["x"], tr["y"], tr["z"] - 150.0], axis=1), atol=2e-3)
    assert not any(n.endswith("quaternion") for b in batches for n in b.schema.names)
