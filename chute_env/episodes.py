"""Episodes: a scenario and a random generator in, one concrete drop out (true wind, forecast, release point).

Everything random in an episode is drawn here from the caller's ``numpy.random.Generator`` in a fixed order, and
the same generator then drives the drop's turbulence and sensor noise, so one seed fixes the whole episode
whether the drop flies alone or in a batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from chute_env.drift import carp_offset
from chute_env.scenario import Scenario
from chute_env.simulator import DropSetup
from chute_env.wind import WindProfile


@dataclass
class Episode:
    """One drop: its setup (truth), the forecast the controller is given, and the target (m, ENU); for a release
    from the aircraft, the opening's summary (chute_env.airdrop.drop.opening_summary)."""

    setup: DropSetup
    forecast: WindProfile
    target_xy: np.ndarray
    scenario: Scenario
    airdrop: dict | None = None


def _draw(rng: np.random.Generator, r, base: float) -> float:
    return base if r is None else float(rng.uniform(r[0], r[1]))


def randomized_scenario(scenario: Scenario, rng: np.random.Generator) -> Scenario:
    """The scenario with every ``randomize`` range drawn (fixed order), validated again."""
    rz = scenario.randomize
    rel, wind = scenario.release, scenario.wind
    alt = _draw(rng, rz.release_altitude_agl_m, rel.altitude_agl_m)
    radius = _draw(rng, rz.release_offset_radius_m, 0.0)
    bearing = rng.uniform(0.0, 2 * math.pi)
    offset = (rel.offset_m[0] + radius * math.sin(bearing), rel.offset_m[1] + radius * math.cos(bearing))
    heading = _draw(rng, rz.heading_deg, rel.heading_deg)
    mass = _draw(rng, rz.payload_mass_kg, scenario.system.masses.payload_kg)
    speed = _draw(rng, rz.wind_speed_ref_mps, wind.speed_ref_mps)
    direction = _draw(rng, rz.wind_direction_ground_deg, wind.direction_ground_deg)
    veer = _draw(rng, rz.wind_veer_deg, wind.veer_deg)
    shear = _draw(rng, rz.wind_shear_exponent, wind.shear_exponent)
    dT = _draw(rng, rz.temperature_offset_k, scenario.atmosphere.temperature_offset_k)
    elev = _draw(rng, rz.drop_zone_elevation_m, scenario.drop_zone.elevation_m)
    return scenario.model_copy(update={
        "release": rel.model_copy(update={"altitude_agl_m": alt, "offset_m": offset, "heading_deg": heading}),
        "system": scenario.system if mass == scenario.system.masses.payload_kg
        else scenario.system.with_payload(mass_kg=mass),
        "wind": wind.model_copy(update={"speed_ref_mps": speed, "direction_ground_deg": direction,
                                        "veer_deg": veer, "shear_exponent": shear}),
        "atmosphere": scenario.atmosphere.model_copy(update={"temperature_offset_k": dT}),
        "drop_zone": scenario.drop_zone.model_copy(update={"elevation_m": elev}),
    })


def forecast_profile(truth: WindProfile, cfg, rng: np.random.Generator, *, z_lo: float, z_hi: float) -> WindProfile:
    """A dropsonde-like forecast: the true mean wind on a coarse grid plus a bias and an altitude-correlated
    (first-order Gauss-Markov in altitude) random error."""
    z = np.arange(z_lo, z_hi + cfg.spacing_m, cfg.spacing_m)
    w = truth(z)[:, :2]
    bias = rng.normal(0.0, cfg.bias_std_mps, size=2)
    noise = rng.standard_normal((len(z), 2))
    a = math.exp(-cfg.spacing_m / cfg.correlation_m)
    err = np.empty_like(noise)
    err[0] = noise[0]
    for k in range(1, len(z)):
        err[k] = a * err[k - 1] + math.sqrt(1 - a * a) * noise[k]
    return WindProfile(z, w + bias + cfg.random_std_mps * err)


def sample_thermals(cfg, rng: np.random.Generator, target_xy: np.ndarray) -> np.ndarray | None:
    n = int(rng.integers(cfg.count[0], cfg.count[1] + 1))
    if n == 0:
        return None
    r = cfg.placement_radius_m * np.sqrt(rng.uniform(size=n))
    b = rng.uniform(0.0, 2 * math.pi, size=n)
    return np.stack([target_xy[0] + r * np.sin(b), target_xy[1] + r * np.cos(b),
                     rng.uniform(*cfg.radius_m, size=n), rng.uniform(*cfg.peak_mps, size=n)], axis=1)


