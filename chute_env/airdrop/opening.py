"""From the aircraft ramp to full open: separation, deployment with snatch, and inflation (Heinrich et al. 1973,
Secs. III.C-III.E), each a replaceable function from the end state of the one before.

A :class:`Opening` holds what happened (one :class:`PhaseRecord` per phase with its trace and events, the
inflation stages) and the full-open state that the descent starts from. Everything is in the air-relative
frame: the aircraft flies at its airspeed through the wind at release altitude, and each body meets the wind at
its own altitude (:mod:`chute_env.airdrop.pointmass`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from chute_env.airdrop import pointmass as pm
from chute_env.airdrop.catalogue import FT, Rigging, load_catalogue
from chute_env.atmosphere import air_density
from chute_env.wind import WindProfile, mean_wind_at

DT_S = 0.002  # step of the ballistic and payout phases
INFLATION_STEPS = 400  # RK4 steps per inflation stage (the report's Simpson rule over n increments of T)
STOW_RESTRAINT_N = 20.0  # per suspension line: the stows' hold on the lines leaving the bag (chosen, see docs)
UNFOLDED_DRAG = 0.015  # drag area of the uninflated canopy while it unfolds, of the full C_D S (Sec. III.D.2c)
# Rebuilt constants of the continuity equation (Eqs. 36-37, bodies lost in the OCR), docs/airdrop.md. The inflow
# ratio kappa (inflow speed through the inlet over the airspeed at T = 1) depends on the canopy's inlet, so it is
# one number per canopy shape, each chosen on one filling time of the report: the G-11A unreefed 5.41 s (flat
# circular) and the T-10 1.65 s (extended skirt). The slope c of Eq. 37 (the inflow speed falls linearly from
# kappa (1 + 2c) at T = 0 to kappa at T = 1) is the same for both, chosen on the G-11A reefed stage times.
INFLOW_RATIO = {"flat_circular": 0.161, "extended_skirt": 0.144}
INFLOW_SLOPE = 2.0


class AirdropError(ValueError):
    """An airdrop cannot be flown as asked (too low to open, a canopy that cannot fill); names the cause."""


@dataclass(frozen=True)
class Air:
    """The atmosphere and mean wind the point masses fly in: what the compiled phases read."""

    temperature_offset_k: float
    model: int  # chute_env.atmosphere.ATMOSPHERE_MODELS code
    z0: float
    dz: float
    table: np.ndarray  # (n, 2) uniform wind table, m/s ENU

    @classmethod
    def of(cls, wind: WindProfile, *, z_lo: float, z_hi: float, temperature_offset_k: float = 0.0,
           model: int = 0) -> Air:
        n = max(2, int(math.ceil((z_hi - z_lo) / 5.0)) + 1)
        z0, dz, table = wind.grid(z_lo, z_hi, n)
        return cls(temperature_offset_k, model, z0, dz, table)

    @property
    def args(self) -> tuple:
        return self.temperature_offset_k, self.model, self.z0, self.dz, self.table

    def rho(self, z_msl: float) -> float:
        return air_density(z_msl, self.temperature_offset_k, self.model)

    def wind(self, z_msl: float) -> np.ndarray:
        """The mean wind (m/s ENU) at z_msl, read from the table as the compiled phases read it."""
        wx, wy = mean_wind_at(z_msl, self.z0, self.dz, self.table)
        return np.array([wx, wy, 0.0])


@dataclass
class PhaseRecord:
    """One phase: its name, trace ((n, 8): t, x, y, z, vx, vy, vz, force N; positions of the load, m ENU MSL) and
    events (time s, name, value)."""

    name: str
    trace: np.ndarray
    events: list[tuple[float, str, float]] = field(default_factory=list)


@dataclass
class Stage:
    """One inflation stage: reefing ratios at its start and end, filling time (s) and peak riser force (N)."""

    r_start: float
    r_end: float
    start_s: float
    filling_time_s: float
    peak_force_n: float


@dataclass
class Opening:
    """Phases 1-3 of a drop: the records, the stages, the snatch (NaN where none), and the full-open state."""

    phases: list[PhaseRecord]
    stages: list[Stage]
    snatch_force_n: float
    snatch_velocity_mps: float
    t: float
    p: np.ndarray  # load position at full open, m ENU MSL
    v: np.ndarray  # inertial velocity at full open, m/s


@dataclass(frozen=True)
class Release:
    """Where and how the load leaves the aircraft: ramp position (m ENU MSL), airspeed (m/s), heading (rad, of
    the aircraft's air-relative track from north towards east)."""

    p: np.ndarray
    airspeed_mps: float
    heading_rad: float

    def air_velocity(self) -> np.ndarray:
        return self.airspeed_mps * np.array([math.sin(self.heading_rad), math.cos(self.heading_rad), 0.0])


@dataclass(frozen=True)
class Reefing:
    """Reefed stages: ratios R_1 < R_2 < ... < 1 (D_p / D_pmax) and the cutter delays (s after line stretch)."""

    ratios: tuple[float, ...]
    cutter_delays_s: tuple[float, ...]

    def __post_init__(self) -> None:
        r, c = self.ratios, self.cutter_delays_s
        if len(r) != len(c) or not r:
            raise ValueError(f"reefing: {len(r)} ratio(s) and {len(c)} cutter delay(s); need one delay per stage")
        if not all(a < b for a, b in zip((0.0,) + r, r + (1.0,), strict=True)):
            raise ValueError(f"reefing ratios {list(r)}: need 0 < R_1 < R_2 < ... < 1 (stages in order)")
        if not all(a < b for a, b in zip((0.0,) + c[:-1], c, strict=True)) or c[-1] > 60.0:
            raise ValueError(f"reefing cutter delays {list(c)} s: need 0 < t_1 < t_2 < ... <= 60 s (in order)")


def _aircraft(rel: Release, air: Air) -> tuple[np.ndarray, np.ndarray]:
    """The aircraft's inertial velocity (airspeed along its heading plus the wind at its altitude)."""
    v = rel.air_velocity() + air.wind(rel.p[2])
    return rel.p.copy(), v


def separate(rig: Rigging, rel: Release, air: Air) -> tuple[PhaseRecord, float, np.ndarray, np.ndarray]:
    """Phase 1 (Sec. III.C): from release to the start of deployment (or of inflation for a static line).

    Static line: the whole packed system falls away (Eqs. 4-7) until it is the static line and L' from the
    aircraft (Eq. 12), L' = suspension to the load plus D0/2 (the main) or the pilot chute's reach.
    Extraction: the extraction drag pulls the load along the floor (Eqs. 8-11) over the in-aircraft travel, then
    it leaves the ramp at its own airspeed (the main deploys at once). Reefed-main extraction: the same with the
    reefed main as the extraction chute, which then stays on until the reefing line is cut.
    Returns (record, t, p, v) at the end of the phase."""
    ac_p, ac_v = _aircraft(rel, air)
    heading = rel.air_velocity() / rel.airspeed_mps
    if rig.deployment in ("static-line", "pilot-chute"):
        reach = rig.static_line_m + (rig.skirt_to_load_m + 0.5 * rig.d0_m if rig.deployment == "static-line"
                                     else rig.aid_reach_m)
        t, p, v, tr = pm.coast(0.0, ac_p, ac_v, rig.m_system_kg, 0.0, rig.cds_load_m2 + rig.cds_bag_m2,
                               rig.m_load_kg, rig.cds_load_m2, 0.0, ac_p, ac_v, reach, -math.inf, *air.args, DT_S)
        return PhaseRecord("separation", tr, [(t, "static line stretched", reach)]), t, p, v
    reefed = rig.deployment == "reefed-main"
    cds_x = rig.reefing_ratio**2 * rig.cds_full_m2 if reefed else rig.cds_aid_m2 - rig.cds_bag_m2
    travel = load_catalogue().envelope.in_aircraft_travel_ft * FT
    t, v_air, x_air, tr_in = pm.in_aircraft(rel.airspeed_mps, rig.m_system_kg, cds_x, travel, air.rho(rel.p[2]), DT_S)
    # the floor moves with the aircraft: the load's distance along the heading in the air, carried by the wind
    w = ac_v - rel.air_velocity()
    tr_in = tr_in.copy()
    tr_in[:, 1:4] = ac_p + np.outer(tr_in[:, 0], w) + np.outer(tr_in[:, 1], heading)
    tr_in[:, 4:7] = np.outer(tr_in[:, 4], heading) + w
    p = ac_p + w * t + heading * x_air
    v = heading * v_air + w
    events = [(t, "load leaves the ramp", v_air)]
    if not reefed:
        return PhaseRecord("separation", tr_in, events), t, p, v
    m_fl = pm.fluid_mass(rig.reefing_ratio**2, air.rho(p[2]), rig.volume_m3, rig.d0_m, rig.dp_max_m,
                         rig.suspension_m)
    t, p, v, tr = pm.coast(t, p, v, rig.m_system_kg, m_fl, cds_x + rig.cds_load_m2, rig.m_load_kg,
                           rig.cds_load_m2, rig.cut_after_release_s, p, v, 0.0, -math.inf, *air.args, DT_S)
    events.append((t, "reefing line cut", rig.reefing_ratio))
    return PhaseRecord("separation", np.concatenate([tr_in, tr[1:]]), events), t, p, v


def snatch_force(dv: float, m_primary: float, m_canopy: float, spring: float) -> float:
    """Snatch force (N) by the energy method (Eq. 21, rebuilt): the relative kinetic energy of the canopy and the
    load-plus-suspension M1 (reduced mass mu = M1 m_c / (M1 + m_c)) is stored in the lines as 1/2 A F^2, so
    F = dv sqrt(mu / A), with 1/A the lines' effective spring constant (N/m)."""
    mu = m_primary * m_canopy / (m_primary + m_canopy)
    return dv * math.sqrt(mu * spring)


def deploy(rig: Rigging, t: float, p: np.ndarray, v: np.ndarray, air: Air) -> tuple[PhaseRecord, float, float,
                                                                                      float, np.ndarray, np.ndarray]:
    """Phase 2 (Sec. III.D): lines pay out until stretched, snatch, then the canopy unfolds from the bag.

    Line payout (Eqs. 13-20): primary m1 = m_A + m_ss/2 with the load's drag; secondary m2 = m_c + m_ss/2 + m_pb
    with (C_D S)_II, both on the load's path. At line stretch the snatch (Eq. 21) brings the canopy to the load's
    speed by momentum exchange. Unfolding (Eqs. 28-29): the primary is load, risers and canopy with 1.5 % of the
    canopy's full drag area; the bag and aid fall back until the separation has grown by D0/2.
    Returns (record, snatch force N, snatch velocity m/s, t, p, v)."""
    args = air.args
    m1 = rig.m_load_kg + 0.5 * rig.m_lines_kg
    m2 = rig.m_canopy_kg + 0.5 * rig.m_lines_kg + rig.m_aid_kg
    v1r = float(np.linalg.norm(v - air.wind(p[2])))
    line_density = rig.m_lines_kg / rig.payout_m
    t, p, v, v2r, sep, tr1 = pm.payout(t, p, v, v1r, 0.0, rig.payout_m, m1, rig.cds_load_m2, m2, rig.cds_aid_m2,
                                       line_density, STOW_RESTRAINT_N * rig.line_count, *args, DT_S)
    w = air.wind(p[2])
    v1r = float(np.linalg.norm(v - w))
    m_primary = rig.m_load_kg + rig.m_lines_kg
    force = snatch_force(v1r - v2r, m_primary, rig.m_canopy_kg, rig.spring_n_per_m)
    after = (m_primary * v1r + rig.m_canopy_kg * v2r) / (m_primary + rig.m_canopy_kg)
    v = w + (v - w) * (after / v1r)
    t_snatch = t
    t, p, v, _, _, tr2 = pm.payout(t, p, v, v2r, sep, sep + 0.5 * rig.d0_m, m_primary + rig.m_canopy_kg,
                                   rig.cds_load_m2 + UNFOLDED_DRAG * rig.cds_full_m2, rig.m_aid_kg, rig.cds_aid_m2,
                                   rig.m_canopy_kg / (0.5 * rig.d0_m), 0.0, *args, DT_S)
    trace = np.concatenate([tr1, tr2])
    trace[len(tr1) - 1, 7] = force
    events = [(t_snatch, "snatch", force), (t, "canopy unfolded", float(np.linalg.norm(v - air.wind(p[2]))))]
    return PhaseRecord("deployment", trace, events), force, v1r, t, p, v


def inflate(rig: Rigging, t: float, p: np.ndarray, v: np.ndarray, air: Air, *, reefing: Reefing | None = None,
            t_line_stretch: float = 0.0, r_start: float = 0.0) -> tuple[PhaseRecord, list[Stage], float,
                                                                         np.ndarray, np.ndarray]:
    """Phase 3 (Sec. III.E): inflation to full open, in one stage or through reefed stages.

    Each stage grows the projected area linearly in its own time (Eqs. 35, 55-59) while the point mass flies with
    the included and apparent air masses and their rates (Eqs. 30-34, the mass-rate term from the momentum of the
    system and its air, :func:`chute_env.airdrop.pointmass._accel`); its duration closes the volume continuity
    (Eqs. 36-40, 50, 60-63). Between stages the reefed canopy coasts at constant drag area (Eqs. 4-7) until its
    cutter fires (delays from line stretch). Returns (record, stages, t, p, v) at full open."""
    ratios = (r_start,) + (reefing.ratios if reefing else ()) + (1.0,)
    cutters = (reefing.cutter_delays_s if reefing else ()) + (None,)
    m_mat = rig.m_load_kg + rig.m_lines_kg + rig.m_canopy_kg
    traces, events, stages = [], [], []
    for r0, r1, cut in zip(ratios[:-1], ratios[1:], cutters, strict=True):
        t_f, p, v, fmax, tr, _ = pm.inflate(
            t, p, v, r0 * r0, r1 * r1, m_mat, rig.m_load_kg, rig.cds_load_m2, rig.cds_full_m2, rig.volume_m3,
            rig.d0_m, rig.dp_max_m, rig.suspension_m, rig.porosity_mps, INFLOW_RATIO[rig.shape], INFLOW_SLOPE,
            *air.args, INFLATION_STEPS)
        if t_f < 0.0:
            raise AirdropError(f"canopy {rig.canopy!r} does not fill from R = {r0:.3f} to {r1:.3f}: its porosity "
                               f"outflow exceeds the inflow")
        stages.append(Stage(r0, r1, t, t_f, fmax))
        k = int(np.argmax(tr[:, 7]))
        events.append((float(tr[k, 0]), "peak opening force" if r1 == 1.0 else f"stage {len(stages)} peak force",
                       fmax))
        traces.append(tr if not traces else tr[1:])
        t += t_f
        if cut is not None and t < t_line_stretch + cut:
            m_fl = pm.fluid_mass(r1 * r1, air.rho(p[2]), rig.volume_m3, rig.d0_m, rig.dp_max_m, rig.suspension_m)
            t, p, v, tr = pm.coast(t, p, v, m_mat, m_fl, rig.cds_load_m2 + r1 * r1 * rig.cds_full_m2,
                                   rig.m_load_kg, rig.cds_load_m2, t_line_stretch + cut, p, v, 0.0, -math.inf,
                                   *air.args, DT_S)
            traces.append(tr[1:])
        if cut is not None:
            events.append((t, f"reefing cutter {len(stages)}", r1))
    events.append((t, "full open", float(np.linalg.norm(v - air.wind(p[2])))))
    return PhaseRecord("inflation", np.concatenate(traces), events), stages, t, p, v


def open_canopy(rig: Rigging, rel: Release, air: Air, *, reefing: Reefing | None = None,
                z_ground_msl: float = -math.inf) -> Opening:
    """Phases 1-3 for a rigging released at ``rel``; raises AirdropError if the load reaches the ground first."""
    if reefing is not None and rig.deployment == "reefed-main":
        raise AirdropError("--reefing: a reefed-main extraction has its own reefing line (the catalogue's); give "
                           "reefed stages only with the other deployments")
    phases = []
    rec, t, p, v = separate(rig, rel, air)
    phases.append(rec)
    force = speed = math.nan
    t_stretch = t
    if rig.deployment in ("pilot-chute", "extraction"):
        rec, force, speed, t, p, v = deploy(rig, t, p, v, air)
        phases.append(rec)
        t_stretch = rec.events[0][0]
    r0 = rig.reefing_ratio if rig.deployment == "reefed-main" else 0.0
    rec, stages, t, p, v = inflate(rig, t, p, v, air, reefing=reefing, t_line_stretch=t_stretch, r_start=r0)
    phases.append(rec)
    low = min(float(np.min(ph.trace[:, 3])) for ph in phases)
    if low <= z_ground_msl:
        raise AirdropError(f"release too low: the load reaches the ground before the {rig.canopy} is fully open "
                           f"({t:.1f} s after release, {rel.p[2] - p[2]:.0f} m below the release altitude)")
    return Opening(phases, stages, force, speed, t, p, v)
