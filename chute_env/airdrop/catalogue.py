"""The airdrop catalogue: canopies, deployment aids and loads of Heinrich, Noreen & Saari (1973), Tables III-VII.

The data file ``chute_env/data/airdrop_catalogue.yaml`` keeps the report's units (the unit is in every key) so
each number can be checked against its table; :func:`rigging` validates a choice of canopy, deployment and load
and converts it to SI once, into the flat :class:`Rigging` the phases read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator

from chute_env.params import ConfigError, _Frozen, read_yaml, validate_model

CATALOGUE_FILE = Path(__file__).resolve().parent.parent / "data" / "airdrop_catalogue.yaml"

FT = 0.3048  # m
LB = 0.45359237  # kg (pound mass)
LBF = 4.4482216152605  # N
KT = 1852.0 / 3600.0  # m/s

DEPLOYMENTS = ("static-line", "pilot-chute", "extraction", "reefed-main")
Pair = tuple[float, float]


def _check_pair(name: str, r: Pair, lo: float, hi: float) -> None:
    if not lo <= r[0] <= r[1] <= hi:
        raise ValueError(f"{name} = {list(r)}: need lo <= hi within [{lo}, {hi}]")


class Bag(_Frozen):
    cds_ft2: float = Field(gt=0.0, le=100.0)
    weight_lb: float = Field(gt=0.0, le=500.0)


class DeploymentRig(_Frozen):
    """How one deployment is rigged on a canopy (Figs 28-32)."""

    static_line_ft: float | None = Field(None, gt=0.0, le=100.0)
    aid: str | None = None
    bridle_ft: float = Field(0.0, ge=0.0, le=100.0)
    skirt_to_load_ft: float | None = Field(None, gt=0.0, le=400.0)
    load: str | None = None
    reefing_line_ft: float | None = Field(None, gt=0.0, le=300.0)
    cut_after_release_s: float | None = Field(None, gt=0.0, le=60.0)


class Canopy(_Frozen):
    description: str
    table: str
    shape: Literal["flat_circular", "extended_skirt"]
    d0_ft: float = Field(gt=1.0, le=300.0)
    cd0: float = Field(gt=0.1, le=2.0)
    projected_diameter_ratio: float = Field(gt=0.3, le=1.0)
    volume_ft3: float = Field(gt=0.0, le=1e7)
    canopy_weight_lb: float = Field(gt=0.0, le=2000.0)
    line_count: int = Field(ge=4, le=500)
    line_length_ft: float = Field(gt=0.0, le=300.0)
    lines_weight_lb: float = Field(gt=0.0, le=1000.0)
    riser_length_ft: float = Field(ge=0.0, le=300.0)
    risers_weight_lb: float = Field(ge=0.0, le=1000.0)
    skirt_to_load_ft: float = Field(gt=0.0, le=400.0)
    porosity_cfm: Pair
    spring_constant_lb_per_ft: float | None = Field(None, gt=0.0, le=1e6)
    bag: Bag
    load_weight_lb: Pair
    default_load: str
    descent: Literal["g12", "point_mass"]
    deployments: dict[str, DeploymentRig]

    @model_validator(mode="after")
    def _check(self) -> Canopy:
        _check_pair("porosity_cfm", self.porosity_cfm, 0.0, 1000.0)
        _check_pair("load_weight_lb", self.load_weight_lb, 1.0, 100_000.0)
        for name, rig in self.deployments.items():
            if name not in DEPLOYMENTS:
                raise ValueError(f"deployment {name!r}: allowed {list(DEPLOYMENTS)}")
            if name in ("static-line", "pilot-chute") and rig.static_line_ft is None:
                raise ValueError(f"deployments.{name}: needs static_line_ft")
            if name in ("pilot-chute", "extraction") and (rig.aid is None or self.spring_constant_lb_per_ft is None):
                raise ValueError(f"deployments.{name}: needs an aid and the canopy's spring_constant_lb_per_ft")
            if name == "reefed-main" and (rig.reefing_line_ft is None or rig.cut_after_release_s is None):
                raise ValueError("deployments.reefed-main: needs reefing_line_ft and cut_after_release_s")
        return self


class Aid(_Frozen):
    """A pilot or extraction parachute: drag area and weight (with its lines and bridle)."""

    description: str
    cds_ft2: float = Field(gt=0.0, le=1000.0)
    weight_lb: float = Field(gt=0.0, le=500.0)
    suspension_ft: float = Field(0.0, ge=0.0, le=100.0)
    d0_ft: float = Field(0.0, ge=0.0, le=100.0)


class Load(_Frozen):
    description: str
    weight_lb: float = Field(gt=0.0, le=100_000.0)
    cds_ft2: float = Field(gt=0.0, le=1000.0)


class Envelope(_Frozen):
    airspeed_kt: Pair
    in_aircraft_travel_ft: float = Field(gt=0.0, le=200.0)

    @model_validator(mode="after")
    def _check(self) -> Envelope:
        _check_pair("airspeed_kt", self.airspeed_kt, 10.0, 400.0)
        return self


class Catalogue(_Frozen):
    canopies: dict[str, Canopy]
    aids: dict[str, Aid]
    loads: dict[str, Load]
    envelope: Envelope

    @model_validator(mode="after")
    def _check_references(self) -> Catalogue:
        for cname, c in self.canopies.items():
            if c.default_load not in self.loads:
                raise ValueError(f"canopies.{cname}.default_load {c.default_load!r}: not in loads")
            for dname, rig in c.deployments.items():
                if rig.aid is not None and rig.aid not in self.aids:
                    raise ValueError(f"canopies.{cname}.deployments.{dname}.aid {rig.aid!r}: not in aids")
                if rig.load is not None and rig.load not in self.loads:
                    raise ValueError(f"canopies.{cname}.deployments.{dname}.load {rig.load!r}: not in loads")
        return self


@lru_cache(maxsize=4)
def load_catalogue(path: Path = CATALOGUE_FILE) -> Catalogue:
    """The validated catalogue (the package's, or another file of the same layout)."""
    return validate_model(Catalogue, read_yaml(path), source=str(path))


@dataclass(frozen=True)
class Rigging:
    """One canopy, deployment and load, in SI: everything the phases read (kg, m, m^2, N/m, s)."""

    canopy: str
    deployment: str
    load: str
    descent: str
    shape: str  # flat_circular or extended_skirt
    d0_m: float
    cd0: float
    dp_max_m: float  # D_pmax, the projected diameter at full inflation
    volume_m3: float
    line_count: int
    suspension_m: float  # L_s of Eq. 41: skirt to the confluence of lines and risers (they run straight on)
    skirt_to_load_m: float
    payout_m: float  # line stretch: lines, risers, extensions and bridle (Sec. III.D.2b)
    porosity_mps: float  # rated fabric porosity, mean of the range, at REF_PRESSURE_PA
    m_load_kg: float
    cds_load_m2: float
    m_canopy_kg: float
    m_lines_kg: float  # m_ss: lines, risers, extensions
    m_aid_kg: float  # m_pb: pilot or extraction chute with its bridle, and the bag
    cds_aid_m2: float  # (C_D S)_II: aid and bag
    cds_bag_m2: float
    spring_n_per_m: float  # 1/A; NaN where the deployment has no snatch
    static_line_m: float  # 0 where none
    aid_reach_m: float  # pilot chute: its suspension and half its diameter (the L' of Eq. 12)
    reefing_ratio: float  # reefed-main extraction: R of the reefing line; 0 otherwise
    cut_after_release_s: float

    @property
    def s0_m2(self) -> float:
        return math.pi / 4.0 * self.d0_m**2

    @property
    def cds_full_m2(self) -> float:
        return self.cd0 * self.s0_m2

    @property
    def m_system_kg(self) -> float:
        return self.m_load_kg + self.m_canopy_kg + self.m_lines_kg + self.m_aid_kg


def reefing_ratio(reefing_line_m: float, dp_max_m: float) -> float:
    """Reefing ratio R = D_p / D_pmax (Eq. 57) of a reefing line of length l_R.

    Rebuilt: the line holds the skirt at the circle of circumference l_R, and a canopy reefed that tightly
    projects little more than its skirt, so D_p = l_R / pi. For the G-11A's 20 ft line this gives
    R^2 (C_D S)_0 = 57 ft^2, close to the 62.2 ft^2 of the extraction chute it replaces (Table VII).
    """
    return min(1.0, reefing_line_m / math.pi / dp_max_m)


def rigging(canopy: str, deployment: str, *, load: str | None = None, load_mass_kg: float | None = None,
            catalogue: Catalogue | None = None) -> Rigging:
    """The SI rigging of ``canopy`` deployed by ``deployment`` carrying ``load`` (the catalogue's, or its
    default) of ``load_mass_kg`` (default: the load's catalogue weight). Errors name the field and allowed values."""
    cat = catalogue or load_catalogue()
    if canopy not in cat.canopies:
        raise ConfigError(f"canopy {canopy!r}: allowed {sorted(cat.canopies)}")
    c = cat.canopies[canopy]
    if deployment not in c.deployments:
        raise ConfigError(f"deployment {deployment!r} for canopy {canopy!r}: allowed {sorted(c.deployments)}")
    rig = c.deployments[deployment]
    load = load or rig.load or c.default_load
    if load not in cat.loads:
        raise ConfigError(f"load {load!r}: allowed {sorted(cat.loads)}")
    ld = cat.loads[load]
    mass = ld.weight_lb * LB if load_mass_kg is None else float(load_mass_kg)
    lo, hi = (w * LB for w in c.load_weight_lb)
    if not lo - 1e-9 <= mass <= hi + 1e-9:  # NaN fails too
        raise ConfigError(f"load mass {mass!r} kg for canopy {canopy!r}: allowed [{lo:.0f}, {hi:.0f}] kg "
                          f"({c.load_weight_lb[0]:.0f}-{c.load_weight_lb[1]:.0f} lb)")
    aid = cat.aids[rig.aid] if rig.aid else None
    skirt_to_load = (rig.skirt_to_load_ft or c.skirt_to_load_ft) * FT
    dp_max = c.projected_diameter_ratio * c.d0_ft * FT
    return Rigging(
        canopy=canopy, deployment=deployment, load=load, descent=c.descent, shape=c.shape,
        d0_m=c.d0_ft * FT, cd0=c.cd0, line_count=c.line_count, dp_max_m=dp_max, volume_m3=c.volume_ft3 * FT**3,
        suspension_m=(c.line_length_ft + c.riser_length_ft) * FT, skirt_to_load_m=skirt_to_load,
        payout_m=skirt_to_load + rig.bridle_ft * FT,
        porosity_mps=0.5 * (c.porosity_cfm[0] + c.porosity_cfm[1]) * FT / 60.0,
        m_load_kg=mass, cds_load_m2=ld.cds_ft2 * FT**2,
        m_canopy_kg=c.canopy_weight_lb * LB, m_lines_kg=(c.lines_weight_lb + c.risers_weight_lb) * LB,
        m_aid_kg=(c.bag.weight_lb + (aid.weight_lb if aid else 0.0)) * LB,
        cds_aid_m2=(c.bag.cds_ft2 + (aid.cds_ft2 if aid else 0.0)) * FT**2, cds_bag_m2=c.bag.cds_ft2 * FT**2,
        spring_n_per_m=(c.spring_constant_lb_per_ft * LBF / FT) if deployment in ("pilot-chute", "extraction")
        else math.nan,
        static_line_m=(rig.static_line_ft or 0.0) * FT,
        aid_reach_m=((aid.suspension_ft + 0.5 * aid.d0_ft) * FT) if aid and deployment == "pilot-chute" else 0.0,
        reefing_ratio=reefing_ratio(rig.reefing_line_ft * FT, dp_max)
        if rig.reefing_line_ft else 0.0,
        cut_after_release_s=rig.cut_after_release_s or 0.0,
    )
