"""A measured drop, checked and reconstructed: the states an identification needs, on one uniform time grid.

:func:`load_flight` reads a drop-log folder (docs/drop-log.md) and

1. checks what the format reader cannot: the columns identification needs, GPS rows complete, GPS gaps, at least
   30 s of flight, GPS velocity consistent with the GPS position track (outliers and biases named by file, line and
   column), a dropsonde profile covering the flight;
2. smooths every channel with a penalized cubic spline (:func:`scipy.interpolate.make_smoothing_spline`) whose
   smoothing weight minimizes the generalized cross validation score of the whole log
   (:mod:`chute_env.sysid.spline_gcv`); derivatives come from the spline, never from differencing noisy samples.

The sensors' clocks are checked later (:mod:`chute_env.sysid.compatibility`): the IMU clock against the
telemetry, the GPS latency against the IMU; an estimate that passes its significance rule is applied with
:meth:`Flight.shift_imu` or :meth:`Flight.shift_gps`.

Errors (:class:`FlightDataError`) reject the log and name the file, line and column; everything the loader
noticed but could work with is kept in ``Flight.notes``. No row is dropped silently.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy
from scipy import integrate, stats
from scipy.interpolate import BSpline, make_smoothing_spline
from scipy.ndimage import uniform_filter1d

from chute_env.atmosphere import G0
from chute_env.droplog import ACCEL_COLUMNS, DropLog, DropLogError, read_drop_log
from chute_env.frames import euler_rate_matrix, euler_to_quat, r_ub_batch
from chute_env.mass_properties import compute_mass_properties
from chute_env.params import ConfigError, SystemParams, validate_model
from chute_env.sysid.sounding import MIN_LEVELS, smoothed_profile
from chute_env.sysid.spline_gcv import gcv_weights
from chute_env.wind import WindProfile

GRID_DT = 0.5  # s, the identification grid
HIGHPASS_S = 20.0  # s, window of the residual high-pass
MIN_DURATION_S = 30.0
GAP_WARN_S, GAP_ERROR_S = 3.0, 30.0
VEL_BIAS_ERROR_MPS = 1.0  # mean |GPS velocity - d/dt GPS position| beyond this: the log is inconsistent
VEL_OUTLIER_MPS = 6.0  # one sample this far from the position track's derivative ...
# ... and this many robust standard deviations of the whole track's disagreement, where the spline follows the GPS
# position's noise: its cross-validated weight is ambiguous where the descent itself wavers (breathing, gusts), and
# the derivative of a track smoothed too little scatters by metres a second (session 22, study seed 7917: 2.4 m/s
# against 0.15-0.45 on the other drops, one sample 8.0 m/s off, the drop refused)
VEL_OUTLIER_SIGMAS = 6.0


class FlightDataError(DropLogError):
    """A drop log cannot be used for identification; the message names the file, line and column."""


@dataclass
class Flight:
    """One drop on the identification grid ``t`` (s since release at full inflation). Frames: ENU {u}."""

    name: str
    path: Path | None
    t: np.ndarray
    pos_u: np.ndarray  # (n, 3) container centroid, m (x, y from the log origin, z MSL)
    vel_u: np.ndarray  # (n, 3) m/s
    # (n,) the GPS vertical velocity (m/s, up) as logged, linearly interpolated to the grid with the latency as it
    # stands (shift_gps); the position spline's derivative where the log has no velocity columns: the output-error
    # vertical-velocity channels' measurement. The velocity's smoothing spline attenuates the descent rate's response
    # to the riser pulls along with the noise (regression slope 0.88-0.97 on the excited drops of a calm campaign
    # with the default 0.1 m/s noise) while the replay's velocity is not smoothed, which pulled the drag's alpha
    # factor down (docs/sysid.md, section 2).
    vz_logged: np.ndarray
    euler: np.ndarray  # (n, 3) roll, pitch, yaw (rad; yaw unwrapped), of {b} in NED
    rates_b: np.ndarray  # (n, 3) p, q, r (rad/s) from their smoothing splines; NaN columns when the log has no rates
    # (n, 3) the rates as logged, linearly interpolated to the grid on the IMU clock as it stands (shift_imu): the
    # output-error yaw-rate channel's measurement.
    # The spline attenuates the rate's motion along with its noise while the replay's rate is not smoothed: with a
    # 0.01 rad/s gyro in calm air the fitted k_CD0 of a thermal campaign moved 4-9 % off (docs/sysid.md).
    rates_logged_b: np.ndarray
    yaw_rate_dot: np.ndarray  # (n,) dr/dt from the rate spline (rad/s^2)
    lbar: np.ndarray | None  # (n, 4) riser telemetry, None when the log has none
    action_t: np.ndarray  # times of the commanded-action samples (s)
    action: np.ndarray  # commanded action at those times (0-8)
    sonde: WindProfile  # the dropsonde's mean wind (m/s, ENU) against altitude
    system: SystemParams
    z_ground_msl: float
    temperature_offset_k: float  # the sonde's measured offset against ISA where it has temperature, else declared
    atmosphere: str
    imu_offset_s: float
    notes: list[str] = field(default_factory=list)
    _imu_splines: tuple = ()
    _rates_raw: tuple = ()  # (IMU stamp times, body rates (m, 3) rad/s) as logged; () without rates
    _gps_splines: tuple = ()  # (position splines, velocity splines), x y z each
    _gps_raw: tuple = ()  # (fix times, positions (m, 3), velocities (m, 3) or None): the fixes as logged
    _accel: tuple = ()  # (IMU stamp times, specific force (m, 3) in {b}, m/s^2) as logged; () without accelerometers
    gps_latency_s: float = 0.0
    temperature_source: str = "declared"  # "sonde": measured along the flight's altitudes (wind.csv temperature_k)
    temperature_offset_se_k: float | None = None  # its standard error (sonde only)
    temperature_levels: int | None = None  # the sonde levels it was measured on (sonde only)
    # (h AGL m, RMS tilt envelope rad): what turbulence alone swings the declared system by, the floor of the tilt
    # channel (chute_env.sysid.gust_swing); None until the pipeline has estimated the campaign's turbulence
    tilt_floor: tuple[np.ndarray, np.ndarray] | None = None

    def segment(self, i0: int, i1: int, name: str) -> Flight:
        """The grid samples i0..i1-1 as a flight of their own (a replay of it starts at t[i0], on the log clock)."""
        arrays = ("t", "pos_u", "vel_u", "vz_logged", "euler", "rates_b", "rates_logged_b", "yaw_rate_dot")
        out = dataclasses.replace(self, name=name, notes=list(self.notes),
                                  **{a: getattr(self, a)[i0:i1].copy() for a in arrays})
        if self.lbar is not None:
            out.lbar = self.lbar[i0:i1].copy()
        return out

    def shift_imu(self, offset_s: float) -> Flight:
        """Resample the IMU channels for an IMU clock ``offset_s`` ahead of GPS time (stamp = true + offset)."""
        eul_spl, rate_spl = self._imu_splines
        tt = self.t + offset_s
        self.euler = np.stack([s(tt) for s in eul_spl], axis=1)
        if rate_spl is None:
            self.rates_b, self.yaw_rate_dot = np.full((len(tt), 3), np.nan), np.full(len(tt), np.nan)
            self.rates_logged_b = self.rates_b.copy()
        else:
            self.rates_b = np.stack([s(tt) for s in rate_spl], axis=1)
            self.yaw_rate_dot = rate_spl[2].derivative()(tt)
            ti, rates = self._rates_raw
            self.rates_logged_b = np.stack([np.interp(tt, ti, rates[:, j]) for j in range(3)], axis=1)
        self.imu_offset_s = offset_s
        return self

    @property
    def rate_splines(self) -> list[BSpline] | None:
        """The body rates' smoothing splines (p, q, r; rad/s against the IMU stamp time); None without rates."""
        return self._imu_splines[1]

    def attitude_rate_consistency(self) -> tuple[np.ndarray, np.ndarray]:
        """(n, 3, 3) W and (n, 3) W omega_measured - d/dt(roll, pitch, yaw) on the grid: the Euler kinematics of
        the IMU's attitude against its rates (:func:`chute_env.frames.euler_rate_matrix`), whose mean mismatch is
        W times the gyro bias; the attitude's rate from its smoothing spline, the rates as logged."""
        tt = self.t + self.imu_offset_s
        eul_dot = np.stack([s.derivative()(tt) for s in self._imu_splines[0]], axis=1)
        w = euler_rate_matrix(self.euler[:, 0], self.euler[:, 1])
        return w, np.einsum("nij,nj->ni", w, self.rates_b) - eul_dot

    @property
    def has_accelerometers(self) -> bool:
        return bool(self._accel)

    def inertial_velocity(self) -> np.ndarray:
        """(n, 3) the container's velocity (m/s, ENU) on the grid from the accelerometers alone, up to a constant:
        the specific force turned by the IMU attitude, R_ub f_b + (0, 0, -G0), integrated (trapezoid) at the IMU's
        samples and read at the grid on the IMU clock as it stands (:meth:`shift_imu`). Model-free; its errors
        (accelerometer and attitude biases) grow as a slow ramp."""
        ti, f_b = self._accel
        eul = np.stack([s(ti) for s in self._imu_splines[0]], axis=1)
        acc = np.einsum("nij,nj->ni", r_ub_batch(euler_to_quat(eul[:, 0], eul[:, 1], eul[:, 2]).T), f_b)
        acc[:, 2] -= G0
        vel = integrate.cumulative_trapezoid(acc, ti, axis=0, initial=0.0)
        return np.stack([np.interp(self.t + self.imu_offset_s, ti, vel[:, j]) for j in range(3)], axis=1)

    def gps_velocity_at(self, times) -> np.ndarray:
        """(n, 3) GPS velocity (m/s, ENU) from its spline at ``times`` on the GPS stamp clock."""
        return np.stack([s(times) for s in self._gps_splines[1]], axis=1)

    def gps_fixes_on_grid(self) -> tuple[np.ndarray, np.ndarray]:
        """(n, 3) position and (n, 3) velocity of the raw GPS fixes, linearly interpolated to the grid (latency
        removed; NaN velocity when the log has none): unsmoothed, so their errors stay white from one grid sample
        to the next, which a Kalman filter needs (:mod:`chute_env.sysid.filter_error`)."""
        tg, pos, vel = self._gps_raw
        tt = self.t + self.gps_latency_s
        p = np.stack([np.interp(tt, tg, pos[:, j]) for j in range(3)], axis=1)
        if vel is None:
            return p, np.full_like(p, np.nan)
        return p, np.stack([np.interp(tt, tg, vel[:, j]) for j in range(3)], axis=1)

    def shift_gps(self, latency_s: float) -> Flight:
        """Resample position and velocity for a GPS ``latency_s`` behind the IMU clock (stamp = true + latency)."""
        pos_spl, vel_spl = self._gps_splines
        tt = self.t + latency_s
        self.pos_u = np.stack([s(tt) for s in pos_spl], axis=1)
        self.vel_u = np.stack([s(tt) for s in vel_spl], axis=1)
        self.gps_latency_s = latency_s
        tg, _, vel = self._gps_raw
        self.vz_logged = self.vel_u[:, 2].copy() if vel is None else np.interp(tt, tg, vel[:, 2])
        return self

    @functools.cached_property
    def z_payload_m(self) -> float:
        """The container centroid's z in {b} (m below the confluence point), from the declared system."""
        return compute_mass_properties(self.system).components[3].z_m

    @property
    def controlled(self) -> bool:
        return bool(np.any(self.action != 0))

    def action_at(self, times) -> np.ndarray:
        """The commanded action held from its last sample (0 before the first)."""
        k = np.searchsorted(self.action_t, np.asarray(times) + 1e-9, side="right") - 1
        return np.where(k >= 0, self.action[np.clip(k, 0, None)], 0)


