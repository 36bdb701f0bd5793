"""Speed of the simulator: one whole default drop, physics steps per second for a batch (rigid, and with the
container swinging), and one whole airdrop from the aircraft ramp to touchdown.

A benchmark measures; it asserts nothing. ``chute bench --json`` prints the figures.
"""

from __future__ import annotations

import dataclasses
import time

import numba
import numpy as np

from chute_env.agents import make_controller
from chute_env.effects import EFFECTS
from chute_env.episodes import build_setup
from chute_env.rollout import run_scenario
from chute_env.scenario import load_scenario
from chute_env.simulator import Simulator


def time_single_drop(repeats: int = 3) -> tuple[float, float]:
    """Best wall time (s) of one whole default drop (neutral risers, no recording) and its flight time (s)."""
    scenario = load_scenario("default")
    ctrl = make_controller("none")
    run_scenario(scenario, ctrl, [0], record=False)  # compile / warm up
    best, flight = np.inf, 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim = run_scenario(scenario, ctrl, [0], record=False)
        best = min(best, time.perf_counter() - t0)
        flight = float(sim.t[0])
    return best, flight


def time_airdrop(repeats: int = 3) -> dict:
    """Best wall time (s) of whole airdrops from the ramp to touchdown at 1,500 m AGL and 130 kt (no recording): a
    G-12D by pilot chute with the 6-DoF descent, a G-11A by extraction with the point-mass descent, and the
    opening alone (phases 1-3) of the G-12D."""
    from chute_env.airdrop.drop import AirdropSpec, Weather, air_of, fly_airdrop
    from chute_env.airdrop.opening import Release, open_canopy

    specs = {"g12d_pilot_chute": AirdropSpec("g12d", "pilot-chute"),
             "g11a_extraction": AirdropSpec("g11a", "extraction", load_mass_kg=1588.0)}
    out = {}
    for name, spec in specs.items():
        fly_airdrop(spec, record=False)  # compile / warm up
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = fly_airdrop(spec, record=False)
            best = min(best, time.perf_counter() - t0)
        out[f"airdrop_{name}_wall_s"] = best
        out[f"airdrop_{name}_flight_s"] = res.summary["flight_time_s"]
    spec, weather = specs["g12d_pilot_chute"], Weather()
    rig, air = spec.rigging(), air_of(weather, spec.altitude_agl_m)
    rel = Release(np.array([0.0, 0.0, spec.altitude_agl_m]), spec.airspeed_kt * 1852.0 / 3600.0, 0.0)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        open_canopy(rig, rel, air)
        best = min(best, time.perf_counter() - t0)
    out["airdrop_opening_wall_s"] = best
    return out


def time_clusters(repeats: int = 3) -> dict:
    """Best wall time (s) of whole cluster drops from 1,500 m AGL in calm air (chute_env.cluster): two and three
    G-12s and Orion's two mains; and whole g12x2 drops per second, 64 at once (cluster_touchdowns)."""
    from chute_env.cluster import cluster_spec, cluster_touchdowns, simulate_cluster
    from chute_env.wind import WindProfile

    out = {}
    for name in ("g12x2", "g12x3", "orion2"):
        spec = cluster_spec(name)
        simulate_cluster(spec, altitude_msl=1650.0, z_ground_msl=150.0, t_end=3000.0)  # compile / warm up
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            simulate_cluster(spec, altitude_msl=1650.0, z_ground_msl=150.0, t_end=3000.0)
            best = min(best, time.perf_counter() - t0)
        out[f"cluster_{name}_wall_s"] = best
    spec, n = cluster_spec("g12x2"), 64
    winds, xy = [WindProfile.uniform(0.0, 0.0)] * n, np.zeros((n, 2))
    cluster_touchdowns(spec, winds[:2], xy[:2], altitude_msl=1650.0, z_ground_msl=150.0)  # compile / warm up
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        cluster_touchdowns(spec, winds, xy, altitude_msl=1650.0, z_ground_msl=150.0)
        best = min(best, time.perf_counter() - t0)
    out["cluster_g12x2_batched_drops_per_s"] = n / best
    return out


def time_batch(batch_size: int, seconds: float, repeats: int = 3, effects: tuple = ()) -> float:
    """Physics (RK4) steps per second for batch_size default drops over ``seconds`` of flight, actions varying;
    ``effects`` ((Effect, values), ...) flown by every drop."""
    scenario = load_scenario("default")
    setups = [build_setup(scenario, np.random.default_rng(i)) for i in range(batch_size)]
    setups = [dataclasses.replace(s, effects=tuple(s.effects) + tuple(effects)) for s in setups]
    best = np.inf
    nsteps = 0
    for rep in range(repeats + 1):
        sim = Simulator(record=False)
        sim.reset(setups)
        rng = np.random.default_rng(rep)
        n_dec = int(seconds / sim.decision_dt)
        t0 = time.perf_counter()
        for _ in range(n_dec):
            sim.step(rng.integers(0, 9, size=batch_size))
        dt = time.perf_counter() - t0
        nsteps = n_dec * sim.nsub * batch_size
        if rep > 0:  # the first pass compiles
            best = min(best, dt)
        for s in setups:  # fresh generators for the next pass
            s.rng = np.random.default_rng(0)
    return nsteps / best


def run_bench(batch_size: int = 1024, batch_seconds: float = 20.0, repeats: int = 3, progress=None) -> dict:
    """The figures of ``chute bench``: batch_size >= 1 drops, batch_seconds in [1, 3600] s of flight (at least one
    decision), repeats >= 1 timed passes (best kept); ``progress(message)`` hears what is being timed."""
    if not (isinstance(batch_size, int) and batch_size >= 1):
        raise ValueError(f"batch_size {batch_size!r}: must be an integer >= 1")
    if not 1.0 <= batch_seconds <= 3600.0:
        raise ValueError(f"batch_seconds {batch_seconds!r}: must be in [1, 3600] s")
    if not (isinstance(repeats, int) and repeats >= 1):
        raise ValueError(f"repeats {repeats!r}: must be an integer >= 1")
    say = progress or (lambda msg: None)
    say(f"timing one whole default drop ({repeats} repeats after a warm-up) ...")
    wall, flight = time_single_drop(repeats)
    say(f"timing {batch_size} drops for {batch_seconds:g} s of flight ({repeats} repeats after a warm-up) ...")
    steps = time_batch(batch_size, batch_seconds, repeats)
    say("timing the same with the container swinging (effect payload_swing, two bodies) ...")
    swing = EFFECTS["payload_swing"]
    steps_swing = time_batch(batch_size, batch_seconds, repeats, ((swing, swing.values({})),))
    say(f"timing whole airdrops from the ramp ({repeats} repeats after a warm-up) ...")
    return {
        "single_drop_wall_s": wall,
        "single_drop_flight_s": flight,
        "realtime_factor": flight / wall,
        "batched_physics_steps_per_s": steps,
        "batched_swing_physics_steps_per_s": steps_swing,
        "batch_size": batch_size,
        "threads": numba.get_num_threads(),
        **time_airdrop(repeats),
        **time_clusters(repeats),
    }
