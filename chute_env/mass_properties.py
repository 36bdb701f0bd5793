"""Geometry and rigid-body mass properties, Table 1 and Eq. 10 of Dobrokhodov et al. 2003.

Body frame {b}: origin O at the centre of the canopy's open-end (skirt) plane, z_b along the symmetry axis
towards the payload (down in steady descent), x_b and y_b in the skirt plane; see :mod:`chute_env.frames`.
Every z below is a z_b coordinate (m); negative values lie above the skirt, inside the canopy.

The suspension lines (2) and the PMAs (3) are thin conical shells of half-angle gamma; the canopy (1) is a
hemispheroidal shell of shape ratio epsilon; the payload (4) a solid cube.

R* (radius of a line cone at its centroid) -- the paper writes R* = R_p - l_SL sin(gamma)/2, but Table A4's
numbers are reproduced (to 4 digits) only with R* = R_p - l_SL sin(gamma) cos(gamma)/2, i.e. by stepping the
centroid's axial distance L cos(gamma)/2 along the slant. We follow Table A4 by default (so the model is the
paper's model) and offer the geometric value with ``SystemParams.exact_line_radius=True``; the difference is
1.3 % in I_zz.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

from chute_env.params import SystemParams


@dataclass(frozen=True)
class Component:
    """Mass properties of one component; inertias (kg m^2) about axes parallel to {b}."""

    name: str
    mass_kg: float
    z_m: float  # centroid z_i in {b}
    i_aa_centroid: float  # I~_aa = I~_bb, about the centroid
    i_cc_centroid: float  # I~_cc, about the symmetry axis
    i_xx_o: float  # I^i_xx = I^i_yy about O, Eq. 10
    i_zz_o: float  # I^i_zz = I~_cc (the centroid lies on the z axis)


@dataclass(frozen=True)
class MassProperties:
    """The whole system's mass properties about O (SI)."""

    components: tuple[Component, ...]
    mass_kg: float
    z_g_m: float
    first_moment_kg_m: float  # K = sum m_i z_i = m z_G
    i_xx: float
    i_yy: float
    i_zz: float
    cone_half_angle_rad: float
    inflated_radius_m: float
    z_cp_m: float  # centre of pressure, z_p = -3/8 eps R_p (Table A3)
    z_payload_bottom_m: float  # lowest point of the container, for ground contact
    reference_area_m2: float  # S0 = pi R0^2 (Eq. 21)

    def as_dict(self) -> dict:
        return {
            "mass_kg": self.mass_kg,
            "z_G_m": self.z_g_m,
            "K_kg_m": self.first_moment_kg_m,
            "I_xx": self.i_xx,
            "I_yy": self.i_yy,
            "I_zz": self.i_zz,
            "cone_half_angle_deg": math.degrees(self.cone_half_angle_rad),
            "R_p_m": self.inflated_radius_m,
            "z_cp_m": self.z_cp_m,
            "S0_m2": self.reference_area_m2,
            "components": [c.__dict__ for c in self.components],
        }


def cone_half_angle(*, r_p: float, a_pl: float, l_sl: float, l_pma: float) -> float:
    """sin(gamma) = (R_p - a_pl/sqrt 2) / (l_SL + l_PMA), text below Table 1 (rad)."""
    return math.asin((r_p - a_pl / math.sqrt(2.0)) / (l_sl + l_pma))


def canopy_shell(*, m: float, r_p: float, eps: float) -> tuple[float, float, float]:
    """Hemispheroidal shell, Table 1 column 1: (z~ (m), I~_aa, I~_cc (kg m^2)). z~ is negative (above O)."""
    z = -0.5 * r_p * eps**0.83
    i_aa = 0.248 * m * r_p**2 * math.exp(0.52 * eps)
    i_cc = 2.0 / 3.0 * m * r_p**2 * (1.0 + 0.143 * math.log(eps))
    return z, i_aa, i_cc


def line_cone(*, m: float, length: float, gamma: float, r_star: float) -> tuple[float, float, float]:
    """Thin conical shell of lines, Table 1 column 2: (z~ from its top, I~_aa, I~_cc)."""
    z = 0.5 * length * math.cos(gamma)
    i_aa = 0.5 * m * (length**2 * (1.0 + math.cos(gamma) ** 2) / 12.0 + r_star**2)
    i_cc = m * (length**2 * math.sin(gamma) ** 2 / 12.0 + r_star**2)
    return z, i_aa, i_cc


@functools.lru_cache(maxsize=256)
def compute_mass_properties(params: SystemParams) -> MassProperties:
    """Centroids, z_G and inertias about O from component data: Table 1, Eq. 10, K = sum m_i z_i.

    Cached: both the parameters (frozen) and the result (frozen) are immutable."""
    g, ms = params.geometry, params.masses
    r_p = g.canopy_radius_uninflated_m * g.inflated_radius_ratio
    eps = g.canopy_shape_ratio
    a = g.payload_size_m
    l_sl, l_pma = g.suspension_line_length_m, g.pma_length_pressurized_m
    gamma = cone_half_angle(r_p=r_p, a_pl=a, l_sl=l_sl, l_pma=l_pma)
    # Horizontal inset of a cone's centroid from its top rim; see the module docstring for the factor.
    slant = 1.0 if params.exact_line_radius else math.cos(gamma)
    r_star_sl = r_p - 0.5 * l_sl * math.sin(gamma) * slant
    r_star_pma = a / math.sqrt(2.0) + 0.5 * l_pma * math.sin(gamma) * slant

    z1, iaa1, icc1 = canopy_shell(m=ms.canopy_kg, r_p=r_p, eps=eps)
    z2, iaa2, icc2 = line_cone(m=ms.suspension_lines_kg, length=l_sl, gamma=gamma, r_star=r_star_sl)
    z3, iaa3, icc3 = line_cone(m=ms.pmas_kg, length=l_pma, gamma=gamma, r_star=r_star_pma)
    z3 += l_sl * math.cos(gamma)  # the PMAs hang below the suspension lines
    z4 = (l_sl + l_pma) * math.cos(gamma) + 0.5 * a
    iaa4 = icc4 = ms.payload_kg * a**2 / 6.0

    rows = []
    for name, m, z, iaa, icc in (
        ("canopy", ms.canopy_kg, z1, iaa1, icc1),
        ("suspension_lines", ms.suspension_lines_kg, z2, iaa2, icc2),
        ("pmas", ms.pmas_kg, z3, iaa3, icc3),
        ("payload", ms.payload_kg, z4, iaa4, icc4),
    ):
        rows.append(Component(name, m, z, iaa, icc, iaa + m * z**2, icc))  # Eq. 10
    mass = sum(c.mass_kg for c in rows)
    k = sum(c.mass_kg * c.z_m for c in rows)
    i_xx = sum(c.i_xx_o for c in rows)
    return MassProperties(
        components=tuple(rows),
        mass_kg=mass,
        z_g_m=k / mass,
        first_moment_kg_m=k,
        i_xx=i_xx,
        i_yy=i_xx,
        i_zz=sum(c.i_zz_o for c in rows),
        cone_half_angle_rad=gamma,
        inflated_radius_m=r_p,
        z_cp_m=-3.0 / 8.0 * eps * r_p,
        z_payload_bottom_m=z4 + 0.5 * a,
        reference_area_m2=math.pi * g.canopy_radius_uninflated_m**2,
    )
