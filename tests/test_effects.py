"""The effect library: each effect does what its description says; parsing and user plug-ins."""

import math

import numpy as np
import pytest
from scipy.signal import detrend, welch

from chute_env.effects import EFFECTS, load_effect_module, parse_effect

from .helpers import calm_setup, fly

LIBRARY = {"breathing", "vertical_air", "pma_asymmetry", "rigging_yaw_bias", "temperature_offset", "control_drag",
           "pendulum_instability"}


def _with(system, spec, **kw):
    return calm_setup(system, effects=(parse_effect(spec),), release_u=np.array([0.0, 0.0, 2150.0]), **kw)


def test_library_and_description_format():
    assert LIBRARY <= set(EFFECTS)
    for e in EFFECTS.values():
        d = e.describe()
        assert set(d) >= {"name", "description", "params"} and d["description"]
        for p in d["params"].values():
            assert p["bounds"][0] <= p["default"] <= p["bounds"][1] and "unit" in p


def test_parse_errors_name_what_is_wrong():
    with pytest.raises(ValueError, match="unknown effect 'nope'"):
        parse_effect("nope:a=1")
    with pytest.raises(ValueError, match="unknown parameter"):
        parse_effect("breathing:amplitud=0.1")
    with pytest.raises(ValueError, match=r"amplitude = 0.9 outside \[0.0, 0.3\]"):
        parse_effect("breathing:amplitude=0.9")
    with pytest.raises(ValueError, match="not a number"):
        parse_effect("breathing:amplitude=big")


def test_breathing_oscillates_the_descent_rate_at_its_frequency(system):
    sim = fly([_with(system, "breathing:amplitude=0.1,frequency_hz=0.2")], until=120.0)
    tr = sim.trajectory(0)
    m = tr["t"] > 20
    f, p = welch(tr["vz"][m], fs=20.0, nperseg=1024, detrend="linear")
    assert f[np.argmax(p)] == pytest.approx(0.2, abs=0.02)
    base = fly([calm_setup(system, release_u=np.array([0.0, 0.0, 2150.0]))], until=120.0).trajectory(0)
    assert np.std(detrend(tr["vz"][m])) > 10 * np.std(detrend(base["vz"][m]))


def test_vertical_air_and_temperature(system):
    high = np.array([0.0, 0.0, 2150.0])
    base = -fly([calm_setup(system, release_u=high)], until=40.0).trajectory(0)["vz"][-100:].mean()
    up = -fly([_with(system, "vertical_air:w_peak_mps=2.5,radius_m=800")], until=40.0).trajectory(0)["vz"][-100:]
    assert base - up.mean() == pytest.approx(2.5, rel=0.05)
    warm = fly([_with(system, "temperature_offset:delta_t_k=20")], until=40.0)
    v_warm = -warm.trajectory(0)["vz"][-100:].mean()
    t_std = 288.15 - 0.0065 * 1830.0  # ISA at the altitude reached after 40 s
    assert v_warm / base == pytest.approx(math.sqrt((t_std + 20.0) / t_std), rel=0.01)


def test_pma_asymmetry_slows_one_riser(system):
    sim = fly([_with(system, "pma_asymmetry:riser=2,tau_factor=2.0")], actions=6, until=12.0)  # risers 2, 3
    tr = sim.trajectory(0)
    t_full = {k: tr["t"][np.argmax(tr[f"l{k}"] >= 1.0 - 1e-12)] for k in (2, 3)}
    assert t_full[3] == pytest.approx(system.control.transition_time_s, abs=0.06)
    assert t_full[2] == pytest.approx(2 * system.control.transition_time_s, abs=0.06)


def test_rigging_yaw_bias_turns_steadily(system):
    pos = fly([_with(system, "rigging_yaw_bias:cn0=3e-4")], until=60.0).trajectory(0)["r"][-100:]
    neg = fly([_with(system, "rigging_yaw_bias:cn0=-3e-4")], until=60.0).trajectory(0)["r"][-100:]
    assert pos.mean() > 0.02 and neg.mean() == pytest.approx(-pos.mean(), rel=1e-6)
    assert np.std(pos) < 0.05 * abs(pos.mean())


def test_control_drag_changes_descent_with_vented_risers(system):
    def vd(spec, action):
        tr = fly([_with(system, spec)], actions=action, until=60.0).trajectory(0)
        return -tr["vz"][tr["t"] > 40].mean()

    base = vd("control_drag:d1=0,d2=0", 5)
    slower = vd("control_drag:d1=0.1,d2=0.2", 5)
    assert slower / base == pytest.approx(1 / math.sqrt(1.2), rel=0.02)
    assert vd("control_drag:d1=0.1,d2=0.2", 0) == pytest.approx(vd("control_drag:d1=0,d2=0", 0), rel=1e-9)


