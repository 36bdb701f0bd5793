"""Replay measured drops through the model: many (drop, parameter set) pairs in one batched simulation.

A replay starts at the first grid time of the flight from the smoothed measured state (full inflation: position,
velocity, attitude and body rates of the log), flies in the dropsonde wind without turbulence, and is driven by the
recorded commands; the PMA pressures follow the model from the commands, so riser lag and asymmetry show up against
the riser telemetry. Parameters reach the model as effects (:mod:`chute_env.effects`); the base factors of
Eqs. 25-26 travel as the internal effect :class:`AeroFactors`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from chute_env import dynamics as dyn
from chute_env.effects import Effect, Param
from chute_env.frames import euler_to_quat, quat_to_euler, r_ub_batch
from chute_env.kernel import StateVector
from chute_env.mass_properties import compute_mass_properties
from chute_env.simulator import DropSetup, SimulationError, Simulator
from chute_env.sysid.flight import GRID_DT, Flight


class AeroFactors(Effect):
    """The identification factors of Eqs. 25-26 (Table 4): k_CD0, k_CDalpha, k_Cm."""

    name = "aero_factors"
    description = "Table-4 factors of Eqs. 25-26"
    params = {"k_cd0": Param(1.2, (0.6, 2.0), "-"), "k_cda": Param(1.25, (0.0, 3.0), "-"),
              "k_cm": Param(0.6, (0.0, 3.0), "-")}

    def modify_params(self, sp, v):
        sp.k_cd0, sp.k_cda, sp.k_cm = v["k_cd0"], v["k_cda"], v["k_cm"]


AERO = AeroFactors()


@dataclass
class ReplayOutput:
    """Model outputs on the flight's grid (time index first): container position/velocity (ENU), Euler angles (yaw
    unwrapped), body rates, riser lengths; ``valid`` is False after a replay diverged."""

    pos_u: np.ndarray
    vel_u: np.ndarray
    euler: np.ndarray
    rates_b: np.ndarray
    lbar: np.ndarray
    n_flying: int  # grid samples up to and including the replay's touchdown
    valid: bool = True
    t_touchdown_s: float = math.inf  # the replay's ground contact (interpolated in the step, flight clock); inf: none

    def position_carried_on(self, t: np.ndarray) -> np.ndarray:
        """``pos_u`` on the grid times ``t`` with the replay carried on past its touchdown at its touchdown velocity
        (the state after contact is frozen at the contact). Compared with a drop that is still descending, a
        replay that lands early then pays for it as one that lands late does, and each sample's residual is a
        continuous function of the parameters: a frozen touchdown point makes the sample at which the replay lands
        jump from one grid step to the next as a parameter moves the contact across a grid time."""
        if not math.isfinite(self.t_touchdown_s):
            return self.pos_u
        k0 = self.n_flying - 1
        out = self.pos_u.copy()
        out[k0:] = self.pos_u[k0] + self.vel_u[k0] * (np.asarray(t)[k0:len(out)] - self.t_touchdown_s)[:, None]
        return out

    def flying_weights(self, t: np.ndarray) -> np.ndarray:
        """Per grid time ``t``: 1 while the replay flies, NaN after its touchdown, and at the touchdown sample the
        share of its step flown before the contact (so a sample enters or leaves the channels that end at the
        touchdown with weight 0, not whole)."""
        w = np.where(np.arange(len(t)) < self.n_flying, 1.0, np.nan)
        if math.isfinite(self.t_touchdown_s) and self.n_flying >= 2:
            k0 = self.n_flying - 1
            w[k0] = min(1.0, max(0.0, (self.t_touchdown_s - t[k0 - 1]) / (t[k0] - t[k0 - 1])))
        return w


def initial_setup(flight: Flight, effects) -> DropSetup:
    """The replay's DropSetup: smoothed measured state at the flight's first grid time, sonde wind, no gusts."""
    mp = compute_mass_properties(flight.system)
    z_pl = mp.components[3].z_m
    roll, pitch, yaw = flight.euler[0]  # the log's yaw is unwrapped: many turns deep after a spin
    r = r_ub_batch(euler_to_quat(roll, pitch, yaw)[None])[0]
    omega = np.nan_to_num(flight.rates_b[0])
    pos_o = flight.pos_u[0] - r[:, 2] * z_pl
    vel_o = flight.vel_u[0] - r @ np.cross(omega, [0.0, 0.0, z_pl])
    return DropSetup(
        system=flight.system, wind=flight.sonde, release_u=pos_o,
        z_ground_msl=flight.z_ground_msl, heading_rad=math.remainder(float(yaw), 2.0 * math.pi),
        roll_rad=float(roll), pitch_rad=float(pitch),
        velocity_u=vel_o, omega_b=omega, temperature_offset_k=flight.temperature_offset_k,
        atmosphere=flight.atmosphere, turbulence="none", effects=tuple(effects), t0_s=float(flight.t[0]),
        # A sonde's profile is measured level by level with its own noise: differentiating it along the path
        # (the air-acceleration forces) adds forcing the flight never had, 0.1 m/s and metres on a test campaign,
        # while the true term moves a drop by centimetres to a few metres (docs/model.md). Replays leave it out.
        air_acceleration=False,
    )


def replay(flights: list[Flight], jobs: list[tuple[int, tuple]]) -> list[ReplayOutput]:
    """Replay each job (flight index, ((Effect, values), ...)) in one batch; outputs on each flight's grid."""
    setups = [initial_setup(flights[i], eff) for i, eff in jobs]
    n_steps = max(len(flights[i].t) for i, _ in jobs) - 1
    t_end = max(flights[i].t[0] for i, _ in jobs) + n_steps * GRID_DT + 1.0
    sim = Simulator(physics_dt=0.05, decision_dt=GRID_DT, record=False, max_time_s=t_end)
    sim.reset(setups)
    n = len(jobs)
    x_hist = np.empty((n_steps + 1, n, dyn.NX))
    l_hist = np.empty((n_steps + 1, n, 4))
    x_hist[0], l_hist[0] = sim.X, sim.lbar
    n_flying = np.full(n, n_steps + 1)
    valid = np.ones(n, dtype=bool)
    acts = np.stack([flights[i].action_at(flights[i].t[0] + GRID_DT * (np.arange(n_steps) + 0.5))
                     for i, _ in jobs], axis=1)
    for k in range(n_steps):
        try:
            sim.step(acts[k])
        except SimulationError:
            valid &= sim.status < dyn.NONFINITE
            sim.stop_drops(~valid, x_hist[k])  # freeze the diverged ones, keep the others flying
        x_hist[k + 1], l_hist[k + 1] = sim.X, sim.lbar
        n_flying = np.where((n_flying > k + 1) & sim.done, k + 2, n_flying)
    out = []
    for j, (i, _) in enumerate(jobs):
        m = len(flights[i].t)
        x = x_hist[:m, j]
        pos, vel = sim.payload_position_velocity_u(x, j)
        state = StateVector(x)
        eul = quat_to_euler(state.q_nb)
        eul[:, 2] = np.unwrap(eul[:, 2])
        eul[:, 2] += 2 * math.pi * round((flights[i].euler[0, 2] - eul[0, 2]) / (2 * math.pi))
        landed = valid[j] and sim.status[j] == dyn.LANDED and n_flying[j] <= m  # contact on this flight's grid
        out.append(ReplayOutput(pos, vel, eul, state.omega_b.copy(), l_hist[:m, j].copy(),
                                min(m, int(n_flying[j])), bool(valid[j]), float(sim.t[j]) if landed else math.inf))
    return out
