"""Batched drop simulation: decision intervals over fixed-step RK4 substeps of the compiled dynamics.

A :class:`Simulator` holds N drops (N = 1 for a single run) in flat arrays and advances all of them with one
call of :func:`chute_env.dynamics.advance_batch` per decision interval. Each drop has its own system, wind,
atmosphere, turbulence generator and riser commands; the same seed gives the same drop whether it runs alone
or inside a batch (tested).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from chute_env import dynamics as dyn
from chute_env.actuators import ACTION_PRESSURE, check_actions, relative_length
from chute_env.atmosphere import ATMOSPHERE_MODELS, H_MAX, H_MIN, air_density
from chute_env.frames import euler_to_quat, quat_to_euler, r_ub_batch
from chute_env.kernel import STATE_SLICES, EnvVector, SystemVector
from chute_env.mass_properties import compute_mass_properties
from chute_env.params import SystemParams
from chute_env.turbulence import N_TURB_NOISE, N_TURB_STATE, SEVERITY, TURBULENCE_MODELS, stationary_state
from chute_env.wind import WindProfile

PARALLEL_MIN_DROPS = 64
_P, _Q, _V, _OMEGA, _SWING = (STATE_SLICES[f] for f in ("p_u", "q_nb", "v_b", "omega_b", "swing"))


class SimulationError(RuntimeError):
    """The integration produced a non-finite or diverging state; the message names the drop, step and state."""


@dataclass
class DropSetup:
    """Everything that defines one drop from full inflation (SI, ENU {u}).

    release_u: position of the body origin O at release (m, x east, y north from the target, z MSL).
    velocity_u: initial inertial velocity of O (m/s); None = the wind at release plus the steady descent rate.
    """

    system: SystemParams
    wind: WindProfile
    release_u: np.ndarray
    z_ground_msl: float = 0.0
    heading_rad: float = 0.0
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    velocity_u: np.ndarray | None = None
    omega_b: np.ndarray | None = None
    temperature_offset_k: float = 0.0
    atmosphere: str = "isa"
    turbulence: str = "none"
    turbulence_scale: float = 1.0  # factor on the Dryden intensities of the severity
    turbulence_model: str = "path"  # chute_env.turbulence: "path" or "aircraft"
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    thermals: np.ndarray | None = None  # (K, 4): x_c (m E), y_c (m N), radius (m), w_peak (m/s, up > 0)
    effects: tuple = ()  # ((Effect, values), ...) from chute_env.effects; applied when the drop starts
    t0_s: float = 0.0  # clock at the start (s): a replay of a log segment keeps the log's time
    gravity: bool = True
    aerodynamics: bool = True
    air_acceleration: bool = True

    def __post_init__(self) -> None:
        if self.atmosphere not in ATMOSPHERE_MODELS:
            raise ValueError(f"atmosphere {self.atmosphere!r}: allowed {sorted(ATMOSPHERE_MODELS)}")
        for name, lo, hi in (("temperature_offset_k", -100.0, 100.0), ("z_ground_msl", H_MIN, H_MAX),
                             ("heading_rad", -4 * math.pi, 4 * math.pi), ("roll_rad", -math.pi / 2, math.pi / 2),
                             ("pitch_rad", -math.pi / 2, math.pi / 2), ("t0_s", 0.0, 1e5)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float, np.floating, np.integer)) and lo <= v <= hi):  # NaN fails too
                raise ValueError(f"DropSetup.{name} = {v!r}: allowed [{lo:g}, {hi:g}]")
        if self.turbulence not in SEVERITY:
            raise ValueError(f"turbulence {self.turbulence!r}: allowed {sorted(SEVERITY)}")
        if self.turbulence_model not in TURBULENCE_MODELS:
            raise ValueError(f"turbulence_model {self.turbulence_model!r}: allowed {sorted(TURBULENCE_MODELS)}")
        if not 0.0 <= self.turbulence_scale <= 5.0:
            raise ValueError(f"turbulence_scale {self.turbulence_scale}: allowed [0, 5]")
        self.release_u = np.asarray(self.release_u, dtype=float)
        if self.release_u.shape != (3,) or not np.all(np.isfinite(self.release_u)):
            raise ValueError(f"release_u {self.release_u!r}: need three finite coordinates (m)")
        if self.thermals is not None:
            th = np.asarray(self.thermals, dtype=float).reshape(-1, 4)
            if not np.all(np.isfinite(th)) or np.any(th[:, 2] <= 0):
                raise ValueError(f"thermals {th.tolist()}: rows [x, y, radius > 0, w_peak], all finite")
            self.thermals = th
        for name in ("velocity_u", "omega_b"):
            v = getattr(self, name)
            if v is not None and (np.shape(v) != (3,) or not np.all(np.isfinite(v))):
                raise ValueError(f"{name} {v!r}: need three finite components")
        if not H_MIN <= self.release_u[2] <= H_MAX:
            raise ValueError(f"DropSetup.release_u altitude {self.release_u[2]:g} m MSL: outside the atmosphere "
                             f"model's range [{H_MIN:g}, {H_MAX:g}] m")
        if self.release_u[2] <= self.z_ground_msl:
            raise ValueError(
                f"release altitude {self.release_u[2]} m MSL is not above the ground {self.z_ground_msl} m MSL")


def steady_descent_rate(system: SystemParams, rho: float) -> float:
    """Vertical speed (m/s) where drag C_D(0) q S0 equals the weight: sqrt(2 m g / (rho C_D(0) S0))."""
    mp = compute_mass_properties(system)
    return dyn.steady_descent_speed(mp.mass_kg, dyn.G_EARTH, rho, system.aero.k_cd0 * system.aero.cd0_bar,
                                    mp.reference_area_m2)


def initial_state(setup: DropSetup) -> np.ndarray:
    """The state x (NX) at release for a setup, the container's swing at rest."""
    q = euler_to_quat(setup.roll_rad, setup.pitch_rad, setup.heading_rad)
    r_ub = r_ub_batch(q[None])[0]
    if setup.velocity_u is None:
        rho = air_density(setup.release_u[2], setup.temperature_offset_k, ATMOSPHERE_MODELS[setup.atmosphere])
        v_u = setup.wind(setup.release_u[2]) + np.array([0.0, 0.0, -steady_descent_rate(setup.system, rho)])
    else:
        v_u = np.asarray(setup.velocity_u, dtype=float)
    omega = np.zeros(3) if setup.omega_b is None else np.asarray(setup.omega_b, dtype=float)
    return dyn.full_state(np.concatenate([setup.release_u, q, r_ub.T @ v_u, omega]))