def sample_episode(scenario: Scenario, rng: np.random.Generator) -> Episode:
    """Draw one episode of ``scenario``; the release point is planned with the forecast (computed air release
    point for the forecast wind, plus the scenario's offset)."""
    sc = randomized_scenario(scenario, rng)
    dz, rel = sc.drop_zone, sc.release
    truth = sc.wind.profile(dz.elevation_m)
    target = np.asarray(dz.target_m, dtype=float)
    top = dz.elevation_m + rel.altitude_agl_m + 500.0
    forecast = forecast_profile(truth, sc.forecast, rng, z_lo=dz.elevation_m, z_hi=top)
    thermals = sample_thermals(sc.thermals, rng, target)
    start = target + np.asarray(rel.offset_m, dtype=float)
    if rel.phase == "aircraft":
        setup, summary = _from_aircraft(sc, truth, forecast, target, start, thermals, rng)
        return Episode(setup, forecast, target, sc, airdrop=summary)
    if rel.at_carp:
        start = start - carp_offset(sc.system, forecast, z_ground_msl=dz.elevation_m, altitude_agl_m=rel.altitude_agl_m,
                                    temperature_offset_k=sc.atmosphere.temperature_offset_k,
                                    atmosphere=sc.atmosphere.model)
    setup = DropSetup(
        system=sc.system, wind=truth,
        release_u=np.array([start[0], start[1], dz.elevation_m + rel.altitude_agl_m]),
        z_ground_msl=dz.elevation_m, heading_rad=math.radians(rel.heading_deg),
        roll_rad=math.radians(rel.roll_deg), pitch_rad=math.radians(rel.pitch_deg),
        temperature_offset_k=sc.atmosphere.temperature_offset_k, atmosphere=sc.atmosphere.model,
        turbulence=sc.turbulence.severity, turbulence_scale=sc.turbulence.intensity_scale,
        turbulence_model=sc.turbulence.model, rng=rng, thermals=thermals,
    )
    return Episode(setup, forecast, target, sc)


def _from_aircraft(sc: Scenario, truth: WindProfile, forecast: WindProfile, target: np.ndarray, start: np.ndarray,
                   thermals, rng: np.random.Generator) -> tuple[DropSetup, dict]:
    """A release from the aircraft: the CARP of the whole drop planned on the forecast (plus the offset), the
    opening flown in the true wind, and the 6-DoF drop handed its full-open state."""
    import dataclasses

    from chute_env.airdrop.carp import solve_carp
    from chute_env.airdrop.catalogue import KT
    from chute_env.airdrop.drop import AirdropSpec, Weather, air_of, check_spec, descent_setup, opening_summary
    from chute_env.airdrop.opening import Release, open_canopy

    rel, dz = sc.release, sc.drop_zone
    spec = AirdropSpec(canopy="g12d", deployment=rel.deployment, load_mass_kg=sc.system.masses.payload_kg,
                       altitude_agl_m=rel.altitude_agl_m, airspeed_kt=rel.airspeed_kt, heading_deg=rel.heading_deg,
                       system=sc.system)
    weather = Weather(wind=truth, z_ground_msl=dz.elevation_m, temperature_offset_k=sc.atmosphere.temperature_offset_k,
                      atmosphere=sc.atmosphere.model, turbulence=sc.turbulence.severity,
                      turbulence_scale=sc.turbulence.intensity_scale, turbulence_model=sc.turbulence.model)
    rig = check_spec(spec, weather)
    if rel.at_carp:
        start = start - target + solve_carp(spec, dataclasses.replace(weather, wind=forecast), target).release_xy_m
    z_release = dz.elevation_m + rel.altitude_agl_m
    ramp = Release(np.array([start[0], start[1], z_release]), rel.airspeed_kt * KT, math.radians(rel.heading_deg))
    air = air_of(weather, z_release)
    op = open_canopy(rig, ramp, air, z_ground_msl=dz.elevation_m)
    summary = opening_summary(op, ramp, air)
    summary["release_point_m"] = start.tolist()
    return descent_setup(op, weather, system=sc.system, rng=rng, thermals=thermals), summary


def build_setup(scenario: Scenario, rng: np.random.Generator) -> DropSetup:
    """The DropSetup of one episode of a scenario (see :func:`sample_episode`)."""
    return sample_episode(scenario, rng).setup
