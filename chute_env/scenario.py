"""Scenarios: the drop zone, release, atmosphere, wind, turbulence and simulation settings, as YAML.

Scenario files ship in ``configs/scenarios/<name>.yaml`` (package data, :mod:`chute_env.config_files`); the name
is the file stem. Every field is validated on
load: unknown keys and out-of-range values are errors that name the file, the field and the value.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from chute_env import config_files
from chute_env.params import ConfigError, SystemParams, _Frozen, deep_merge, read_yaml, validate_model
from chute_env.wind import WindProfile
from chute_env.yamlio import short_repr

MAX_WIND_MPS = 60.0  # mean wind at any height; far beyond the airdrop limits (about 13 m/s at the surface)
MAX_OFFSET_M = 50_000.0  # release offset and target per axis (the observation's position bounds)


def _check_xy(name: str, xy: tuple[float, float]) -> None:
    if not all(math.isfinite(v) and abs(v) <= MAX_OFFSET_M for v in xy):
        raise ValueError(f"{name} = {list(xy)}: each of (east, north) within [-{MAX_OFFSET_M:.0f}, "
                         f"{MAX_OFFSET_M:.0f}] m")


class WindConfig(_Frozen):
    """Mean wind. ``power_law``: speed_ref (h/h_ref)^shear_exponent, direction (FROM, deg clockwise from north)
    veering linearly from direction_ground_deg by veer_deg up to h_ref. ``table``: a dropsonde-like profile
    (heights above ground, east and north components). ``uniform``: the same (east, north) wind everywhere."""

    type: Literal["power_law", "table", "uniform"] = "power_law"
    speed_ref_mps: float = Field(10.0, ge=0.0, le=MAX_WIND_MPS)
    ref_height_agl_m: float = Field(1500.0, gt=0.0, le=20000.0)
    shear_exponent: float = Field(0.25, ge=0.0, le=1.0)
    direction_ground_deg: float = Field(240.0, ge=-360.0, le=720.0)
    veer_deg: float = Field(40.0, ge=-180.0, le=180.0)
    z_agl_m: list[float] | None = None
    wx_mps: list[float] | None = None
    wy_mps: list[float] | None = None
    uniform_mps: tuple[float, float] = (0.0, 0.0)

    @model_validator(mode="after")
    def _check_table(self) -> WindConfig:
        if self.type == "table":
            cols = (self.z_agl_m, self.wx_mps, self.wy_mps)
            if any(c is None for c in cols) or len({len(c) for c in cols}) != 1 or len(self.z_agl_m) < 1:
                raise ValueError("type 'table' needs z_agl_m, wx_mps and wy_mps lists of one length")
            z = np.asarray(self.z_agl_m, dtype=float)
            if not (np.all(np.isfinite(z)) and np.all(np.diff(z) > 0) and z[0] >= -100.0 and z[-1] <= 20000.0):
                raise ValueError(f"z_agl_m = {short_repr(self.z_agl_m)}: need strictly increasing heights in "
                                 "[-100, 20000] m")
            speed = np.hypot(self.wx_mps, self.wy_mps)
            if not np.all(np.isfinite(speed)) or speed.max() > MAX_WIND_MPS:
                k = int(np.argmax(np.where(np.isfinite(speed), speed, np.inf)))
                raise ValueError(f"wind speed {speed[k]:.1f} m/s at z_agl_m = {self.z_agl_m[k]}: allowed "
                                 f"[0, {MAX_WIND_MPS}] m/s")
        if self.type == "uniform" and not math.hypot(*self.uniform_mps) <= MAX_WIND_MPS:
            raise ValueError(f"uniform_mps = {list(self.uniform_mps)}: speed {math.hypot(*self.uniform_mps):.1f} m/s, "
                             f"allowed [0, {MAX_WIND_MPS}] m/s")
        return self

    def profile(self, z_ground_msl: float) -> WindProfile:
        if self.type == "uniform":
            return WindProfile.uniform(*self.uniform_mps)
        if self.type == "table":
            w = np.stack([self.wx_mps, self.wy_mps], axis=1)
            return WindProfile(z_ground_msl + np.asarray(self.z_agl_m), w)
        return WindProfile.power_law(
            z_ground_msl=z_ground_msl, speed_ref_mps=self.speed_ref_mps, ref_height_agl_m=self.ref_height_agl_m,
            shear_exponent=self.shear_exponent, direction_ground_deg=self.direction_ground_deg,
            veer_deg=self.veer_deg,
        )


class ReleaseConfig(_Frozen):
    """Release. ``phase: full_open`` (the default) starts the drop fully inflated in steady descent at the release
    point, heading ``heading_deg``; ``phase: aircraft`` starts it at the aircraft's ramp (airspeed, heading of the
    track, altitude): separation, deployment and inflation of a G-12D (chute_env.airdrop) are flown in the true
    wind before the episode's first decision, which comes at full open. With ``at_carp`` the offset is from the
    computed air release point (for ``aircraft``, the CARP of the whole drop, its throw and height loss included)."""

    phase: Literal["full_open", "aircraft"] = "full_open"
    airspeed_kt: float = Field(130.0, ge=90.0, le=160.0, description="aircraft airspeed (phase aircraft)")
    deployment: Literal["pilot-chute", "extraction"] = Field("pilot-chute", description="how the G-12D deploys "
                                                              "(phase aircraft)")
    altitude_agl_m: float = Field(1500.0, ge=50.0, le=10000.0)
    at_carp: bool = True
    offset_m: tuple[float, float] = (0.0, 0.0)  # (east, north) m, each within +-MAX_OFFSET_M
    heading_deg: float = Field(0.0, ge=-360.0, le=360.0)
    roll_deg: float = Field(0.0, ge=-45.0, le=45.0)
    pitch_deg: float = Field(0.0, ge=-45.0, le=45.0)

    @model_validator(mode="after")
    def _check_offset(self) -> ReleaseConfig:
        _check_xy("offset_m", self.offset_m)
        return self


class DropZoneConfig(_Frozen):
    elevation_m: float = Field(150.0, ge=-500.0, le=5000.0, description="ground altitude above MSL (m)")
    target_m: tuple[float, float] = (0.0, 0.0)

    @model_validator(mode="after")
    def _check_target(self) -> DropZoneConfig:
        _check_xy("target_m", self.target_m)
        return self


class AtmosphereConfig(_Frozen):
    model: Literal["isa", "heinrich"] = "isa"
    temperature_offset_k: float = Field(0.0, ge=-50.0, le=50.0)


class TurbulenceConfig(_Frozen):
    severity: Literal["none", "light", "moderate", "severe"] = "light"
    intensity_scale: float = Field(1.0, ge=0.0, le=5.0, description="factor on the MIL-spec Dryden sigmas "
                                   "(e.g. 0.3 for the calm morning air of a test campaign)")
    model: Literal["aircraft", "path"] = Field("path", description="how the field is oriented and crossed "
                                               "(chute_env.turbulence): along the canopy's air-relative path with "
                                               "eddy decay, or the specification's aircraft form")


class SimConfig(_Frozen):
    physics_dt_s: float = Field(0.05, gt=0.0, le=0.2)
    decision_dt_s: float = Field(1.0, gt=0.0, le=10.0)
    log_rate_hz: float = Field(10.0, gt=0.0, le=100.0)
    max_time_s: float = Field(1200.0, gt=0.0, le=10000.0)

    @model_validator(mode="after")
    def _check_steps(self) -> SimConfig:
        n = self.decision_dt_s / self.physics_dt_s
        if abs(n - round(n)) > 1e-9:
            raise ValueError(f"decision_dt_s={self.decision_dt_s} is not a whole multiple of "
                             f"physics_dt_s={self.physics_dt_s}")
        return self


Range = tuple[float, float]


def _check_range(name: str, r: Range | None, lo: float, hi: float) -> None:
    if r is not None and not (lo <= r[0] <= r[1] <= hi):
        raise ValueError(f"{name} = {list(r)}: need lo <= hi within [{lo}, {hi}]")


class RandomizeConfig(_Frozen):
    """Per-episode randomisation: each field is a uniform [lo, hi] range, or null to keep the scenario value."""

    release_altitude_agl_m: Range | None = None
    release_offset_radius_m: Range | None = None  # offset from the release point, at a uniform random bearing
    heading_deg: Range | None = None
    payload_mass_kg: Range | None = None
    wind_speed_ref_mps: Range | None = None
    wind_direction_ground_deg: Range | None = None
    wind_veer_deg: Range | None = None
    wind_shear_exponent: Range | None = None
    temperature_offset_k: Range | None = None
    drop_zone_elevation_m: Range | None = None

    @model_validator(mode="after")
    def _check(self) -> RandomizeConfig:
        limits = {"release_altitude_agl_m": (50, 10000), "release_offset_radius_m": (0, 20000),
                  "heading_deg": (-360, 720), "payload_mass_kg": (1, 10000), "wind_speed_ref_mps": (0, 60),
                  "wind_direction_ground_deg": (-360, 720), "wind_veer_deg": (-180, 180),
                  "wind_shear_exponent": (0, 1), "temperature_offset_k": (-50, 50),
                  "drop_zone_elevation_m": (-500, 5000)}
        for name, (lo, hi) in limits.items():
            _check_range(name, getattr(self, name), lo, hi)
        return self


class ForecastConfig(_Frozen):
    """Forecast (dropsonde) error: a constant bias per component plus an altitude-correlated random error."""

    bias_std_mps: float = Field(0.0, ge=0.0, le=20.0)
    random_std_mps: float = Field(0.0, ge=0.0, le=20.0)
    correlation_m: float = Field(500.0, gt=0.0, le=20000.0)
    spacing_m: float = Field(50.0, gt=0.0, le=1000.0, description="altitude spacing of the forecast table")


class ThermalConfig(_Frozen):
    """Thermal (w > 0) and downdraft (w < 0) columns placed at random near the target."""

    count: tuple[int, int] = (0, 0)
    radius_m: Range = (150.0, 400.0)
    peak_mps: Range = (-2.0, 3.0)
    placement_radius_m: float = Field(1500.0, ge=0.0, le=20000.0)

    @model_validator(mode="after")
    def _check(self) -> ThermalConfig:
        if not 0 <= self.count[0] <= self.count[1] <= 8:
            raise ValueError(f"count = {list(self.count)}: need 0 <= lo <= hi <= 8")
        _check_range("radius_m", self.radius_m, 1.0, 5000.0)
        _check_range("peak_mps", self.peak_mps, -10.0, 10.0)
        return self


class ObservationConfig(_Frozen):
    """Sensor noise (standard deviations) and latency of the observation."""

    position_noise_m: float = Field(0.0, ge=0.0, le=100.0)
    velocity_noise_mps: float = Field(0.0, ge=0.0, le=10.0)
    attitude_noise_rad: float = Field(0.0, ge=0.0, le=0.5)
    rate_noise_radps: float = Field(0.0, ge=0.0, le=1.0)
    latency_steps: int = Field(0, ge=0, le=10, description="observations arrive this many decisions late")
    wind_estimate: bool = Field(False, description="append the in-flight wind estimate (observation."
                                "ESTIMATE_FIELDS) to every observation; on in the v1 environments")


class RewardConfig(_Frozen):
    """Reward terms (see chute_env.envs.core): shaping by progress of the forecast-predicted landing point towards
    the target, terminal miss, success bonus and a cost per riser command change."""

    progress_weight: float = Field(1.0, ge=0.0, le=100.0)
    miss_weight: float = Field(1.0, ge=0.0, le=100.0)
    success_bonus: float = Field(1.0, ge=0.0, le=100.0)
    actuation_cost: float = Field(0.01, ge=0.0, le=10.0)
    distance_scale_m: float = Field(100.0, gt=0.0, le=10000.0)
    shaping: Literal["forecast", "estimate"] = Field(
        "forecast", description="the predicted landing point of the progress term: with the forecast drift, or with "
        "the drift of the in-flight wind estimate (needs observation.wind_estimate)")


class EpisodeConfig(_Frozen):
    success_radius_m: float = Field(50.0, gt=0.0, le=10000.0)
    time_limit_s: float = Field(900.0, gt=0.0, le=10000.0)


class Scenario(_Frozen):
    name: str = "unnamed"
    description: str = ""
    system: SystemParams = SystemParams()
    release: ReleaseConfig = ReleaseConfig()
    drop_zone: DropZoneConfig = DropZoneConfig()
    atmosphere: AtmosphereConfig = AtmosphereConfig()
    wind: WindConfig = WindConfig()
    turbulence: TurbulenceConfig = TurbulenceConfig()
    sim: SimConfig = SimConfig()
    randomize: RandomizeConfig = RandomizeConfig()
    forecast: ForecastConfig = ForecastConfig()
    thermals: ThermalConfig = ThermalConfig()
    observation: ObservationConfig = ObservationConfig()
    reward: RewardConfig = RewardConfig()
    episode: EpisodeConfig = EpisodeConfig()

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        if self.reward.shaping == "estimate" and not self.observation.wind_estimate:
            raise ValueError("reward.shaping = 'estimate' needs observation.wind_estimate: true (the v1 envs)")
        return self


def available_scenarios() -> list[str]:
    """Scenario names: the shipped ones and those in CHUTE_CONFIG_PATH (:mod:`chute_env.config_files`)."""
    return config_files.available("scenarios")


def load_scenario(name_or_path: str | Path, overrides: dict | None = None) -> Scenario:
    """Load a scenario by name (shipped, or in CHUTE_CONFIG_PATH) or by .yaml path; ``overrides`` as nested
    dicts (an explicit value wins over the randomisation, :func:`apply_overrides`)."""
    path = config_files.resolve(name_or_path, "scenarios")
    data = read_yaml(path) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping of scenario fields")
    data.setdefault("name", path.stem)
    if overrides:
        data = apply_overrides(data, overrides, source=str(path))
    return validate_model(Scenario, data, source=str(path))


# Scenario fields that ``randomize`` redraws every episode, and the range that does it.
RANDOMIZED_FIELDS = {
    ("release", "altitude_agl_m"): "release_altitude_agl_m",
    ("release", "offset_m"): "release_offset_radius_m",
    ("release", "heading_deg"): "heading_deg",
    ("system", "masses", "payload_kg"): "payload_mass_kg",
    ("wind", "speed_ref_mps"): "wind_speed_ref_mps",
    ("wind", "direction_ground_deg"): "wind_direction_ground_deg",
    ("wind", "veer_deg"): "wind_veer_deg",
    ("wind", "shear_exponent"): "wind_shear_exponent",
    ("atmosphere", "temperature_offset_k"): "temperature_offset_k",
    ("drop_zone", "elevation_m"): "drop_zone_elevation_m",
}


def _given(d: object, path: tuple[str, ...]) -> bool:
    for key in path:
        if not isinstance(d, dict) or key not in d:
            return False
        d = d[key]
    return True


def apply_overrides(data: dict, overrides: dict, *, source: str) -> dict:
    """``data`` with nested ``overrides`` merged in, where an explicit value wins over the per-episode
    randomisation: overriding a field that ``randomize`` redraws (:data:`RANDOMIZED_FIELDS`) fixes it (that range
    is cleared). Giving the field and its range together is a contradiction, and an error."""
    if not isinstance(overrides, dict):
        raise ConfigError(f"{source}: overrides = {short_repr(overrides)}: expected a mapping of scenario fields")
    merged = deep_merge(data, overrides)
    for path, key in RANDOMIZED_FIELDS.items():
        if not _given(overrides, path):
            continue
        if _given(overrides, ("randomize", key)) and overrides["randomize"][key] is not None:
            raise ConfigError(f"{source}: overrides give both {'.'.join(path)} and randomize.{key}; an explicit "
                              f"value fixes the field, so leave out one of them")
        if isinstance(merged.get("randomize"), dict):
            merged["randomize"] = {**merged["randomize"], key: None}
    return merged
