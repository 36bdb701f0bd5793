"""The spline weight's generalized cross validation (chute_env/sysid/spline_gcv.py) against scipy."""

import numpy as np
import pytest
from scipy.interpolate import make_smoothing_spline

from chute_env.sysid.spline_gcv import GRID, gcv_scores, gcv_weights


def test_the_score_is_the_one_of_the_hat_matrix_scipy_smooths_with():
    """On unequally spaced times, the score from the banded factors equals n |(I - A) y|^2 / tr(I - A)^2 with the
    hat matrix A built column by column from scipy's spline of each unit vector."""
    rng = np.random.default_rng(3)
    n = 40
    t = np.sort(rng.uniform(0.0, 10.0, n))
    y = np.stack([np.sin(t) + 0.2 * rng.standard_normal(n), 0.1 * t**2 + rng.standard_normal(n)], axis=1)
    lams = np.array([1e-3, 0.1, 10.0, 1e3])
    ours = gcv_scores(t, y, lams)
    for i, lam in enumerate(lams):
        hat = np.stack([make_smoothing_spline(t, e, lam=lam)(t) for e in np.eye(n)], axis=1)
        resid = y - hat @ y
        expected = n * np.sum(resid**2, axis=0) / (n - np.trace(hat)) ** 2
        assert ours[i] == pytest.approx(expected, rel=1e-8)


@pytest.mark.parametrize("jitter", [0.0, 0.3])
def test_the_weight_smooths_as_scipys_own_choice(jitter):
    """A descent-like column (a trend with curvature and a swing, white noise) sampled at 20 Hz, evenly and with
    timing jitter: the spline at the grid's best weight is as close to the truth as scipy's own GCV spline (within
    3 %; measured within 1 %), and near it: RMS difference under 0.03 noise standard deviations (measured 0.01 at
    most), largest under 0.15 (0.06, at an end)."""
    rng = np.random.default_rng(7)
    n, h, sigma = 600, 0.05, 0.2
    t = np.arange(n) * h + jitter * h * rng.uniform(-0.5, 0.5, n)
    truth = 0.5 * t + 0.05 * t**2 + 2.0 * np.sin(2 * np.pi * t / 9.0)
    for _ in range(3):
        y = truth + sigma * rng.standard_normal(n)
        ours = make_smoothing_spline(t, y, lam=gcv_weights(t, y[:, None])[0])(t)
        scipys = make_smoothing_spline(t, y)(t)
        rms = lambda f: np.sqrt(np.mean((f - truth) ** 2))  # noqa: E731
        assert rms(ours) <= 1.03 * rms(scipys)
        assert np.sqrt(np.mean((ours - scipys) ** 2)) < 0.03 * sigma
        assert np.max(np.abs(ours - scipys)) < 0.15 * sigma


def test_a_straight_line_is_smoothed_to_a_line_and_columns_are_scored_apart():
    """A line in noise takes the smoothest weight of the grid (GCV prefers the spline's null space); a column's
    score does not depend on the columns smoothed beside it."""
    rng = np.random.default_rng(11)
    t = np.arange(2000) * 0.05
    line = 3.0 - 0.4 * t + rng.standard_normal(t.size)
    wiggle = np.sin(t) + 0.1 * rng.standard_normal(t.size)
    both = gcv_weights(t, np.stack([line, wiggle], axis=1))
    assert both[0] == pytest.approx(0.05**3 * GRID[-1])
    assert both[1] < 0.05**3 * GRID[-1] / 100
    assert both[1] == gcv_weights(t, wiggle[:, None])[0]
