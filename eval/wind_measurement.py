"""What one in-flight wind measurement holds (a study, not a test):
``python -m chute_env.eval.wind_measurement [--level landing] [--seeds 50000:50020] [--controller heuristic]``.

At every decision the wind a guided system measures (GPS ground velocity minus the canopy's modelled drive,
:func:`chute_env.wind_estimator.measured_wind_error` plus the forecast) is split against the simulator's truth into:

- the measurement's own error: measured minus the true wind at the canopy, gusts included (the payload's swing in
  its GPS velocity, the drive model during riser transitions);
- the gust: the true wind minus the drop's mean profile there (what no forecast holds);
- the forecast's error: the mean profile minus the forecast.

Each is reported as an RMS per axis (m/s) and its autocorrelation at a few lags (s), pooled over the drops; the
lags say which part persists long enough to plan with. Whatever a filter does, it sees only the sum of the three.
"""

from __future__ import annotations

import json

import numpy as np
from gymnasium.utils import seeding

from chute_env.agents import make_controller
from chute_env.cli_options import Parser, seed_range
from chute_env.envs.core import LandingCore
from chute_env.observation import OBS_INDEX
from chute_env.scenario import load_scenario
from chute_env.wind_estimator import measured_wind_error

LAGS_S = (1, 3, 5, 10, 20, 40)
NEAR_GROUND_M = 300.0


def _autocorrelation(parts: list[np.ndarray], lag: int) -> float | None:
    """Pooled autocorrelation at ``lag`` samples of per-drop series (n_i, 2), each about its own drop's mean; None
    for series that do not vary (no gust in calm air)."""
    parts = [p - p.mean(axis=0) for p in parts]
    den = sum(float((p * p).sum()) for p in parts)
    if den == 0.0:
        return None
    return round(sum(float((p[:-lag] * p[lag:]).sum()) for p in parts if len(p) > lag) / den, 3)


def _summary(parts: list[np.ndarray], near: list[np.ndarray], dt: float) -> dict:
    low = np.concatenate([p[k] for p, k in zip(parts, near, strict=True)])
    return {"rms_mps": float(np.sqrt(np.mean(np.concatenate(parts)**2))),
            "rms_below_300m_agl_mps": float(np.sqrt(np.mean(low**2))),
            "drop_mean_rms_mps": float(np.sqrt(np.mean([p.mean(axis=0)**2 for p in parts]))),
            "autocorrelation": {f"{lag}s": _autocorrelation(parts, max(1, int(round(lag / dt)))) for lag in LAGS_S}}


def run(level: str = "landing", seeds=range(50000, 50020), controller: str = "heuristic") -> dict:
    """The study over ``seeds`` flown in one batch (see the module docstring); returns its table as a dict."""
    scenario = load_scenario(level)
    seeds = list(seeds)
    n = len(seeds)
    core = LandingCore(scenario, n, record=True)
    obs = core.reset_drops(range(n), [seeding.np_random(s)[0] for s in seeds])
    ctrl = make_controller(controller)
    ctrl.reset(seed=seeds[0], infos=[core.episode_info(i) for i in range(n)])
    rows: list[list] = [[] for _ in range(n)]  # t, h_agl, measured wind (2), forecast (2)
    flying = np.ones(n, dtype=bool)
    fc = [OBS_INDEX["forecast_wx"], OBS_INDEX["forecast_wy"]]
    while flying.any():
        met = measured_wind_error(obs) + obs[:, fc]
        for i in np.flatnonzero(flying):
            rows[i].append([core.sim.t[i], obs[i, OBS_INDEX["h_agl"]], *met[i], *obs[i, fc]])
        obs, _, term, trunc, _ = core.step(ctrl.act_batch(obs))
        flying &= ~(term | trunc)
    meas, gust, fc_err, near = [], [], [], []
    for i in range(n):
        r = np.array(rows[i])
        tr = core.sim.trajectory(i)
        true = np.column_stack([np.interp(r[:, 0], tr["t"], tr["wx"]), np.interp(r[:, 0], tr["t"], tr["wy"])])
        mean = core.episodes[i].setup.wind(core.episodes[i].setup.z_ground_msl + r[:, 1])[:, :2]
        meas.append(r[:, 2:4] - true)
        gust.append(true - mean)
        fc_err.append(mean - r[:, 4:6])
        near.append(r[:, 1] < NEAR_GROUND_M)
    dt = scenario.sim.decision_dt_s
    return {"level": level, "seeds": [seeds[0], seeds[-1] + 1], "controller": controller,
            "measurement_error": _summary(meas, near, dt), "gust": _summary(gust, near, dt),
            "forecast_error": _summary(fc_err, near, dt)}


def main() -> None:
    ap = Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", default="landing")
    ap.add_argument("--seeds", type=seed_range, default="50000:50020", help="FIRST:END (end excluded)")
    ap.add_argument("--controller", default="heuristic")
    args = ap.parse_args()
    print(json.dumps(run(args.level, args.seeds, args.controller), indent=2))


if __name__ == "__main__":
    main()
