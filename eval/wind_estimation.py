"""How well the in-flight wind estimator knows the wind (a study, not a test):
``python -m chute_env.eval.wind_estimation [--level landing] [--seeds 60000:60100] [--controller heuristic]
[--measurement-std 8] [--gust-state]``.

Flies the drops with a controller; at every decision feeds the observations to
:class:`chute_env.wind_estimator.WindEstimator` (matched to the level's forecast error model) and compares, per
altitude band above the ground:

- the wind error: the estimate of the mean wind at the present altitude (forecast + estimated error) against the
  true mean wind there, RMS over both axes, beside the forecast's own error (what a controller that trusts the
  forecast uses);
- the drift to the ground: the estimated correction of the forecast drift against the true one (the integral of
  the true forecast error over the rest of the descent, at the present descent rate), RMS per axis, and how often
  the truth falls within the stated 2 sigma.

Gusts are not the forecast's error: the true wind here is the mean profile of each drop. ``--gust-state`` gives
the estimator its gust state (the level's turbulence, sqrt R as given): the wind error is then its estimate of the
forecast's error apart from the gust, while its drift also carries the gust met now, which the truth here does not.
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
from chute_env.wind_estimator import MEASUREMENT_STD_MPS, WindEstimator, gust_arguments

BANDS_M = (0.0, 250.0, 500.0, 1000.0, 1500.0, 2500.0)


def _true_drift_error(episode, forecast, h_agl: float, z_ground: float, v: float, dz: float = 10.0) -> np.ndarray:
    """The integral of (true mean wind - forecast) from the ground to h_agl, over the descent rate v (m, (2,))."""
    if h_agl <= 0.0:
        return np.zeros(2)
    z = z_ground + np.arange(0.0, h_agl, dz) + 0.5 * dz
    err = episode.setup.wind(z)[:, :2] - forecast(z)[:, :2]
    return err.sum(axis=0) * dz / v


def run(level: str = "landing", seeds=range(60000, 60100), controller: str = "heuristic", batch: int = 50,
        measurement_std_mps: float = MEASUREMENT_STD_MPS, gust_state: bool = False) -> dict:
    """The study over ``seeds`` (see the module docstring); returns its table as a dict."""
    scenario = load_scenario(level)
    seeds = list(seeds)
    rows = []  # (h_agl, est wind err (2), forecast err (2), drift est (2), drift true (2), drift std)
    for start in range(0, len(seeds), batch):
        chunk = seeds[start:start + batch]
        n = len(chunk)
        core = LandingCore(scenario, n)
        obs = core.reset_drops(range(n), [seeding.np_random(s)[0] for s in chunk])
        ctrl = make_controller(controller)
        infos = [core.episode_info(i) for i in range(n)]
        ctrl.reset(seed=chunk[0], infos=infos)
        gust = gust_arguments(infos[0]["turbulence_forecast"]) if gust_state else {}
        est = WindEstimator.for_forecast(scenario.forecast, measurement_std_mps=measurement_std_mps, **gust)
        est.reset(n)
        flying = np.ones(n, dtype=bool)
        while flying.any():
            est.update(obs)
            err, _ = est.error_now()
            v = np.maximum(-obs[:, OBS_INDEX["vz"]], 1.0)
            dcorr, dstd = est.drift_correction(v)
            for i in np.flatnonzero(flying):
                ep = core.episodes[i]
                z0 = ep.setup.z_ground_msl
                h = float(obs[i, OBS_INDEX["h_agl"]])
                fc = obs[i, [OBS_INDEX["forecast_wx"], OBS_INDEX["forecast_wy"]]]
                true_err = ep.setup.wind(np.array([z0 + h]))[0, :2] - fc
                rows.append(np.concatenate([[h], err[i], true_err, dcorr[i],
                                            _true_drift_error(ep, ep.forecast, h, z0, float(v[i])), [dstd[i]]]))
            obs, _, term, trunc, _ = core.step(ctrl.act_batch(obs))
            flying &= ~(term | trunc)
    a = np.array(rows)
    out = {"level": level, "seeds": [seeds[0], seeds[-1]], "drops": len(seeds), "controller": controller,
           "measurement_std_mps": measurement_std_mps, "gust_state": gust_state, "bands": []}
    for lo, hi in zip(BANDS_M[:-1], BANDS_M[1:], strict=True):
        m = (a[:, 0] >= lo) & (a[:, 0] < hi)
        if not m.any():
            continue
        b = a[m]
        miss = b[:, 5:7] - b[:, 7:9]
        out["bands"].append({
            "band_agl_m": [lo, hi], "samples": int(m.sum()),
            "wind_rms_estimate_mps": float(np.sqrt(np.mean((b[:, 1:3] - b[:, 3:5]) ** 2))),
            "wind_rms_forecast_mps": float(np.sqrt(np.mean(b[:, 3:5] ** 2))),
            "drift_rms_estimate_m": float(np.sqrt(np.mean(miss**2))),
            "drift_rms_forecast_m": float(np.sqrt(np.mean(b[:, 7:9] ** 2))),
            "drift_within_2sigma": float(np.mean(np.all(np.abs(miss) <= 2.0 * b[:, 9:10], axis=1))),
        })
    return out


def main() -> None:
    ap = Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", default="landing")
    ap.add_argument("--seeds", type=seed_range, default="60000:60100", help="FIRST:END (end excluded)")
    ap.add_argument("--controller", default="heuristic")
    ap.add_argument("--measurement-std", type=float, default=MEASUREMENT_STD_MPS)
    ap.add_argument("--gust-state", action="store_true", help="the estimator carries the gust as a state")
    args = ap.parse_args()
    print(json.dumps(run(args.level, args.seeds, args.controller, measurement_std_mps=args.measurement_std,
                         gust_state=args.gust_state), indent=2))


if __name__ == "__main__":
    main()
