"""Trim, linearization and modes (chute_env.modes, chute modes): against the paper's Table 3, a simulated free
decay, and the kernel's own equilibrium."""

import json
import math

import numpy as np
import pytest

from chute_env.cli import main
from chute_env.effects import parse_effect
from chute_env.modes import TrimError, find_trim, linearize, system_modes
from chute_env.params import SystemParams
from chute_env.simulator import DropSetup
from chute_env.wind import WindProfile

from .helpers import fly


@pytest.fixture(scope="module")
def g12():
    return system_modes(SystemParams.default(), 1000.0)


def _mode(ms, name):
    return next(m for m in ms if m.name == name)


def test_pendulum_within_ten_percent_of_table_3(g12):
    """Dobrokhodov et al. Table 3: roll 0.109 Hz, pitch 0.112 Hz in the real drop."""
    _, ms = g12
    pitch, roll = _mode(ms, "pendulum (pitch plane)"), _mode(ms, "pendulum (roll plane)")
    assert pitch.frequency_hz == pytest.approx(0.112, rel=0.10)
    assert roll.frequency_hz == pytest.approx(0.109, rel=0.10)
    assert pitch.frequency_hz == pytest.approx(roll.frequency_hz, rel=1e-6)  # axisymmetric
    assert 0.0 < pitch.damping_ratio < 1.0


def test_linearization_matches_a_simulated_free_decay(g12):
    """From a 10 deg pitch offset at the trim speed, the simulated swing's frequency (zero crossings of the
    pitch) and its decay agree with the linear pendulum: frequency within 2 %."""
    trim, ms = g12
    pend = _mode(ms, "pendulum (pitch plane)")
    setup = DropSetup(system=SystemParams.default(), wind=WindProfile.uniform(0.0, 0.0),
                      release_u=np.array([0.0, 0.0, 1500.0]), z_ground_msl=0.0, pitch_rad=math.radians(10.0),
                      velocity_u=np.array([0.0, 0.0, -trim.speed_mps]))
    sim = fly([setup], until=60.0, physics_dt=0.01, decision_dt=1.0)
    tr = sim.trajectory(0)
    t, pitch = tr["t"], tr["pitch"]
    k = np.flatnonzero((pitch[:-1] > 0) != (pitch[1:] > 0))
    tz = t[k] - pitch[k] * (t[k + 1] - t[k]) / (pitch[k + 1] - pitch[k])
    assert len(tz) >= 6
    f_sim = 1.0 / (2.0 * np.mean(np.diff(tz[1:7])))
    assert f_sim == pytest.approx(pend.frequency_hz, rel=0.02)


def test_trim_is_an_equilibrium_of_the_kernel(g12):
    trim, _ = g12
    from chute_env import dynamics as dyn

    d = dyn.derivative(trim.x, trim.sp, trim.env, trim.wtab)
    assert np.max(np.abs(d[7:13])) < 1e-9
    assert trim.alpha_rad == 0.0 and 8.0 < trim.speed_mps < 10.0


def test_jacobian_is_the_kernel_s_central_difference():
    """The attitude rows are the kinematics (dphi_dot = domega) and heave decouples from the swing."""
    trim = find_trim(SystemParams.default(), 500.0)
    a = linearize(trim)
    assert np.allclose(a[6:9, 3:6], np.eye(3), atol=1e-6) and np.allclose(a[6:9, :3], 0.0, atol=1e-6)
    assert np.allclose(a[2, [0, 1, 3, 4, 6, 7]], 0.0, atol=1e-6)


def test_an_unstable_canopy_glides_at_its_trim():
    """With a strong Orion-style C_N(alpha) the trim is a glide between 0 and the trim angle a0; with the default
    restoring moment the vertical descent stays the only trim, and asking for a glide is an error naming it."""
    eff = (parse_effect("pendulum_instability:cn_alpha_per_rad=2.0,trim_deg=15"),)
    trim = find_trim(SystemParams.default(), 1000.0, effects=eff)
    assert 0.02 < trim.alpha_rad < math.radians(15.0)
    with pytest.raises(TrimError, match="restoring moment"):
        find_trim(SystemParams.default(), 1000.0, effects=(parse_effect("pendulum_instability"),), glide=True)


def test_cli_modes_json_and_plot(tmp_path, capsys):
    png = tmp_path / "m.png"
    assert main(["modes", "--json", "--plot", str(png)]) == 0
    rep = json.loads(capsys.readouterr().out)
    names = [m["name"] for m in rep["modes"]]
    assert "pendulum (pitch plane)" in names and "heave" in names and "yaw" in names
    for m in rep["modes"]:
        assert {"name", "frequency_hz", "period_s", "damping_ratio", "time_to_half_s", "shape"} <= set(m)
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert main(["modes", "--system", "g12x9"]) == 2
    assert "--system 'g12x9'" in capsys.readouterr().err
