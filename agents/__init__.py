"""Controllers (installed as ``chute_env.agents``): each acts on observations only.

Importing the package registers the built-in controllers (their modules register themselves with
:func:`chute_env.agents.base.register`); :func:`make_controller` builds one by name.
"""

from chute_env.agents import handover, heuristic, mpc, rllib_policy, sb3_policy, simple  # noqa: F401  (register the built-ins)
from chute_env.agents.base import CONTROLLERS, Controller, make_controller

__all__ = ["Controller", "make_controller", "CONTROLLERS"]
