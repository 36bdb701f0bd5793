"""ArduPilot DataFlash binary logs (``.bin``, https://ardupilot.org/dev/docs/code-overview-adding-a-new-log-message.html)
through pymavlink's DFReader.

Messages read: ``GPS`` (instance 0: ``TimeUS``, ``Status`` >= 3 for a 3-D fix, ``GWk``/``GMS`` GPS week and
milliseconds, ``Lat``/``Lng`` deg, ``Alt`` m MSL, ``Spd`` m/s, ``GCrs`` deg, ``VZ`` m/s down), ``ATT`` (``Roll``,
``Pitch``, ``Yaw`` deg), ``IMU`` (instance 0: ``GyrX/Y/Z`` rad/s) and ``RCOU`` (``C1``..``C14`` PWM, named ``C1``...
in an actuator map). Time stamps are the boot clock (``TimeUS``). UTC from GPS time with 18 leap seconds (valid
since 2017). The IMU is taken to be aligned with the container.
"""

from __future__ import annotations

import contextlib
import io
import struct
from pathlib import Path

import numpy as np

from chute_env.importers.records import LogImportError, RawLog, Series

HEAD = b"\xa3\x95"
FMT_TYPE = 0x80
GPS_EPOCH_UNIX_S = 315964800.0  # 1980-01-06T00:00:00Z
LEAP_SECONDS = 18.0
STRUCT_SIZES = {"a": 64, "b": 1, "B": 1, "g": 2, "h": 2, "H": 2, "i": 4, "I": 4, "f": 4, "n": 4, "N": 16, "Z": 64,
                "c": 2, "C": 2, "e": 4, "E": 4, "L": 4, "d": 8, "M": 1, "q": 8, "Q": 8}


def check_complete(path: Path) -> None:
    """Every message starts with the two head bytes and ends inside the file (lengths from the FMT messages)."""
    data = path.read_bytes()
    if data[:3] != HEAD + bytes([FMT_TYPE]):
        raise LogImportError(f"{path}: not a DataFlash log (expected it to start with a FMT message, bytes A3 95 80; "
                             f"found {data[:3].hex(' ')})")
    lengths = {FMT_TYPE: 89}
    pos, n = 0, len(data)
    while pos < n:
        if data[pos:pos + 2] != HEAD:
            raise LogImportError(f"{path}: byte {pos}: expected a message head A3 95, found "
                                 f"{data[pos:pos + 2].hex(' ')} (corrupt or not DataFlash)")
        if pos + 3 > n:
            break
        kind = data[pos + 2]
        if kind not in lengths:
            raise LogImportError(f"{path}: byte {pos}: message type {kind} has no FMT definition before it")
        if pos + lengths[kind] > n:
            raise LogImportError(f"{path}: truncated: the message at byte {pos} needs {lengths[kind]} bytes, the file "
                                 f"ends after {n - pos} (a log cut at power loss? --allow-truncated reads what is "
                                 "complete)")
        if kind == FMT_TYPE:
            t, length = struct.unpack_from("<BB", data, pos + 3)
            lengths[t] = length
        pos += lengths[kind]
    if pos != n:
        raise LogImportError(f"{path}: truncated: {n - pos} stray bytes after the last complete message")


def _collect(reader, types: list[str]) -> dict[str, list]:
    out = {t: [] for t in types}
    while True:
        m = reader.recv_match(type=types)
        if m is None:
            return out
        out[m.get_type()].append(m)


def read_dataflash(path: Path, *, allow_truncated: bool = False) -> RawLog:
    """A DataFlash ``.bin`` log as a :class:`RawLog` (module docstring)."""
    from pymavlink import DFReader

    path = Path(path)
    if not allow_truncated:
        check_complete(path)
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            reader = DFReader.DFReader_binary(str(path), zero_time_base=True)
            msgs = _collect(reader, ["GPS", "ATT", "IMU", "RCOU"])
    except Exception as exc:  # DFReader raises several types for a malformed file
        raise LogImportError(f"{path}: not a readable DataFlash log: {exc}") from None
    gps = [m for m in msgs["GPS"] if getattr(m, "I", 0) == 0]
    if not gps:
        raise LogImportError(f"{path}: no GPS: the log has no GPS messages (instance 0)")
    fix = np.array([m.Status for m in gps]) >= 3
    gps = [m for m, ok in zip(gps, fix, strict=True) if ok]
    if not gps:
        raise LogImportError(f"{path}: GPS: no sample with a 3-D fix (Status >= 3)")
    t = np.array([m.TimeUS for m in gps]) * 1e-6
    spd, crs = np.array([m.Spd for m in gps]), np.radians([m.GCrs for m in gps])
    cols = {"lat_deg": np.array([m.Lat for m in gps]), "lon_deg": np.array([m.Lng for m in gps]),
            "alt_msl_m": np.array([m.Alt for m in gps], dtype=float),
            "vn": spd * np.cos(crs), "ve": spd * np.sin(crs), "vd": np.array([m.VZ for m in gps], dtype=float)}
    wk, ms = np.array([m.GWk for m in gps]), np.array([m.GMS for m in gps])
    utc = None
    if np.any(wk > 0):
        ok = wk > 0
        utc = float(np.median(GPS_EPOCH_UNIX_S + wk[ok] * 604800.0 + ms[ok] * 1e-3 - LEAP_SECONDS - t[ok]))
    notes = [f"GPS: {int((~fix).sum())} samples without a 3-D fix dropped; velocity from Spd, GCrs and VZ"]
    raw = RawLog(path=path, format="dataflash", gps=Series(t, cols), utc_at_clock_zero_s=utc, notes=notes)
    if msgs["ATT"]:
        att = msgs["ATT"]
        yaw = np.radians([m.Yaw for m in att])
        raw.attitude = Series(np.array([m.TimeUS for m in att]) * 1e-6,
                              {"roll": np.radians([m.Roll for m in att]), "pitch": np.radians([m.Pitch for m in att]),
                               "yaw": np.angle(np.exp(1j * yaw))})
    imu = [m for m in msgs["IMU"] if getattr(m, "I", 0) == 0]
    if imu:
        raw.rates = Series(np.array([m.TimeUS for m in imu]) * 1e-6,
                           {c: np.array([getattr(m, f"Gyr{a}") for m in imu], dtype=float)
                            for c, a in zip("pqr", "XYZ", strict=True)})
    if msgs["RCOU"]:
        rc = msgs["RCOU"]
        names = [c for c in rc[0].get_fieldnames() if c.startswith("C") and c[1:].isdigit()]
        raw.actuators = Series(np.array([m.TimeUS for m in rc]) * 1e-6,
                               {c: np.array([getattr(m, c) for m in rc], dtype=float) for c in names})
    return raw
