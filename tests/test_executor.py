"""Sweeps on every executor (chute_env.executor): the same rows serial, in local processes and as local Ray tasks;
a Ray worker killed mid-chunk is retried with the same result; clear errors for what cannot work."""

import json
import os
import sys
from pathlib import Path

import pytest

from chute_env.cli import main
from chute_env.eval.benchmark import Suite, run_suite
from chute_env.executor import ExecutorError, make_executor

SUITE = Suite(levels=["landing_calm", "landing"], controllers=[{"name": "none"}, {"name": "heuristic"},
                                                              {"name": "random"}], drops=8, seed=30000, batch_size=2)


def _rows(result):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in result["results"]]


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    return run_suite(SUITE, tmp_path_factory.mktemp("serial") / "res", quiet=True)


def test_processes_and_chunking_give_the_serial_rows(serial, tmp_path):
    with make_executor("processes", workers=2) as ex:
        par = run_suite(SUITE, tmp_path / "res", quiet=True, executor=ex, chunk=4)
    assert _rows(par) == _rows(serial)
    with pytest.raises(ValueError, match="multiple of the suite's batch_size 2"):
        run_suite(SUITE, tmp_path / "res2", quiet=True, chunk=3)
    assert not (tmp_path / "res2").exists()


def test_ray_is_optional_and_says_which_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if not installed
    with pytest.raises(ExecutorError, match=r"pip install 'chute-env\[ray\]'"):
        make_executor("ray")
    assert main(["eval", "--suite", "smoke", "--ray", "--out", "unused"]) == 2


def test_local_ray_gives_the_serial_rows_and_survives_a_killed_worker(serial, tmp_path, monkeypatch):
    ray = pytest.importorskip("ray")
    monkeypatch.setenv("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    monkeypatch.setenv("RAY_USAGE_STATS_ENABLED", "0")
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False,
             object_store_memory=200 * 1024**2,
             runtime_env={"py_modules": [str(Path(__file__).parent)],
                          "env_vars": {"CHUTE_TEST_DIE_ONCE": str(tmp_path / "died")}})
    try:
        with make_executor("ray") as ex:  # attaches to the instance above
            par = run_suite(SUITE, tmp_path / "res", quiet=True, executor=ex, chunk=2)
            assert _rows(par) == _rows(serial)
            from tests.raytasks import die_once_then_fly

            jobs = [("landing", SUITE.controllers[1], [30000 + k], 1, None, False, (), None) for k in range(3)]
            first = ex.map(die_once_then_fly, jobs)
        assert (tmp_path / "died").exists()  # one worker really died and the task ran again
        from chute_env.eval.benchmark import fly_chunk

        assert [r["miss"] for r, _ in first] == [fly_chunk(j)[0]["miss"] for j in jobs]
        (tmp_path / "suite.yaml").write_text(json.dumps(SUITE.model_dump()))
        rc = main(["eval", "--suite", str(tmp_path / "suite.yaml"), "--ray", "--chunk", "4", "--quiet",
                   "--out", str(tmp_path / "cli")])
        assert rc == 0
        assert _rows(json.loads((tmp_path / "cli" / "results.json").read_text())) == _rows(serial)
    finally:
        ray.shutdown()


@pytest.mark.slow
def test_a_two_node_ray_cluster_gives_the_serial_rows(serial, tmp_path, monkeypatch):
    """A Ray cluster of two nodes (Ray's own test cluster: a head and a worker node on this machine, one CPU each,
    token authentication on, as `ray start --head` / `ray start --address` make): `chute eval --ray --address
    HOST:PORT` gives the serial rows, and chunks sent through the executor run on both nodes."""
    pytest.importorskip("ray")
    import ray
    from ray.cluster_utils import Cluster

    monkeypatch.setenv("RAY_USAGE_STATS_ENABLED", "0")
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    try:
        cluster.add_node(num_cpus=1)
        (tmp_path / "suite.yaml").write_text(json.dumps(SUITE.model_dump()))
        rc = main(["eval", "--suite", str(tmp_path / "suite.yaml"), "--ray", "--address", cluster.address,
                   "--quiet", "--out", str(tmp_path / "cli")])
        assert rc == 0
        assert _rows(json.loads((tmp_path / "cli" / "results.json").read_text())) == _rows(serial)
        assert not ray.is_initialized()  # the CLI let go of the cluster it connected to
        ray.init(address=cluster.address, log_to_driver=False,
                 runtime_env={"py_modules": [str(Path(__file__).parent)]})
        assert len([n for n in ray.nodes() if n["Alive"]]) == 2
        with make_executor("ray") as ex:
            from tests.raytasks import node_and_fly

            jobs = [("landing", SUITE.controllers[1], [30000 + k], 1, None, False, (), None) for k in range(4)]
            out = ex.map(node_and_fly, jobs)
        assert len({node for node, _ in out}) == 2
        from chute_env.eval.benchmark import fly_chunk

        assert [r["miss"] for _, (r, _) in out] == [fly_chunk(j)[0]["miss"] for j in jobs]
    finally:
        ray.shutdown()
        cluster.shutdown()


