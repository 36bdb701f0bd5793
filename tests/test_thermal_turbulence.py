"""Turbulence in vertical air: the eddies ride with the air mass, a thermal column's rising air included."""

import numpy as np

from .helpers import calm_setup, fly

DT = 0.05  # the recorded trajectory's step (the physics step)


def _vertical_gust_correlation(system, w_up: float, lag_s: float, n: int = 24, until_s: float = 150.0) -> float:
    """Correlation over lag_s of the vertical gust (the true vertical wind minus the column's) met by n drops in
    light turbulence inside a uniform updraft of w_up (m/s; a column far wider than the drift), pooled over the drops
    from the structure function, 1 - E[(g(t + lag) - g(t))^2] / (2 E[g^2]), so that no drop's mean is removed."""
    th = np.array([[0.0, 0.0, 1e7, w_up]]) if w_up else None
    setups = [calm_setup(system, turbulence="light", thermals=th, rng=np.random.default_rng(900 + k))
              for k in range(n)]
    sim = fly(setups, until=until_s, decision_dt=0.5)
    wz = [sim.trajectory(i)["wz"] for i in range(n)]
    m = min(int(until_s / DT), *(len(w) for w in wz))  # a drop may land first
    g = np.array([w[:m] - w_up for w in wz])
    k = int(round(lag_s / DT))
    return float(1.0 - np.mean((g[:, k:] - g[:, :-k]) ** 2) / (2.0 * np.mean(g**2)))


def test_a_canopy_in_an_updraft_crosses_the_eddies_at_its_airspeed(system):
    """The field is frozen in the air, and a column's air rises with its eddies: a canopy crosses them at its speed
    through the air (about 7 m/s down), not at its ground speed (4 m/s in a 3 m/s updraft). So the vertical gust it
    meets decorrelates as fast inside the updraft as in still air. Crossed at the ground speed (until session 13),
    its correlation over 40 s rose from 0.57 to 0.70 in a 3 m/s updraft (48 drops), and a canopy slowed to a hover
    stayed in one gust: a study drop at the full MIL-spec light turbulence hovered for 250 s at 1,300 m in a 4.4 m/s
    column, which the loader then refused as a unit error."""
    still = _vertical_gust_correlation(system, 0.0, 40.0)
    rising = _vertical_gust_correlation(system, 3.0, 40.0)
    # the first-order form's exp(-(V + sigma_w) t / L_w) over 40 s: about 0.5 at 1,500 m, 0.2 at 450 m, where L_w = h
    assert 0.25 < still < 0.75
    assert abs(rising - still) < 0.05