def test_pendulum_instability_sustains_a_tilt(system):
    setup = _with(system, "pendulum_instability:cn_alpha_per_rad=2.0,trim_deg=15", pitch_rad=0.02)
    tr = fly([setup], until=150.0).trajectory(0)
    stable = fly([calm_setup(system, pitch_rad=0.02, release_u=np.array([0.0, 0.0, 2150.0]))],
                 until=150.0).trajectory(0)
    tilt = np.hypot(tr["roll"], tr["pitch"])[-400:]
    assert np.degrees(tilt.mean()) > 3.0
    assert np.degrees(np.hypot(stable["roll"], stable["pitch"])[-400:].max()) < 0.1


def test_an_unstable_canopy_released_across_the_air_flies_as_with_a_tenth_of_the_step(system):
    """Orion Eq. 6's cubic is a fit about the trim: far from it the normal force is held at the canopy's drag (the
    cubic gives C_N 12 at the 53 deg of this release, and the 0.05 s step diverged). Released with 8 m/s across
    the air and 6 m/s down, the drop settles as it does with a 0.005 s step, and still swings to a tilt."""
    setup = _with(system, "pendulum_instability:cn_alpha_per_rad=2.25,trim_deg=15",
                  velocity_u=np.array([8.0, 0.0, -6.0]))
    coarse = fly([setup], until=30.0).trajectory(0)
    fine = fly([setup], until=30.0, physics_dt=0.005).trajectory(0)
    t = coarse["t"]
    for k in ("x", "y", "z", "vx", "vz", "roll", "pitch"):
        ref = np.interp(t, fine["t"], fine[k])
        position = k in ("x", "y", "z")  # against the distance flown; the rest against their largest value
        scale = max(np.ptp(np.abs(ref)), 1.0) if position else max(np.abs(ref).max(), 1e-2)
        assert np.abs(coarse[k] - ref).max() < 0.02 * scale, k
    assert np.degrees(np.hypot(coarse["roll"], coarse["pitch"])).max() > 5.0


def test_user_effect_from_an_import_path(tmp_path, monkeypatch, system):
    (tmp_path / "my_effects.py").write_text(
        "from chute_env import dynamics as dyn\n"
        "from chute_env.effects import Effect, Param, register_effect\n\n"
        "@register_effect\nclass HeavyCanopy(Effect):\n"
        "    name = 'heavy_canopy'\n    description = 'more drag'\n"
        "    params = {'factor': Param(1.1, (1.0, 2.0), '-')}\n\n"
        "    def modify_params(self, sp, v):\n        sp[dyn.P_KCD0] *= v['factor']\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    load_effect_module("my_effects")
    try:
        eff, values = parse_effect("heavy_canopy:factor=1.21")
        tr = fly([calm_setup(system, effects=((eff, values),))], until=40.0).trajectory(0)
        base = fly([calm_setup(system)], until=40.0).trajectory(0)
        assert tr["vz"][-100:].mean() / base["vz"][-100:].mean() == pytest.approx(1 / 1.1, rel=0.01)
    finally:
        EFFECTS.pop("heavy_canopy", None)
    with pytest.raises(ValueError, match="cannot be imported"):
        load_effect_module("no_such_module_xyz")


@pytest.mark.parametrize("field, value, message", [
    ("null", {"gain": 1.0}, "null names 'gain'"),
    ("null", {"factor": 0.5}, r"null factor = 0.5 outside \[1.0, 2.0\]"),
    ("signature", "vz_hp", r"signature 'vz_hp': \['vz_hp'\] is not a tuple"),
    ("signature", ("vz_hp", "heading"), r"\['heading'\] is not a tuple of channels"),
])
def test_an_effects_null_and_signature_are_checked_when_registered(field, value, message):
    """Its null must name its own parameters inside their bounds; its signature is a tuple of the output-error
    residual channels (a bare string, a typo): otherwise refused in one line, and not registered."""
    from chute_env.effects import Effect, Param, register_effect

    class Bad(Effect):
        name = "bad_effect"
        params = {"factor": Param(1.1, (1.0, 2.0), "-")}

    setattr(Bad, field, value)
    with pytest.raises(ValueError, match=message):
        register_effect(Bad)
    assert "bad_effect" not in EFFECTS


def test_the_signature_names_the_channels_the_residuals_have():
    """OUTPUT_CHANNELS, what a signature may name, is what chute_env.sysid.residuals.channels returns for a drop
    with riser telemetry; the vented-riser drag's is the high-passed descent rate, and describe() lists it."""
    from chute_env.effects import OUTPUT_CHANNELS
    from chute_env.sysid.residuals import SIGMA

    assert set(OUTPUT_CHANNELS) == (set(SIGMA) - {"riser"}) | {"l1", "l2", "l3", "l4"}
    assert EFFECTS["control_drag"].signature == ("vz_hp",)
    assert EFFECTS["control_drag"].describe()["signature"] == ["vz_hp"]
    assert all(e.signature == () for n, e in EFFECTS.items() if n != "control_drag")
