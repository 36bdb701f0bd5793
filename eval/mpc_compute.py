"""Compute per decision of the MPC and of the robust MPC (a benchmark, not a test):
``python -m chute_env.eval.mpc_compute [--samples 0,1,4,8] [--drops 20] [--first-seed 50000]``.

One batch of ``Landing-v0`` drops flown to the ground by the MPC at each ``wind_samples`` (0: as shipped); its
replans are timed (the rollouts of every drop of the batch, per drop and replan) and the whole batch's wall time
gives drops per second. The kernels are compiled and warmed first. Run it on an otherwise idle machine.
"""

from __future__ import annotations

import json
import time

import numpy as np

from chute_env.agents.mpc import MPCControl
from chute_env.cli_options import Parser
from chute_env.eval.benchmark import fly_test_set


class _TimedMPC(MPCControl):
    """The MPC, its replans timed: (seconds, drops) per replan in ``spent``."""

    def __init__(self, spent: list, **kwargs) -> None:
        super().__init__(**kwargs)
        self.spent = spent

    def _rollout(self, o, plan):
        t = time.perf_counter()
        best = super()._rollout(o, plan)
        self.spent.append((time.perf_counter() - t, int(np.count_nonzero(plan))))
        return best


def time_mpc(samples: int, seeds: list[int]) -> dict:
    """Milliseconds per drop and replan, replans, rollouts per drop and replan, drops per second, CEP50 (m)."""
    spent: list[tuple[float, int]] = []
    t0 = time.perf_counter()
    out = fly_test_set("landing", lambda: _TimedMPC(spent, wind_samples=samples), seeds, len(seeds))
    wall = time.perf_counter() - t0
    return {"wind_samples": samples,
            "ms_per_drop_and_replan": round(1e3 * sum(s for s, _ in spent) / sum(n for _, n in spent), 2),
            "replans": len(spent), "rollouts_per_drop_and_replan": len(MPCControl().sequences) * max(1, samples),
            "drops_per_s": round(len(seeds) / wall, 3), "cep50_m": round(float(np.median(out["miss"])), 2)}


def main() -> None:
    ap = Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", default="0,1,4,8", help="comma-separated wind_samples values (0-64)")
    ap.add_argument("--drops", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=50000)
    args = ap.parse_args()
    try:
        samples = [int(k) for k in args.samples.split(",")]
    except ValueError:
        ap.error(f"--samples {args.samples!r}: allowed comma-separated integers 0-64")
    if any(not 0 <= k <= 64 for k in samples):
        ap.error(f"--samples {args.samples}: allowed integers 0-64")
    if not 1 <= args.drops <= 10_000:
        ap.error(f"--drops {args.drops}: allowed 1-10000")
    if args.first_seed < 0:
        ap.error(f"--first-seed {args.first_seed}: allowed >= 0")
    fly_test_set("landing", lambda: MPCControl(wind_samples=1), [args.first_seed], 1)  # compile and warm
    seeds = list(range(args.first_seed, args.first_seed + args.drops))
    print(json.dumps([time_mpc(k, seeds) for k in samples], indent=2))


if __name__ == "__main__":
    main()
