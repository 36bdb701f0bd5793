"""Fly one Landing-v0 episode with the heuristic controller through the Gymnasium API.

    python examples/quickstart_env.py [--seed N]
"""

import argparse

import gymnasium as gym

import chute_env  # noqa: F401  (registers the environments)
from chute_env.agents import make_controller


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    env = gym.make("chute_env/Landing-v0")
    obs, info = env.reset(seed=args.seed)
    controller = make_controller("heuristic")
    controller.reset(seed=args.seed, infos=[info])
    total, done = 0.0, False
    while not done:
        action, _ = controller.predict(obs)
        obs, reward, terminated, truncated, info = env.step(int(action))
        total += reward
        done = terminated or truncated
    print(f"miss {info['miss_distance_m']:.1f} m, flight {info['flight_time_s']:.0f} s, "
          f"{info['actuations']} actuations, return {total:.2f}, success {info['is_success']}")


if __name__ == "__main__":
    main()
