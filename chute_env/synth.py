"""Measured-like drop logs from the simulator (``chute synth-drop``): sensors, a dropsonde, hidden effects.

The log looks like flight-test data: GPS position/velocity at a few Hz, IMU attitude, rates and specific force at
tens of Hz with noise and bias and a constant time offset against the GPS, actuator telemetry, a coarse noisy
dropsonde profile that differs from the true wind, and turbulence. The drop log records nothing about injected
effects, the true wind or the sensor errors; those go to a separate ``truth.json`` that an identification pipeline
must never read.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from gymnasium.utils import seeding
from pydantic import Field

from chute_env import __version__
from chute_env.atmosphere import G0
from chute_env.droplog import ACCEL_COLUMNS, DROP_LOG_FOLDER, drop_log_texts, resample_at, write_drop_log_files
from chute_env.fileio import replace_folder, write_file
from chute_env.frames import euler_to_quat, r_ub_batch
from chute_env.params import _Frozen
from chute_env.rollout import run_scenario
from chute_env.scenario import Scenario


class SensorConfig(_Frozen):
    """Sensor rates, noise (standard deviations) and biases, as a data sheet would give them."""

    gps_rate_hz: float = Field(4.0, gt=0.0, le=50.0)
    gps_horizontal_std_m: float = Field(1.5, ge=0.0, le=50.0)
    gps_vertical_std_m: float = Field(3.0, ge=0.0, le=50.0)
    gps_velocity_std_mps: float = Field(0.1, ge=0.0, le=5.0)
    gps_velocity_scale: float = Field(1.0, ge=0.5, le=1.5, description="GPS velocity = scale x truth + noise")
    imu_rate_hz: float = Field(20.0, gt=0.0, le=200.0)
    attitude_std_rad: float = Field(0.005, ge=0.0, le=0.2)
    attitude_bias_std_rad: float = Field(0.005, ge=0.0, le=0.2)
    rate_std_radps: float = Field(0.01, ge=0.0, le=1.0)
    rate_bias_std_radps: float = Field(0.002, ge=0.0, le=0.1)
    accelerometers: bool = Field(True, description="the IMU logs its specific force (trajectory.csv ax, ay, az)")
    accel_std_mps2: float = Field(0.05, ge=0.0, le=5.0)
    accel_bias_std_mps2: float = Field(0.05, ge=0.0, le=5.0)
    imu_time_offset_s: float = Field(0.12, ge=-2.0, le=2.0, description="IMU clock ahead of GPS time")
    gps_latency_s: float = Field(0.0, ge=0.0, le=2.0, description="GPS fixes stamped this late (true time + latency)")
    actuator_rate_hz: float = Field(10.0, gt=0.0, le=100.0)
    riser_length_std: float = Field(0.01, ge=0.0, le=0.2)
    sonde_spacing_m: float = Field(100.0, gt=0.0, le=2000.0)
    sonde_std_mps: float = Field(0.7, ge=0.0, le=10.0)
    sonde_bias_std_mps: float = Field(0.5, ge=0.0, le=10.0)
    sonde_temperature: bool = Field(False, description="the sonde also measures temperature (wind.csv temperature_k)")
    sonde_temperature_std_k: float = Field(0.5, ge=0.0, le=20.0)


def _sample(truth: dict, rate_hz: float, offset_s: float = 0.0) -> tuple[np.ndarray, dict]:
    """Truth columns interpolated at a sensor's sample times t_k = k / rate (stamped t_k + offset)."""
    tk = np.arange(0.0, truth["t"][-1] + 1e-9, 1.0 / rate_hz)
    out = resample_at(truth, tk)
    del out["t"]
    return tk + offset_s, out


def _specific_force_b(truth: dict) -> np.ndarray:
    """(n, 3) specific force at the container in its body frame {b} (m/s^2): R_bu (dv/dt - g), the acceleration
    differentiated (second-order central differences) from the recorded container velocity at the physics rate,
    g = (0, 0, -G0) in ENU."""
    vel = np.stack([truth[c] for c in ("vx", "vy", "vz")], axis=1)
    acc = np.gradient(vel, truth["t"], axis=0)
    acc[:, 2] += G0
    r_ub = r_ub_batch(euler_to_quat(truth["roll"], truth["pitch"], truth["yaw"]).T)
    return np.einsum("nji,nj->ni", r_ub, acc)


