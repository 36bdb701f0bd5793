"""The residual's input cross-correlation, per drop and pooled over drops, and the rule that reads it."""

import numpy as np
from scipy.signal import lfilter

from chute_env.sysid.pipeline import XCORR_FACTOR, remaining_structure
from chute_env.sysid.residuals import SIGMA, pooled_xcorr

N = 800  # samples of a drop


def _held(rng) -> np.ndarray:
    """A riser command: vented or not, held 40 samples at a time (coloured, as the excite input is)."""
    return np.repeat(rng.choice([0.0, 1.0], size=N // 40 + 1), 40)[:N]


def _red(rng) -> np.ndarray:
    """A slow residual (AR(1), correlation 0.9 a sample), independent of any input."""
    return lfilter([1.0], [1.0, -0.9], rng.standard_normal(N))


def test_one_drop_gives_the_normalized_cross_correlation_at_each_lag():
    rng = np.random.default_rng(1)
    u = _held(rng)
    e = np.roll(u, 7) + 0.3 * rng.standard_normal(N)  # the input seven samples late
    e[:30] = np.nan  # no residual before the first fix
    x = pooled_xcorr([(e, u)], 20)
    ok = np.isfinite(e)
    ed, ud = np.where(ok, e - np.nanmean(e), 0.0), u - u.mean()
    direct = [np.dot(ed[k:], ud[:N - k]) / np.sqrt(np.dot(ed[k:], ed[k:]) * np.dot(ud, ud)) for k in range(21)]
    best = int(np.argmax(np.abs(direct)))
    assert x["lag"] == best == 7
    assert np.isclose(x["rho"], direct[best], rtol=1e-12)
    assert x["drops"] == x["same_sign"] == 1
    held = pooled_xcorr([(e, u), (_red(rng), np.ones(N))], 20)  # a drop whose input never moves says nothing
    assert held == x


def test_the_pooled_band_holds_an_independent_residual_99_percent_of_the_time():
    rng = np.random.default_rng(2)
    draws = 400
    exceed = 0
    for _ in range(draws):
        x = pooled_xcorr([(_red(rng), _held(rng)) for _ in range(4)], 0)
        exceed += abs(x["rho"]) > x["band99"]
    assert 0.0025 <= exceed / draws <= 0.025  # 1 %, and the Bartlett band is neither too narrow nor far too wide


def test_an_input_driven_part_too_weak_for_any_one_drop_is_seen_pooled():
    rng = np.random.default_rng(3)
    pairs = []
    for _ in range(4):
        u = _held(rng)
        pairs.append((2.4 * lfilter([0.1], [1.0, -0.9], u) + _red(rng), u))  # a first-order response to the input
    alone = [pooled_xcorr([p], 80) for p in pairs]
    assert all(abs(a["rho"]) < XCORR_FACTOR * a["band99"] for a in alone)
    pooled = pooled_xcorr(pairs, 80)
    assert abs(pooled["rho"]) > XCORR_FACTOR * pooled["band99"] and pooled["rho"] > 0
    assert pooled["same_sign"] == pooled["drops"] == 4
    assert pooled["band99"] < 0.6 * np.mean([a["band99"] for a in alone])


def test_an_input_correlation_remains_only_if_significant_large_enough_and_alike_in_half_the_drops():
    def rule(**kw):
        x = {"rho": 0.4, "lag_s": 3.0, "band99": 0.1, "explained": 2 * SIGMA["r"], "drops": 4, "same_sign": 4} | kw
        return remaining_structure([], {"r": {"yaw_input": x}})

    assert len(rule()) == 1 and "r residual follows yaw_input over the 4 controlled drops" in rule()[0]
    assert rule(same_sign=2) and not rule(same_sign=1)  # one drop's correlation is not the system's
    assert not rule(rho=XCORR_FACTOR * 0.1 * 0.99)
    assert not rule(explained=0.5 * SIGMA["r"])  # significant but negligible: an effect fitted a few per cent off
    assert not rule(drops=0, same_sign=0)
