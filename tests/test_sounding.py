"""The dropsonde's levels smoothed into the replay's mean wind (chute_env.sysid.sounding)."""

import numpy as np
import pytest

from chute_env.sysid.sounding import MIN_LEVELS, log_height, smoothed_profile
from chute_env.wind import WindProfile

Z_GROUND = 250.0
TRUTH = WindProfile.power_law(z_ground_msl=Z_GROUND, speed_ref_mps=9.0, ref_height_agl_m=1500.0, shear_exponent=0.25,
                              direction_ground_deg=240.0, veer_deg=30.0)
ALONG = Z_GROUND + np.arange(0.0, 1500.0, 2.0)  # where a replay flies


def _levels(spacing_m, noise_mps, seed=0):
    z = Z_GROUND + np.arange(0.0, 1500.0 + spacing_m, spacing_m)
    return z, TRUTH(z)[:, :2] + np.random.default_rng(seed).normal(0.0, noise_mps, (len(z), 2))


def _rms(profile, below_agl_m=np.inf):
    near = ALONG < Z_GROUND + below_agl_m
    return float(np.sqrt(np.mean((profile(ALONG[near]) - TRUTH(ALONG[near]))[:, :2] ** 2)))


def test_a_uniform_wind_stays_uniform():
    # A steady uniform wind must reach the replay without shear (the system then descends as in calm air).
    z = Z_GROUND + np.arange(-40.0, 1600.0, 20.0)  # levels below the ground too
    prof, spread = smoothed_profile(z, np.tile([3.0, -4.0], (len(z), 1)), Z_GROUND)
    assert np.allclose(prof(ALONG)[:, :2], [3.0, -4.0], atol=1e-9) and np.allclose(spread, 0.0, atol=1e-9)


@pytest.mark.parametrize(("spacing_m", "mean_ratio"), [(5.0, 0.4), (20.0, 0.5), (100.0, 0.85)])
def test_smoothing_takes_the_level_noise_off_a_power_law_profile(spacing_m, mean_ratio):
    # Five soundings each with synth-drop's default sonde noise (0.7 m/s): the smoothed profile's error against
    # the truth, as a share of the levels' interpolated as written, is never above 1 and its mean below the bound
    # (measured 0.16, 0.28, 0.68: the fewer the levels, the less there is to average).
    ratios = []
    for seed in range(5):
        z, w = _levels(spacing_m, 0.7, seed)
        smooth, spread = smoothed_profile(z, w, Z_GROUND)
        ratios.append(_rms(smooth) / _rms(WindProfile(z, w)))
        if spacing_m <= 20.0:  # with many levels their scatter about it is about the noise's 0.7 m/s
            assert 0.5 < spread.mean() < 0.9
    assert max(ratios) < 1.0 and np.mean(ratios) < mean_ratio, ratios


def test_exact_coarse_levels_keep_the_surface_layer_shear():
    # Levels 100 m apart without noise: linear interpolation misses the wind's fall to the ground (the replay's
    # canopy then tilts off the drop's in its last 20 s); in log height the smoothed profile follows it.
    z, w = _levels(100.0, 0.0)
    smooth, _ = smoothed_profile(z, w, Z_GROUND)
    written = _rms(WindProfile(z, w), below_agl_m=100.0)
    assert written > 0.4 and _rms(smooth, below_agl_m=100.0) < 0.25 * written


def test_few_levels_are_interpolated_as_written():
    z, w = _levels(500.0, 0.7)
    assert len(z) < MIN_LEVELS
    prof, spread = smoothed_profile(z, w, Z_GROUND)
    assert spread is None and np.allclose(prof(z)[:, :2], w)


def test_the_log_height_coordinate_increases_smoothly_through_the_ground():
    h = np.linspace(-50.0, 50.0, 1001)
    s = log_height(h)
    assert np.all(np.diff(s) > 0)
    slope = np.diff(s) / np.diff(h)
    assert abs(slope[499] - slope[500]) < 1e-3  # continuous slope at h = 0 (1 / H0 both sides)
