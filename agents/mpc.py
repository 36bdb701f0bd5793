"""A receding-horizon planner on the batched simulator (the same compiled dynamics as the environment).

Every ``replan_s`` seconds it rebuilds the simulator state of each drop from its observation (GPS/IMU-like state,
riser lengths) and rolls out candidate command sequences to the ground under the FORECAST wind, with the nominal
system and no turbulence: "hold action a for H seconds, then neutral", for every a and every H in
``horizons_s`` (H = inf holds to the ground). The sequence with the smallest predicted miss (plus
``actuation_cost_m`` per command change) is followed until the next replan. Compute per decision is bounded by
``max_rollouts`` sequences per drop and by the coarser internal step ``physics_dt`` (RK4 at 0.25 s); the rollouts
take a command only where a hold can end (every 5 s for the default holds, :func:`rollout_step`), which plans
exactly as stepping them every decision would with a fifth of the Python steps.
Like the heuristic it corrects the forecast in flight: the measured wind error at the present altitude, low-pass
filtered, is added to the whole forecast profile of the rollouts.

Short holds only (5, 10, 20 s, then neutral) by default: plans that hold a command for most of the descent hit
the target exactly in the forecast and leave nothing for the gusts it does not know; short corrections, replanned
every 5 s, keep the predicted landing point on the target all the way down. On development seeds 50000+ this took
the CEP50 from 79.7 m (holds of 5, 15, 40 s and to the ground, 75 % drive margin) to 44.3 m.

It needs the forecast (wind and temperature), the drop-zone elevation and the rigged payload mass, which a real
system has from its dropsonde and mission plan: :meth:`reset` takes them from the environment's reset ``info``
(``forecast_wind``, ``temperature_offset_k``, ``z_ground_msl``, ``target_m``, ``payload_mass_kg``); the
observation alone is not enough to plan to the ground.
"""

from __future__ import annotations

import math

import numpy as np

from chute_env.actuators import pressure_from_relative_length
from chute_env.agents.base import Controller, register
from chute_env.frames import euler_to_quat, r_ub_batch
from chute_env.mass_properties import compute_mass_properties
from chute_env.observation import OBS_INDEX
from chute_env.params import SystemParams
from chute_env.simulator import DropSetup, Simulator, payload_state_u
from chute_env.wind import WindProfile
from chute_env.wind_estimator import measured_wind_error


def rollout_step(decision_dt: float, holds) -> float:
    """The rollouts' command interval (s): the longest multiple of decision_dt at which every finite hold ends, so
    that a rollout commands exactly what one stepped at decision_dt would (the holds of 5, 10, 20 s: 5 s), with a
    fifth of the Python steps; decision_dt itself when a hold is not a whole number of decisions."""
    counts = [h / decision_dt for h in holds if 0.0 < h < np.inf]
    if not counts or any(abs(c - round(c)) > 1e-9 for c in counts):
        return decision_dt
    return decision_dt * math.gcd(*(int(round(c)) for c in counts))


