"""Gymnasium environments of chute-env, registered on ``import chute_env``.

| id | scenario (configs/scenarios/) | what varies |
|---|---|---|
| ``chute_env/LandingCalm-v0`` | ``landing_calm`` | no wind; release, payload, air, drop zone |
| ``chute_env/Landing-v0`` | ``landing`` | + sheared veering wind, light turbulence, forecast error |
| ``chute_env/LandingGusty-v0`` | ``landing_gusty`` | + moderate turbulence, larger forecast error, thermals |
| ``chute_env/Aircraft-v0`` | ``aircraft`` | Landing-v0 released from the aircraft ramp; starts at full open |
"""

from __future__ import annotations

import gymnasium as gym

LEVELS = {
    "chute_env/LandingCalm-v0": "landing_calm",
    "chute_env/Landing-v0": "landing",
    "chute_env/LandingGusty-v0": "landing_gusty",
    "chute_env/Aircraft-v0": "aircraft",
}


def register_envs() -> None:
    """Register every level once (idempotent: a second call changes nothing)."""
    for env_id, scenario in LEVELS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="chute_env.envs.landing:LandingEnv",
            vector_entry_point="chute_env.envs.vector:LandingVectorEnv",
            kwargs={"scenario": scenario},
        )