def _imu(truth: dict, s: SensorConfig, rng, seed: int) -> tuple[np.ndarray, dict, dict]:
    """The IMU's stamp times, columns (attitude, rates and, with ``accelerometers``, specific force) with noise and
    per-drop biases, and the biases drawn (for truth.json)."""
    if s.accelerometers:
        truth = truth | dict(zip(ACCEL_COLUMNS, _specific_force_b(truth).T, strict=True))
    ti, im = _sample(truth, s.imu_rate_hz, s.imu_time_offset_s)
    n = len(ti)
    att_bias = rng.normal(0, s.attitude_bias_std_rad, 3)
    rate_bias = rng.normal(0, s.rate_bias_std_radps, 3)
    imu = {}
    for j, c in enumerate(("roll", "pitch", "yaw")):
        v = im[c] + att_bias[j] + rng.normal(0, s.attitude_std_rad, n)
        imu[c] = np.angle(np.exp(1j * v)) if c != "pitch" else np.clip(v, -np.pi / 2, np.pi / 2)
    for j, c in enumerate(("p", "q", "r")):
        imu[c] = im[c] + rate_bias[j] + rng.normal(0, s.rate_std_radps, n)
    biases = {"attitude_bias_rad": att_bias.tolist(), "rate_bias_radps": rate_bias.tolist(), "accel_bias_mps2": None}
    if s.accelerometers:  # their own generator: switching them on changes no other sensor's noise
        arng = seeding.np_random(seed + 7_000_029)[0]
        bias = arng.normal(0, s.accel_bias_std_mps2, 3)
        biases["accel_bias_mps2"] = bias.tolist()
        for j, c in enumerate(ACCEL_COLUMNS):
            imu[c] = im[c] + bias[j] + arng.normal(0, s.accel_std_mps2, n)
    return ti, imu, biases


def _sonde(setup, s: SensorConfig, rng, seed: int) -> dict:
    """The dropsonde's columns: the true mean wind with a bias and noise, and (``sonde_temperature``) temperature."""
    z = np.arange(setup.z_ground_msl, setup.release_u[2] + s.sonde_spacing_m, s.sonde_spacing_m)
    w = setup.wind(z)[:, :2] + rng.normal(0, s.sonde_bias_std_mps, 2) + rng.normal(0, s.sonde_std_mps, (len(z), 2))
    sonde = {"z": z, "wx": w[:, 0], "wy": w[:, 1]}
    if s.sonde_temperature:  # its own generator: switching it on changes no other sensor's noise
        from chute_env.atmosphere import isa_temperature_pressure

        trng = seeding.np_random(seed + 7_000_019)[0]
        t_isa = np.array([isa_temperature_pressure(h)[0] for h in z])
        sonde["temperature_k"] = t_isa + setup.temperature_offset_k + trng.normal(0, s.sonde_temperature_std_k, len(z))
    return sonde


