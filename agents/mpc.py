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

With ``wind_samples`` = K > 0 it plans against the wind estimator instead (:mod:`chute_env.wind_estimator`, the
Kalman filter matched to the sonde's error model): every sequence is rolled out under K error profiles below the
present altitude drawn from the filter's posterior (the bias and the altitude-correlated error met so far, and
the Gauss-Markov error still to come, at the wind table's 10 m nodes), and scored by its mean miss over them. The
draws are antithetic (the mean profile plus and minus each deviation; an odd K also flies the mean profile itself,
so K = 1 plans with the filter's mean profile alone) and common to all sequences of a drop, so the sequences are
compared on the same winds. Compute grows with K: K rollouts per sequence (25 sequences by default) per drop and
replan. ``wind_measurement_std_mps`` is the filter's sqrt R. Measured on development seeds (docs/guidance.md), neither
the filter's mean profile nor the sampled profiles planned better than the low-passed error, so K = 0 stays the
default. With ``gust_state`` the filter also carries the gust met now (the reset info's ``turbulence_forecast``),
which the rollouts see fade below over its integral scale instead of holding to the ground.

It needs the forecast (wind and temperature), the drop-zone elevation and the rigged payload mass, which a real
system has from its dropsonde and mission plan: :meth:`reset` takes them from the environment's reset ``info``
(``forecast_wind``, ``temperature_offset_k``, ``z_ground_msl``, ``target_m``, ``payload_mass_kg``, and with
``wind_samples`` the sonde's error model ``forecast_error``); the observation alone is not enough to plan to the
ground.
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
from chute_env.simulator import DropSetup, Simulator
from chute_env.wind import WindProfile
from chute_env.wind_estimator import MEASUREMENT_STD_MPS, WindEstimator, gust_arguments, measured_wind_error


def rollout_step(decision_dt: float, holds) -> float:
    """The rollouts' command interval (s): the longest multiple of decision_dt at which every finite hold ends, so
    that a rollout commands exactly what one stepped at decision_dt would (the holds of 5, 10, 20 s: 5 s), with a
    fifth of the Python steps; decision_dt itself when a hold is not a whole number of decisions."""
    counts = [h / decision_dt for h in holds if 0.0 < h < np.inf]
    if not counts or any(abs(c - round(c)) > 1e-9 for c in counts):
        return decision_dt
    return decision_dt * math.gcd(*(int(round(c)) for c in counts))


def _shared_info(infos: list[dict], key: str, needs: str, what: str):
    """The reset infos' ``key`` (``what``, which the argument ``needs`` asks for): every drop of the batch must carry
    it, the same."""
    values = [info.get(key) for info in infos]
    if any(v is None for v in values) or any(v != values[0] for v in values[1:]):
        raise ValueError(f"mpc: {needs} needs {what} ('{key}') in every reset info, the same for the whole batch")
    return values[0]


@register
class MPCControl(Controller):
    name = "mpc"

    arg_ranges = {"replan_s": (0.1, 600.0), "max_rollouts": (1, 10_000), "physics_dt": (0.01, 1.0),
                  "actuation_cost_m": (0.0, 1e4), "decision_dt": (0.01, 60.0), "wind_filter_s": (0.01, 1e4),
                  "drive_margin": (0.0, 10.0), "wind_samples": (0, 64),
                  "wind_measurement_std_mps": (0.01, 100.0)}

    def __init__(self, replan_s: float = 5.0, horizons_s=(5.0, 10.0, 20.0), max_rollouts: int = 40,
                 physics_dt: float = 0.25, actuation_cost_m: float = 2.0, decision_dt: float = 1.0,
                 wind_filter_s: float = 15.0, drive_margin: float = 1.0, wind_samples: int = 0,
                 wind_measurement_std_mps: float = MEASUREMENT_STD_MPS, gust_state: bool = False,
                 system: SystemParams | None = None) -> None:
        if not isinstance(gust_state, bool):
            raise ValueError(f"mpc: gust_state = {gust_state!r}: must be true or false")
        if gust_state and not wind_samples:
            raise ValueError("mpc: gust_state needs wind_samples >= 1 (it is a state of the wind estimator)")
        self.replan_s, self.physics_dt, self.actuation_cost_m = replan_s, physics_dt, actuation_cost_m
        self.gust_state = gust_state
        self.samples, self.measurement_std = int(wind_samples), float(wind_measurement_std_mps)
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
        k = len(self.sequences) * max(1, self.samples)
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
        self._z_ground = np.array([float(i["z_ground_msl"]) for i in self._infos])
        self._estimator = None
        if self.samples:
            model = _shared_info(self._infos, "forecast_error", "wind_samples", "the sonde's error model")
            gust = {}
            if self.gust_state:
                gust = gust_arguments(_shared_info(self._infos, "turbulence_forecast", "gust_state",
                                                   "the turbulence forecast"))
            self._estimator = WindEstimator(**model, measurement_std_mps=self.measurement_std, **gust)
            self._estimator.reset(n)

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
                                o[:, 2] + self._z_ground])
        p_o = p_pl - np.einsum("nij,nj->ni", r, arm_b)
        v_pl_b = np.einsum("nji,nj->ni", r, o[:, 3:6].astype(float))
        v_o_b = v_pl_b - np.cross(omega, arm_b)
        x = np.concatenate([p_o, q, v_o_b, omega], axis=1)
        pressure = pressure_from_relative_length(o[:, OBS_INDEX["l1"]:OBS_INDEX["l4"] + 1])
        return x, pressure

    def _rollout(self, o: np.ndarray, plan: np.ndarray) -> np.ndarray:
        """Index of the best sequence per drop (meaningful where ``plan``; the other drops' rollouts are stopped
        at once, so they cost nothing)."""
        n, k, m = len(o), len(self.sequences), max(1, self.samples)
        sim = self._sim
        x, pressure = self._states_from_obs(o)
        sim.restart_drops(range(sim.n), np.repeat(x, k * m, axis=0), np.repeat(pressure, k * m, axis=0),
                          actions=np.repeat(self._prev_action, k * m))
        sim.stop_drops(np.repeat(~plan, k * m))
        if self.samples:  # (drop, sample, sequence) order: each drop's sequences fly its samples' winds
            nodes_agl = sim.wind_nodes_msl.reshape(n, m * k, -1)[:, 0] - self._z_ground[:, None]
            profiles = self._error_profiles(o[:, OBS_INDEX["h_agl"]], nodes_agl)
            sim.offset_mean_wind(np.repeat(profiles.reshape(n * m, -1, 2), k, axis=0))
        else:
            sim.offset_mean_wind(np.repeat(self._wind_err, k, axis=0))
        acts = np.array([a for a, _ in self.sequences])
        hold = np.array([h for _, h in self.sequences])
        while not sim.done.all() and sim.t.max() < sim.max_time_s:
            t = sim.t.reshape(n, m, k)
            cmd = np.where(t < hold - 1e-9, acts, 0).ravel()
            sim.step(cmd)
        pos, _ = sim.payload_state()
        miss = np.linalg.norm(pos[:, :2].reshape(n, m, k, 2) - self._targets[:, None, None, :], axis=-1).mean(axis=1)
        cost = miss + self.actuation_cost_m * sim.actuations.reshape(n, m, k)[:, 0]
        return np.argmin(cost, axis=1)

    def _error_profiles(self, h_agl: np.ndarray, nodes_agl: np.ndarray) -> np.ndarray:
        """The wind's error at the wind-table nodes (n, samples, nodes, 2) (m/s) drawn from the estimator's
        posterior: per axis its states (the bias, the correlated error, with a gust state the gust) at the present
        altitude h from their joint Gaussian, then each continued down the nodes as the Gauss-Markov process it is
        (s' = a s + sigma sqrt(1 - a^2) w, a = exp(-dh / l)); nodes above h hold the error at h."""
        est, m = self._estimator, self.samples
        n, nodes = nodes_agl.shape
        half, states = m // 2, est.states
        chol = np.linalg.cholesky(est.p + 1e-12 * np.eye(states))  # (n, states, states), shared by the two axes
        dev = np.einsum("nij,nkja->nkia", chol, self.rng.standard_normal((n, half, states, 2)))
        steps = self.rng.standard_normal((n, half, nodes, states, 2))
        x, h_prev = est.x.copy(), h_agl.copy()
        mean = np.repeat(x.sum(axis=1)[:, None], nodes, axis=1)
        devs = np.repeat(dev.sum(axis=2)[:, :, None], nodes, axis=2)
        below_h = nodes_agl < h_agl[:, None]
        top = int(np.flatnonzero(below_h.any(axis=0)).max(initial=-1))  # above every drop the walk changes nothing
        for j in range(top, -1, -1):  # the nodes ascend: walk down from the highest below a drop
            below = below_h[:, j]
            dh = np.where(below, np.maximum(h_prev - nodes_agl[:, j], 0.0), 0.0)
            a = np.exp(-dh[:, None] / est.lengths)  # (n, states)
            x *= a[:, :, None]
            dev = a[:, None, :, None] * dev + (est.sigmas * np.sqrt(1.0 - a * a))[:, None, :, None] * steps[:, :, j]
            h_prev = np.where(below, nodes_agl[:, j], h_prev)
            mean[below, j] = x.sum(axis=1)[below]
            devs[below, :, j] = dev.sum(axis=2)[below]
        draws = [mean[:, None]] if m % 2 else []
        if half:
            draws += [mean[:, None] + devs, mean[:, None] - devs]
        return np.concatenate(draws, axis=1)

    def act_batch(self, obs, active: np.ndarray | None = None, previous: np.ndarray | None = None):
        """Actions (N,) for observation rows (N, N_OBS). ``active`` (N,) bool, default all: the drops this planner
        commands; the others only update its wind estimate (their rows of the result are neutral) and replan as
        soon as they become active. ``previous`` (N,): the commands the drops actually held since the last call,
        when another controller gave them (the rollouts start from them and count a change as an actuation)."""
        o = np.asarray(obs, dtype=float)
        n = len(o)
        active = np.ones(n, dtype=bool) if active is None else np.asarray(active, dtype=bool)
        if self._sim is None:
            self._build(n)
            self._prev_action = np.zeros(n, dtype=np.int64)
            self._plan = np.zeros(n, dtype=np.int64)
            self._since = np.full(n, np.inf)  # seconds since each drop's last replan
        if self._estimator is not None:
            self._estimator.update(o)
        else:
            self._wind_err += self.alpha * (measured_wind_error(o) - self._wind_err)
        if previous is not None:
            self._prev_action = np.asarray(previous, dtype=np.int64).reshape(n)
        self._since = np.where(active, self._since, np.inf)  # an inactive drop replans when it becomes active
        replan = active & (self._since >= self.replan_s - 1e-9)
        if replan.any():
            self._plan = np.where(replan, self._rollout(o, replan), self._plan)
            self._since = np.where(replan, 0.0, self._since)
        acts = np.array([self.sequences[i][0] for i in self._plan])
        hold = np.array([self.sequences[i][1] for i in self._plan])
        out = np.where(active & (self._since < hold - 1e-9), acts, 0).astype(np.int64)
        self._since = self._since + self.decision_dt
        self._prev_action = out
        return out


@register
class GustMPCControl(MPCControl):
    """The MPC planning with the wind estimator's mean profile and its gust state (``wind_samples=1,
    gust_state=True``), sqrt R = 3 m/s: the GPS-minus-drive measurement's own error (1.3 m/s RMS per sample in
    LandingGusty-v0, correlated 0.6-0.7 from one decision to the next, so worth a white noise of about 5 times its
    variance: (1 + rho) / (1 - rho)), since the gust is a state now and no longer part of the noise. Chosen on
    development seeds 50000-50119 (docs/guidance.md); any other MPC argument may be given."""

    name = "mpc_gust"

    def __init__(self, wind_samples: int = 1, gust_state: bool = True, wind_measurement_std_mps: float = 3.0,
                 **kwargs) -> None:
        super().__init__(wind_samples=wind_samples, gust_state=gust_state,
                         wind_measurement_std_mps=wind_measurement_std_mps, **kwargs)
