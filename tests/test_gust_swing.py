"""The gust swing that floors the identification's tilt channel (chute_env.sysid.gust_swing)."""

import numpy as np
import pytest

from chute_env.agents import make_controller
from chute_env.scenario import load_scenario
from chute_env.synth import write_campaign, write_synthetic_drop
from chute_env.sysid.fit import Dataset
from chute_env.sysid.flight import load_flight
from chute_env.sysid.gust_swing import gust_swing
from chute_env.sysid.pipeline import Split, set_tilt_floor
from chute_env.sysid.replay import AERO, replay
from chute_env.sysid.residuals import channels, tilt_envelope, tilt_floor, wind_basis


@pytest.fixture(scope="module")
def free_drops(tmp_path_factory):
    """Four uncontrolled drops of the sysid scenario at the full MIL-spec light level, effect-free."""
    out = tmp_path_factory.mktemp("swing")
    sc = load_scenario("sysid", {"turbulence": {"intensity_scale": 1.0}})
    write_campaign(out, sc, [9100 + k for k in range(4)], uncontrolled=4)
    return [load_flight(p) for p in sorted(out.glob("drop_*"))]


def _rms_above(f, values, h_min=150.0):
    ok = f.pos_u[:, 2] - f.z_ground_msl > h_min
    return float(np.sqrt(np.mean(np.broadcast_to(values, ok.shape)[ok] ** 2)))


def test_the_swing_is_zero_in_calm_air_and_grows_with_the_turbulence(free_drops):
    f = free_drops[0]
    h, g0 = gust_swing(f, 0.0)
    assert np.all(g0 == 0.0) and h[0] == 0.0 and h[-1] >= f.pos_u[0, 2] - f.z_ground_msl
    _, g_half = gust_swing(f, 0.5)
    _, g_full = gust_swing(f, 1.0)
    rms_half, rms_full = (np.sqrt(np.mean(g[h > 150.0] ** 2)) for g in (g_half, g_full))
    assert 0.0 < rms_half < rms_full
    # Small angles: the swing is linear in the gusts.
    assert rms_full / rms_half == pytest.approx(2.0, rel=0.2)
    np.testing.assert_array_equal(gust_swing(f, 1.0)[1], g_full)  # fixed seed: the same floor every run


def test_the_swing_matches_the_measured_tilt_of_effect_free_uncontrolled_drops(free_drops):
    """Simulated drops of the same scenario, seen through the loader (IMU noise and bias, smoothing): the floor's
    mean square over the drops is the measured envelope's within the drop-to-drop spread of one turbulence level."""
    meas = [_rms_above(f, tilt_envelope(f.euler)) for f in free_drops]
    floor = [_rms_above(f, np.interp(f.pos_u[:, 2] - f.z_ground_msl, *gust_swing(f, 1.0))) for f in free_drops]
    assert np.sqrt(np.mean(np.square(floor))) == pytest.approx(np.sqrt(np.mean(np.square(meas))), rel=0.25)


def test_the_tilt_channel_adds_the_floor_to_the_replay_in_quadrature(free_drops):
    f = free_drops[1]
    out = replay([f], [(0, ((AERO, AERO.values({})),))])[0]
    res = channels(f, out, wind_basis(f))
    bare = res["tilt"]
    f.tilt_floor = gust_swing(f, 1.0)
    try:
        floored = channels(f, out, wind_basis(f))["tilt"]
        g = tilt_floor(f)
    finally:
        f.tilt_floor = None
    euler = f.euler.copy()
    euler[:, :2] -= res["_attitude_offset"]  # the attitude's offset from the replay, profiled out
    measured = tilt_envelope(euler)
    whole = slice(0, out.n_flying - 1)  # the touchdown sample is tapered by the share of its step flown
    np.testing.assert_allclose(floored[whole], (measured - np.hypot(measured - bare, g))[whole])
    # The gustless replay of an uncontrolled drop falls short of the measured swing; with the floor, not so.
    assert np.nanmean(bare) > 2.0 * abs(np.nanmean(floored))


def test_only_the_uncontrolled_drops_get_the_floor(free_drops, tmp_path):
    """The excited drops keep the bare replay: their swing under the riser pulls is what k_Cm is fitted from."""
    sc = load_scenario("sysid", {"turbulence": {"intensity_scale": 1.0}})
    write_synthetic_drop(tmp_path / "excite", sc, make_controller("excite"), "excite", 9200)
    excited = load_flight(tmp_path / "excite")
    sp = Split(Dataset([free_drops[2], excited]), Dataset([free_drops[3]]), [], [], False)
    try:
        swing = set_tilt_floor(sp, 1.0)
        assert excited.tilt_floor is None
        assert free_drops[2].tilt_floor is not None and free_drops[3].tilt_floor is not None
        assert sorted(swing["tilt_floor_rms_deg"]) == sorted([free_drops[2].name, free_drops[3].name])
        assert swing["intensity"] == 1.0 and all(v > 0.5 for v in swing["tilt_floor_rms_deg"].values())
    finally:
        for f in free_drops:
            f.tilt_floor = None
