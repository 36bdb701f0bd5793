"""ISA, temperature offset and Heinrich's two-exponential fit (Heinrich & Rust 1973, Eq. 1)."""

import numpy as np
import pytest

from chute_env.atmosphere import density, heinrich_coefficients, temperature


def test_isa_reference_values():
    assert density(0.0) == pytest.approx(1.225, rel=1e-4)
    assert density(11000.0) == pytest.approx(0.36392, rel=1e-3)
    assert density(5000.0) == pytest.approx(0.73612, rel=1e-3)
    assert temperature(0.0) == pytest.approx(288.15)
    assert temperature(11000.0) == pytest.approx(216.65)
    # ISA at 15 km geopotential (we neglect the geometric-geopotential difference, 0.6 % here)
    assert density(15000.0) == pytest.approx(0.19367, rel=1e-3)


def test_temperature_offset_thins_the_air():
    assert density(1000.0, 15.0) < density(1000.0)
    assert density(1000.0, 15.0) / density(1000.0) == pytest.approx(temperature(1000.0) / temperature(1000.0, 15.0))


def test_heinrich_fit_close_to_isa():
    h = np.linspace(0.0, 10000.0, 41)
    ratio = density(h, model="heinrich") / density(h)
    assert np.all(np.abs(ratio - 1.0) < 0.03)
    h1, _, h2, _ = heinrich_coefficients()
    assert 8000.0 < h1 < 10000.0  # a tropospheric density scale height
    assert h2 == pytest.approx(287.05287 * 216.65 / 9.80665, rel=0.01)  # isothermal stratosphere: RT/g


def test_unknown_model():
    with pytest.raises(ValueError, match="allowed"):
        density(0.0, model="mars")
