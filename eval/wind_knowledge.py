"""How much of the MPC's miss is not knowing the wind (a study, not a test):
``python -m chute_env.eval.wind_knowledge [--level landing] [--seeds 10000:10200] [--without turbulence|thermals]
[--out FILE]``.

The same drops (by default the standard suite's frozen ``Landing-v0`` set) flown by the MPC three ways:

- ``forecast``: as shipped and benchmarked: the dropsonde forecast, corrected in flight by the low-passed wind error
  measured at the present altitude;
- ``true_mean``: an oracle no real system has: the drop's true mean wind profile in place of the forecast, and no
  in-flight correction (the gusts are all that is left unknown);
- ``true_mean_following``: the same oracle with the shipped in-flight correction, which then follows the gusts.

Each arm's CEP50 / CEP90 with bootstrap 95 % intervals and a paired sign test against ``forecast`` on the same
drops. The gap between ``forecast`` and ``true_mean`` is what a perfect wind estimate could gain the MPC; what is
left in ``true_mean`` is the gusts and the canopy's limited drive. ``--without turbulence`` (or ``thermals``) flies
the level with that part of its weather taken out, to split the rest between the gusts and the drive (the same
seeds; the drops' other draws may differ once a part that consumes random numbers is gone).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from gymnasium.utils import seeding

from chute_env.agents import make_controller
from chute_env.cli_options import Parser, seed_range
from chute_env.envs.core import LandingCore
from chute_env.eval.statistics import cep_interval, sign_test
from chute_env.scenario import load_scenario

ARMS = ("forecast", "true_mean", "true_mean_following")


def fly(level: str, seeds: list[int], arm: str, batch: int = 20, overrides: dict | None = None) -> np.ndarray:
    """Miss distances (m) of the drops ``seeds`` of ``level`` (with nested scenario ``overrides``) flown by the MPC
    in ``arm`` (see the module)."""
    if arm not in ARMS:
        raise ValueError(f"wind_knowledge: arm {arm!r}; allowed {', '.join(ARMS)}")
    scenario = load_scenario(level, overrides)
    misses = []
    for start in range(0, len(seeds), batch):
        chunk = seeds[start:start + batch]
        n = len(chunk)
        core = LandingCore(scenario, n, record=False)
        obs = core.reset_drops(range(n), [seeding.np_random(s)[0] for s in chunk])
        infos = [core.episode_info(i) for i in range(n)]
        if arm != "forecast":
            for i, info in enumerate(infos):
                z = info["forecast_wind"]["z_msl"]
                info["forecast_wind"]["w_xy"] = core.episodes[i].setup.wind(z)[:, :2]
        ctrl = make_controller("mpc")
        if arm == "true_mean":
            ctrl.alpha = 0.0  # no in-flight correction: the mean wind is known, the gusts are not
        ctrl.reset(seed=chunk[0], infos=infos)
        ended: dict[int, float] = {}
        while len(ended) < n:
            obs, _, _, _, done = core.step(ctrl.act_batch(obs))
            for i, info in done.items():
                ended.setdefault(i, info["miss_distance_m"])
        misses += [ended[i] for i in range(n)]
    return np.asarray(misses)


WITHOUT = {"turbulence": {"turbulence": {"severity": "none"}}, "thermals": {"thermals": {"count": [0, 0]}}}


def run(level: str = "landing", seeds=range(10000, 10200), without=()) -> dict:
    """Every arm on the same drops; ``without`` names parts of the weather taken out of the level (``WITHOUT``:
    the turbulence, the thermals), to see what limits the oracle."""
    seeds = list(seeds)
    overrides: dict = {}
    for part in without:
        if part not in WITHOUT:
            raise ValueError(f"wind_knowledge: without {part!r}; allowed {', '.join(WITHOUT)}")
        overrides |= WITHOUT[part]
    out: dict = {"level": level, "seeds": [seeds[0], seeds[-1] + 1], "without": sorted(without), "arms": {}}
    misses = {}
    for arm in ARMS:
        t0 = time.perf_counter()
        m = misses[arm] = fly(level, seeds, arm, overrides=overrides or None)
        row = {"cep50_m": float(np.quantile(m, 0.5)), "cep50_ci95_m": cep_interval(m, 0.5),
               "cep90_m": float(np.quantile(m, 0.9)), "cep90_ci95_m": cep_interval(m, 0.9),
               "within_50m": float((m < 50.0).mean()), "wall_s": round(time.perf_counter() - t0, 1)}
        if arm != "forecast":
            row["vs_forecast"] = sign_test(m, misses["forecast"])
        out["arms"][arm] = row
    return out


def main() -> None:
    ap = Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", default="landing")
    ap.add_argument("--seeds", type=seed_range, default="10000:10200", help="FIRST:END (end excluded)")
    ap.add_argument("--out", type=Path, help="also write the JSON here")
    ap.add_argument("--without", action="append", choices=sorted(WITHOUT), default=[],
                    help="fly the level without this part of its weather (repeatable)")
    args = ap.parse_args()
    res = run(args.level, args.seeds, args.without)
    text = json.dumps(res, indent=2)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
