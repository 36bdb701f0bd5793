"""Batching, seeding, ground contact and step settings of the Simulator."""

import numpy as np
import pytest

from chute_env.agents import make_controller
from chute_env.dynamics import LANDED
from chute_env.rollout import run_scenario
from chute_env.scenario import load_scenario
from chute_env.simulator import PARALLEL_MIN_DROPS, Simulator

from .helpers import calm_setup, fly


def test_batched_equals_single_runs():
    """A batch large enough for the threaded kernel; drops equal their own one-drop (serial) runs bit for bit."""
    scen = load_scenario("default")
    seeds = list(range(100, 100 + PARALLEL_MIN_DROPS))
    batch = run_scenario(scen, make_controller("none"), seeds, record=False)
    for k, s in [(0, seeds[0]), (17, seeds[17]), (63, seeds[63])]:
        single = run_scenario(scen, make_controller("none"), [s], record=False)
        assert np.array_equal(single.X[0], batch.X[k])
        assert single.t[0] == batch.t[k]


def test_same_seed_same_drop_and_different_seed_differs():
    scen = load_scenario("default")
    a = run_scenario(scen, make_controller("pointing"), [1], record=False)
    b = run_scenario(scen, make_controller("pointing"), [1], record=False)
    c = run_scenario(scen, make_controller("pointing"), [2], record=False)
    assert np.array_equal(a.X, b.X)
    assert not np.array_equal(a.X, c.X)


def test_touchdown_is_interpolated_to_the_ground(system):
    sim = fly([calm_setup(system, pitch_rad=0.1)])
    assert sim.status[0] == LANDED
    tr = sim.trajectory(0)
    half = system.geometry.payload_size_m / 2
    # the container centroid is half an edge above the ground (within the tilt's effect)
    assert tr["z"][-1] - 150.0 == pytest.approx(half, abs=0.02)
    assert tr["t"][-1] == pytest.approx(sim.t[0])
    assert np.all(np.diff(tr["t"]) > 0) and np.diff(tr["t"]).max() <= 0.05 + 1e-12
    s = sim.summary(0)
    assert s["flight_time_s"] == pytest.approx(sim.t[0])
    assert s["touchdown_velocity_mps"][2] < -8.0


def test_the_risers_stop_at_the_contact(system):
    """A riser still venting when the container touches down: its pressure stops at the contact, interpolated in the
    step as the state is, so the riser lengths the simulator ends on are the recorded contact row's, not the full
    step's (a replay's touchdown riser then moved in steps of the physics step as a parameter moved the contact
    within it: a jag in the identification cost, docs/sysid.md section 2)."""
    t_land = fly([calm_setup(system)], record=False).t[0]
    sim = fly([calm_setup(system)], actions=lambda t: 1 if t >= t_land - 1.5 else 0)
    tr = sim.trajectory(0)
    last = np.array([tr[f"l{k + 1}"][-1] for k in range(4)])
    before = np.array([tr[f"l{k + 1}"][-2] for k in range(4)])
    assert sim.status[0] == LANDED and np.abs(last - before).max() > 1e-3  # still moving at the contact
    np.testing.assert_allclose(sim.lbar[0], last, rtol=0, atol=1e-12)


def test_landed_drops_stay_put(system):
    sim = Simulator(record=False)
    sim.reset([calm_setup(system, release_u=np.array([0.0, 0.0, 400.0])), calm_setup(system)])
    while not sim.done[0]:
        sim.step([0, 0])
    x_landed, t_landed = sim.X[0].copy(), sim.t[0]
    sim.step([3, 3])
    assert np.array_equal(sim.X[0], x_landed) and sim.t[0] == t_landed
    assert sim.actuations[0] == 0 and sim.actuations[1] == 1


def test_decision_interval_must_be_a_multiple_of_the_step():
    with pytest.raises(ValueError, match="whole multiple"):
        Simulator(physics_dt=0.03, decision_dt=1.0)
    with pytest.raises(ValueError, match=r"physics_dt=0.0.*need \(0, 1\] s"):
        Simulator(physics_dt=0.0)


def test_turbulence_intensity_scale(system):
    """Scale 0 flies as no turbulence; the gust grows with the scale (same noise draws)."""
    def drop(severity, scale):
        s = calm_setup(system, turbulence=severity, turbulence_scale=scale, rng=np.random.default_rng(3))
        sim = fly([s], until=60.0)
        return sim.trajectory(0)

    none, zero = drop("none", 1.0), drop("light", 0.0)
    assert np.allclose(zero["state"], none["state"], atol=1e-9)
    gust = {k: np.std(drop("light", k)["wz"]) for k in (0.3, 1.0)}
    assert 0.2 < gust[0.3] / gust[1.0] < 0.4
    with pytest.raises(ValueError, match="turbulence_scale"):
        calm_setup(system, turbulence_scale=-1.0)