def _line(rows: np.ndarray, i: int) -> int:
    """File line of data row index i (the header is line 1)."""
    return int(rows[i]) + 2


def _splines(t, y) -> list[BSpline]:
    """One smoothing spline per column of ``y`` (n, m), each column's weight the minimum of its generalized cross
    validation score over the whole log (:func:`chute_env.sysid.spline_gcv.gcv_weights`). It used to be chosen by
    cross validation on 400 samples in the log's middle, which over-smoothed a drop whose swings were all outside
    them (docs/sysid.md, section 2). The channels of one sensor share their sample times and are fitted together:
    scipy's set-up of a smoothing spline depends on the times alone and is most of its cost."""
    return _fit_columns(t, y, gcv_weights(t, y))


def _fit_columns(x, y, lam) -> list[BSpline]:
    """Smoothing splines of the columns of ``y`` (n, m) with weights ``lam`` (m,): one scipy call per distinct
    weight where scipy smooths several columns at once (1.16 and later), the same numbers column by column before."""
    fits: list = [None] * y.shape[1]
    for value in np.unique(lam):
        cols = np.flatnonzero(lam == value)
        if _MULTI_COLUMN:
            spl = make_smoothing_spline(x, y[:, cols], lam=value)
            splines = [BSpline.construct_fast(spl.t, spl.c[:, i], spl.k) for i in range(len(cols))]
        else:
            splines = [make_smoothing_spline(x, y[:, j], lam=value) for j in cols]
        for j, spline in zip(cols, splines, strict=True):
            fits[j] = spline
    return fits


