"""Lester's (1962) planar stability theory: the Kirchhoff equations of a canopy-load system in a plane (Eqs. 19-21),
Henn's rigid-dynamics form that Lester shows to be wrong (Eqs. 22-24), the frequency cubic of small oscillations
about a vertical descent (Eqs. 42-46) and its Routh-Hurwitz conditions (Eq. 47).

Lester's plane: x along the axis of symmetry towards the load, y normal to it, r the rotation about z; the load is a
point mass M at the origin O, the canopy's mass is neglected, and the fluid's kinetic energy is
2T = A u^2 + B v^2 + 2 (F - B s) v r + (B s^2 - 2 F s + R) r^2 (Eq. 12), A, B, F, R taken at a point s from O.
The kernel's planar motion in the x_b-z_b plane is the same form with u_L = w, v_L = u, r = q (z_b is the axis,
towards the payload), so every coefficient maps (:func:`lester_parameters`); tests/test_stability.py checks the
kernel against Eqs. 19-21 term by term and the cubic's roots against the kernel's own linearization.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from chute_env.kernel import SystemVector


@dataclass(frozen=True)
class LesterParameters:
    """Lester's planar system (SI): load mass M (kg), apparent masses A (axial), B (normal), F (kg m), R (kg m^2) at
    a point s (m) from the load, reference radius K (m), descent speed V0 (m/s), density rho (kg/m^3), and the
    aerodynamic derivatives of Eq. 36 (drag coefficient C_D on pi K^2, lift and moment slopes per rad and per unit
    of the reduced rate r K / V0)."""

    M: float
    A: float
    B: float
    F: float
    R: float
    s: float
    K: float
    V0: float
    rho: float
    CD: float
    dCL_deta: float = 0.0
    dCL_dr: float = 0.0
    dCN_deta: float = 0.0
    dCN_dr: float = 0.0

    @property
    def time_scale_s(self) -> float:
        """Lester's time unit: t = (2 M / (rho pi K^2 V0)) tau."""
        return 2.0 * self.M / (self.rho * math.pi * self.K**2 * self.V0)

    @property
    def mass_number(self) -> float:
        """The mass-effect number 2 M / (rho pi K^3)."""
        return 2.0 * self.M / (self.rho * math.pi * self.K**3)


def lester_cubic(p: LesterParameters) -> np.ndarray:
    """[alpha_3, alpha_2, alpha_1, alpha_0] of the frequency equation (Eq. 42), Eqs. 43-46."""
    f, s, i2 = p.F / (p.M * p.K), p.s / p.K, p.R / (p.B * p.K**2)
    mx, my, mm = p.A / p.M, p.B / p.M, p.mass_number
    g = f - my * s
    a3 = f * f + 2.0 * f * s - my * ((1.0 + my) * i2 + s * s)
    a2 = (g * (p.dCN_deta - p.dCL_dr) + (1.0 + my) * p.dCN_dr
          - (p.CD + p.dCL_deta) * ((i2 + s * s) * my - 2.0 * f * s))
    a1 = ((p.dCL_dr - mm * (1.0 + mx)) * ((mx - my) * mm - p.dCN_deta)
          + (p.CD + p.dCL_deta) * p.dCN_dr - p.dCL_deta * g * mm)
    a0 = (p.dCN_deta - (mx - my) * mm) * mm * p.CD
    return np.array([a3, a2, a1, a0])


def routh_hurwitz(alpha: np.ndarray) -> bool:
    """Eq. 47: alpha_2/alpha_3 > 0, alpha_0/alpha_3 > 0 and alpha_1 alpha_2 - alpha_0 alpha_3 > 0 (and alpha_1 of
    the same sign, which the three imply)."""
    a3, a2, a1, a0 = alpha
    return bool(a2 / a3 > 0 and a0 / a3 > 0 and (a1 * a2 - a0 * a3) * np.sign(a3) ** 2 > 0 and a1 / a3 > 0)


def lester_roots(p: LesterParameters) -> np.ndarray:
    """The cubic's roots in 1/s (Lester's x_j divided by his time unit)."""
    return np.roots(lester_cubic(p)) / p.time_scale_s


def _totals(p: LesterParameters) -> tuple[float, float, float, float]:
    c = p.F - p.B * p.s
    return p.M + p.A, p.M + p.B, c, p.R + p.B * p.s**2 - 2.0 * p.F * p.s


def kirchhoff_rates(y: np.ndarray, p: LesterParameters) -> np.ndarray:
    """d(u, v, r)/dt of Eqs. 19-21 with no external force (an ideal fluid, no gravity)."""
    u, v, r = y
    ma, mb, c, j = _totals(p)
    rhs_u = mb * v * r + c * r * r
    rhs_v = -ma * u * r
    rhs_r = (p.A - p.B) * u * v - c * u * r
    # [mb c; c j] [v_dot; r_dot] = [rhs_v; rhs_r]
    det = mb * j - c * c
    return np.array([rhs_u / ma, (j * rhs_v - c * rhs_r) / det, (mb * rhs_r - c * rhs_v) / det])