def payload_state_u(x: np.ndarray, z_payload: np.ndarray, hinge_z: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Container centroid position (m) and velocity (m/s), ENU, for states x (M, NX) and centroid z_b (M,) at
    rest; ``hinge_z`` (M,): the swing hinge's z_b, where the container swings (dynamics.swing_solve), else rigid."""
    omega = x[:, _OMEGA]  # per-step hot path: the layout's slices, not a view object
    r = r_ub_batch(x[:, _Q])
    swing = x[:, _SWING]
    if hinge_z is None or not swing.any():
        pos = x[:, _P] + r[:, :, 2] * z_payload[:, None]
        vel_b = x[:, _V].copy()
        vel_b[:, 0] += omega[:, 1] * z_payload  # omega x [0, 0, z] = [q z, -p z, 0]
        vel_b[:, 1] -= omega[:, 0] * z_payload
        return pos, np.einsum("nij,nj->ni", r, vel_b)
    th1, th2, w1, w2 = swing.T
    ln = z_payload - hinge_z
    s1, c1, s2, c2 = np.sin(th1), np.cos(th1), np.sin(th2), np.cos(th2)
    arm = np.column_stack([ln * s2, -ln * c2 * s1, hinge_z + ln * c2 * c1])
    rel = np.column_stack([ln * c2 * w2, -ln * (c2 * c1 * w1 - s2 * s1 * w2), -ln * (c2 * s1 * w1 + s2 * c1 * w2)])
    vel_b = x[:, _V] + np.cross(omega, arm) + rel
    return x[:, _P] + np.einsum("nij,nj->ni", r, arm), np.einsum("nij,nj->ni", r, vel_b)


def container_attitude(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The container's attitude q_np (M, 4) and body rates (M, 3, rad/s, in its own axes) for states x (M, NX):
    {b}'s, turned by the swing R_x(th1) R_y(th2) and its rate E th_dot (dynamics.swing_solve); {b}'s when rigid."""
    swing = x[:, _SWING]
    if not swing.any():
        return x[:, _Q], x[:, _OMEGA]
    r_bp = Rotation.from_euler("XY", swing[:, :2])
    q = (Rotation.from_quat(x[:, _Q][:, [1, 2, 3, 0]]) * r_bp).as_quat()[:, [3, 0, 1, 2]]
    th1, w1, w2 = swing[:, 0], swing[:, 2], swing[:, 3]
    rel = np.column_stack([w1, np.cos(th1) * w2, np.sin(th1) * w2])
    return q, r_bp.inv().apply(x[:, _OMEGA] + rel)


def _wind_span(setup: DropSetup) -> tuple[float, float]:
    return setup.z_ground_msl - 100.0, setup.release_u[2] + 1000.0


def wind_table_size(setup: DropSetup, spacing: float = 10.0) -> int:
    """Nodes needed to tabulate the setup's wind every ``spacing`` m (or closer) over its altitude span."""
    lo, hi = _wind_span(setup)
    return int(math.ceil((hi - lo) / spacing)) + 1


def pack_environment(setup: DropSetup, nw: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's environment vector (NE,) and uniform wind table (nw, 2) of a setup.

    The table's nodes depend on the setup alone (padded with its last value up to nw), so a drop sees the same
    wind whatever batch it flies in.
    """
    own = wind_table_size(setup)
    nw = own if nw is None else nw
    lo, hi = _wind_span(setup)
    z0, dz, table = setup.wind.grid(lo, hi, own)
    if nw > own:
        table = np.concatenate([table, np.repeat(table[-1:], nw - own, axis=0)])
    env = dyn.pack_env(z_ground_msl=setup.z_ground_msl, temperature_offset_k=setup.temperature_offset_k,
                       atmosphere=ATMOSPHERE_MODELS[setup.atmosphere], turbulence_severity=SEVERITY[setup.turbulence],
                       wind_z0_m=z0, wind_dz_m=dz, turbulence_scale=setup.turbulence_scale,
                       turbulence_model=TURBULENCE_MODELS[setup.turbulence_model])
    return env, table


class Simulator:
    """N drops advanced together; decision interval ``decision_dt`` (s) over RK4 substeps of ``physics_dt``.

    Args:
        physics_dt: RK4 step (s), default 0.05.
        decision_dt: interval between riser commands (s), default 1.0; a whole multiple of physics_dt.
        record: keep every substep's state for logs (off for training and benchmarks).
        max_time_s: a drop still flying after this time is reported as truncated.
    """

    def __init__(self, *, physics_dt: float = 0.05, decision_dt: float = 1.0, record: bool = True,
                 max_time_s: float = 1200.0) -> None:
        if not (0 < physics_dt <= 1.0 and 0 < decision_dt <= 60.0):  # NaN fails too
            raise ValueError(f"physics_dt={physics_dt}, decision_dt={decision_dt}: need (0, 1] s and (0, 60] s")
        if not 0 < max_time_s <= 1e5:
            raise ValueError(f"max_time_s={max_time_s}: need (0, 1e5] s")
        nsub = decision_dt / physics_dt
        if abs(nsub - round(nsub)) > 1e-9 or round(nsub) < 1:
            raise ValueError(f"decision_dt={decision_dt} s must be a whole multiple of physics_dt={physics_dt} s")
        self.physics_dt, self.decision_dt, self.nsub = physics_dt, decision_dt, int(round(nsub))
        self.record, self.max_time_s = record, max_time_s
        self.n = 0

    # -- set-up ------------------------------------------------------------------------------------------
    def reset(self, setups: Sequence[DropSetup]) -> None:
        """Start one drop per setup (full inflation at release)."""
        setups = list(setups)
        if not setups:
            raise ValueError("reset: need at least one DropSetup")
        n = self.n = len(setups)
        self.setups = list(setups)
        self._packed: dict = {}
        self.SP = np.empty((n, dyn.NP))
        self.ENV = np.empty((n, dyn.NE))
        self.WTAB = np.empty((n, max(wind_table_size(s) for s in setups), 2))
        self._wtab_base = np.empty_like(self.WTAB)  # the setups' own tables, before offset_mean_wind
        self.THERM = np.zeros((n, max([1] + [len(s.thermals) for s in setups if s.thermals is not None]), 4))
        self.X = np.empty((n, dyn.NX))
        self.z_payload = np.empty(n)
        self.TURB = np.zeros((n, N_TURB_STATE))
        self.P = np.ones((n, 4))  # all risers pressurized at release
        self.target = np.ones((n, 4))
        self.status = np.zeros(n, dtype=np.int64)
        self.t = np.zeros(n)
        self.actions = np.zeros(n, dtype=np.int64)
        self.actuations = np.zeros(n, dtype=np.int64)
        self._turbulent = np.zeros(n, dtype=bool)
        self._rec = np.zeros((n, self.nsub if self.record else 0, dyn.NREC))
        self._nrec = np.zeros(n, dtype=np.int64)
        self._noise = np.zeros((n, self.nsub, N_TURB_NOISE))
        self.history: list[list[np.ndarray]] = [[] for _ in range(n)]
        self.reset_drops(range(n), setups)

    def reset_drops(self, indices, setups: Sequence[DropSetup]) -> None:
        """Restart the drops at ``indices`` with new setups (the others keep flying)."""
        for i, s in zip(indices, setups, strict=True):
            for effect, values in s.effects:
                s = effect.modify_setup(s, values)
            key = (s.system, s.gravity, s.aerodynamics, s.air_acceleration)
            if key not in self._packed:
                self._packed[key] = (dyn.pack_system(s.system, gravity=s.gravity, aerodynamics=s.aerodynamics,
                                                     air_acceleration=s.air_acceleration),
                                     compute_mass_properties(s.system).components[3].z_m)
            self.SP[i], self.z_payload[i] = self._packed[key]
            for effect, values in s.effects:
                effect.modify_params(SystemVector(self.SP[i]), values)
            self._check_swing_step(i)
            need = wind_table_size(s)
            if need > self.WTAB.shape[1]:
                self.WTAB = np.concatenate([self.WTAB, np.zeros((self.n, need - self.WTAB.shape[1], 2))], axis=1)
                self._wtab_base = np.concatenate([self._wtab_base, np.zeros((self.n, need - self._wtab_base.shape[1],
                                                                             2))], axis=1)
            k = 0 if s.thermals is None else len(s.thermals)
            if k > self.THERM.shape[1]:
                self.THERM = np.concatenate([self.THERM, np.zeros((self.n, k - self.THERM.shape[1], 4))], axis=1)
            self.ENV[i], self.WTAB[i] = pack_environment(s, self.WTAB.shape[1])
            self._wtab_base[i] = self.WTAB[i]
            self.THERM[i] = 0.0
            if k:
                self.THERM[i, :k] = s.thermals
            self.setups[i] = s
            self.X[i] = initial_state(s)
            self._turbulent[i] = SEVERITY[s.turbulence] >= 0
            self.TURB[i] = stationary_state(s.rng) if self._turbulent[i] else 0.0
            self.P[i] = self.target[i] = 1.0
            self.status[i], self.t[i], self.actions[i], self.actuations[i] = dyn.FLYING, s.t0_s, 0, 0
            self.history[i] = []
            if self.record:
                self.history[i].append(self._record_row(i, s.t0_s, self.X[i], np.zeros(4), self._wind_at(i)))

    def _check_swing_step(self, i: int) -> None:
        w_c = dyn.swing_mode_rate(self.SP[i])
        if w_c * self.physics_dt > dyn.SWING_STEP_MAX:
            raise ValueError(f"drop {i}: effect payload_swing: the swing couples into a {w_c / (2 * math.pi):.3g} Hz "
                             f"mode, faster than physics_dt = {self.physics_dt:g} s follows; allowed physics_dt <= "
                             f"{dyn.SWING_STEP_MAX / w_c:.3g} s, or a lower frequency_hz or hinge_above_m")

    def restart_drops(self, indices, x: np.ndarray, pressure: np.ndarray, *, t_s: float = 0.0,
                      actions=None) -> None:
        """Continue the drops at ``indices`` (same setups) from states x (k, NX), or rigid ones (k, 13) [p_u, q_nb,
        v_b, omega_b] with the swing at rest, and riser pressures (k, 4), flying, with the clock at ``t_s`` and no
        actuations counted; ``actions``: the commands held so far (k,), default neutral. What a planner's rollout or
        a replay from a measured state needs; the turbulence state and generator go on as they were."""
        idx = np.asarray(list(indices), dtype=np.int64)
        self.X[idx] = dyn.full_state(np.asarray(x, dtype=float).reshape(len(idx), -1))
        self.P[idx] = np.asarray(pressure, dtype=float).reshape(len(idx), 4)
        self.status[idx], self.t[idx], self.actuations[idx] = dyn.FLYING, t_s, 0
        self.actions[idx] = 0 if actions is None else check_actions(actions, len(idx))

    def stop_drops(self, mask: np.ndarray, x: np.ndarray | None = None) -> None:
        """End the drops where ``mask`` is True (status landed), optionally at states x (N, NX) for those drops:
        a replay keeps a diverged drop at its last good state while the others fly on."""
        mask = np.asarray(mask, dtype=bool)
        if x is not None:
            self.X[mask] = dyn.full_state(x)[mask]
        self.status[mask] = dyn.LANDED

    def offset_mean_wind(self, offset_xy: np.ndarray) -> None:
        """Every drop's mean wind = its setup's profile + a horizontal offset (m/s, ENU): (N, 2) the same at every
        altitude, or (N, nodes, 2) at the wind table's nodes (:attr:`wind_nodes_msl`, linear between them); a
        planner correcting its forecast by the wind error it measured."""
        off = np.asarray(offset_xy, dtype=float)
        if off.shape not in ((self.n, 2), self.WTAB.shape):
            raise ValueError(f"offset_mean_wind: offset of shape {off.shape}; allowed ({self.n}, 2) or "
                             f"{self.WTAB.shape} (drops, wind-table nodes, 2)")
        self.WTAB[:] = self._wtab_base + (off[:, None, :] if off.ndim == 2 else off)

    @property
    def wind_nodes_msl(self) -> np.ndarray:
        """(N, nodes) altitudes (m MSL) of each drop's wind-table nodes (a uniform grid; the kernel holds the last
        node's wind above it)."""
        e = self.env
        return np.asarray(e.wind_z0_m)[:, None] + np.asarray(e.wind_dz_m)[:, None] * np.arange(self.WTAB.shape[1])

    @property
    def params(self) -> SystemVector:
        """The drops' kernel parameters by name (a view: (N,) per scalar field)."""
        return SystemVector(self.SP)

    @property
    def env(self) -> EnvVector:
        """The drops' kernel environment by name (a view)."""
        return EnvVector(self.ENV)

    def _wind_at(self, i: int) -> np.ndarray:
        gust = np.zeros(3)
        return np.array(dyn.wind_u(self.X[i], gust, self.ENV[i], self.WTAB[i], self.THERM[i]))

    def _record_row(self, i, t, x, lbar, wind_u) -> np.ndarray:
        return np.concatenate([[t], x, lbar, wind_u, [self.actions[i]]])

    # -- stepping ----------------------------------------------------------------------------------------
    @property
    def lbar(self) -> np.ndarray:
        """Relative riser lengths l-bar (N, 4), 0 pressurized .. 1 vented."""
        return relative_length(self.P)

    @property
    def done(self) -> np.ndarray:
        return self.status != dyn.FLYING

    @property
    def truncated(self) -> np.ndarray:
        return (self.status == dyn.FLYING) & (self.t >= self.max_time_s - 1e-9)

    def step(self, actions) -> np.ndarray:
        """Command actions (N,) (Discrete(9), see chute_env.actuators) and advance one decision interval.

        Drops already landed keep their state. Returns the status array (0 flying, 1 landed).
        Raises SimulationError if a state turns non-finite or diverges.
        """
        actions = check_actions(actions, self.n)
        flying = self.status == dyn.FLYING
        changed = flying & (actions != self.actions)
        self.actuations += changed
        self.actions = np.where(flying, actions, self.actions)
        self.target[:] = ACTION_PRESSURE[self.actions]
        for i in np.flatnonzero(flying & self._turbulent):
            self._noise[i] = self.setups[i].rng.standard_normal((self.nsub, N_TURB_NOISE))
        t0 = self.t.copy()
        # Threads pay off only for larger batches; both kernels give identical results (tested).
        kernel = dyn.advance_batch if self.n >= PARALLEL_MIN_DROPS else dyn.advance_serial
        kernel(self.X, self.P, self.target, self.status, self.t, self.SP, self.ENV, self.WTAB, self.TURB,
               self.THERM, self._noise, self.physics_dt, self.nsub, self._rec, self._nrec)
        bad = np.flatnonzero(self.status >= dyn.NONFINITE)
        if bad.size:
            i = int(bad[0])
            kind = ("non-finite" if self.status[i] == dyn.NONFINITE
                    else "diverging (|v| > 300 m/s or |omega| > 50 rad/s)")
            raise SimulationError(
                f"drop {i}: state became {kind} in the decision step starting at t = {t0[i]:.3f} s "
                f"(substep of {self.physics_dt} s); state [p_u, q_nb, v_b, omega_b] = {np.array2string(self.X[i])}"
            )
        if self.record:
            for i in np.flatnonzero(flying):
                for s in range(self._nrec[i]):
                    row = self._rec[i, s]
                    t = t0[i] + (s + 1) * self.physics_dt if s < self._nrec[i] - 1 else self.t[i]
                    self.history[i].append(np.concatenate([[t], row, [self.actions[i]]]))
        return self.status.copy()

    # -- outputs -----------------------------------------------------------------------------------------
    @property
    def hinge_z(self) -> np.ndarray:
        """(N,) z_b of each drop's swing hinge (m; the container's centroid where it does not swing)."""
        return SystemVector(self.SP).hinge_z_m

    def payload_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Every drop's container centroid position (m) and velocity (m/s), ENU, swung where it swings."""
        return payload_state_u(self.X, self.z_payload, self.hinge_z)

    def payload_position_velocity_u(self, x: np.ndarray, i: int):
        """Container centroid position (m) and velocity (m/s) in ENU for states x (M, NX) of drop i."""
        x = np.atleast_2d(x)
        return payload_state_u(x, np.full(len(x), self.z_payload[i]), np.full(len(x), self.hinge_z[i]))

    def summary(self, i: int = 0, target_xy=(0.0, 0.0)) -> dict:
        """Touchdown summary of drop i: miss distance, flight time, touchdown velocity (payload, ENU)."""
        pos, vel = self.payload_position_velocity_u(self.X[i:i + 1], i)
        miss = float(np.hypot(pos[0, 0] - target_xy[0], pos[0, 1] - target_xy[1]))
        return {
            "landed": bool(self.status[i] == dyn.LANDED),
            "miss_distance_m": miss,
            "flight_time_s": float(self.t[i]),
            "touchdown_point_m": [float(pos[0, 0]), float(pos[0, 1])],
            "touchdown_velocity_mps": [float(v) for v in vel[0]],
            "actuations": int(self.actuations[i]),
        }

    def drop_log_columns(self, i: int, target_xy, log_rate_hz: float) -> dict:
        """Drop-log trajectory columns (docs/drop-log.md) of drop i at log_rate_hz, x/y relative to the target."""
        from chute_env.droplog import resample

        tr = {k: v for k, v in self.trajectory(i).items() if k != "state"}
        tr["x"] = tr["x"] - target_xy[0]
        tr["y"] = tr["y"] - target_xy[1]
        return resample(tr, log_rate_hz)

    def trajectory(self, i: int = 0) -> dict:
        """The recorded substep history of drop i as named columns (see docs/drop-log.md)."""
        if not self.record:
            raise RuntimeError("trajectory: this Simulator was created with record=False")
        h = np.array(self.history[i])
        nx = dyn.NX
        x = h[:, 1:1 + nx]
        pos, vel = self.payload_position_velocity_u(x, i)
        q_np, rates = container_attitude(x)  # the IMU rides on the container
        eul = quat_to_euler(q_np)
        out = {"t": h[:, 0], "x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2],
               "vx": vel[:, 0], "vy": vel[:, 1], "vz": vel[:, 2],
               "roll": eul[:, 0], "pitch": eul[:, 1], "yaw": eul[:, 2],
               "p": rates[:, 0], "q": rates[:, 1], "r": rates[:, 2]}
        for k in range(4):
            out[f"l{k + 1}"] = h[:, 1 + nx + k]
        out["action"] = h[:, 1 + dyn.NREC].astype(int)
        # true wind at O incl. gusts (drop-log names)
        out["wx"], out["wy"], out["wz"] = h[:, 5 + nx], h[:, 6 + nx], h[:, 7 + nx]
        out["state"] = x
        return out