_MULTI_COLUMN = tuple(int(p) for p in scipy.__version__.split(".")[:2]) >= (1, 16)


# measured / model steady descent rate; feet read as metres give 3.3. The lower bound leaves room for rising air:
# a drop through a 2 m/s thermal in full MIL-spec light turbulence descended at 0.46 x the model's rate.
DESCENT_RATIO = (0.3, 2.5)
RATE_SLOPE = (0.5, 2.0)  # IMU rates / rates from the IMU attitude's derivative; deg/s read as rad/s give 57
MIN_RATE_RMS = 0.02  # rad/s of attitude motion needed before the rate slope means anything


def check_plausible(tpath: Path, tg, pos_spl, ti, eul_spl, rate_spl, *, system: SystemParams,
                    temperature_offset_k: float, atmosphere: str) -> None:
    """Check the log against what the format declares (metres, seconds, radians; this system): the median descent
    rate of the GPS track against the system's steady descent rate at that altitude (Eq. 25 drag = weight), and
    the IMU body rates against the rates implied by the IMU attitude (z-y-x Euler kinematics). A FlightDataError
    names the file, the column and what is implausible."""
    from chute_env.atmosphere import ATMOSPHERE_MODELS, air_density
    from chute_env.simulator import steady_descent_rate

    core = slice(len(tg) // 10, len(tg) - len(tg) // 10 or None)
    vz = pos_spl[2].derivative()(tg)[core]
    z_mid = float(np.median(pos_spl[2](tg)[core]))
    vd_log = -float(np.median(vz))
    model = ATMOSPHERE_MODELS.get(atmosphere, ATMOSPHERE_MODELS["isa"])
    vd_model = steady_descent_rate(system, air_density(min(max(z_mid, -400.0), 20000.0), temperature_offset_k, model))
    ratio = vd_log / vd_model
    if not DESCENT_RATIO[0] <= ratio <= DESCENT_RATIO[1]:
        raise FlightDataError(
            f"{tpath}: column 'z': the GPS track descends at {vd_log:.2f} per second (median), {ratio:.2f} x the "
            f"{vd_model:.2f} m/s this system descends at {z_mid:.0f} m (allowed {DESCENT_RATIO[0]}-"
            f"{DESCENT_RATIO[1]} x): the log must be in metres and seconds for the system in meta.json (feet give "
            "3.3 x)")
    if rate_spl is None:
        return
    phi, th = eul_spl[0](ti), eul_spl[1](ti)
    dphi, dth, dpsi = (s.derivative()(ti) for s in eul_spl)
    implied = np.stack([dphi - dpsi * np.sin(th),
                        dth * np.cos(phi) + dpsi * np.sin(phi) * np.cos(th),
                        -dth * np.sin(phi) + dpsi * np.cos(phi) * np.cos(th)], axis=1)
    for j, c in enumerate(("p", "q", "r")):
        x, y = implied[:, j], rate_spl[j](ti)
        rms_x, rms_y = float(np.sqrt(np.mean(x**2))), float(np.sqrt(np.mean(y**2)))
        if rms_y > RATE_SLOPE[1] * 2.5 * max(rms_x, MIN_RATE_RMS):  # little motion: compare the magnitudes
            raise FlightDataError(
                f"{tpath}: column {c!r}: the body rate's RMS {rms_y:.3f} is {rms_y / max(rms_x, 1e-9):.0f} x the "
                f"{rms_x:.3f} rad/s implied by the attitude columns: rates must be rad/s in the body frame {{b}} "
                "(deg/s give 57 x)")
        if rms_x < MIN_RATE_RMS:
            continue
        lo, hi = slope_bracket(x, y)
        if hi < RATE_SLOPE[0] or lo > RATE_SLOPE[1]:
            raise FlightDataError(
                f"{tpath}: column {c!r}: the body rate is {lo:.2f}-{hi:.2f} x the rate implied by the attitude "
                f"columns (allowed {RATE_SLOPE[0]}-{RATE_SLOPE[1]} x): rates must be rad/s in the body frame {{b}} "
                "(deg/s give 57 x)")


def slope_bracket(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """The slope of y against x where both carry independent errors: it lies between the regression of y on x,
    cov / var(x) (biased towards 0 by the errors in x), and the inverse of the regression of x on y, var(y) / cov
    (biased away from 0 by the errors in y). The implied rate is the derivative of a smoothed noisy attitude and
    the measured rate is noisy too: at 0.3 of the MIL-spec turbulence, a drop's pitch rate regressed on its implied
    rate gave 0.43 (correlation 0.63; the reverse regression 1.08), which alone refused two of thirty study
    campaigns. (0, 0) where they do not rise together (a rate of the wrong sign)."""
    cov = float(np.dot(x, y))
    if cov <= 0.0:
        return 0.0, 0.0
    return cov / float(np.dot(x, x)), float(np.dot(y, y)) / cov


def load_flight(folder: Path, *, name: str | None = None) -> Flight:
    """Read, check and reconstruct one drop log (see the module docstring)."""
    log = read_drop_log(Path(folder))
    return flight_from_log(log, name=name or Path(folder).name)


def flight_from_log(log: DropLog, *, name: str) -> Flight:
    """A :class:`Flight` from a read drop log: one step per sensor (GPS, sonde and meta, IMU, telemetry), then the
    plausibility checks against what the log declares."""
    path = log.path
    tpath = path / "trajectory.csv" if path else Path("trajectory.csv")
    tr, notes = log.trajectory, []
    for c in ("x", "y", "z", "action"):
        if c not in tr:
            raise FlightDataError(f"{tpath}: line 1: column {c!r} is required for identification")
    tg, pos_spl, vel_spl, raw = _gps_track(tr, tpath, notes)
    sonde, system, atm = _sonde_and_meta(log, path, pos_spl[2](tg), notes)
    ti, eul_spl, rate_spl, rates_raw = _imu(tr, tpath, notes)
    accel = _accelerometers(tr, tpath, notes)
    check_plausible(tpath, tg, pos_spl, ti, eul_spl, rate_spl, system=system,
                    temperature_offset_k=float(atm.get("temperature_offset_k", 0.0)),
                    atmosphere=str(atm.get("model", "isa")))
    grid = np.arange(math.ceil(tg[0] / GRID_DT) * GRID_DT, tg[-1] + 1e-9, GRID_DT)
    t = tr["t"]
    act = np.isfinite(tr["action"])
    return Flight(
        name=name, path=path, t=grid,
        pos_u=np.empty((len(grid), 3)), vel_u=np.empty((len(grid), 3)), vz_logged=np.empty(len(grid)),
        euler=np.empty((len(grid), 3)), rates_b=np.empty((len(grid), 3)), rates_logged_b=np.empty((len(grid), 3)),
        yaw_rate_dot=np.empty(len(grid)),
        lbar=_telemetry(tr, grid, tpath, notes),
        action_t=t[act], action=tr["action"][act].astype(int),
        sonde=sonde,
        system=system, z_ground_msl=float(log.meta["drop_zone_elevation_m"]),
        temperature_offset_k=float(atm.get("temperature_offset_k", 0.0)), atmosphere=str(atm.get("model", "isa")),
        temperature_source=atm.get("temperature_source", "declared"),
        temperature_offset_se_k=atm.get("temperature_offset_se_k"),
        temperature_levels=atm.get("temperature_levels"),
        imu_offset_s=0.0,
        notes=notes, _imu_splines=(eul_spl, rate_spl), _rates_raw=rates_raw, _gps_splines=(pos_spl, vel_spl),
        _gps_raw=raw, _accel=accel,
    ).shift_imu(0.0).shift_gps(0.0)


def _gps_track(tr: dict, tpath: Path, notes: list[str]):
    """GPS rows checked (complete fixes, enough of them, gaps) and smoothed; velocity checked against the track."""
    t = tr["t"]
    rows = np.arange(len(t))
    gps = np.isfinite(tr["x"])
    for c in ("y", "z"):
        bad = np.flatnonzero(gps != np.isfinite(tr[c]))
        if bad.size:
            raise FlightDataError(f"{tpath}: line {_line(rows, bad[0])}, column {c!r}: GPS fix incomplete "
                                  f"(x {'present' if gps[bad[0]] else 'empty'}, {c} not)")
    tg = t[gps]
    if len(tg) < 20 or tg[-1] - tg[0] < MIN_DURATION_S:
        raise FlightDataError(f"{tpath}: column 'x': {len(tg)} GPS fixes over {tg[-1] - tg[0] if len(tg) else 0:.1f} s;"
                              f" identification needs at least 20 over {MIN_DURATION_S:.0f} s")
    for g in np.flatnonzero(np.diff(tg) > GAP_WARN_S):
        i = rows[gps][g + 1]
        msg = f"{tpath}: line {_line(rows, i)}: GPS gap of {tg[g + 1] - tg[g]:.1f} s before t = {tg[g + 1]:.2f} s"
        if tg[g + 1] - tg[g] > GAP_ERROR_S:
            raise FlightDataError(msg + f" (over {GAP_ERROR_S:.0f} s: the track cannot be reconstructed)")
        notes.append(msg + " (bridged by the smoothing spline)")
    pos = np.stack([tr[c][gps] for c in ("x", "y", "z")], axis=1)
    pos_spl = _splines(tg, pos)
    if not all(c in tr and np.isfinite(tr[c][gps]).all() for c in ("vx", "vy", "vz")):
        notes.append(f"{tpath}: no complete GPS velocity columns; velocity from the position spline")
        return tg, pos_spl, [s.derivative() for s in pos_spl], (tg, pos, None)
    vel = np.stack([tr[c][gps] for c in ("vx", "vy", "vz")], axis=1)
    for j, c in enumerate(("vx", "vy", "vz")):
        d = vel[:, j] - pos_spl[j].derivative()(tg)
        core = slice(4, len(d) - 4)  # spline ends are less certain
        if abs(np.mean(d[core])) > VEL_BIAS_ERROR_MPS:
            raise FlightDataError(f"{tpath}: column {c!r}: GPS velocity differs from the derivative of the "
                                  f"position track by {np.mean(d[core]):+.2f} m/s on average (allowed "
                                  f"{VEL_BIAS_ERROR_MPS} m/s): wrong units, frame or sign?")
        k = int(np.argmax(np.abs(d[core]))) + 4
        scatter = float(stats.median_abs_deviation(d[core], scale="normal"))
        limit = max(VEL_OUTLIER_MPS, VEL_OUTLIER_SIGMAS * scatter)
        if abs(d[k]) > limit:
            raise FlightDataError(f"{tpath}: line {_line(rows[gps], k)}, column {c!r}: {vel[k, j]:.2f} m/s "
                                  f"disagrees with the position track ({vel[k, j] - d[k]:.2f} m/s) by more "
                                  f"than {limit:.3g} m/s ({VEL_OUTLIER_MPS:g} m/s, or {VEL_OUTLIER_SIGMAS:g} robust "
                                  f"standard deviations of the track's disagreement)")
    return tg, pos_spl, _splines(tg, vel), (tg, pos, vel)


def _sonde_and_meta(log: DropLog, path: Path | None, z_track: np.ndarray, notes: list[str]):
    """The dropsonde profile, the system and the atmosphere of the log (meta.json)."""
    wpath = path / "wind.csv" if path else Path("wind.csv")
    if log.wind["z"].size < 2:
        raise FlightDataError(f"{wpath}: need at least two sonde levels")
    meta = log.meta
    mpath = path / "meta.json" if path else Path("meta.json")
    if "drop_zone_elevation_m" not in meta:
        raise FlightDataError(f"{mpath}: key 'drop_zone_elevation_m' is required")
    z_ground = float(meta["drop_zone_elevation_m"])  # a number in range: read_drop_log checked it
    try:
        sonde, spread = smoothed_profile(log.wind["z"], np.stack([log.wind["wx"], log.wind["wy"]], axis=1), z_ground)
    except ValueError as exc:
        raise FlightDataError(f"{wpath}: {exc}") from None
    if spread is None:
        notes.append(f"wind.csv: {log.wind['z'].size} sonde levels, interpolated as written (smoothing needs "
                     f"{MIN_LEVELS})")
    else:
        notes.append(f"wind.csv: {log.wind['z'].size} sonde levels smoothed (spline in log height, cross-validated); "
                     f"the levels' RMS about it {spread[0]:.2f} m/s east, {spread[1]:.2f} north")
    try:
        system = validate_model(SystemParams, meta.get("system", {}), source=str(mpath) + ": system")
    except ConfigError as exc:
        raise FlightDataError(str(exc)) from None
    z_lo, z_hi = float(log.wind["z"][0]), float(log.wind["z"][-1])
    if z_lo > z_track.min() + 50.0 or z_hi < z_track.max() - 50.0:
        notes.append(f"wind.csv: the sonde covers {z_lo:.0f}-{z_hi:.0f} m, the flight {z_track.min():.0f}-"
                     f"{z_track.max():.0f} m; held constant outside")
    return sonde, system, _measured_atmosphere(log, wpath, z_track, notes)


def _measured_atmosphere(log: DropLog, wpath: Path, z_track: np.ndarray, notes: list[str]) -> dict:
    """meta.json's atmosphere, with the temperature offset the sonde measured over the flight's altitudes when
    wind.csv carries temperature_k (a measurement beats a declaration: data compatibility, not a fit)."""
    from chute_env.atmosphere import measured_temperature_offset

    atm = dict(log.meta.get("atmosphere", {}))
    if "temperature_k" not in log.wind:
        return atm
    band = (log.wind["z"] >= z_track.min() - 50.0) & (log.wind["z"] <= z_track.max() + 50.0)
    got = measured_temperature_offset(log.wind["z"][band], log.wind["temperature_k"][band])
    if got is None or got[2] < 2:
        notes.append(f"{wpath}: column 'temperature_k' has fewer than two levels in the flight's altitudes; the "
                     "declared temperature offset is used")
        return atm
    dt, se, n = got
    declared = float(atm.get("temperature_offset_k", 0.0))
    notes.append(f"{wpath}: the sonde measures ISA {dt:+.2f} +- {se:.2f} K over {n} levels (declared "
                 f"{declared:+.2f} K); the measured offset is used")
    return atm | {"temperature_offset_k": dt, "temperature_source": "sonde", "temperature_offset_se_k": se,
                  "temperature_levels": n}


def _imu(tr: dict, tpath: Path, notes: list[str]):
    """IMU sample times, smoothing splines of the attitude (yaw unwrapped) and, when logged, the body rates' splines
    and the rates themselves ((times, (m, 3)); () without rates)."""
    if not all(c in tr for c in ("roll", "pitch", "yaw")):
        raise FlightDataError(f"{tpath}: line 1: attitude columns roll, pitch, yaw are required for identification")
    imu = np.isfinite(tr["roll"]) & np.isfinite(tr["pitch"]) & np.isfinite(tr["yaw"])
    ti = tr["t"][imu]
    if len(ti) < 20:
        raise FlightDataError(f"{tpath}: column 'roll': {len(ti)} attitude samples; need at least 20")
    eul = np.stack([tr["roll"][imu], tr["pitch"][imu], np.unwrap(tr["yaw"][imu])], axis=1)
    has_rates = all(c in tr for c in ("p", "q", "r")) and np.all(np.isfinite(np.stack(
        [tr[c][imu] for c in ("p", "q", "r")])))
    eul_spl = _splines(ti, eul)
    if not has_rates:
        notes.append(f"{tpath}: no body rates; the yaw equation error and the IMU clock offset are not available")
        return ti, eul_spl, None, ()
    rates = np.stack([tr[c][imu] for c in ("p", "q", "r")], axis=1)
    return ti, eul_spl, _splines(ti, rates), (ti, rates)


ACCEL_G_RANGE = (0.5, 1.5)  # the median |specific force| of a descent, in G0: about 1 (a ~ 0 on average)


def _accelerometers(tr: dict, tpath: Path, notes: list[str]) -> tuple:
    """(IMU stamp times, specific force (m, 3)) of the rows that carry all three accelerometer columns, or () with
    a note when the log has none or too few. A median magnitude far from G0 is a unit error (a log in g, or in
    another unit), and a positive median ``az`` a frame error ({b}'s z points down to the payload, so hanging the
    accelerometers read about (0, 0, -G0); a z-up IMU frame reads +G0): both refused by name."""
    if not all(c in tr for c in ACCEL_COLUMNS):
        return ()
    f = np.stack([tr[c] for c in ACCEL_COLUMNS], axis=1)
    rows = np.isfinite(f).all(axis=1)
    if rows.sum() < 20:
        notes.append(f"{tpath}: {int(rows.sum())} accelerometer samples; not used")
        return ()
    g = float(np.median(np.linalg.norm(f[rows], axis=1))) / G0
    if not ACCEL_G_RANGE[0] <= g <= ACCEL_G_RANGE[1]:
        lo, hi = (x * G0 for x in ACCEL_G_RANGE)
        raise FlightDataError(f"{tpath}: columns 'ax', 'ay', 'az': median specific force {g * G0:.3g} m/s^2; "
                              f"allowed {lo:.3g}-{hi:.3g} (a descent gives about {G0:.2f}): the accelerometers "
                              f"must be logged in m/s^2")
    az = float(np.median(f[rows, 2]))
    if az > 0.0:
        raise FlightDataError(f"{tpath}: column 'az': median {az:.3g} m/s^2; allowed below 0 (body z points down to "
                              f"the payload, so a hanging IMU reads about -{G0:.2f}): convert a z-up IMU frame to "
                              f"{{b}} (docs/drop-log.md)")
    return tr["t"][rows], f[rows]


def _telemetry(tr: dict, grid: np.ndarray, tpath: Path, notes: list[str]) -> np.ndarray | None:
    """Riser-length telemetry on the grid (clipped to [0, 1]); None, with a note, when the log has none."""
    if all(c in tr for c in ("l1", "l2", "l3", "l4")):
        tel = np.isfinite(tr["l1"])
        if tel.sum() >= 20:
            return np.clip(np.stack([np.interp(grid, tr["t"][tel], tr[f"l{k}"][tel]) for k in range(1, 5)], axis=1),
                           0.0, 1.0)
    notes.append(f"{tpath}: no riser telemetry; riser lengths from the commands and the nominal PMA model")
    return None


def payload_arm_u(euler: np.ndarray, rates_b: np.ndarray, z_pl: float) -> tuple[np.ndarray, np.ndarray]:
    """Where the container sits from the confluence point and how fast it swings about it, ENU: (R_ub r_pl (m),
    R_ub (omega_b x r_pl) (m/s)), each (n, 3), from the attitude ``euler`` (roll, pitch, yaw; rad), the body
    rates (rad/s) and r_pl = (0, 0, z_pl) in {b} (m). Kinematics only: no model coefficient enters."""
    r = r_ub_batch(euler_to_quat(euler[:, 0], euler[:, 1], euler[:, 2]).T)
    arm = np.stack([rates_b[:, 1] * z_pl, -rates_b[:, 0] * z_pl, np.zeros(len(rates_b))], axis=1)
    return r[:, :, 2] * z_pl, np.einsum("nij,nj->ni", r, arm)


def highpass(e: np.ndarray, window_s: float = HIGHPASS_S) -> np.ndarray:
    """e minus its centred moving average over ``window_s`` (NaN tail filled with the last value first)."""
    ok = np.isfinite(e)
    if not ok.any():
        return e
    filled = np.where(ok, e, e[ok][-1])
    return filled - uniform_filter1d(filled, max(1, int(round(window_s / GRID_DT))), mode="nearest")
