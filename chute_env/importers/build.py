"""A :class:`~chute_env.importers.records.RawLog` as a drop-log folder (``kind: measured``, docs/drop-log.md).

Frames: latitude/longitude become east/north metres of the origin (the target when given, else the touchdown
point) by ``pymap3d.geodetic2enu`` on WGS-84, both taken at the drop zone's elevation (the tangent-plane position
of the fix's foot; at the fix's own height the scale grows by h / R_earth, 0.2 m per km at 1,500 m); z stays the
altitude above MSL the logger recorded; NED velocities become ENU. The GPS antenna is taken to sit at the
container's centroid (the drop log's reference point).

Release: the drop log's clock starts at full inflation. Unless ``release_time_s`` is given, it is detected from
the GPS descent rate: the longest run of samples descending faster than 2 m/s (a 1 s running median) is the
descent under canopy plus the fall before it; full inflation is the first sample of that run from which the
descent rate stays within 30 % of the run's median for 5 s (the fall and the opening shock pass through that band
in well under a second). Touchdown is the run's last sample. The drop-zone elevation, unless given, is the median
GPS altitude after touchdown (at least 5 fixes there).

Riser telemetry comes from the actuator outputs through an actuator map: per riser ``l1``..``l4`` the output's
name and its values when pressurized (l = 0) and vented (l = 1), linear between. A value more than 5 % beyond
that span is an error; within it, it is clipped. The commanded action, which a logger does not record, is
reconstructed from the telemetry: each transition is dated back to its start from the linear pressure ramp of the
PMA model (:func:`commanded_vented`); the commanded vented set gives the action (none, one riser, or an adjacent
pair; any other set leaves the cell empty). Every assumption made goes into ``meta.json["import"]["assumptions"]``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pymap3d
from scipy.ndimage import median_filter

from chute_env import __version__
from chute_env.actuators import pressure_from_relative_length
from chute_env.droplog import ACCEL_COLUMNS, TRAJECTORY_COLUMNS, write_drop_log
from chute_env.fileio import sha256_of
from chute_env.importers.records import LogImportError, RawLog, check_raw_log
from chute_env.params import SystemParams

DESCENT_MIN_MPS = 2.0
STEADY_BAND = 0.30
STEADY_HOLD_S = 5.0
GROUND_FIXES = 5
VZ_AGREEMENT_MPS = 1.0
SPAN_TOLERANCE = 0.05
WIND_BIN_M = 100.0
RAMP_BAND = (0.15, 0.85)  # pressures of a transition's ramp, clear of the plateaus and their noise


def _vertical_speed(raw: RawLog) -> np.ndarray:
    g = raw.gps
    if "vd" in g.columns:
        return -np.asarray(g.columns["vd"], dtype=float)
    return np.gradient(np.asarray(g.columns["alt_msl_m"], dtype=float), g.t)


def detect_release(raw: RawLog, release_time_s: float | None = None) -> dict:
    """Full inflation and touchdown on the logger clock (s), by the rule of the module docstring."""
    t = raw.gps.t
    dt = float(np.median(np.diff(t)))
    vz = median_filter(_vertical_speed(raw), size=max(1, int(round(1.0 / dt))) | 1, mode="nearest")
    down = vz < -DESCENT_MIN_MPS
    edges = np.flatnonzero(np.diff(np.concatenate([[0], down.astype(int), [0]])))
    runs = list(zip(edges[::2], edges[1::2], strict=True))
    if not runs:
        raise LogImportError(f"{raw.path}: GPS: no descent faster than {DESCENT_MIN_MPS} m/s in the log; is this a "
                             f"drop? (vertical speed {vz.min():.1f} to {vz.max():.1f} m/s)")
    i0, i1 = max(runs, key=lambda r: t[r[1] - 1] - t[r[0]])
    # the log ends with the fix after the run (the other sensors' samples up to it included), or the last sample
    end = float(t[i1]) if i1 < len(t) else math.inf
    i1 -= 1
    if release_time_s is not None:
        if not t[0] <= release_time_s < t[i1]:
            raise LogImportError(f"{raw.path}: --release-time {release_time_s} s: outside the logged descent "
                                 f"[{t[0]:.3f}, {t[i1]:.3f}] s (logger clock)")
        return {"release_log_time_s": float(release_time_s), "touchdown_log_time_s": float(t[i1]),
                "end_log_time_s": end, "release_rule": "given"}
    steady = float(np.median(vz[i0:i1 + 1]))
    inside = np.abs(vz - steady) < STEADY_BAND * abs(steady)
    hold = max(1, int(round(STEADY_HOLD_S / dt)))
    for k in range(i0, i1 + 1 - hold):
        if inside[k:k + hold].all():
            return {"release_log_time_s": float(t[k]), "touchdown_log_time_s": float(t[i1]),
                    "end_log_time_s": end, "release_rule": "detected", "steady_descent_rate_mps": -steady}
    raise LogImportError(f"{raw.path}: GPS: the descent never holds a steady rate for {STEADY_HOLD_S:.0f} s; give "
                         f"--release-time")


def riser_lengths(raw: RawLog, actuator_map: dict) -> np.ndarray:
    """(n, 4) relative riser lengths on ``raw.actuators.t`` by the actuator map (module docstring)."""
    if raw.actuators is None:
        raise LogImportError(f"{raw.path}: an actuator map was given but the log has no actuator outputs")
    out = np.empty((len(raw.actuators.t), 4))
    for k in range(4):
        entry = actuator_map[f"l{k + 1}"]
        name = entry["output"]
        if name not in raw.actuators.columns:
            raise LogImportError(f"{raw.path}: actuator map l{k + 1}: output {name!r} not in the log "
                                 f"(outputs: {sorted(raw.actuators.columns)[:12]})")
        a, b = float(entry["pressurized"]), float(entry["vented"])
        lk = (np.asarray(raw.actuators.columns[name], dtype=float) - a) / (b - a)
        bad = np.flatnonzero((lk < -SPAN_TOLERANCE) | (lk > 1.0 + SPAN_TOLERANCE))
        if bad.size:
            i = int(bad[0])
            v = raw.actuators.columns[name][i]
            raise LogImportError(f"{raw.path}: output {name!r} at t = {raw.actuators.t[i]:.3f} s: {v!r} is outside "
                                 f"the mapped span [{min(a, b):g}, {max(a, b):g}] (l{k + 1}, 5 % tolerance)")
        out[:, k] = np.clip(lk, 0.0, 1.0)
    return out


def commanded_vented(t: np.ndarray, lbar: np.ndarray, transition_time_s: float) -> np.ndarray:
    """(n, 4) bool: each riser's vent command, dated to the start of the transition it caused. The PMA pressure
    P = 1 - sqrt(l) (Fig. 11, :func:`chute_env.actuators.pressure_from_relative_length`) ramps linearly at 1/tau
    after a command, so the ramp samples around each crossing of mid-pressure, fitted by a line, date the command
    where the line leaves the plateau (P = 1 pressurized, 0 vented). With fewer than three ramp samples the
    command is dated half the nominal transition time before the crossing."""
    pressure = pressure_from_relative_length(lbar)
    vented = pressure < 0.5
    out = vented.copy()
    for k in range(lbar.shape[1]):
        pk = pressure[:, k]
        for i in np.flatnonzero(np.diff(vented[:, k].astype(int))) + 1:
            near = np.abs(t - t[i]) < transition_time_s
            ramp = near & (pk > RAMP_BAND[0]) & (pk < RAMP_BAND[1])
            start = 1.0 if vented[i, k] else 0.0
            if ramp.sum() >= 3:
                slope, icept = np.polyfit(t[ramp], pk[ramp], 1)
                t_cmd = (start - icept) / slope if slope != 0.0 else t[i]
            else:
                t_cmd = t[i] - 0.5 * transition_time_s
            t_cmd = min(t[i], max(t_cmd, t[i] - 2.0 * transition_time_s))
            out[(t >= t_cmd) & (np.arange(len(t)) < i), k] = vented[i, k]
    return out


def action_from_lengths(t: np.ndarray, lbar: np.ndarray, transition_time_s: float) -> np.ndarray:
    """The action (0-8, NaN when no action vents that set) of the commanded vented set (:func:`commanded_vented`)."""
    code = commanded_vented(t, lbar, transition_time_s) @ (1 << np.arange(4))
    table = np.full(16, np.nan)
    table[0] = 0
    for k in range(4):
        table[1 << k] = k + 1
        table[(1 << k) | (1 << ((k + 1) % 4))] = 5 + k
    return table[code]


def wind_from_drift(z: np.ndarray, vx: np.ndarray, vy: np.ndarray) -> dict:
    """Mean horizontal velocity of the descent in 100 m altitude bins: the wind a canopy drifting with the air
    implies (its drive and swing included), when no sounding is given."""
    edges = np.arange(math.floor(z.min() / WIND_BIN_M), math.ceil(z.max() / WIND_BIN_M) + 1) * WIND_BIN_M
    k = np.clip(np.digitize(z, edges) - 1, 0, len(edges) - 2)
    zc, wx, wy = [], [], []
    for b in range(len(edges) - 1):
        m = (k == b) & np.isfinite(vx) & np.isfinite(vy)
        if m.sum() >= 3:
            zc.append(float(z[m].mean()))
            wx.append(float(vx[m].mean()))
            wy.append(float(vy[m].mean()))
    return {"z": np.array(zc), "wx": np.array(wx), "wy": np.array(wy)}


def _merge(series: list[tuple[np.ndarray, dict[str, np.ndarray]]]) -> dict[str, np.ndarray]:
    """Rows on the union of the sample times (microsecond resolution), empty (NaN) where a sensor had none."""
    t = np.unique(np.round(np.concatenate([s[0] for s in series]), 6))
    cols = {"t": t, **{c: np.full(len(t), np.nan) for c in TRAJECTORY_COLUMNS if c != "t"}}
    for ts, values in series:
        idx = np.searchsorted(t, np.round(ts, 6))
        for c, v in values.items():
            cols.setdefault(c, np.full(len(t), np.nan))[idx] = v  # an optional column where a sensor gives it
    return cols


def _window(s, t0: float, t_end: float):
    m = (s.t >= t0) & (s.t < t_end)
    return s.t[m] - t0, {c: np.asarray(v, dtype=float)[m] for c, v in s.columns.items()}, m


def _drop_zone_elevation(raw: RawLog, t_touchdown: float, given: float | None, assumptions: list[str]) -> float:
    if given is not None:
        return given
    alt = np.asarray(raw.gps.columns["alt_msl_m"], dtype=float)
    after = raw.gps.t > t_touchdown
    if after.sum() < GROUND_FIXES:
        raise LogImportError(f"{raw.path}: GPS: {int(after.sum())} fixes after touchdown (t = {t_touchdown:.1f} s); "
                             f"give --drop-zone-elevation M (need {GROUND_FIXES} on the ground to measure it)")
    z = float(np.median(alt[after]))
    assumptions.append(f"drop-zone elevation {z:.1f} m MSL: median GPS altitude after touchdown")
    return z


def _gps_enu(raw: RawLog, t0: float, t_end: float, z_ground: float, target_latlon, assumptions: list[str]):
    """(times since release, ENU columns, origin (lat, lon)) of the GPS fixes of the drop."""
    tg, g, m = _window(raw.gps, t0, t_end)
    if target_latlon is None:
        origin = (float(g["lat_deg"][-1]), float(g["lon_deg"][-1]))
        assumptions.append("no target given: x, y are metres from the touchdown point, target_m = [0, 0]")
    else:
        origin = target_latlon
    h = np.full(int(m.sum()), z_ground)  # east/north of each fix's foot on the drop zone's level
    e, n, _ = pymap3d.geodetic2enu(g["lat_deg"], g["lon_deg"], h, origin[0], origin[1], z_ground)
    cols = {"x": np.asarray(e), "y": np.asarray(n), "z": g["alt_msl_m"]}
    if "vd" in g:
        cols |= {"vx": g["ve"], "vy": g["vn"], "vz": -g["vd"]}
    else:
        assumptions.append("the log has no GPS velocity; vx, vy, vz are left empty")
    return tg, cols, origin


def _sensor_series(raw: RawLog, t0: float, t_end: float, actuator_map: dict | None, transition_time_s: float,
                   assumptions: list[str]) -> list:
    """The attitude, rate, accelerometer and riser-telemetry samples of the drop, as (times since release,
    columns)."""
    series = []
    if raw.attitude is not None:
        ta, a, _ = _window(raw.attitude, t0, t_end)
        series.append((ta, {"roll": a["roll"], "pitch": a["pitch"], "yaw": np.angle(np.exp(1j * a["yaw"]))}))
    if raw.rates is not None:
        tr, r, _ = _window(raw.rates, t0, t_end)
        series.append((tr, {c: r[c] for c in ("p", "q", "r")}))
    if raw.accel is not None:
        tr, a, _ = _window(raw.accel, t0, t_end)
        series.append((tr, {c: a[c] for c in ACCEL_COLUMNS}))
    if actuator_map is None:
        assumptions.append("no actuator map: no riser telemetry; action 0 (uncontrolled) at release")
        return series + [(np.array([0.0]), {"action": np.array([0.0])})]
    lb = riser_lengths(raw, actuator_map)
    mt = (raw.actuators.t >= t0) & (raw.actuators.t < t_end)
    t = raw.actuators.t[mt]
    series.append((t - t0, {**{f"l{k + 1}": lb[mt, k] for k in range(4)},
                            "action": action_from_lengths(t, lb[mt], transition_time_s)}))
    assumptions.append("action reconstructed from the riser telemetry (onset of each transition)")
    return series


def check_vertical_velocity(raw: RawLog) -> None:
    """The logged vertical velocity against the altitude track's rate where the altitude changes faster than
    2 m/s: a sign or unit slip (down-positive read as up, feet, cm/s) shows as a mean difference of m/s."""
    g = raw.gps
    if "vd" not in g.columns or len(g.t) < 10:
        return
    rate = median_filter(np.gradient(np.asarray(g.columns["alt_msl_m"], dtype=float), g.t), size=5, mode="nearest")
    moving = np.abs(rate) > DESCENT_MIN_MPS
    if moving.sum() < 10:
        return
    diff = float(np.mean(-np.asarray(g.columns["vd"])[moving] - rate[moving]))
    if abs(diff) > VZ_AGREEMENT_MPS:
        raise LogImportError(f"{raw.path}: GPS vertical velocity differs from the rate of the altitude track by "
                             f"{diff:+.2f} m/s on average; expected them to agree within {VZ_AGREEMENT_MPS} m/s "
                             "(the velocity's sign, units or frame?)")


def build_drop_log(raw: RawLog, *, target_latlon: tuple[float, float] | None = None,
                   drop_zone_elevation_m: float | None = None, release_time_s: float | None = None,
                   sonde: dict | None = None, sonde_meta: dict | None = None,
                   actuator_map: dict | None = None) -> tuple[dict, dict, dict]:
    """(trajectory columns, wind columns, meta) of the drop log; nothing is written."""
    check_raw_log(raw)
    system = SystemParams.default()
    assumptions = list(raw.notes) + [
        "the GPS antenna is at the container's centroid",
        "z is the logger's altitude above MSL; x, y by pymap3d.geodetic2enu (WGS-84) at the drop zone's elevation"]
    check_vertical_velocity(raw)
    ev = detect_release(raw, release_time_s)
    t0, t_end = ev["release_log_time_s"], ev.pop("end_log_time_s")
    z_ground = _drop_zone_elevation(raw, ev["touchdown_log_time_s"], drop_zone_elevation_m, assumptions)
    tg, gps_cols, origin = _gps_enu(raw, t0, t_end, z_ground, target_latlon, assumptions)
    traj = _merge([(tg, gps_cols)] + _sensor_series(raw, t0, t_end, actuator_map, system.control.transition_time_s,
                                                    assumptions))
    if sonde is None:
        have_v = np.isfinite(traj["vx"])
        sonde = wind_from_drift(traj["z"][have_v], traj["vx"][have_v], traj["vy"][have_v])
        if len(sonde["z"]) < 2:
            raise LogImportError(f"{raw.path}: no sounding given and the descent spans under two 100 m bins of GPS "
                                 "velocity; give --sonde FILE")
        assumptions.append("no sounding: wind.csv is the mean GPS drift per 100 m of altitude (canopy drive and "
                           "swing included)")
    meta = {
        "kind": "measured", "source": "chute import-log", "chute_env_version": __version__,
        "drop_zone_elevation_m": z_ground, "target_m": [0.0, 0.0],
        "atmosphere": {"model": "isa", "temperature_offset_k": (sonde_meta or {}).get("temperature_offset_k", 0.0)},
        "system": system.model_dump(),
        "release_full_inflation": True,
        "import": {
            "file": raw.path.name, "format": raw.format, "sha256": sha256_of(raw.path),
            "origin_lat_lon_deg": list(origin), "origin": "target" if target_latlon else "touchdown",
            **ev, "release_utc_s": None if raw.utc_at_clock_zero_s is None else raw.utc_at_clock_zero_s + t0,
            "sonde": sonde_meta, "actuator_map": actuator_map,
            "assumptions": assumptions + ["system: the default G-12/A-22 (Tables A1-A4)"],
        },
    }
    return traj, sonde, meta


def import_to_folder(raw: RawLog, out: Path, **kwargs) -> dict:
    """Build the drop log and write it as ``out`` (swapped in whole; nothing written on an error). Returns meta."""
    traj, wind, meta = build_drop_log(raw, **kwargs)
    write_drop_log(Path(out), traj, wind, meta)
    return meta
