"""Shared set-ups for the tests."""

import numpy as np

from chute_env import dynamics as dyn
from chute_env.simulator import DropSetup, Simulator, pack_environment
from chute_env.wind import WindProfile


def calm_setup(system, **kw) -> DropSetup:
    args = dict(system=system, wind=WindProfile.uniform(0.0, 0.0), release_u=np.array([0.0, 0.0, 1650.0]),
                z_ground_msl=150.0)
    args.update(kw)
    return DropSetup(**args)


def fly(setups, actions=0, until=None, physics_dt=0.05, decision_dt=1.0, record=True) -> Simulator:
    """Fly setups with a constant action (or a function of time) until landing or ``until`` seconds."""
    sim = Simulator(physics_dt=physics_dt, decision_dt=decision_dt, record=record)
    sim.reset(setups)
    while not sim.done.all() and (until is None or sim.t.max() < until - 1e-9):
        a = actions(sim.t[0]) if callable(actions) else actions
        sim.step(np.full(sim.n, a))
    return sim


def kernel_inputs(setup):
    sp = dyn.pack_system(setup.system, gravity=setup.gravity, aerodynamics=setup.aerodynamics,
                         air_acceleration=setup.air_acceleration)
    env, wtab = pack_environment(setup)
    return sp, env, wtab