@register
class MPCControl(Controller):
    name = "mpc"

    arg_ranges = {"replan_s": (0.1, 600.0), "max_rollouts": (1, 10_000), "physics_dt": (0.01, 1.0),
                  "actuation_cost_m": (0.0, 1e4), "decision_dt": (0.01, 60.0), "wind_filter_s": (0.01, 1e4),
                  "drive_margin": (0.0, 10.0)}

    def __init__(self, replan_s: float = 5.0, horizons_s=(5.0, 10.0, 20.0), max_rollouts: int = 40,
                 physics_dt: float = 0.25, actuation_cost_m: float = 2.0, decision_dt: float = 1.0,
                 wind_filter_s: float = 15.0, drive_margin: float = 1.0, system: SystemParams | None = None) -> None:
        self.replan_s, self.physics_dt, self.actuation_cost_m = replan_s, physics_dt, actuation_cost_m
        self.decision_dt = decision_dt
        self.alpha = min(1.0, decision_dt / wind_filter_s)
        base = system or SystemParams.default()
        # drive_margin < 1 plans with less drive than the canopy has (a reserve); 1 = the nominal model.
        self.system = base.merged({"control": {"drive_ratio": drive_margin * base.control.drive_ratio}})
        seqs = [(0, 0.0)] + [(a, h) for h in horizons_s for a in range(1, 9)]
        self.sequences = seqs[:max(1, int(max_rollouts))]
        self.z4 = compute_mass_properties(self.system).components[3].z_m
        self.rollout_dt = rollout_step(decision_dt, [h for _, h in self.sequences])

    def reset(self, seed=None, infos=None):
        super().reset(seed)
        self._infos = None if infos is None else list(infos)
        self._sim = None

    def _build(self, n: int) -> None:
        if self._infos is None or len(self._infos) != n:
            raise ValueError("mpc: reset(infos=...) needs the environment's reset info of every drop "
                             "(forecast_wind, z_ground_msl, target_m)")
        k = len(self.sequences)
        setups = []
        systems: dict = {}
        for info in self._infos:
            fw = info["forecast_wind"]
            wind = WindProfile(np.asarray(fw["z_msl"]), np.asarray(fw["w_xy"]))
            z0 = float(info["z_ground_msl"])
            mass = float(info.get("payload_mass_kg", self.system.masses.payload_kg))
            if mass not in systems:
                systems[mass] = self.system.with_payload(mass_kg=mass)
            s = DropSetup(system=systems[mass], wind=wind, release_u=np.array([0.0, 0.0, z0 + 5000.0]),
                          z_ground_msl=z0, temperature_offset_k=float(info.get("temperature_offset_k", 0.0)))
            setups += [s] * k
        self._sim = Simulator(physics_dt=self.physics_dt, decision_dt=self.rollout_dt, record=False, max_time_s=3000.0)
        self._sim.reset(setups)
        self._wind_err = np.zeros((n, 2))
        self._targets = np.array([np.asarray(i["target_m"], dtype=float) for i in self._infos])

    def _states_from_obs(self, o: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Body-origin states x (N, 13) and riser pressures (N, 4) consistent with the observations."""
        n = len(o)
        yaw = np.arctan2(o[:, OBS_INDEX["sin_yaw"]], o[:, OBS_INDEX["cos_yaw"]])
        q = np.array([euler_to_quat(o[i, OBS_INDEX["roll"]], o[i, OBS_INDEX["pitch"]], yaw[i]) for i in range(n)])
        r = r_ub_batch(q)
        omega = o[:, 10:13].astype(float)
        arm_b = np.zeros((n, 3))
        arm_b[:, 2] = self.z4
        p_pl = np.column_stack([o[:, 0] + self._targets[:, 0], o[:, 1] + self._targets[:, 1],
                                o[:, 2] + np.array([float(i["z_ground_msl"]) for i in self._infos])])
        p_o = p_pl - np.einsum("nij,nj->ni", r, arm_b)
        v_pl_b = np.einsum("nji,nj->ni", r, o[:, 3:6].astype(float))
        v_o_b = v_pl_b - np.cross(omega, arm_b)
        x = np.concatenate([p_o, q, v_o_b, omega], axis=1)
        pressure = pressure_from_relative_length(o[:, OBS_INDEX["l1"]:OBS_INDEX["l4"] + 1])
        return x, pressure

    def _rollout(self, o: np.ndarray) -> np.ndarray:
        """Index of the best sequence per drop."""
        n, k = len(o), len(self.sequences)
        sim = self._sim
        x, pressure = self._states_from_obs(o)
        sim.restart_drops(range(sim.n), np.repeat(x, k, axis=0), np.repeat(pressure, k, axis=0),
                          actions=np.repeat(self._prev_action, k))
        sim.offset_mean_wind(np.repeat(self._wind_err, k, axis=0))
        acts = np.array([a for a, _ in self.sequences])
        hold = np.array([h for _, h in self.sequences])
        while not sim.done.all() and sim.t.max() < sim.max_time_s:
            t = sim.t.reshape(n, k)
            cmd = np.where(t < hold[None, :] - 1e-9, acts[None, :], 0).ravel()
            sim.step(cmd)
        pos, _ = payload_state_u(sim.X, sim.z_payload)
        miss = np.linalg.norm(pos[:, :2].reshape(n, k, 2) - self._targets[:, None, :], axis=-1)
        cost = miss + self.actuation_cost_m * sim.actuations.reshape(n, k)
        return np.argmin(cost, axis=1)

    def act_batch(self, obs):
        o = np.asarray(obs, dtype=float)
        n = len(o)
        if self._sim is None:
            self._build(n)
            self._prev_action = np.zeros(n, dtype=np.int64)
            self._plan = np.zeros(n, dtype=np.int64)
            self._since = np.full(n, np.inf)  # seconds since each drop's last replan
        self._wind_err += self.alpha * (measured_wind_error(o) - self._wind_err)
        replan = self._since >= self.replan_s - 1e-9
        if replan.any():
            self._plan = np.where(replan, self._rollout(o), self._plan)
            self._since = np.where(replan, 0.0, self._since)
        acts = np.array([self.sequences[i][0] for i in self._plan])
        hold = np.array([self.sequences[i][1] for i in self._plan])
        out = np.where(self._since < hold - 1e-9, acts, 0).astype(np.int64)
        self._since = self._since + self.decision_dt
        self._prev_action = out
        return out
