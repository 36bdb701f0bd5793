"""Controllers (installed as ``chute_env.agents``): each acts on observations only."""

from chute_env.agents.base import CONTROLLERS, Controller, make_controller

__all__ = ["Controller", "make_controller", "CONTROLLERS"]