def synthesize(scenario: Scenario, controller, seed: int, *, effects=(), sensors: SensorConfig | None = None):
    """Fly the drop and return (trajectory columns, dropsonde columns, truth dict)."""
    sim = run_scenario(scenario, controller, [seed], record=True, effects=tuple(effects))
    target = np.asarray(scenario.drop_zone.target_m, dtype=float)
    truth = sim.drop_log_columns(0, target, 1.0 / sim.physics_dt)
    rng = seeding.np_random(seed + 7_000_003)[0]  # sensor noise independent of the flight's own generator
    s = sensors or SensorConfig()
    for eff, v in effects:  # an effect may act on the sensors too (Effect.modify_sensors)
        s = eff.modify_sensors(s, v)
    rows: dict[float, dict] = {}

    def add(times, cols):
        for k, tk in enumerate(times):
            key = round(float(tk), 6)
            if key < 0.0:
                continue
            row = rows.setdefault(key, {})
            for c, v in cols.items():
                row[c] = v[k]

    tg, g = _sample(truth, s.gps_rate_hz, s.gps_latency_s)
    n = len(tg)
    add(tg, {"x": g["x"] + rng.normal(0, s.gps_horizontal_std_m, n),
             "y": g["y"] + rng.normal(0, s.gps_horizontal_std_m, n),
             "z": g["z"] + rng.normal(0, s.gps_vertical_std_m, n),
             **{c: s.gps_velocity_scale * g[c] + rng.normal(0, s.gps_velocity_std_mps, n) for c in ("vx", "vy", "vz")}})
    ti, imu, biases = _imu(truth, s, rng, seed)
    add(ti, imu)
    ta, act = _sample(truth, s.actuator_rate_hz)
    n = len(ta)
    add(ta, {**{f"l{k}": np.clip(act[f"l{k}"] + rng.normal(0, s.riser_length_std, n), 0.0, 1.0) for k in range(1, 5)},
             "action": act["action"]})
    times = np.array(sorted(rows))
    names = ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "p", "q", "r", "l1", "l2", "l3", "l4", "action")
    names += ACCEL_COLUMNS if s.accelerometers else ()
    traj = {"t": times, **{c: np.array([rows[t].get(c, np.nan) for t in times]) for c in names}}

    setup = sim.setups[0]
    sonde = _sonde(setup, s, rng, seed)
    summary = sim.summary(0, target)
    zt = np.arange(setup.z_ground_msl, setup.release_u[2] + 50.0, 50.0)
    wt = setup.wind(zt)
    true = {"effects": [{"name": e.name, "params": v} for e, v in effects], "seed": seed, "sensors": s.model_dump(),
            "imu_time_offset_s": s.imu_time_offset_s, "gps_latency_s": s.gps_latency_s,
            **biases, "temperature_offset_k": setup.temperature_offset_k,
            "thermals": None if setup.thermals is None else np.asarray(setup.thermals).tolist(),
            "true_mean_wind": {"z": zt.tolist(), "wx": wt[:, 0].tolist(), "wy": wt[:, 1].tolist()},
            "summary": summary}
    return traj, sonde, true, sim


def write_synthetic_drop(out: Path, scenario: Scenario, controller, controller_name: str, seed: int, *, effects=(),
                         sensors: SensorConfig | None = None) -> dict:
    """Write the drop log and truth.json into ``out``; returns the flight summary."""
    sensors = sensors or SensorConfig()
    traj, sonde, true, sim = synthesize(scenario, controller, seed, effects=effects, sensors=sensors)
    nominal = sim.setups[0]
    meta = {"kind": "measured", "source": "chute synth-drop", "chute_env_version": __version__,
            "scenario": scenario.name, "controller": controller_name, "seed": seed,
            "drop_zone_elevation_m": nominal.z_ground_msl, "target_m": list(scenario.drop_zone.target_m),
            "atmosphere": {"model": scenario.atmosphere.model,
                           "temperature_offset_k": scenario.atmosphere.temperature_offset_k},
            "system": scenario.system.model_dump(), "sensors": sensors.model_dump(),
            "release_full_inflation": True}
    texts = drop_log_texts(traj, sonde, meta)
    with replace_folder(out, **DROP_LOG_FOLDER) as tmp:
        write_drop_log_files(tmp, texts)
        write_file(tmp / "truth.json", json.dumps(true, indent=2) + "\n")
    return true["summary"]


def write_campaign(out: Path, scenario: Scenario, seeds, *, uncontrolled: int = 2, effects=(),
                   sensors: SensorConfig | None = None) -> list[Path]:
    """A flight-test campaign: one drop log per seed in ``out/drop_NN``, the first ``uncontrolled`` flown with
    neutral risers, the others with the open-loop ``excite`` input; all share the same hidden effects."""
    from chute_env.agents import make_controller

    paths = []
    for k, seed in enumerate(seeds):
        name = "none" if k < uncontrolled else "excite"
        p = Path(out) / f"drop_{k:02d}"
        write_synthetic_drop(p, scenario, make_controller(name), name, int(seed), effects=effects, sensors=sensors)
        paths.append(p)
    return paths
