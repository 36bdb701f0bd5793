"""Benchmark your own controller on frozen drops, side by side with a built-in one.

    python examples/custom_controller.py [--drops N]
"""

import argparse

import numpy as np

from chute_env.agents.base import Controller
from chute_env.eval.benchmark import ControllerEntry, fly_test_set, metrics
from chute_env.observation import OBS_INDEX


class AlwaysUpwind(Controller):
    """A deliberately simple rule: vent the pair whose drive points most nearly against the forecast drift."""

    name = "always_upwind"

    def act_batch(self, obs):
        from chute_env.actuators import drive_vectors_u

        o = np.asarray(obs, dtype=float)
        drift = o[:, [OBS_INDEX["forecast_drift_x"], OBS_INDEX["forecast_drift_y"]]]
        miss = o[:, [OBS_INDEX["dx"], OBS_INDEX["dy"]]] + drift
        drive = drive_vectors_u(o[:, OBS_INDEX["cos_yaw"]], o[:, OBS_INDEX["sin_yaw"]])
        score = -np.einsum("nak,nk->na", drive, miss)
        best = np.argmax(score, axis=1)
        return np.where(np.linalg.norm(miss, axis=1) > 30.0, best, 0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--drops", type=int, default=50)
    args = ap.parse_args()
    seeds = list(range(10_000, 10_000 + args.drops))  # the standard suite's first Landing-v0 drops
    for label, entry in (("always_upwind", AlwaysUpwind), ("heuristic", ControllerEntry(name="heuristic"))):
        m = metrics(fly_test_set("landing", entry, seeds, len(seeds)))
        print(f"{label:>14}: CEP50 {m['cep50_m']:6.1f} m  CEP90 {m['cep90_m']:6.1f} m  "
              f"within 50 m {100 * m['within_50m']:3.0f} %  actuations {m['actuations_per_drop']:.1f}")


if __name__ == "__main__":
    main()
