"""PMA risers (Figs. 11-12) and the Discrete(9) action table."""

import numpy as np
import pytest

from chute_env.actuators import (
    ACTION_PRESSURE,
    ACTION_VENTED,
    action_drive_direction_b,
    check_action,
    check_actions,
    pressure_after,
    relative_length,
    riser_length_m,
)

from .helpers import calm_setup, fly


def test_action_table():
    assert ACTION_VENTED[0] == ()
    assert [ACTION_VENTED[a] for a in range(1, 5)] == [(1,), (2,), (3,), (4,)]
    assert [ACTION_VENTED[a] for a in range(5, 9)] == [(1, 2), (2, 3), (3, 4), (4, 1)]
    assert ACTION_PRESSURE.shape == (9, 4)
    assert (ACTION_PRESSURE == 0).sum(axis=1).tolist() == [0, 1, 1, 1, 1, 2, 2, 2, 2]


def test_length_map():
    assert relative_length(1.0) == 0.0 and relative_length(0.0) == 1.0
    p = np.linspace(0, 1, 11)
    assert np.all(np.diff([relative_length(x) for x in p]) < 0)
    assert riser_length_m(0.0) == pytest.approx(5.80) and riser_length_m(1.0) == pytest.approx(7.62)


def test_transition_takes_tau_and_continues_mid_way(system):
    tau = system.control.transition_time_s
    assert pressure_after(1.0, 0.0, tau, tau) == 0.0
    assert pressure_after(1.0, 0.0, 0.5 * tau, tau) == pytest.approx(0.5)
    # command reversed mid-transition: continue from the present pressure
    assert pressure_after(0.5, 1.0, 0.25 * tau, tau) == pytest.approx(0.75)
    sim = fly([calm_setup(system)], actions=lambda t: 1 if t < 2 else 0, until=8.0)
    tr = sim.trajectory(0)
    i = np.argmax(tr["l1"])
    assert tr["t"][i] == pytest.approx(2.0, abs=0.06)  # turned back at 2 s, before full vent
    assert 0.0 < tr["l1"][i] < 0.5
    assert tr["l1"][-1] == 0.0


def test_drive_directions_point_away_from_vented():
    d1 = action_drive_direction_b(1)  # riser 1 at 45 deg -> drive towards 225 deg
    assert np.allclose(d1, [-np.sqrt(0.5), -np.sqrt(0.5), 0.0])
    d5 = action_drive_direction_b(5)  # risers at 45 and 135 deg -> -y_b
    assert np.allclose(d5, [0.0, -1.0, 0.0])
    assert np.allclose(action_drive_direction_b(0), 0.0)


@pytest.mark.parametrize("bad", [-1, 9, 2.5, "x", None])
def test_invalid_action(bad):
    with pytest.raises(ValueError, match="0..8"):
        check_action(bad)


def test_invalid_batch_actions():
    with pytest.raises(ValueError, match="action 12 \\(drop 1\\)"):
        check_actions([0, 12, 3], 3)
    with pytest.raises(ValueError, match="shape"):
        check_actions([0, 1], 3)
    assert check_actions(4, 3).tolist() == [4, 4, 4]
