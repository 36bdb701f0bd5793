"""Acceptance: the model against the paper's and the field's numbers."""

import math

import numpy as np
import pytest
from scipy.signal import welch

from chute_env.agents import make_controller
from chute_env.atmosphere import density
from chute_env.mass_properties import compute_mass_properties
from chute_env.rollout import run_scenario
from chute_env.scenario import load_scenario

from .helpers import calm_setup, fly


def test_steady_descent_rate_sea_level_and_density_scaling(system):
    """8.0-9.0 m/s at sea level in calm air (G-12 with 2,200 lb: about 28.5 ft/s); rate ~ rho^-1/2."""
    sim = fly([calm_setup(system, z_ground_msl=0.0, release_u=np.array([0.0, 0.0, 3000.0]))])
    tr = sim.trajectory(0)
    near_ground = (tr["z"] < 150.0) & (tr["z"] > 50.0)
    v_sl = -tr["vz"][near_ground].mean()
    assert 8.0 <= v_sl <= 9.0
    mp = compute_mass_properties(system)
    cd0 = system.aero.k_cd0 * system.aero.cd0_bar
    rho_sl = density(100.0)
    assert v_sl == pytest.approx(math.sqrt(2 * mp.mass_kg * 9.80665 / (rho_sl * cd0 * mp.reference_area_m2)), rel=0.01)
    high = (tr["z"] < 2700.0) & (tr["z"] > 2500.0)
    v_hi = -tr["vz"][high].mean()
    assert v_hi / v_sl == pytest.approx(math.sqrt(rho_sl / density(2600.0)), rel=0.01)


def test_roll_pitch_spectra_peak_near_0_11_hz():
    """Uncontrolled drops in the default wind with a 3 deg initial disturbance: the Monte Carlo mean of the Welch
    spectra of roll and pitch peaks at 0.11 +/- 0.015 Hz (Table 3: 0.109 and 0.112 Hz measured)."""
    scen = load_scenario("default", {"release": {"roll_deg": 3.0, "pitch_deg": 3.0}})
    seeds = list(range(16))
    sim = run_scenario(scen, make_controller("none"), seeds)
    for channel in ("roll", "pitch"):
        spectra = []
        for i in range(len(seeds)):
            tr = sim.trajectory(i)
            fs = 1.0 / (tr["t"][2] - tr["t"][1])
            f, p = welch(tr[channel], fs=fs, nperseg=1024, nfft=8192, detrend="linear")
            spectra.append(p)
        peak = f[np.argmax(np.mean(spectra, axis=0))]
        assert peak == pytest.approx(0.11, abs=0.015), channel