@pytest.mark.slow
def test_sysid_study_campaigns_are_the_same_in_worker_processes():
    """The study's task (one campaign: synth-drops, then chute sysid by filter error) gives the same row in a worker
    process."""
    from chute_env.eval.sysid_study import study_task

    jobs = [("breathing", 1000, "filter-error", 0.3, 6, 2)]
    with make_executor("processes", workers=1) as ex:
        par = ex.map(study_task, jobs)
    ser = [study_task(j) for j in jobs]
    strip = [{k: v for k, v in r.items() if k != "wall_s"} for r in (par[0], ser[0])]
    assert strip[0] == strip[1]


def test_sweep_over_two_fields_is_the_same_in_processes(tmp_path):
    """chute sweep's grid (wind speed x release altitude): each cell as its own seeded drops, the same rows serial
    and in 2 processes; more wind, a wider dispersion for the uncontrolled canopy; a bad key named."""
    from chute_env.eval.benchmark import ControllerEntry
    from chute_env.eval.sweep import parse_param, run_sweep

    params = [parse_param("wind.speed_ref_mps=4:12:2"), parse_param("release.altitude_agl_m=800:1500:2")]
    kw = dict(drops=6, seed=40000, batch_size=3)
    ser = run_sweep("landing", ControllerEntry(name="none"), params, out=tmp_path / "s", **kw)
    with make_executor("processes", workers=2) as ex:
        par = run_sweep("landing", ControllerEntry(name="none"), params, out=tmp_path / "p", executor=ex, chunk=3, **kw)
    strip = [[{k: v for k, v in c.items() if k != "wall_s"} for c in r["cells"]] for r in (ser, par)]
    assert strip[0] == strip[1] and len(strip[0]) == 4
    cells = {(c["wind.speed_ref_mps"], c["release.altitude_agl_m"]): c for c in ser["cells"]}
    assert cells[(12.0, 1500.0)]["mean_miss_m"] > cells[(4.0, 1500.0)]["mean_miss_m"]
    assert {"sweep.json", "sweep.csv", "sweep.md", "sweep.png"} <= {p.name for p in (tmp_path / "s").iterdir()}
    assert main(["sweep", "--param", "wind.no_such=1:2:2", "--drops", "2", "--out", str(tmp_path / "bad")]) == 2
    assert not (tmp_path / "bad").exists()


def test_train_fans_out_seeds_as_independent_runs(tmp_path, capsys):
    """fan_out.seeds: one run folder per seed, trained in 2 worker processes; each run's evaluations equal a run
    of the same config in this process (same seed, same machine: the same learning)."""
    from chute_env.train.config import expand_runs, load_train_config
    from chute_env.train.runner import train_task

    rc = main(["train", "--config", "smoke", "fan_out.seeds=[0, 1]", "--processes", "2", "--runs",
               str(tmp_path / "runs"), "--no-progress"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "smoke-s0" in out and "smoke-s1" in out
    runs = expand_runs(load_train_config("smoke", ["fan_out.seeds=[0, 1]"]))
    assert [r.seed for r in runs] == [0, 1]
    here = train_task((runs[1].model_dump(), str(tmp_path / "here")))
    there = sorted((tmp_path / "runs" / "smoke-s1").iterdir())
    assert len(there) == 1
    assert json.loads((there[0] / "eval.json").read_text()) == here["eval"]


def test_ctrl_c_cancels_the_workers_and_writes_nothing(tmp_path):
    """Ctrl-C (SIGINT to the process group, as a terminal sends it) during an eval on 2 worker processes: exit
    130, no result folder, no temporary folder, no worker left running."""
    import signal
    import subprocess
    import time

    (tmp_path / "in").mkdir()
    suite = tmp_path / "in" / "suite.yaml"
    suite.write_text(json.dumps(SUITE.model_copy(update={"drops": 200}).model_dump()))
    out = tmp_path / "res"
    # A shell starts background jobs with SIGINT ignored, and Python installs no KeyboardInterrupt handler then:
    # the child gets the terminal's default, whatever this test runner inherited (nohup, `&`).
    p = subprocess.Popen([sys.executable, "-m", "chute_env.cli", "eval", "--suite", str(suite), "--processes", "2",
                          "--out", str(out)], stderr=subprocess.PIPE, text=True, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        seen = []
        while not any("tasks" in x for x in seen):  # the first finished task: the workers are up and flying
            seen.append(p.stderr.readline())  # (a library's warning may come first)
            assert seen[-1], f"the eval ended before its first task: {seen}"
        time.sleep(1.0)
        os.killpg(p.pid, signal.SIGINT)
        assert p.wait(timeout=300) == 130
        assert "interrupted" in p.stderr.read()
    finally:  # never leave the eval and its workers flying behind a failed assertion
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert [q.name for q in tmp_path.iterdir()] == ["in"]
    for _ in range(240):  # the whole group is gone (terminated workers linger as zombies until reaped: 2 s here)
        try:
            os.killpg(p.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.25)
    else:
        pytest.fail("a worker process outlived the interrupted eval")
