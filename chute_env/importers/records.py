"""What an importer reads from a logger file, in SI units on the logger's clock, before any frame change.

Every format reader (:mod:`chute_env.importers.ulog`, ``dataflash``, ``flysight``, ``csvlog``) returns a
:class:`RawLog`; :mod:`chute_env.importers.droplog_build` turns it into a drop-log folder. The checks here are the
ones every format shares: GPS present, times strictly increasing, values finite and in range, named by file and
field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


class LogImportError(ValueError):
    """A logger file cannot be imported; the message names the file, the field and what was expected."""


@dataclass
class Series:
    """Samples of one sensor: times (s, logger clock, strictly increasing) and named columns (SI units)."""

    t: np.ndarray
    columns: dict[str, np.ndarray]


@dataclass
class RawLog:
    """A logger file's content. ``gps`` has lat_deg, lon_deg, alt_msl_m and, when logged, vn, ve, vd (m/s NED);
    ``attitude`` roll, pitch, yaw (rad, z-y-x Euler in NED); ``rates`` p, q, r (rad/s, body); ``accel`` ax, ay, az
    (the accelerometers' specific force, m/s^2, body); ``actuators`` the
    raw outputs named as the format names them (mapped to riser lengths by an actuator map)."""

    path: Path
    format: str
    gps: Series
    attitude: Series | None = None
    rates: Series | None = None
    accel: Series | None = None
    actuators: Series | None = None
    utc_at_clock_zero_s: float | None = None  # Unix time (s) at logger time 0, when the log carries GPS time
    notes: list[str] = field(default_factory=list)  # assumptions made while reading, recorded in meta.json


def text_number(path: Path, line: int, name: str, text: str) -> float:
    """A number from a text log's cell; an error naming the file, line and field otherwise."""
    try:
        v = float(text)
    except ValueError:
        raise LogImportError(f"{path}: line {line}, field {name!r}: {text[:40]!r} is not a number") from None
    if not math.isfinite(v):
        raise LogImportError(f"{path}: line {line}, field {name!r}: {text!r} is not finite")
    return v


def read_text_lines(path: Path, what: str) -> list[str]:
    """A text file's lines; a missing file, or one that is not UTF-8 text, is an error saying it is not ``what``."""
    try:
        return Path(path).read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError as exc:
        raise LogImportError(f"{path}: not UTF-8 text (byte {exc.start}): not {what}") from None
    except FileNotFoundError:
        raise LogImportError(f"{path}: no such file") from None


GPS_RANGES = {"lat_deg": (-90.0, 90.0), "lon_deg": (-180.0, 360.0), "alt_msl_m": (-1000.0, 30000.0),
              "vn": (-200.0, 200.0), "ve": (-200.0, 200.0), "vd": (-200.0, 200.0)}
ATTITUDE_RANGES = {"roll": (-np.pi - 1e-6, np.pi + 1e-6), "pitch": (-np.pi / 2 - 1e-6, np.pi / 2 + 1e-6),
                   "yaw": (-2 * np.pi - 1e-6, 2 * np.pi + 1e-6)}
RATE_RANGES = {"p": (-50.0, 50.0), "q": (-50.0, 50.0), "r": (-50.0, 50.0)}
MIN_GPS_FIXES = 20


def check_series(path: Path, what: str, s: Series, ranges: dict[str, tuple[float, float]]) -> None:
    """Strictly increasing finite times, and every listed column present, finite and within its range."""
    t = np.asarray(s.t, dtype=float)
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        raise LogImportError(f"{path}: {what}: time stamps must be finite numbers")
    back = np.flatnonzero(np.diff(t) <= 0.0)
    if back.size:
        i = int(back[0])
        raise LogImportError(f"{path}: {what}: time is not strictly increasing at sample {i + 1} "
                             f"({t[i]:.6f} s then {t[i + 1]:.6f} s); expected a monotonic logger clock")
    for name, (lo, hi) in ranges.items():
        if name not in s.columns:
            continue
        v = np.asarray(s.columns[name], dtype=float)
        if v.shape != t.shape:
            raise LogImportError(f"{path}: {what}.{name}: {v.shape[0]} values for {t.shape[0]} time stamps")
        bad = np.flatnonzero(~np.isfinite(v) | (v < lo) | (v > hi))
        if bad.size:
            i = int(bad[0])
            raise LogImportError(f"{path}: {what}.{name} at t = {t[i]:.3f} s: {v[i]!r}; expected a finite value in "
                                 f"[{lo:g}, {hi:g}]")


def check_raw_log(raw: RawLog) -> None:
    """The checks every format shares (module docstring)."""
    if raw.gps is None or len(raw.gps.t) < MIN_GPS_FIXES:
        n = 0 if raw.gps is None else len(raw.gps.t)
        raise LogImportError(f"{raw.path}: GPS: {n} position fixes; a drop log needs at least {MIN_GPS_FIXES} "
                             f"(latitude, longitude, altitude)")
    for c in ("lat_deg", "lon_deg", "alt_msl_m"):
        if c not in raw.gps.columns:
            raise LogImportError(f"{raw.path}: GPS: no {c.split('_')[0]} field")
    check_series(raw.path, "GPS", raw.gps, GPS_RANGES)
    for what, s, ranges in (("attitude", raw.attitude, ATTITUDE_RANGES), ("rates", raw.rates, RATE_RANGES)):
        if s is not None:
            check_series(raw.path, what, s, ranges)
    if raw.actuators is not None:
        check_series(raw.path, "actuators", raw.actuators, {c: (-1e9, 1e9) for c in raw.actuators.columns})
