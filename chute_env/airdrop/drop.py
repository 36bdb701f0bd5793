"""The whole airdrop: from the aircraft ramp to touchdown (Heinrich et al. 1973 phases 1-3, then the descent).

:func:`fly_airdrop` flies the opening (:mod:`chute_env.airdrop.opening`) and hands the full-open state to the
descent: the controlled 6-DoF G-12 model of Dobrokhodov et al. (2003) for the G-12D (velocity, position of the
load, attitude aligned with the air-relative flight path, no rotation), or a point-mass descent with the
canopy's own C_D0 S0 and air masses for the canopies that model does not cover (their 6-DoF coefficients,
Eqs. 166-171 of the report, are lost in the OCR).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from chute_env.airdrop import pointmass as pm
from chute_env.airdrop.catalogue import KT, Rigging, load_catalogue, rigging
from chute_env.airdrop.opening import Air, AirdropError, Opening, Reefing, Release, open_canopy
from chute_env.atmosphere import ATMOSPHERE_MODELS, H_MAX
from chute_env.droplog import PHASES
from chute_env.params import ConfigError, SystemParams
from chute_env.wind import WindProfile

DESCENT_DT_S = 0.02  # point-mass descent step


@dataclass(frozen=True)
class AirdropSpec:
    """What is dropped, and from where: canopy and deployment (catalogue names), the load (catalogue name and
    mass, default the catalogue's), the aircraft's altitude above the drop zone (m), airspeed (kt) and heading
    (deg from north towards east), the ramp's horizontal position (m ENU from the target), reefed stages, and the
    6-DoF system of a G-12 descent."""

    canopy: str = "g12d"
    deployment: str = "pilot-chute"
    load: str | None = None
    load_mass_kg: float | None = None
    altitude_agl_m: float = 1500.0
    airspeed_kt: float = 130.0
    heading_deg: float = 0.0
    release_xy_m: tuple[float, float] = (0.0, 0.0)
    reefing: Reefing | None = None
    system: SystemParams | None = None  # the G-12's 6-DoF system for the descent; None: the paper's, with the load

    def descent_system(self, rig: Rigging) -> SystemParams:
        return self.system if self.system is not None else SystemParams.default().with_payload(mass_kg=rig.m_load_kg)

    def rigging(self) -> Rigging:
        return rigging(self.canopy, self.deployment, load=self.load, load_mass_kg=self.load_mass_kg)


@dataclass(frozen=True)
class Weather:
    """The air the drop falls through: mean wind, ground elevation (m MSL), atmosphere and turbulence (the
    6-DoF descent's; the opening phases see the mean wind)."""

    wind: WindProfile = field(default_factory=lambda: WindProfile.uniform(0.0, 0.0))
    z_ground_msl: float = 0.0
    temperature_offset_k: float = 0.0
    atmosphere: str = "isa"
    turbulence: str = "none"
    turbulence_scale: float = 1.0
    turbulence_model: str = "path"


def check_spec(spec: AirdropSpec, weather: Weather) -> Rigging:
    """The rigging of a spec, after checking it against the catalogue's envelope; errors name the field."""
    rig = spec.rigging()
    env = load_catalogue().envelope
    lo, hi = env.airspeed_kt
    if not lo <= spec.airspeed_kt <= hi:  # NaN fails too
        raise ConfigError(f"airspeed_kt = {spec.airspeed_kt!r}: allowed [{lo:g}, {hi:g}] kt (the catalogue's "
                          "envelope)")
    top = H_MAX - weather.z_ground_msl - 500.0
    if not 60.0 <= spec.altitude_agl_m <= top:
        raise ConfigError(f"altitude_agl_m = {spec.altitude_agl_m!r}: allowed [60, {top:.0f}] m above the drop zone")
    if not (math.isfinite(spec.heading_deg) and -360.0 <= spec.heading_deg <= 360.0):
        raise ConfigError(f"heading_deg = {spec.heading_deg!r}: allowed [-360, 360] deg")
    if not all(math.isfinite(v) and abs(v) <= 1e6 for v in spec.release_xy_m):
        raise ConfigError(f"release_xy_m = {list(spec.release_xy_m)}: each within [-1e6, 1e6] m")
    return rig


@dataclass
class AirdropResult:
    """A flown airdrop: the rigging, the opening, the descent's trace (load, drop-log column names, t from
    release) and the summary (the JSON of ``chute airdrop``)."""

    spec: AirdropSpec
    rig: Rigging
    opening: Opening
    descent: dict
    summary: dict


def air_of(weather: Weather, top_msl: float) -> Air:
    return Air.of(weather.wind, z_lo=weather.z_ground_msl - 100.0, z_hi=top_msl + 200.0,
                  temperature_offset_k=weather.temperature_offset_k,
                  model=ATMOSPHERE_MODELS[weather.atmosphere])


def full_open_attitude(v_rel: np.ndarray) -> tuple[float, float]:
    """(heading, pitch) (rad) that put the body axis z_b (skirt to payload) along the air-relative velocity
    v_rel (m/s ENU): z_b = (sin th sin psi, sin th cos psi, -cos th) in {u} for roll 0."""
    e = v_rel / np.linalg.norm(v_rel)
    return math.atan2(e[0], e[1]), math.acos(min(1.0, max(-1.0, -e[2])))


def descent_setup(op: Opening, weather: Weather, *, system: SystemParams, rng: np.random.Generator | None = None,
                  thermals: np.ndarray | None = None):
    """The 6-DoF G-12 drop (a DropSetup) handed the full-open state: the load where the opening left it, the
    body axis z_b (skirt to payload) along the air-relative flight path, the inertial velocity, no rotation,
    and the clock at the time of full open."""
    from chute_env.mass_properties import compute_mass_properties
    from chute_env.simulator import DropSetup

    z_payload = compute_mass_properties(system).components[3].z_m
    v_rel = op.v - weather.wind(op.p[2])
    heading, pitch = full_open_attitude(v_rel)
    return DropSetup(system=system, wind=weather.wind, release_u=op.p - v_rel / np.linalg.norm(v_rel) * z_payload,
                     z_ground_msl=weather.z_ground_msl, heading_rad=heading, pitch_rad=min(pitch, math.pi / 2),
                     velocity_u=op.v, omega_b=np.zeros(3), temperature_offset_k=weather.temperature_offset_k,
                     atmosphere=weather.atmosphere, turbulence=weather.turbulence,
                     turbulence_scale=weather.turbulence_scale, turbulence_model=weather.turbulence_model,
                     rng=rng if rng is not None else np.random.default_rng(0), t0_s=op.t, thermals=thermals)


def g12_descent(op: Opening, system: SystemParams, weather: Weather, *, rng: np.random.Generator | None = None,
                record: bool = True, max_time_s: float = 3000.0):
    """The 6-DoF G-12 descent from the full-open state, risers neutral: a Simulator holding the one drop."""
    from chute_env.simulator import Simulator

    setup = descent_setup(op, weather, system=system, rng=rng)
    sim = Simulator(physics_dt=0.05, decision_dt=1.0, record=record, max_time_s=op.t + max_time_s)
    sim.reset([setup])
    while not (sim.done[0] or sim.truncated[0]):
        sim.step(np.zeros(1, dtype=np.int64))
    return sim


def point_mass_descent(op: Opening, rig: Rigging, weather: Weather, air: Air) -> np.ndarray:
    """A point-mass descent to the ground with the canopy's full drag area and its air masses at full open
    (the trace, :data:`chute_env.airdrop.pointmass.TRACE_COLUMNS`)."""
    m_mat = rig.m_load_kg + rig.m_lines_kg + rig.m_canopy_kg
    m_fl = pm.fluid_mass(1.0, air.rho(op.p[2]), rig.volume_m3, rig.d0_m, rig.dp_max_m, rig.suspension_m)
    _, _, _, tr = pm.coast(op.t, op.p, op.v, m_mat, m_fl, rig.cds_full_m2 + rig.cds_load_m2, rig.m_load_kg,
                           rig.cds_load_m2, op.t + 3000.0, op.p, op.v, 0.0, weather.z_ground_msl, *air.args,
                           DESCENT_DT_S)
    return tr


def _descent_columns(op: Opening, rig: Rigging, weather: Weather, air: Air, rng, record: bool,
                     system: SystemParams) -> dict:
    if rig.descent == "g12":
        sim = g12_descent(op, system, weather, rng=rng, record=record)
        s = sim.summary(0)
        cols = ({k: v for k, v in sim.trajectory(0).items() if k != "state"} if record else {})
        return {"columns": cols, "touchdown": np.array(s["touchdown_point_m"]), "t_end": s["flight_time_s"],
                "touchdown_velocity": s["touchdown_velocity_mps"], "landed": s["landed"], "model": "6-DoF G-12"}
    tr = point_mass_descent(op, rig, weather, air)
    cols = {name: tr[:, k] for k, name in enumerate(pm.TRACE_COLUMNS)} if record else {}
    return {"columns": cols, "touchdown": tr[-1, 1:3].copy(), "t_end": float(tr[-1, 0]),
            "touchdown_velocity": tr[-1, 4:7].tolist(), "landed": bool(tr[-1, 3] <= weather.z_ground_msl + 1e-6),
            "model": "point mass"}


def fly_airdrop(spec: AirdropSpec, weather: Weather | None = None, *, target_xy=(0.0, 0.0),
                rng: np.random.Generator | None = None, record: bool = True) -> AirdropResult:
    """Fly one whole airdrop; ``target_xy`` (m ENU) scores the miss distance."""
    weather = weather or Weather()
    rig = check_spec(spec, weather)
    z_release = weather.z_ground_msl + spec.altitude_agl_m
    air = air_of(weather, z_release)
    rel = Release(np.array([spec.release_xy_m[0], spec.release_xy_m[1], z_release]), spec.airspeed_kt * KT,
                  math.radians(spec.heading_deg))
    op = open_canopy(rig, rel, air, reefing=spec.reefing, z_ground_msl=weather.z_ground_msl)
    d = _descent_columns(op, rig, weather, air, rng, record, spec.descent_system(rig))
    summary = opening_summary(op, rel, air)
    summary.update({
        "canopy": rig.canopy, "deployment": rig.deployment, "load": rig.load, "load_mass_kg": rig.m_load_kg,
        "altitude_agl_m": spec.altitude_agl_m, "airspeed_kt": spec.airspeed_kt, "heading_deg": spec.heading_deg,
        "descent_model": d["model"], "landed": d["landed"],
        "miss_distance_m": float(np.hypot(*(d["touchdown"] - np.asarray(target_xy, dtype=float)))),
        "flight_time_s": d["t_end"], "touchdown_point_m": d["touchdown"].tolist(),
        "touchdown_velocity_mps": [float(v) for v in d["touchdown_velocity"]],
    })
    return AirdropResult(spec, rig, op, d["columns"], summary)


def opening_summary(op: Opening, rel: Release, air: Air) -> dict:
    """The opening's figures: snatch, stages, peak force, time to full open, height lost and forward throw
    (from the exit, along and across the aircraft's track, over the ground and in the air mass)."""
    exit_t, exit_p = _exit(op, rel)
    d = op.p - exit_p
    along = np.array([math.sin(rel.heading_rad), math.cos(rel.heading_rad)])
    across = np.array([along[1], -along[0]])  # to the right of the track
    drift = air.wind(rel.p[2])[:2] * (op.t - exit_t)  # the air mass's own motion since the exit, at the ramp's wind
    v_rel = op.v - air.wind(op.p[2])
    snatch = None if math.isnan(op.snatch_force_n) else op.snatch_force_n
    return {
        "snatch_force_n": snatch,
        "snatch_velocity_mps": None if snatch is None else op.snatch_velocity_mps,
        "stages": [{"reefing_ratio_start": s.r_start, "reefing_ratio_end": s.r_end, "start_s": s.start_s,
                    "filling_time_s": s.filling_time_s, "peak_force_n": s.peak_force_n} for s in op.stages],
        "peak_opening_force_n": max(s.peak_force_n for s in op.stages),
        "time_to_full_open_s": op.t,
        "altitude_lost_m": float(rel.p[2] - op.p[2]),
        "forward_throw_m": {"along_track": float(d[:2] @ along), "cross_track": float(d[:2] @ across),
                            "total": float(np.hypot(d[0], d[1]))},
        "forward_throw_air_m": {"along_track": float((d[:2] - drift) @ along),
                                "cross_track": float((d[:2] - drift) @ across)},
        "full_open": {"position_m": op.p.tolist(), "velocity_mps": op.v.tolist(),
                      "airspeed_mps": float(np.linalg.norm(v_rel)),
                      "flight_path_angle_deg": math.degrees(math.atan2(-v_rel[2], math.hypot(v_rel[0], v_rel[1])))},
    }


def _exit(op: Opening, rel: Release) -> tuple[float, np.ndarray]:
    """When and where the load left the aircraft: the ramp event of an extraction, else the release."""
    for t, name, _ in op.phases[0].events:
        if name == "load leaves the ramp":
            k = int(np.searchsorted(op.phases[0].trace[:, 0], t - 1e-9))
            return t, op.phases[0].trace[min(k, len(op.phases[0].trace) - 1), 1:4].copy()
    return 0.0, rel.p.copy()


__all__ = ["PHASES", "AirdropError", "AirdropResult", "AirdropSpec", "Weather", "check_spec", "fly_airdrop"]
