"""Parachute clusters: N canopies (1-8) on one payload, the particle model of the Orion two-parachute modal
analysis (Sec. III, Eqs. 19-29) generalized to N canopies and to elastic, tension-only risers, in the air.

Each body is a particle. The payload has mass m_L and its own drag area; canopy k has its dry mass (the only weight
it carries, Eq. 26: the entrapped air's weight is its buoyancy) and its total mass m_C (dry mass plus included and
apparent air, Table 5), whose air part carries momentum relative to the air. The canopy's axis runs along its riser
from the canopy to the payload (Orion's b_3). Its aerodynamics act on the air-relative velocity at the canopy, at
the angle of attack alpha between the axis and that velocity:
- ``orion``: C_A(alpha) and C_N(alpha) of Eqs. 5-6 with trim angle alpha_0, plus C_N_alphadot alpha_dot (Table 1),
  alpha_dot the whole rate of the angle (the axis turning away from the air velocity and the air velocity turning
  away from the axis; the second depends on the canopy's acceleration, which the damping force itself changes, and
  is solved for in closed form); the normal force lies in the plane of the axis and the air velocity;
- ``drag``: the G-12's drag along the air velocity, C_D0 q S (its normal part C_D sin alpha restores).
Breathing (Orion Sec. V, Eqs. 52-53) is a prescribed oscillation eta = sin(2 pi t / T) of each canopy's axial force,
C_A = C_A0 + C_A_eta eta. Proximity (the interference that pushes canopies apart, Sec. III) is a documented,
switchable repulsion between each pair, normal to the canopy's axis, c_prox q S exp(-d / d_prox) (d the distance
between canopy centres); canopies that touch (d below the inflated diameter) also press apart with
10 q S (1 - d / D), stiff enough to keep the overlap to a few per cent. A riser pulls with k (l - L0) + c dl/dt while
stretched and never pushes; k is set by a
1 % static stretch under the canopy's share of the load, c by a damping ratio of 0.3 of the riser's axial mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Literal

import numpy as np
from numba import njit, prange
from pydantic import Field

from chute_env.apparent_mass import apparent_mass_terms
from chute_env.atmosphere import air_density
from chute_env.drift import drift as drift_integral
from chute_env.mass_properties import compute_mass_properties
from chute_env.params import ConfigError, SystemParams, _Frozen, read_yaml, validate_model
from chute_env.simulator import SimulationError
from chute_env.wind import WindProfile, mean_wind_and_slope_at

CLUSTER_FILE = Path(__file__).resolve().parent / "data" / "clusters.yaml"
G = 9.80665
MAX_CANOPIES = 8
STATIC_STRETCH = 0.01  # riser stretch under the canopy's share of the payload's weight
RISER_DAMPING_RATIO = 0.3
CONTACT = 10.0  # contact force over q S at full overlap
SETTLED_FLYOUT_RAD = 1e-3  # a trim's risers move less than this over its last 20 s
MAX_SPEED = 300.0  # m/s: a body faster than this has diverged (as in the 6-DoF simulator)
SINGLE = "g12x1"  # the 6-DoF system as one canopy, computed from its parameters (single_canopy)
# canopy parameter vector layout (one row per canopy in the compiled code)
CP_FIELDS = ("s_ref", "m_dry", "m_tot", "l0", "k", "c", "model", "c0", "ca_alpha", "alpha0", "cn_alpha",
             "cn_alphadot", "breath_amp", "breath_freq", "ca_eta", "c_prox", "d_prox", "alpha_from_system",
             "d_contact")
_I = {name: k for k, name in enumerate(CP_FIELDS)}
_S_REF = _I["s_ref"]
_M_DRY = _I["m_dry"]
_M_TOT = _I["m_tot"]
_L0 = _I["l0"]
_K = _I["k"]
_C = _I["c"]
_MODEL = _I["model"]
_C0 = _I["c0"]
_CA_ALPHA = _I["ca_alpha"]
_ALPHA0 = _I["alpha0"]
_CN_ALPHA = _I["cn_alpha"]
_CN_ALPHADOT = _I["cn_alphadot"]
_BREATH_AMP = _I["breath_amp"]
_BREATH_FREQ = _I["breath_freq"]
_CA_ETA = _I["ca_eta"]
_C_PROX = _I["c_prox"]
_D_PROX = _I["d_prox"]
_ALPHA_FROM_SYSTEM = _I["alpha_from_system"]
_D_CONTACT = _I["d_contact"]


class Aero(_Frozen):
    model: Literal["orion", "drag"]
    cd0: float = Field(0.75, gt=0.0, le=3.0, description="drag coefficient on S_ref (model drag)")
    ca0: float = Field(0.8, gt=0.0, le=3.0, description="C_A0 of Eq. 5 (model orion)")
    ca_alpha: float = Field(0.0, ge=-5.0, le=5.0, description="C_A_alpha of Eq. 5 (1/rad)")
    alpha0_rad: float = Field(0.23, gt=0.0, le=1.0, description="trim angle alpha_0 of Eqs. 5-6")
    cn_alpha_per_rad: float = Field(0.4, ge=0.0, le=10.0, description="C_N_alpha of Eq. 6 (1/rad)")
    cn_alphadot_s: float = Field(0.0, ge=0.0, le=20.0, description="C_N_alphadot (s/rad), Table 1")


class CanopySpec(_Frozen):
    reference_area_m2: float = Field(gt=1.0, le=1e5)
    dry_mass_kg: float = Field(gt=0.0, le=1e5)
    total_mass_kg: float = Field(gt=0.0, le=1e6)
    riser_length_m: float = Field(gt=0.5, le=1000.0)
    aero: Aero


class Proximity(_Frozen):
    cn_prox: float = Field(0.0, ge=0.0, le=20.0, description="repulsion coefficient at zero distance")
    distance_m: float = Field(20.0, gt=0.0, le=1000.0, description="its decay length d_prox (m)")


class ClusterSpec(_Frozen):
    description: str = ""
    canopies: int = Field(ge=1, le=MAX_CANOPIES)
    canopy: CanopySpec
    payload_mass_kg: float = Field(gt=0.0, le=1e6)
    payload_cds_m2: float = Field(0.0, ge=0.0, le=1e4)
    proximity: Proximity = Proximity()


@lru_cache(maxsize=2)
def shipped_clusters() -> dict[str, ClusterSpec]:
    raw = read_yaml(CLUSTER_FILE)
    return {name: validate_model(ClusterSpec, body, source=f"{CLUSTER_FILE}: {name}") for name, body in raw.items()}


def cluster_names() -> list[str]:
    """The names ``--system`` takes for a cluster: the shipped ones and ``g12x1`` (:func:`single_canopy`)."""
    return sorted([*shipped_clusters(), SINGLE])


def cluster_spec(name: str, *, system: SystemParams | None = None, rho: float = 1.225) -> ClusterSpec:
    """A shipped cluster by name (orion2, g12x2, g12x3), or ``g12x1``: the 6-DoF ``system`` (default the paper's
    G-12/A-22) as one canopy, its air mass at density ``rho`` (kg/m^3)."""
    if name == SINGLE:
        return single_canopy(system or SystemParams(), rho=rho)
    systems = shipped_clusters()
    if name not in systems:
        raise ConfigError(f"cluster system {name!r}: allowed {cluster_names()}")
    return systems[name]


def single_canopy(system: SystemParams, *, rho: float) -> ClusterSpec:
    """The 6-DoF G-12/A-22 model as a one-canopy cluster, the N = 1 check of the particle model against it.

    Two particles carry the system's mass and first moment K (Eq. 10), so its mass centre: one at the canopy's
    centre of pressure z_cp, one at the payload's centroid; the canopy's air mass is alpha11 of Eq. 15 at ``rho``
    (the lateral apparent mass, which sets how the system follows a change of wind; the axial alpha33 only changes
    the heave transient); drag C_D(0) = k_CD0 C-bar_D,alpha=0 on S0 (Eq. 25) along the air velocity; no payload
    drag (the 6-DoF model has none). Not carried: the rigid body's rotational inertia, its C_m(alpha) moment and
    the apparent moments, so the pendulum differs (docs/clusters.md)."""
    mp = compute_mass_properties(system)
    z_c, z_l = mp.z_cp_m, next(c.z_m for c in mp.components if c.name == "payload")
    length = z_l - z_c
    m_l = (mp.first_moment_kg_m - mp.mass_kg * z_c) / length
    m_c = mp.mass_kg - m_l
    fluid = apparent_mass_terms(system.geometry, system.apparent, rho=rho)["alpha11"]
    cd0 = system.aero.k_cd0 * system.aero.cd0_bar
    return ClusterSpec(description="the 6-DoF G-12/A-22 as one canopy (N = 1)", canopies=1,
                       canopy=CanopySpec(reference_area_m2=mp.reference_area_m2, dry_mass_kg=m_c,
                                         total_mass_kg=m_c + fluid, riser_length_m=length / (1.0 + STATIC_STRETCH),
                                         aero=Aero(model="drag", cd0=cd0)),
                       payload_mass_kg=m_l, payload_cds_m2=0.0)


def check_reach(spec: ClusterSpec, flyout_rad: float) -> None:
    """A cluster whose canopies cannot sit side by side at the flyout angle on their risers is an error: on a ring of
    radius L sin(flyout) the neighbours' centres are 2 L sin(flyout) sin(pi / N) apart, at least an inflated canopy
    diameter (0.648 of the nominal, Heinrich's flat circular D_pmax)."""
    c = spec.canopy
    if not 0.0 <= flyout_rad < 1.2:
        raise ConfigError(f"flyout {flyout_rad!r} rad: allowed [0, 1.2)")
    if spec.canopies >= 2:
        d = inflated_diameter(spec)
        gap = 2.0 * c.riser_length_m * math.sin(flyout_rad) * math.sin(math.pi / spec.canopies)
        need = d / (2.0 * math.sin(math.pi / spec.canopies) * math.sin(max(flyout_rad, 1e-9)))
        if gap < 0.999 * d:
            raise ConfigError(f"the risers of {spec.canopies} canopies of {d:.1f} m cannot reach: at a flyout of "
                              f"{flyout_rad:.2f} rad neighbours are {gap:.1f} m apart (need >= {d:.1f} m; risers of "
                              f"{need:.1f} m, or a larger flyout)")


def inflated_diameter(spec: ClusterSpec) -> float:
    """The inflated canopy's diameter (m): 0.648 of the nominal (Heinrich's flat circular D_pmax)."""
    return 0.648 * 2.0 * math.sqrt(spec.canopy.reference_area_m2 / math.pi)


def min_flyout(spec: ClusterSpec) -> float:
    """The smallest flyout (rad) at which neighbouring canopies on their risers do not overlap (0 for one)."""
    if spec.canopies < 2:
        return 0.0
    x = inflated_diameter(spec) / (2.0 * spec.canopy.riser_length_m * math.sin(math.pi / spec.canopies))
    if x >= 1.0:
        raise ConfigError(f"the risers of {spec.canopies} canopies ({spec.canopy.riser_length_m:.1f} m) cannot "
                          f"reach: canopies of {inflated_diameter(spec):.1f} m overlap at every flyout")
    return math.asin(x)


def default_flyout(spec: ClusterSpec) -> float:
    """The flyout (rad) a cluster starts at: the trim angle alpha_0 of an Orion canopy; else 0 for one canopy (in
    trim, like the 6-DoF model's release) and the smallest flyout at which the risers reach plus 0.05 rad for more."""
    if spec.canopy.aero.model == "orion":
        return spec.canopy.aero.alpha0_rad
    return 0.0 if spec.canopies == 1 else min_flyout(spec) + 0.05


def canopy_rows(spec: ClusterSpec, *, proximity: bool = True, breathing_amplitude: float = 0.0,
                breathing_period_s: float = 7.0, ca_eta: float = 0.0, alpha_from_system: bool = False) -> np.ndarray:
    """The compiled code's (N, len(CP_FIELDS)) parameter rows of a cluster."""
    c, a = spec.canopy, spec.canopy.aero
    share = spec.payload_mass_kg * G / spec.canopies
    k = share / (STATIC_STRETCH * c.riser_length_m)
    m_red = c.total_mass_kg * (spec.payload_mass_kg / spec.canopies) / (c.total_mass_kg
                                                                        + spec.payload_mass_kg / spec.canopies)
    row = np.zeros(len(CP_FIELDS))
    vals = {"s_ref": c.reference_area_m2, "m_dry": c.dry_mass_kg, "m_tot": c.total_mass_kg, "l0": c.riser_length_m,
            "k": k, "c": 2.0 * RISER_DAMPING_RATIO * math.sqrt(k * m_red), "model": 1.0 if a.model == "orion" else 0.0,
            "c0": a.ca0 if a.model == "orion" else a.cd0, "ca_alpha": a.ca_alpha, "alpha0": a.alpha0_rad,
            "cn_alpha": a.cn_alpha_per_rad, "cn_alphadot": a.cn_alphadot_s, "breath_amp": breathing_amplitude,
            "breath_freq": 1.0 / breathing_period_s, "ca_eta": ca_eta,
            "c_prox": spec.proximity.cn_prox if proximity else 0.0, "d_prox": spec.proximity.distance_m,
            "alpha_from_system": 1.0 if alpha_from_system else 0.0, "d_contact": inflated_diameter(spec)}
    for name, v in vals.items():
        row[_I[name]] = v
    return np.tile(row, (spec.canopies, 1))


@njit(cache=True)
def cluster_rates(y, t, cp, m_load, cds_load, dT, model, z0, dzw, wtab, out, tension):
    """dy/dt of the cluster state y = [p_L, v_L, p_1, v_1, ..., p_N, v_N] (m, m/s ENU); riser tensions (N) into
    ``tension``. Long because it is the compiled equation of motion of every body in one allocation-free
    function; its parts are tested against Orion's Eqs. 24-31 and against conservation in tests/test_cluster.py."""
    n = cp.shape[0]
    out[:] = 0.0
    out[0:3] = y[3:6]
    rho_l = air_density(y[2], dT, model)
    wx, wy, _, _ = mean_wind_and_slope_at(y[2], z0, dzw, wtab)
    vr0, vr1, vr2 = y[3] - wx, y[4] - wy, y[5]
    sl = math.sqrt(vr0 * vr0 + vr1 * vr1 + vr2 * vr2)
    fl0 = -0.5 * rho_l * sl * cds_load * vr0
    fl1 = -0.5 * rho_l * sl * cds_load * vr1
    fl2 = -0.5 * rho_l * sl * cds_load * vr2 - m_load * G
    for k in range(n):
        b = 6 + 6 * k
        p0, p1, p2 = y[b], y[b + 1], y[b + 2]
        v0, v1, v2 = y[b + 3], y[b + 4], y[b + 5]
        rho = air_density(p2, dT, model)
        wkx, wky, skx, sky = mean_wind_and_slope_at(p2, z0, dzw, wtab)
        ux, uy, uz = v0 - wkx, v1 - wky, v2  # air-relative velocity of the canopy
        s = math.sqrt(ux * ux + uy * uy + uz * uz)
        if cp[k, _ALPHA_FROM_SYSTEM] != 0.0:  # Orion's alpha' = theta' (Eq. 30): against the payload's air velocity
            ux, uy, uz = vr0 * s / max(sl, 1e-12), vr1 * s / max(sl, 1e-12), vr2 * s / max(sl, 1e-12)
        dx, dy, dz = y[0] - p0, y[1] - p1, y[2] - p2
        ell = math.sqrt(dx * dx + dy * dy + dz * dz)
        e0, e1, e2 = dx / ell, dy / ell, dz / ell  # axis: canopy to payload (Orion's b_3)
        rv0, rv1, rv2 = y[3] - v0, y[4] - v1, y[5] - v2
        ldot = e0 * rv0 + e1 * rv1 + e2 * rv2
        ext = ell - cp[k, _L0]
        ten = cp[k, _K] * ext + cp[k, _C] * ldot if ext > 0.0 else 0.0
        ten = max(ten, 0.0)
        tension[k] = ten
        f0, f1, f2 = ten * e0, ten * e1, ten * e2 - cp[k, _M_DRY] * G
        fl0 -= ten * e0
        fl1 -= ten * e1
        fl2 -= ten * e2
        q = 0.5 * rho * s * s * cp[k, _S_REF]
        b0, b1, b2, alpha = 0.0, 0.0, 0.0, 0.0
        damped = False
        if s > 1e-9:
            ca = e0 * ux / s + e1 * uy / s + e2 * uz / s
            alpha = math.acos(min(1.0, max(-1.0, ca)))
            la0, la1, la2 = ux - (ux * e0 + uy * e1 + uz * e2) * e0, uy - (ux * e0 + uy * e1 + uz * e2) * e1, \
                uz - (ux * e0 + uy * e1 + uz * e2) * e2
            lat = math.sqrt(la0 * la0 + la1 * la1 + la2 * la2)
            if lat > 1e-12:
                b0, b1, b2 = la0 / lat, la1 / lat, la2 / lat
            eta = cp[k, _BREATH_AMP] * math.sin(2.0 * math.pi * cp[k, _BREATH_FREQ] * t)
            if cp[k, _MODEL] == 0.0:  # drag along the air velocity
                cd = cp[k, _C0] * (1.0 + cp[k, _CA_ETA] * eta)
                f0 -= cd * q * ux / s
                f1 -= cd * q * uy / s
                f2 -= cd * q * uz / s
            else:  # Orion Eqs. 5-6; Table 1's damping once every other force is known (below)
                a0 = cp[k, _ALPHA0]
                c_a = (cp[k, _C0] + 0.5 * cp[k, _CA_ALPHA] * a0 * (alpha * alpha / (a0 * a0) - 1.0)
                       + cp[k, _CA_ETA] * eta)
                c_n = cp[k, _CN_ALPHA] / (2.0 * a0 * a0) * (alpha ** 3 - a0 * a0 * alpha)
                f0 += q * (-c_n * b0 - c_a * e0)
                f1 += q * (-c_n * b1 - c_a * e1)
                f2 += q * (-c_n * b2 - c_a * e2)
                damped = cp[k, _CN_ALPHADOT] != 0.0
        for j in range(n):
            if j == k:
                continue
            bj = 6 + 6 * j
            d0, d1, d2 = p0 - y[bj], p1 - y[bj + 1], p2 - y[bj + 2]
            dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            if cp[k, _C_PROX] > 0.0:  # proximity: each other canopy pushes this one away, normal to its axis
                dn = d0 * e0 + d1 * e1 + d2 * e2
                n0, n1, n2 = d0 - dn * e0, d1 - dn * e1, d2 - dn * e2
                nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
                if nn > 1e-9:
                    push = cp[k, _C_PROX] * q * math.exp(-dist / cp[k, _D_PROX]) / nn
                    f0 += push * n0
                    f1 += push * n1
                    f2 += push * n2
            if 1e-9 < dist < cp[k, _D_CONTACT]:  # contact: overlapping canopies press apart, 10 q S at full overlap
                push = CONTACT * q * (1.0 - dist / cp[k, _D_CONTACT]) / dist
                f0 += push * d0
                f1 += push * d1
                f2 += push * d2
        # the air part of m_C carries its momentum relative to the air: m_tot a = F + m_air dw/dt (along the path)
        m_air = cp[k, _M_TOT] - cp[k, _M_DRY]
        if damped:  # C_N_alphadot alpha_dot, Table 1: the force it makes changes alpha_dot, solved exactly
            # the axis turns at de/dt = (rv - e ldot) / ell; alpha grows as it turns away from the air velocity ...
            adot = -((rv0 - e0 * ldot) * b0 + (rv1 - e1 * ldot) * b1 + (rv2 - e2 * ldot) * b2) / ell
            gain = 0.0
            if cp[k, _ALPHA_FROM_SYSTEM] == 0.0:  # ... and as the air velocity turns away from the axis,
                # du/dt . n / s with n = cos(alpha) b - sin(alpha) e normal to u; du/dt = (F + m_air dw/dt -
                # m_tot dw/dt) / m_tot is linear in the damping force -q C_N_alphadot adot b
                cal, sal = math.cos(alpha), math.sin(alpha)
                n0, n1, n2 = cal * b0 - sal * e0, cal * b1 - sal * e1, cal * b2 - sal * e2
                adot += ((f0 - cp[k, _M_DRY] * skx * v2) * n0 + (f1 - cp[k, _M_DRY] * sky * v2) * n1
                         + f2 * n2) / (cp[k, _M_TOT] * s)
                gain = q * cp[k, _CN_ALPHADOT] * cal / (cp[k, _M_TOT] * s)
            adot /= 1.0 + gain
            f0 -= q * cp[k, _CN_ALPHADOT] * adot * b0
            f1 -= q * cp[k, _CN_ALPHADOT] * adot * b1
            f2 -= q * cp[k, _CN_ALPHADOT] * adot * b2
        out[b:b + 3] = y[b + 3:b + 6]
        out[b + 3] = (f0 + m_air * skx * v2) / cp[k, _M_TOT]
        out[b + 4] = (f1 + m_air * sky * v2) / cp[k, _M_TOT]
        out[b + 5] = f2 / cp[k, _M_TOT]
    out[3] = fl0 / m_load
    out[4] = fl1 / m_load
    out[5] = fl2 / m_load


@njit(cache=True)
def _rk4(y, t, dt, cp, m_load, cds_load, dT, model, z0, dzw, wtab, k1, k2, k3, k4, scratch):
    """One RK4 step of :func:`cluster_rates` from y at t, given its rates k1 there: the new state."""
    cluster_rates(y + 0.5 * dt * k1, t + 0.5 * dt, cp, m_load, cds_load, dT, model, z0, dzw, wtab, k2, scratch)
    cluster_rates(y + 0.5 * dt * k2, t + 0.5 * dt, cp, m_load, cds_load, dT, model, z0, dzw, wtab, k3, scratch)
    cluster_rates(y + dt * k3, t + dt, cp, m_load, cds_load, dT, model, z0, dzw, wtab, k4, scratch)
    return y + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@njit(cache=True)
def fly_cluster(y0, t0, t_end, dt, every, z_stop, cp, m_load, cds_load, dT, model, z0, dzw, wtab):
    """RK4 at dt (s) from y0 until t_end or the payload is down to z_stop (m MSL); every ``every``-th step
    recorded: (times (M,), states (M, len(y)), riser tensions (M, N))."""
    n = cp.shape[0]
    nmax = int((t_end - t0) / dt / every) + 3
    ts = np.empty(nmax)
    ys = np.empty((nmax, y0.shape[0]))
    tens = np.empty((nmax, n))
    y = y0.copy()
    k1, k2, k3, k4 = np.empty_like(y), np.empty_like(y), np.empty_like(y), np.empty_like(y)
    ten = np.empty(n)
    scratch = np.empty(n)
    t = t0
    m = 0
    step = 0
    while True:
        cluster_rates(y, t, cp, m_load, cds_load, dT, model, z0, dzw, wtab, k1, ten)
        last = t >= t_end - 1e-12 or y[2] <= z_stop or not np.isfinite(y[2])
        if (step % every == 0 or last) and m < nmax:
            ts[m] = t
            ys[m] = y
            tens[m] = ten
            m += 1
        if last:
            break
        y = _rk4(y, t, dt, cp, m_load, cds_load, dT, model, z0, dzw, wtab, k1, k2, k3, k4, scratch)
        t += dt
        step += 1
    return ts[:m], ys[:m], tens[:m]


@njit(cache=True, parallel=True)
def land_clusters(y0s, t_end, dt, z_stop, cp, m_load, cds_load, dT, model, z0, dzw, wtabs):
    """The batched :func:`fly_cluster` without records: every drop b from y0s[b] in its own wind table wtabs[b]
    (same grid) until t_end or its payload is down to z_stop, in parallel over drops. Returns (end times (B,), end
    states (B, len(y))), the last records :func:`fly_cluster` would give."""
    nb = y0s.shape[0]
    n = cp.shape[0]
    t_out = np.empty(nb)
    y_out = np.empty_like(y0s)
    for b in prange(nb):
        y = y0s[b].copy()
        k1, k2, k3, k4 = np.empty_like(y), np.empty_like(y), np.empty_like(y), np.empty_like(y)
        ten = np.empty(n)
        scratch = np.empty(n)
        t = 0.0
        while True:
            cluster_rates(y, t, cp, m_load, cds_load, dT, model, z0, dzw, wtabs[b], k1, ten)
            if t >= t_end - 1e-12 or y[2] <= z_stop or not np.isfinite(y[2]):
                break
            y = _rk4(y, t, dt, cp, m_load, cds_load, dT, model, z0, dzw, wtabs[b], k1, k2, k3, k4, scratch)
            t += dt
        t_out[b] = t
        y_out[b] = y
    return t_out, y_out


@dataclass
class ClusterDrop:
    """A flown cluster drop: times (s), the payload's and each canopy's position and velocity (m, m/s ENU), and
    the riser tensions (N)."""

    spec: ClusterSpec
    t: np.ndarray
    payload_p: np.ndarray  # (M, 3)
    payload_v: np.ndarray
    canopy_p: np.ndarray  # (M, N, 3)
    canopy_v: np.ndarray
    tension: np.ndarray  # (M, N)

    def flyout(self) -> np.ndarray:
        """(M, N) angle (rad) of each riser from the vertical."""
        d = self.canopy_p - self.payload_p[:, None, :]
        return np.arccos(np.clip(d[..., 2] / np.linalg.norm(d, axis=-1), -1.0, 1.0))


def initial_state(spec: ClusterSpec, *, release_u: np.ndarray, velocity_u: np.ndarray, flyout_rad: float,
                  azimuth_rad: float = 0.0, stretch: float = STATIC_STRETCH) -> np.ndarray:
    """Payload at release_u, canopies on a ring at the flyout angle above it (first at azimuth_rad from north
    towards east), risers at their static stretch, every body at velocity_u."""
    n, c = spec.canopies, spec.canopy
    ell = c.riser_length_m * (1.0 + stretch)
    y = np.zeros(6 * (n + 1))
    y[0:3], y[3:6] = release_u, velocity_u
    for k in range(n):
        az = azimuth_rad + 2.0 * math.pi * k / n
        off = ell * np.array([math.sin(flyout_rad) * math.sin(az), math.sin(flyout_rad) * math.cos(az),
                              math.cos(flyout_rad)])
        y[6 + 6 * k:9 + 6 * k] = release_u + off
        y[9 + 6 * k:12 + 6 * k] = velocity_u
    return y


def steady_descent_rate(spec: ClusterSpec, rho: float) -> float:
    """Vertical speed (m/s) where the canopies' axial drag carries every weight (canopy axes vertical)."""
    c = spec.canopy
    coef = c.aero.ca0 if c.aero.model == "orion" else c.aero.cd0
    w = (spec.payload_mass_kg + spec.canopies * c.dry_mass_kg) * G
    return math.sqrt(2.0 * w / (rho * spec.canopies * c.reference_area_m2 * coef + rho * spec.payload_cds_m2))


def _start(spec, altitude_msl, z_ground_msl, wind, flyout_rad, azimuth_rad, t_end, dt, velocity_u,
           temperature_offset_k, atmosphere, release_xy):
    """The checked start of a cluster drop: its state y0 and the wind grid (z0, dz, table) it flies in."""
    if flyout_rad is None:
        flyout_rad = default_flyout(spec)
    if spec.canopies >= 2:
        check_reach(spec, flyout_rad)
    for name, v, lo, hi in (("altitude_msl", altitude_msl, -500.0, 15000.0), ("t_end", t_end, 0.0, 1e5),
                            ("dt", dt, 1e-4, 0.2)):
        if not lo <= v <= hi:  # NaN fails too
            raise ConfigError(f"{name} = {v!r}: allowed [{lo:g}, {hi:g}]")
    if altitude_msl <= z_ground_msl:
        raise ConfigError(f"altitude_msl {altitude_msl} is not above the ground {z_ground_msl}")
    rho = air_density(altitude_msl, temperature_offset_k, atmosphere)
    v0 = wind(altitude_msl) - np.array([0.0, 0.0, steady_descent_rate(spec, rho)]) if velocity_u is None \
        else np.asarray(velocity_u, dtype=float)
    y0 = initial_state(spec, release_u=np.array([release_xy[0], release_xy[1], altitude_msl]), velocity_u=v0,
                       flyout_rad=flyout_rad, azimuth_rad=azimuth_rad)
    top = altitude_msl + 2.0 * spec.canopy.riser_length_m + 500.0
    n_tab = max(2, int(math.ceil((top - z_ground_msl + 100.0) / 10.0)) + 1)
    return y0, wind.grid(z_ground_msl - 100.0, top, n_tab)


def _check_finite(t: np.ndarray, ys: np.ndarray, n: int, alpha_from_system: bool) -> None:
    """A cluster whose states turned non-finite or faster than MAX_SPEED is an error naming when."""
    speed = np.abs(ys[:, 3::6]).max(axis=1) if len(t) else np.zeros(0)
    bad = np.flatnonzero(~np.isfinite(ys).all(axis=1) | ~(speed < MAX_SPEED))
    if bad.size:
        why = " (alpha_from_system: Orion's alpha' = theta' holds for small motions only)" if alpha_from_system else ""
        raise SimulationError(f"the cluster of {n} canopies diverged by t = {np.atleast_1d(t)[bad[0]]:.2f} s: a body "
                              f"faster than {MAX_SPEED:g} m/s or non-finite{why}")


def simulate_cluster(spec: ClusterSpec, *, altitude_msl: float = 1500.0, z_ground_msl: float = 0.0,
                     wind: WindProfile | None = None, flyout_rad: float | None = None, azimuth_rad: float = 0.0,
                     t_end: float = 600.0, dt: float = 0.02, record_every: int = 5, proximity: bool = True,
                     breathing_amplitude: float = 0.0, breathing_period_s: float = 7.0, ca_eta: float = 0.0,
                     velocity_u: np.ndarray | None = None, temperature_offset_k: float = 0.0,
                     atmosphere: int = 0, alpha_from_system: bool = False,
                     release_xy: tuple[float, float] = (0.0, 0.0)) -> ClusterDrop:
    """Fly a cluster from ``altitude_msl`` in the mean wind (default calm) until the ground or t_end; the
    canopies start on a ring at ``flyout_rad`` (default :func:`default_flyout`) with every body at the wind plus
    the steady descent rate. ``alpha_from_system``: every canopy's angle of attack against the payload's air
    velocity instead of its own (Orion's assumption alpha' = theta' of Eq. 30, which leaves out the damping of the
    canopy's own motion)."""
    y0, (zw0, dzw, table) = _start(spec, altitude_msl, z_ground_msl, wind or WindProfile.uniform(0.0, 0.0),
                                   flyout_rad, azimuth_rad, t_end, dt, velocity_u, temperature_offset_k, atmosphere,
                                   release_xy)
    cp = canopy_rows(spec, proximity=proximity, breathing_amplitude=breathing_amplitude,
                     breathing_period_s=breathing_period_s, ca_eta=ca_eta, alpha_from_system=alpha_from_system)
    t, ys, ten = fly_cluster(y0, 0.0, t_end, dt, record_every, z_ground_msl, cp, spec.payload_mass_kg,
                             spec.payload_cds_m2, temperature_offset_k, atmosphere, zw0, dzw, table)
    _check_finite(t, ys, spec.canopies, alpha_from_system)
    n = spec.canopies
    can = ys[:, 6:].reshape(len(t), n, 6)
    return ClusterDrop(spec, t, ys[:, 0:3], ys[:, 3:6], can[:, :, 0:3], can[:, :, 3:6], ten)


def cluster_touchdowns(spec: ClusterSpec, winds, release_xy, *, altitude_msl: float = 1500.0,
                       z_ground_msl: float = 0.0, t_end: float = 1200.0, dt: float = 0.02, proximity: bool = True,
                       temperature_offset_k: float = 0.0, atmosphere: int = 0) -> dict:
    """Many drops of one cluster at once (:func:`land_clusters`, parallel over drops), each in its own mean wind
    from its own release point (m E, N), for Monte Carlo work: each drop ends as :func:`simulate_cluster`'s would,
    with the same state. Returns ``touchdown_m`` (B, 2), ``velocity_mps`` (B, 3), ``flight_time_s`` (B,) and
    ``landed`` (B,)."""
    release_xy = np.asarray(release_xy, dtype=float).reshape(-1, 2)
    winds = list(winds)
    if len(winds) != len(release_xy) or not len(winds):
        raise ConfigError(f"cluster_touchdowns: {len(winds)} winds for {len(release_xy)} release points (need one "
                          "each, at least one)")
    starts = [_start(spec, altitude_msl, z_ground_msl, w, None, 0.0, t_end, dt, None, temperature_offset_k,
                     atmosphere, xy) for w, xy in zip(winds, release_xy, strict=True)]
    zw0, dzw, _ = starts[0][1]
    cp = canopy_rows(spec, proximity=proximity)
    t, y = land_clusters(np.array([s[0] for s in starts]), t_end, dt, z_ground_msl, cp, spec.payload_mass_kg,
                         spec.payload_cds_m2, temperature_offset_k, atmosphere, zw0, dzw,
                         np.array([s[1][2] for s in starts]))
    _check_finite(t, y, spec.canopies, False)
    return {"touchdown_m": y[:, 0:2].copy(), "velocity_mps": y[:, 3:6].copy(), "flight_time_s": t,
            "landed": y[:, 2] <= z_ground_msl}


def drop_log_columns(drop: ClusterDrop, wind: WindProfile, *, target_xy=(0.0, 0.0), rate_hz: float = 10.0) -> dict:
    """Drop-log columns (docs/drop-log.md) of a cluster drop at rate_hz: the payload's position and velocity, the
    attitude of the cluster's axis (from the canopies' centroid to the payload, as z_b; roll 0, no rates), neutral
    risers, the wind at the payload, and each canopy's centre and riser tension (canopy<k>_x/y/z/tension_n)."""
    from chute_env.droplog import resample

    n = drop.spec.canopies
    cols = {"t": drop.t, "x": drop.payload_p[:, 0] - target_xy[0], "y": drop.payload_p[:, 1] - target_xy[1],
            "z": drop.payload_p[:, 2], "vx": drop.payload_v[:, 0], "vy": drop.payload_v[:, 1],
            "vz": drop.payload_v[:, 2]}
    axis = drop.payload_p - drop.canopy_p.mean(axis=1)
    e = axis / np.linalg.norm(axis, axis=1, keepdims=True)  # z_b = (sin th sin psi, sin th cos psi, -cos th)
    cols["pitch"] = np.arccos(np.clip(-e[:, 2], -1.0, 1.0))
    cols["yaw"] = np.arctan2(e[:, 0], e[:, 1])
    zero = np.zeros(len(drop.t))
    cols.update({"roll": zero, "p": zero, "q": zero, "r": zero, "l1": zero, "l2": zero, "l3": zero, "l4": zero,
                 "action": zero})
    w = wind(drop.payload_p[:, 2])
    cols["wx"], cols["wy"], cols["wz"] = w[:, 0], w[:, 1], zero
    for k in range(n):
        cols[f"canopy{k + 1}_x"] = drop.canopy_p[:, k, 0] - target_xy[0]
        cols[f"canopy{k + 1}_y"] = drop.canopy_p[:, k, 1] - target_xy[1]
        cols[f"canopy{k + 1}_z"] = drop.canopy_p[:, k, 2]
        cols[f"canopy{k + 1}_tension_n"] = drop.tension[:, k]
    return resample(cols, rate_hz)


def drift(spec: ClusterSpec, wind: WindProfile, *, z_ground_msl: float, altitude_agl_m: float,
          temperature_offset_k: float = 0.0, atmosphere: int = 0, dz: float = 5.0) -> np.ndarray:
    """Horizontal drift (m) of the cluster from altitude_agl_m to the ground at its steady descent rate (the offset
    of its full-open computed air release point, :func:`chute_env.drift.drift`)."""
    return drift_integral(wind, lambda rho: steady_descent_rate(spec, rho), z_ground_msl=z_ground_msl,
                    altitude_agl_m=altitude_agl_m, temperature_offset_k=temperature_offset_k,
                    atmosphere_model=atmosphere, dz=dz)


def fly_scenario(spec: ClusterSpec, scenario, *, name: str) -> tuple[ClusterDrop, dict, WindProfile]:
    """A cluster dropped in a scenario's mean wind (its turbulence, thermals and forecast error are not modelled
    here): released with its canopies at the release altitude (as the 6-DoF model's origin O, in the skirt plane) and
    the payload on the risers below, above the target plus the offset, at the cluster's own full-open CARP when the
    scenario says so. Returns the drop, its summary (the keys of ``chute simulate``) and the wind."""
    from chute_env.atmosphere import ATMOSPHERE_MODELS

    dz, rel = scenario.drop_zone, scenario.release
    wind = scenario.wind.profile(dz.elevation_m)
    target = np.asarray(dz.target_m, dtype=float)
    model = ATMOSPHERE_MODELS[scenario.atmosphere.model]
    start = target + np.asarray(rel.offset_m, dtype=float)
    below = spec.canopy.riser_length_m * (1.0 + STATIC_STRETCH) * math.cos(default_flyout(spec))
    payload_agl = rel.altitude_agl_m - below
    if payload_agl <= 0.0:
        raise ConfigError(f"release.altitude_agl_m {rel.altitude_agl_m:g}: the canopies of {spec.description or name} "
                          f"hang {below:.0f} m above the payload, which would start below the ground")
    if rel.at_carp:
        start = start - drift(spec, wind, z_ground_msl=dz.elevation_m, altitude_agl_m=payload_agl,
                              temperature_offset_k=scenario.atmosphere.temperature_offset_k, atmosphere=model)
    drop = simulate_cluster(spec, altitude_msl=dz.elevation_m + payload_agl, z_ground_msl=dz.elevation_m,
                            wind=wind, t_end=scenario.episode.time_limit_s,
                            temperature_offset_k=scenario.atmosphere.temperature_offset_k, atmosphere=model,
                            release_xy=(float(start[0]), float(start[1])), azimuth_rad=math.radians(rel.heading_deg))
    p, v = drop.payload_p[-1], drop.payload_v[-1]
    summary = {"landed": bool(p[2] <= dz.elevation_m + 1e-6),
               "miss_distance_m": float(np.hypot(*(p[:2] - target))), "flight_time_s": float(drop.t[-1]),
               "touchdown_point_m": [float(p[0]), float(p[1])], "touchdown_velocity_mps": [float(x) for x in v],
               "actuations": 0, "system": name, "canopies": spec.canopies,
               "max_flyout_deg": float(np.degrees(drop.flyout().max())),
               "max_riser_tension_n": float(drop.tension.max()),
               "turbulence": "not modelled (the cluster flies the scenario's mean wind)"}
    return drop, summary, wind


@dataclass(frozen=True)
class Maypole:
    """A two-canopy maypole orbit (Orion Sec. IV): flyout Phi (rad), the normal-force coefficient holding it, the
    dynamic pressure and descent speed of Eq. 51, the orbit radius R = L sin Phi (m) and the rate Omega of Eq. 48
    (rad/s)."""

    flyout_rad: float
    cn: float
    q_pa: float
    speed_mps: float
    radius_m: float
    omega_rps: float


def maypole(spec: ClusterSpec, flyout_rad: float, cn: float, *, rho: float) -> Maypole:
    """The steady maypole of a two-canopy cluster with normal-force coefficient ``cn`` at ``flyout_rad``: Eq. 51 gives
    the dynamic pressure that carries the weights, q = (2 W_C + W_L) / (2 S (C_N sin Phi + C_A cos Phi)), and
    Eq. 48 the orbit rate, Omega = sqrt((q S C_N - W_C sin Phi) / (m_C R cos Phi)), R = L sin Phi."""
    c = spec.canopy
    s, w_c, w_l = c.reference_area_m2, c.dry_mass_kg * G, spec.payload_mass_kg * G
    ca = c.aero.ca0 if c.aero.model == "orion" else c.aero.cd0
    q = (2.0 * w_c + w_l) / (2.0 * s * (cn * math.sin(flyout_rad) + ca * math.cos(flyout_rad)))
    radius = c.riser_length_m * (1.0 + STATIC_STRETCH) * math.sin(flyout_rad)
    lift = q * s * cn - w_c * math.sin(flyout_rad)
    if lift <= 0.0:
        raise ConfigError(f"no maypole at C_N = {cn}: the normal force {q * s * cn:.0f} N does not exceed the canopy "
                          f"weight's share {w_c * math.sin(flyout_rad):.0f} N")
    omega = math.sqrt(lift / (c.total_mass_kg * radius * math.cos(flyout_rad)))
    return Maypole(flyout_rad, cn, q, math.sqrt(2.0 * q / rho), radius, omega)


def maypole_state(spec: ClusterSpec, orbit: Maypole, altitude_msl: float) -> np.ndarray:
    """The cluster state on the orbit: the payload descending at the orbit's speed, each canopy at the flyout on its
    riser with the orbit's tangential speed Omega R added (anticlockwise seen from above)."""
    v = np.array([0.0, 0.0, -orbit.speed_mps])
    y = initial_state(spec, release_u=np.array([0.0, 0.0, altitude_msl]), velocity_u=v, flyout_rad=orbit.flyout_rad)
    for k in range(spec.canopies):
        b = 6 + 6 * k
        rad = y[b:b + 3] - y[0:3]
        rad[2] = 0.0
        r = float(np.linalg.norm(rad))
        y[b + 3:b + 6] = v + orbit.omega_rps * r * np.cross([0.0, 0.0, 1.0], rad / r)
    return y


def cluster_trim(spec: ClusterSpec, altitude_msl: float, *, settle_s: float = 200.0, proximity: bool = True,
                 alpha_from_system: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The steady symmetric descent of a cluster near ``altitude_msl`` in calm air (flown from its default start
    until it settles): the state y and the canopy rows it was flown with."""
    start = altitude_msl + 10.0 * settle_s
    d = simulate_cluster(spec, altitude_msl=start, t_end=settle_s, proximity=proximity,
                         alpha_from_system=alpha_from_system, record_every=1)
    swing = float(np.ptp(d.flyout()[d.t > d.t[-1] - 20.0], axis=0).max())
    if swing > SETTLED_FLYOUT_RAD:
        raise ConfigError(f"no steady descent of this cluster near {altitude_msl:g} m: after {settle_s:g} s its risers "
                          f"still swing by {swing:.3g} rad (over {SETTLED_FLYOUT_RAD:g}) in 20 s; its motion is "
                          "undamped or unstable there, so it has no trim to linearize about")
    y = np.concatenate([d.payload_p[-1], d.payload_v[-1]] + [np.concatenate([d.canopy_p[-1, k], d.canopy_v[-1, k]])
                                                               for k in range(spec.canopies)])
    return y, canopy_rows(spec, proximity=proximity, alpha_from_system=alpha_from_system)


def _name_cluster_mode(vec: np.ndarray, y: np.ndarray, n: int, lam: complex) -> str:
    """A cluster mode's name from its eigenvector: how the canopies move relative to the payload on the ring (out
    together: scissors; round the axis together: maypole; all one way: pendulum; along the risers: riser stretch),
    or the payload's heave, or a neutral motion of the whole system."""
    pl = vec[0:3]
    score = {"scissors": 0.0, "maypole": 0.0, "pendulum": 0.0, "riser stretch": 0.0}
    net = np.zeros(3, dtype=complex)
    for k in range(n):
        b = 6 + 6 * k
        rel = vec[b:b + 3] - pl
        off = y[b:b + 3] - y[0:3]
        e = -off / np.linalg.norm(off)
        rad = np.array([off[0], off[1], 0.0])
        u = rad / np.linalg.norm(rad) if np.linalg.norm(rad) > 1e-9 else np.array([1.0, 0.0, 0.0])
        tng = np.cross([0.0, 0.0, 1.0], u)
        score["scissors"] += rel @ u / n
        score["maypole"] += rel @ tng / n
        score["riser stretch"] += rel @ e / n
        net += np.array([rel[0], rel[1], 0.0]) / n
    score = {k: abs(v) for k, v in score.items()}
    score["pendulum"] = float(np.linalg.norm(net))
    if n == 1:  # one canopy has no ring: every sideways motion of it is the pendulum
        score["pendulum"] = max(score.pop("scissors"), score.pop("maypole"), score["pendulum"])
    heave = abs(pl[2])
    top = max(score, key=score.get)
    if abs(lam) < 1e-6:
        big = score.get("maypole", 0.0) > 1e-3 * np.abs(vec).max()
        if n > 1 and score["maypole"] >= max(score["scissors"], score["pendulum"]) and big:
            return "maypole (rotation about the vertical, neutral)"
        return "translation (neutral)"
    if heave > 2.0 * score[top]:
        return "altitude (through the density)" if abs(lam) < 0.01 else "heave"
    if top == "pendulum":
        return "pendulum" if abs(lam.imag) > 1e-9 else "pendulum subsidence"
    return top if abs(lam.imag) > 1e-9 or top == "riser stretch" else f"{top} subsidence"


def cluster_modes(spec: ClusterSpec, altitude_msl: float = 1000.0, **kw):
    """The modes of a cluster in steady descent: the numerical Jacobian of the compiled rates (the same function the
    simulation integrates) at the settled state, its eigenvalues, each named from its eigenvector. Returns (the
    trim state, list of :class:`chute_env.modes.Mode`); shapes are the named motions' shares."""
    from chute_env.modes import Mode

    y, cp = cluster_trim(spec, altitude_msl, **kw)
    z0, dz, tab = WindProfile.uniform(0.0, 0.0).grid(-100.0, altitude_msl + 5000.0, 50)
    n, m = spec.canopies, len(y)
    out, ten = np.empty(m), np.empty(n)

    def rates(x):
        cluster_rates(x, 0.0, cp, spec.payload_mass_kg, spec.payload_cds_m2, 0.0, 0, z0, dz, tab, out, ten)
        return out.copy()

    jac = np.empty((m, m))
    for k in range(m):
        h = 1e-5 * max(1.0, abs(y[k])) if k % 6 < 3 else 1e-6
        e = np.zeros(m)
        e[k] = h
        jac[:, k] = (rates(y + e) - rates(y - e)) / (2.0 * h)
    lam, vec = np.linalg.eig(jac)
    modes = []
    for k in np.argsort(np.abs(lam)):
        lk = complex(lam[k])
        if lk.imag < -1e-9:
            continue
        name = _name_cluster_mode(vec[:, k], y, n, lk)
        wn = abs(lk)
        f = lk.imag / (2 * math.pi)
        modes.append(Mode(name, lk, f, 1.0 / f if f > 1e-9 else None, -lk.real / wn if wn > 1e-9 else 0.0,
                          math.log(2.0) / -lk.real if abs(lk.real) > 1e-9 else None, {}))
    return y, modes