def henn_rates(y: np.ndarray, p: LesterParameters) -> np.ndarray:
    """d(u, v, r)/dt of Henn's Eqs. 22-24 (F = 0; the moment equation from rigid dynamics about the load point)."""
    u, v, r = y
    ma, mb = p.M + p.A, p.M + p.B
    j, c = p.R + p.B * p.s**2, -p.B * p.s
    rhs_u = mb * v * r - p.B * p.s * r * r
    rhs_v = -ma * u * r
    rhs_r = p.A * p.s * u * r
    det = mb * j - c * c
    return np.array([rhs_u / ma, (j * rhs_v - c * rhs_r) / det, (mb * rhs_r - c * rhs_v) / det])


def kinetic_energy(y: np.ndarray, p: LesterParameters) -> float:
    """The system's and fluid's kinetic energy (J), Eq. 15 with the canopy mass neglected."""
    u, v, r = y
    ma, mb, c, j = _totals(p)
    return 0.5 * (ma * u * u + mb * v * v + j * r * r + 2.0 * c * v * r)


def reduce_to_lester(sp: np.ndarray) -> np.ndarray:
    """A copy of a kernel system vector with Lester's assumptions: all material mass at the origin O (no first
    moment, no inertia of its own), the aerodynamic force at O (z_cp = 0), no rate terms."""
    out = np.array(sp, dtype=float, copy=True)
    v = SystemVector(out)
    v.first_moment_kg_m = 0.0
    v.i_xx = v.i_yy = 0.0
    v.z_cp_m = 0.0
    v.air_acceleration_on = 0.0
    return out


def lester_parameters(sp: np.ndarray, rho: float, speed_mps: float, cd: float, *,
                      load_distance_m: float = 0.0) -> LesterParameters:
    """Lester's coefficients of a kernel system in steady vertical descent at speed_mps and density rho, drag
    coefficient cd on S0: M = m, A = rho alpha33, B = rho alpha11, F = rho alpha15 and R = rho alpha44 taken at the
    kernel's origin (the skirt), K = R0, and the moment slope of the restoring 2 q S0 R0 k_cm C_m*(alpha) of Eq. 22
    (C_m* = c sin a cos a). Lester's eta is measured against his r (v = -V0 eta), so a restoring moment has
    dC_N/deta = -2 k_cm c. ``load_distance_m``: Lester's load point O below the skirt (s = -distance; 0 puts the
    load at the skirt, as :func:`reduce_to_lester` does to the kernel)."""
    v = SystemVector(np.asarray(sp, dtype=float))
    r0 = float(v.r0_m)
    scale = float(v.s0_m2) / (math.pi * r0 * r0)  # coefficients on pi R0^2
    return LesterParameters(M=float(v.mass_kg), A=rho * float(v.alpha33), B=rho * float(v.alpha11),
                            F=rho * float(v.alpha15), R=rho * float(v.alpha44), s=-load_distance_m, K=r0,
                            V0=speed_mps, rho=rho, CD=cd * scale,
                            dCN_deta=-2.0 * float(v.k_cm) * float(v.cm_slope_per_rad) * scale)


def physical(p: LesterParameters) -> bool:
    """Whether the planar mass matrix [[M + B, F - B s], [F - B s, R + B s^2 - 2 F s]] of system and air is positive
    definite (the paper's apparent masses alone need not be; their sum with the body's must)."""
    _, mb, c, j = _totals(p)
    return mb > 0 and j > 0 and mb * j - c * c > 0


def stability_map(p: LesterParameters, slopes: np.ndarray, b_over_a: np.ndarray) -> np.ndarray:
    """Eq. 47 over a grid: 1 where Lester's system with moment slope dC_N/deta = slopes[j] and apparent-mass ratio
    B/A = b_over_a[i] is stable, 0 where not, NaN where its mass matrix is not positive definite (no physical
    system); shape (len(b_over_a), len(slopes))."""
    out = np.full((len(b_over_a), len(slopes)), np.nan)
    for i, r in enumerate(b_over_a):
        for j, c in enumerate(slopes):
            q = replace(p, dCN_deta=float(c), B=float(r) * p.A)
            if physical(q):
                out[i, j] = float(routh_hurwitz(lester_cubic(q)))
    return out


def plot_stability_map(p: LesterParameters, path, *, slopes=None, b_over_a=None, marks=()) -> None:
    """The stable region of Eq. 47 over dC_N/deta and B/A (a PNG), with ``marks`` ((label, slope, ratio), ...)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    slopes = np.linspace(-0.6, 0.6, 121) if slopes is None else slopes
    b_over_a = np.linspace(0.05, 2.0, 79) if b_over_a is None else b_over_a
    ok = stability_map(p, slopes, b_over_a)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.set_facecolor("#d9d9d9")  # grey: no physical system (mass matrix not positive definite)
    ax.contourf(slopes, b_over_a, ok, levels=[-0.5, 0.5, 1.5], colors=["#f4c7c3", "#c8e6c9"])
    for label, c, r in marks:
        ax.plot(c, r, "k*", ms=10)
        ax.annotate(label, (c, r), textcoords="offset points", xytext=(6, 6), fontsize=8)
    ax.set(xlabel="dC_N/d(eta) (1/rad, Lester's sign: restoring < 0)", ylabel="B / A (normal over axial apparent mass)",
           title="Lester Eq. 47: stable (green), unstable (red), not physical (grey)")
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
