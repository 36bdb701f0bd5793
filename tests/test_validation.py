"""Acceptance: the model against the paper's and the field's numbers (measured by chute_env.eval.model_validation)."""

import math

import numpy as np
import pytest

from chute_env.atmosphere import density
from chute_env.eval.model_validation import attitude_psd_peaks, descent_rates, drive, yaw_in_transition
from chute_env.mass_properties import compute_mass_properties


def test_steady_descent_rate_sea_level_and_density_scaling(system):
    """8.0-9.0 m/s at sea level in calm air (G-12 with 2,200 lb: about 28.5 ft/s); rate ~ rho^-1/2."""
    d = descent_rates(system)
    assert 8.0 <= d["sea_level_mps"] <= 9.0
    mp = compute_mass_properties(system)
    cd0 = system.aero.k_cd0 * system.aero.cd0_bar
    analytic = math.sqrt(2 * mp.mass_kg * 9.80665 / (density(100.0) * cd0 * mp.reference_area_m2))
    assert d["sea_level_mps"] == pytest.approx(analytic, rel=0.01)
    assert d["ratio"] == pytest.approx(d["ratio_rho_pred"], rel=0.01)


def test_roll_pitch_spectra_peak_near_0_11_hz():
    """Uncontrolled drops in the default wind with a 3 deg initial disturbance: the Monte Carlo mean of the Welch
    spectra of roll and pitch peaks at 0.11 +/- 0.015 Hz (Table 3: 0.109 and 0.112 Hz measured)."""
    peaks = attitude_psd_peaks(n_drops=16)
    assert peaks["roll_hz"] == pytest.approx(0.11, abs=0.015)
    assert peaks["pitch_hz"] == pytest.approx(0.11, abs=0.015)


def test_riser_drive_ratio_and_direction(system):
    """Steady horizontal air-relative speed / descent rate with one riser vented ~ drive_ratio; the push is away
    from the vented riser (riser 1 at azimuth 45 deg, heading north: drive towards 225 deg)."""
    one = drive(system, 1)
    assert 0.25 <= one["ratio"] <= 0.4
    assert one["ratio"] == pytest.approx(system.control.drive_ratio, rel=0.15)
    assert one["direction_deg"] == pytest.approx(225.0, abs=5.0)
    two = drive(system, 5)  # risers 1 and 2 vented: towards 270 deg (west), harder
    assert two["ratio"] > 1.3 * one["ratio"]
    assert two["direction_deg"] == pytest.approx(270.0, abs=5.0)


def test_yaw_during_riser_transition_with_adjacent_vented(system):
    """Riser 2 vents while riser 1 is already vented: 15-20 deg of yaw over the 4.5 s transition (paper, Fig. 9)."""
    assert 15.0 <= abs(yaw_in_transition(system)) <= 20.0


def test_vent_refill_cycles_turn_the_same_way_each_time(system):
    """Eq. 23 as printed: the sign comes from the neighbours (riser 1 vented, riser 3 not), the bump C_n^l is even
    about mid-transition, so venting and refilling riser 2 both turn the canopy the same way by the same amount:
    repeated cycles ratchet the heading. The whole event is about twice the window (yaw rate decaying over T_r)."""
    from chute_env.eval.model_validation import yaw_of_cycles, yaw_over_transition

    turns = yaw_of_cycles(system, cycles=2)
    assert len(turns) == 4 and all(np.sign(y) == np.sign(turns[0]) for y in turns)
    assert max(turns) - min(turns) < 0.05 * abs(turns[0])
    one = yaw_over_transition(system)
    assert 15.0 <= abs(one["window_deg"]) <= 20.0
    assert abs(turns[0]) == pytest.approx(abs(one["whole_event_deg"]), rel=0.05)
    assert 1.6 <= one["whole_event_deg"] / one["window_deg"] <= 2.2


def test_path_turbulence_drives_the_pendulum_from_trim():
    """Released exactly in trim, so only turbulence (the ``path`` model) can excite the pendulum: the roll and pitch
    spectra peak within 10 % of Table 3 (0.109 / 0.112 Hz)."""
    peaks = attitude_psd_peaks(16, 0.0, model="path")
    assert peaks["roll_hz"] == pytest.approx(0.109, rel=0.10)
    assert peaks["pitch_hz"] == pytest.approx(0.112, rel=0.10)


def test_attitude_and_descent_rate_rms_grow_with_the_turbulence_level():
    """Released in trim, only turbulence moves the system: every RMS grows from light to moderate to severe, and in
    light turbulence the swing stays a few degrees (the paper's flight plots show a few degrees; no RMS is printed)."""
    from chute_env.eval.model_validation import attitude_rms

    rms = [attitude_rms(8, severity=level) for level in ("light", "moderate", "severe")]
    for key in ("roll_deg", "pitch_deg", "descent_rate_mps"):
        assert rms[0][key] < rms[1][key] < rms[2][key], key
    assert 0.5 < rms[0]["roll_deg"] < 5.0
