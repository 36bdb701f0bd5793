"""Scenarios: the drop zone, release, atmosphere, wind, turbulence and simulation settings, as YAML.

Scenario files live in ``configs/scenarios/<name>.yaml``; the name is the file stem. Every field is validated on
load: unknown keys and out-of-range values are errors that name the file, the field and the value.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from chute_env.atmosphere import ATMOSPHERE_MODELS, air_density
from chute_env.params import ConfigError, SystemParams, _Frozen, deep_merge, read_yaml, validate_model
from chute_env.simulator import DropSetup, steady_descent_rate
from chute_env.wind import WindProfile

REPO_CONFIGS = Path(__file__).resolve().parent.parent / "configs"


class WindConfig(_Frozen):
    """Mean wind. ``power_law``: speed_ref (h/h_ref)^shear_exponent, direction (FROM, deg clockwise from north)
    veering linearly from direction_ground_deg by veer_deg up to h_ref. ``table``: a dropsonde-like profile
    (heights above ground, east and north components). ``uniform``: the same (east, north) wind everywhere."""

    type: Literal["power_law", "table", "uniform"] = "power_law"
    speed_ref_mps: float = Field(10.0, ge=0.0, le=60.0)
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
    """Release (full inflation). With ``at_carp`` the offset is from the computed air release point."""

    altitude_agl_m: float = Field(1500.0, ge=50.0, le=10000.0)
    at_carp: bool = True
    offset_m: tuple[float, float] = (0.0, 0.0)
    heading_deg: float = Field(0.0, ge=-360.0, le=360.0)
    roll_deg: float = Field(0.0, ge=-45.0, le=45.0)
    pitch_deg: float = Field(0.0, ge=-45.0, le=45.0)


class DropZoneConfig(_Frozen):
    elevation_m: float = Field(150.0, ge=-500.0, le=5000.0, description="ground altitude above MSL (m)")
    target_m: tuple[float, float] = (0.0, 0.0)


class AtmosphereConfig(_Frozen):
    model: Literal["isa", "heinrich"] = "isa"
    temperature_offset_k: float = Field(0.0, ge=-50.0, le=50.0)


class TurbulenceConfig(_Frozen):
    severity: Literal["none", "light", "moderate", "severe"] = "light"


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


def scenario_dirs() -> list[Path]:
    """Where scenario names are looked up: ./configs/scenarios, then the repository's configs/scenarios."""
    return [Path.cwd() / "configs" / "scenarios", REPO_CONFIGS / "scenarios"]


def available_scenarios() -> list[str]:
    names = set()
    for d in scenario_dirs():
        names.update(p.stem for p in d.glob("*.yaml"))
    return sorted(names)


def load_scenario(name_or_path: str | Path, overrides: dict | None = None) -> Scenario:
    """Load a scenario by name (file stem in configs/scenarios) or by path; ``overrides`` as nested dicts."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        for d in scenario_dirs():
            if (d / f"{name_or_path}.yaml").is_file():
                path = d / f"{name_or_path}.yaml"
                break
        else:
            raise ConfigError(f"unknown scenario {str(name_or_path)!r}: available {available_scenarios()}")
    data = read_yaml(path) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping of scenario fields")
    data.setdefault("name", path.stem)
    if overrides:
        data = deep_merge(data, overrides)
    return validate_model(Scenario, data, source=str(path))


def carp_offset(system: SystemParams, wind: WindProfile, *, z_ground_msl: float, altitude_agl_m: float,
                temperature_offset_k: float = 0.0, atmosphere: str = "isa", dz: float = 5.0) -> np.ndarray:
    """Horizontal drift (m, ENU) of an unsteered drop from altitude_agl_m to the ground.

    The computed air release point is target - drift: sum over altitude slices of w(z) dz / V_d(z), with the
    steady descent rate V_d at the local density.
    """
    z = z_ground_msl + np.arange(0.0, altitude_agl_m, dz) + 0.5 * dz
    model = ATMOSPHERE_MODELS[atmosphere]
    vd = np.array([steady_descent_rate(system, air_density(zz, temperature_offset_k, model)) for zz in z])
    w = wind(z)[:, :2]
    return (w * (dz / vd)[:, None]).sum(axis=0)


def build_setup(scenario: Scenario, rng: np.random.Generator, *, forecast: WindProfile | None = None) -> DropSetup:
    """The DropSetup of a scenario; the release point is planned with ``forecast`` (default: the true mean wind)."""
    dz = scenario.drop_zone
    wind = scenario.wind.profile(dz.elevation_m)
    rel = scenario.release
    target = np.asarray(dz.target_m, dtype=float)
    start = target + np.asarray(rel.offset_m, dtype=float)
    if rel.at_carp:
        start = start - carp_offset(scenario.system, forecast or wind, z_ground_msl=dz.elevation_m,
                                    altitude_agl_m=rel.altitude_agl_m,
                                    temperature_offset_k=scenario.atmosphere.temperature_offset_k,
                                    atmosphere=scenario.atmosphere.model)
    return DropSetup(
        system=scenario.system, wind=wind,
        release_u=np.array([start[0], start[1], dz.elevation_m + rel.altitude_agl_m]),
        z_ground_msl=dz.elevation_m, heading_rad=math.radians(rel.heading_deg),
        roll_rad=math.radians(rel.roll_deg), pitch_rad=math.radians(rel.pitch_deg),
        temperature_offset_k=scenario.atmosphere.temperature_offset_k, atmosphere=scenario.atmosphere.model,
        turbulence=scenario.turbulence.severity, rng=rng,
    )
