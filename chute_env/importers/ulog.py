"""PX4 ULog files (https://docs.px4.io/main/en/dev_log/ulog_file_format.html) through pyulog.

Topics read: GPS from ``vehicle_gps_position`` (or ``sensor_gps``; ``vehicle_global_position`` when neither is
logged), fields ``lat``/``lon`` (1e-7 deg) and ``alt`` (mm MSL) or, in newer PX4, ``latitude_deg``,
``longitude_deg``, ``altitude_msl_m``; ``vel_n_m_s``, ``vel_e_m_s``, ``vel_d_m_s``; ``time_utc_usec`` for the UTC
of the clock. Attitude from ``vehicle_attitude.q[0..3]`` (Hamilton w, x, y, z; FRD body to NED, the convention of
:mod:`chute_env.frames`), body rates from ``sensor_combined.gyro_rad[0..2]`` (or ``vehicle_angular_velocity.xyz``),
the specific force from ``sensor_combined.accelerometer_m_s2[0..2]`` (FRD, m/s^2),
actuator outputs from ``actuator_outputs.output[0..15]`` (named ``output[k]`` in an actuator map). Time stamps are
the logger's boot clock (microseconds); the IMU is taken to be aligned with the container (x forward = {b} x).
"""

from __future__ import annotations

import contextlib
import io
import struct
from pathlib import Path

import numpy as np

from chute_env.droplog import ACCEL_COLUMNS
from chute_env.frames import quat_to_euler
from chute_env.importers.records import LogImportError, RawLog, Series

HEADER = b"ULog\x01\x12\x35"
TOPICS = ["vehicle_gps_position", "sensor_gps", "vehicle_global_position", "vehicle_attitude", "sensor_combined",
          "vehicle_angular_velocity", "actuator_outputs"]


def check_complete(path: Path) -> None:
    """The header, and every message header's size up to the file's end: a cut file is an error, not a shorter log."""
    data = path.read_bytes()
    if len(data) < 16 or data[:7] != HEADER:
        raise LogImportError(f"{path}: not a ULog file (expected the 7-byte ULog header 'ULog' 0x01 0x12 0x35, "
                             f"found {data[:7]!r})")
    pos, n = 16, len(data)
    while pos + 3 <= n:
        size, kind = struct.unpack_from("<HB", data, pos)
        if pos + 3 + size > n:
            raise LogImportError(f"{path}: truncated: message {chr(kind)!r} at byte {pos} needs {size} bytes, the file "
                                 f"ends after {n - pos - 3} (a log cut at power loss? --allow-truncated reads what "
                                 "is complete)")
        pos += 3 + size
    if pos != n:
        raise LogImportError(f"{path}: truncated: {n - pos} stray bytes after the last complete message")


def _dataset(ulog, name):
    for d in ulog.data_list:
        if d.name == name and d.multi_id == 0:
            return d
    return None


def _gps(path: Path, ulog) -> tuple[Series, float | None, list[str]]:
    notes = []
    for name in ("vehicle_gps_position", "sensor_gps", "vehicle_global_position"):
        d = _dataset(ulog, name)
        if d is None:
            continue
        f = d.data
        t = f["timestamp"] * 1e-6
        if "latitude_deg" in f:
            lat, lon, alt = f["latitude_deg"], f["longitude_deg"], f["altitude_msl_m"]
        elif name == "vehicle_global_position":
            lat, lon, alt = f["lat"], f["lon"], f["alt"]
        else:
            lat, lon, alt = f["lat"] * 1e-7, f["lon"] * 1e-7, f["alt"] * 1e-3
        cols = {"lat_deg": np.asarray(lat, float), "lon_deg": np.asarray(lon, float),
                "alt_msl_m": np.asarray(alt, float)}
        if "vel_n_m_s" in f:
            cols |= {"vn": f["vel_n_m_s"].astype(float), "ve": f["vel_e_m_s"].astype(float),
                     "vd": f["vel_d_m_s"].astype(float)}
        if "fix_type" in f:
            good = f["fix_type"] >= 3
            notes.append(f"GPS: {name}, {int((~good).sum())} samples without a 3-D fix dropped")
            t, cols = t[good], {c: v[good] for c, v in cols.items()}
        else:
            notes.append(f"GPS: {name}")
        utc = None
        if "time_utc_usec" in f:
            ok = f["time_utc_usec"][: len(f["timestamp"])] > 0
            if ok.any():
                utc = float(np.median(f["time_utc_usec"][ok] * 1e-6 - f["timestamp"][ok] * 1e-6))
        return Series(t, cols), utc, notes
    raise LogImportError(f"{path}: no GPS: none of the topics vehicle_gps_position, sensor_gps, "
                         f"vehicle_global_position is logged (topics: {sorted({d.name for d in ulog.data_list})})")


def read_ulog(path: Path, *, allow_truncated: bool = False) -> RawLog:
    """A ULog file as a :class:`RawLog` (module docstring)."""
    from pyulog import ULog

    path = Path(path)
    if not allow_truncated:
        check_complete(path)
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out):  # pyulog reports corruption on stdout
            ulog = ULog(str(path), TOPICS)
    except Exception as exc:  # pyulog raises several types for a malformed file
        raise LogImportError(f"{path}: not a readable ULog file: {exc}") from None
    gps, utc, notes = _gps(path, ulog)
    if "corrupt" in out.getvalue():
        notes.append("pyulog reported corrupt data; the readable messages were used")
    raw = RawLog(path=path, format="ulog", gps=gps, utc_at_clock_zero_s=utc, notes=notes)
    att = _dataset(ulog, "vehicle_attitude")
    if att is not None:
        q = np.stack([att.data[f"q[{k}]"] for k in range(4)], axis=1).astype(float)
        e = quat_to_euler(q)
        raw.attitude = Series(att.data["timestamp"] * 1e-6, {"roll": e[:, 0], "pitch": e[:, 1], "yaw": e[:, 2]})
    for name, field in (("sensor_combined", "gyro_rad"), ("vehicle_angular_velocity", "xyz")):
        d = _dataset(ulog, name)
        if d is not None and f"{field}[0]" in d.data:
            raw.rates = Series(d.data["timestamp"] * 1e-6,
                               {c: d.data[f"{field}[{k}]"].astype(float) for k, c in enumerate("pqr")})
            break
    imu = _dataset(ulog, "sensor_combined")
    if imu is not None and "accelerometer_m_s2[0]" in imu.data:
        raw.accel = Series(imu.data["timestamp"] * 1e-6,
                           {c: imu.data[f"accelerometer_m_s2[{k}]"].astype(float) for k, c in enumerate(ACCEL_COLUMNS)})
    act = _dataset(ulog, "actuator_outputs")
    if act is not None:
        raw.actuators = Series(act.data["timestamp"] * 1e-6,
                               {k: v.astype(float) for k, v in act.data.items() if k.startswith("output[")})
    return raw
