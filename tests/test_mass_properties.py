"""Table 1 / Eq. 10 reproduce Tables A3 and A4 of Dobrokhodov et al. 2003 within 1 %."""

import math

import pytest

from chute_env.mass_properties import compute_mass_properties
from chute_env.params import ConfigError, SystemParams

# Table A3 (m) and Table A4 (kg m^2): (z_i, I~aa, I_xx^i, I_zz^i)
TABLE_A = {
    "canopy": (-2.76, 365.93, 539.16, 623.98),
    "suspension_lines": (7.50, 1047.09, 3032.22, 770.76),
    "pmas": (17.80, 53.43, 4296.81, 36.98),
    "payload": (21.20, 245.59, 445287.93, 245.59),
}


def test_components_match_tables_a3_a4(system):
    mp = compute_mass_properties(system)
    assert [c.name for c in mp.components] == list(TABLE_A)
    for c in mp.components:
        z, iaa, ixx, izz = TABLE_A[c.name]
        assert c.z_m == pytest.approx(z, rel=0.01, abs=0.01)
        assert c.i_aa_centroid == pytest.approx(iaa, rel=0.01)
        assert c.i_xx_o == pytest.approx(ixx, rel=0.01)
        assert c.i_zz_o == pytest.approx(izz, rel=0.01)


def test_system_totals(system):
    mp = compute_mass_properties(system)
    assert mp.mass_kg == pytest.approx(1061.5)
    assert mp.z_g_m == pytest.approx(20.19, rel=0.01)
    assert mp.i_xx == pytest.approx(453156.13, rel=0.01)
    assert mp.i_yy == mp.i_xx
    assert mp.i_zz == pytest.approx(1677.30, rel=0.01)
    assert mp.z_cp_m == pytest.approx(-2.00, abs=0.01)
    assert math.degrees(mp.cone_half_angle_rad) == pytest.approx(15.31, abs=0.01)
    assert mp.first_moment_kg_m == pytest.approx(mp.mass_kg * mp.z_g_m)


def test_paper_fractions(system):
    """The text below Eq. 10: the payload gives > 98 % of I_xx and < 15 % of I_zz."""
    mp = compute_mass_properties(system)
    payload = mp.components[3]
    assert payload.i_xx_o / mp.i_xx > 0.98
    assert payload.i_zz_o / mp.i_zz < 0.15


def test_derived_quantities_follow_payload(system):
    base = compute_mass_properties(system)
    heavy = compute_mass_properties(system.with_payload(mass_kg=1500.0))
    assert heavy.mass_kg == pytest.approx(base.mass_kg + 510.0)
    assert heavy.z_g_m > base.z_g_m
    assert heavy.i_xx > base.i_xx and heavy.i_zz > base.i_zz
    bigger = compute_mass_properties(system.with_payload(size_m=1.5))
    assert bigger.components[3].z_m != base.components[3].z_m
    assert bigger.cone_half_angle_rad < base.cone_half_angle_rad  # wider box, narrower cone


def test_exact_line_radius_flag_changes_izz_by_about_1_percent(system):
    paper = compute_mass_properties(system)
    exact = compute_mass_properties(system.merged({"exact_line_radius": True}))
    assert exact.i_zz != paper.i_zz
    assert abs(exact.i_zz / paper.i_zz - 1.0) == pytest.approx(0.013, abs=0.004)


@pytest.mark.parametrize(
    "overrides, field",
    [
        ({"masses": {"payload_kg": -5.0}}, "masses.payload_kg"),
        ({"geometry": {"canopy_shape_ratio": 0.3}}, "geometry.canopy_shape_ratio"),
        ({"geometry": {"canopy_shape_ratio": 1.2}}, "geometry.canopy_shape_ratio"),
        ({"geometry": {"payload_size_m": 0.0}}, "geometry.payload_size_m"),
        ({"masses": {"canopy_kgs": 1.0}}, "masses.canopy_kgs"),
    ],
)
def test_invalid_parameters_name_the_field(system, overrides, field):
    with pytest.raises(ConfigError) as err:
        system.merged(overrides)
    assert field in str(err.value)


def test_infeasible_rigging_is_rejected(system):
    with pytest.raises(ConfigError, match="payload_size_m"):
        system.merged({"geometry": {"canopy_radius_uninflated_m": 1.2}})


def test_field_defaults_equal_the_data_file():
    assert SystemParams() == SystemParams.default()
