"""The tilt that turbulence alone gives the declared system: the floor of the identification's tilt channel.

A replay flies without gusts, so it cannot swing as the measured canopy does: its tilt envelope (the 10-s RMS of
the tilt angle, :func:`chute_env.sysid.residuals.tilt_envelope`) falls short of the measured one by the gust-driven
swing. Any candidate that makes the replay tilt more then explains that shortfall, true or not: at the full
MIL-spec light level the effect-free campaign of seed 7413 was credited a pendulum instability of trim 12.4 deg on
the tilt channel alone (held-out tilt cost -52 %; measured envelope of its uncontrolled drops 2.8-3.0 deg, their
gustless replays 1.1 deg). Turbulence and the model's own swing are independent, so their mean squares add: the
model's envelope is sqrt(replay^2 + g(z)^2), with g(z) the RMS envelope of the declared system's uncontrolled
descent in the scenario's turbulence model (MIL-F-8785C light Dryden gusts crossed along the canopy's path,
:mod:`chute_env.turbulence`) at the campaign's intensity, simulated here: ``SWING_DROPS`` drops from the flight's
release state, the mean square taken over them at each height above ground. The intensity is the one the
filter-error method's noise fit finds on the vertical axis (:func:`chute_env.sysid.filter_error.fit_noise`): the
vertical gusts are what the descent rate measures, and the MIL-spec model ties the horizontal gusts that swing the
canopy to them. The pipeline floors the uncontrolled drops only (:func:`chute_env.sysid.pipeline.set_tilt_floor`
says why). An approximation, stated: the quadrature sum holds for small angles, where the swing is linear in the
gusts; a canopy whose own dynamics differ (a pendulum instability) swings differently in the same air, which the
replay of that candidate carries, not the floor.
"""

from __future__ import annotations

import numpy as np

from chute_env.frames import quat_to_euler
from chute_env.kernel import StateVector
from chute_env.simulator import DropSetup, Simulator
from chute_env.sysid.flight import GRID_DT, Flight
from chute_env.sysid.residuals import tilt_envelope

SWING_DROPS = 8
SWING_SEED = 20_240_613  # fixed: the same campaign gives the same floor
LEVEL_STEP_M = 10.0


def gust_swing(flight: Flight, intensity: float, drops: int = SWING_DROPS) -> tuple[np.ndarray, np.ndarray]:
    """(h, g): heights above ground (m, increasing) and the RMS tilt envelope (rad) there of ``drops`` uncontrolled
    descents of ``flight``'s declared system from its first measured position, in its sonde wind and light Dryden
    turbulence scaled by ``intensity`` (0 gives zero swing)."""
    h_top = float(flight.pos_u[0, 2] - flight.z_ground_msl)
    h = np.arange(0.0, h_top + LEVEL_STEP_M, LEVEL_STEP_M)
    if intensity <= 0.0:
        return h, np.zeros_like(h)
    rngs = np.random.default_rng(SWING_SEED).spawn(drops)
    setups = [DropSetup(system=flight.system, wind=flight.sonde, release_u=flight.pos_u[0],
                        z_ground_msl=flight.z_ground_msl, heading_rad=0.0,
                        temperature_offset_k=flight.temperature_offset_k, atmosphere=flight.atmosphere,
                        turbulence="light", turbulence_scale=float(min(intensity, 5.0)), rng=rng, t0_s=0.0)
              for rng in rngs]
    t_end = 3.0 * float(flight.t[-1] - flight.t[0]) + 60.0  # a drop slowed by an updraft the model lacks
    sim = Simulator(physics_dt=0.05, decision_dt=GRID_DT, record=False, max_time_s=t_end)
    sim.reset(setups)
    states, flying = [sim.X.copy()], [np.ones(drops, dtype=bool)]
    while not sim.done.all() and sim.t.max() < t_end - 1e-9:
        flying.append(~sim.done)
        sim.step(np.zeros(drops, dtype=np.int64))
        states.append(sim.X.copy())
    x, live = np.stack(states, axis=1), np.stack(flying, axis=1)  # (drops, steps, NX), (drops, steps)
    ms = np.zeros_like(h)
    for i in range(drops):
        xi = x[i, live[i]]
        env = tilt_envelope(quat_to_euler(StateVector(xi).q_nb))
        z = sim.payload_position_velocity_u(xi, i)[0][:, 2] - flight.z_ground_msl
        order = np.argsort(z)
        ms += np.interp(h, z[order], env[order] ** 2)
    return h, np.sqrt(ms / drops)
