"""chute-env: a guided round cargo parachute (G-12/A-22 with PMA risers) for simulation and RL."""

__version__ = "0.1.0"

from chute_env.envs import register_envs  # noqa: E402

register_envs()
