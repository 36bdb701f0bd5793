"""Gymnasium environments of chute-env, registered on ``import chute_env``.

| id | scenario (configs/scenarios/) | what varies |
|---|---|---|
| ``chute_env/LandingCalm-v0`` | ``landing_calm`` | no wind; release, payload, air, drop zone |
| ``chute_env/Landing-v0`` | ``landing`` | + sheared veering wind, light turbulence, forecast error |
| ``chute_env/LandingGusty-v0`` | ``landing_gusty`` | + moderate turbulence, larger forecast error, thermals |
| ``chute_env/Aircraft-v0`` | ``aircraft`` | Landing-v0 released from the aircraft ramp; starts at full open |

Version 1 of the three landing levels (``LandingCalm-v1``, ``Landing-v1``, ``LandingGusty-v1``) flies the same
drops and appends the in-flight wind estimate to every observation (``observation.wind_estimate``; fields in
:data:`chute_env.observation.ESTIMATE_FIELDS`). The v0 envs stay as they were.
"""

from __future__ import annotations

import gymnasium as gym

from chute_env.params import deep_merge

LEVELS = {
    "chute_env/LandingCalm-v0": "landing_calm",
    "chute_env/Landing-v0": "landing",
    "chute_env/LandingGusty-v0": "landing_gusty",
    "chute_env/Aircraft-v0": "aircraft",
    "chute_env/LandingCalm-v1": "landing_calm",
    "chute_env/Landing-v1": "landing",
    "chute_env/LandingGusty-v1": "landing_gusty",
}
# Scenario overrides that define an env version beyond its scenario.
VERSION_OVERRIDES = {env_id: {"observation": {"wind_estimate": True}} for env_id in LEVELS if env_id.endswith("-v1")}


def env_overrides(env_id: str, extra: dict | None = None) -> dict:
    """The scenario overrides of a registered env id, with ``extra`` (e.g. a training config's env_kwargs) merged
    over them."""
    return deep_merge(VERSION_OVERRIDES.get(env_id, {}), extra or {})


def register_envs() -> None:
    """Register every level once (idempotent: a second call changes nothing)."""
    for env_id, scenario in LEVELS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="chute_env.envs.landing:LandingEnv",
            vector_entry_point="chute_env.envs.vector:LandingVectorEnv",
            # Its own argument, merged under the user's overrides field by field (gym.make merges kwargs
            # only at the top level: observation={...} would drop the version's wind_estimate).
            kwargs={"scenario": scenario, "version_overrides": VERSION_OVERRIDES.get(env_id, {})},
        )
