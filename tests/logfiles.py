"""Logger files written from their documented formats, for the importer tests (never by the importers under test).

ULog: https://docs.px4.io/main/en/dev_log/ulog_file_format.html -- a 16-byte header ('ULog' 01 12 35, version,
uint64 start time in us), then messages of a 3-byte header (uint16 size, uint8 type): 'B' flag bits, 'F' formats
("name:type field;..."), 'A' subscriptions (uint8 multi_id, uint16 msg_id, name), 'D' data (uint16 msg_id, payload).
DataFlash: messages of 0xA3 0x95, a type byte and the payload; type 128 'FMT' (Type, Length, Name[4],
Format[16], Columns[64]) defines the others; format characters as ArduPilot's LogStructure.h.
"""

from __future__ import annotations

import struct
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pymap3d

from chute_env.frames import euler_to_quat

ULOG_TYPES = {"uint8_t": "B", "int8_t": "b", "uint16_t": "H", "int16_t": "h", "uint32_t": "I", "int32_t": "i",
              "uint64_t": "Q", "int64_t": "q", "float": "f", "double": "d", "bool": "?", "char": "c"}


def _ulog_message(kind: bytes, payload: bytes) -> bytes:
    return struct.pack("<HB", len(payload), kind[0]) + payload


def write_ulog(path: Path, topics: dict[str, tuple[list[tuple[str, str]], np.ndarray]]) -> None:
    """topics: name -> (fields [(type, name)], rows (n, n_fields)); the first field must be uint64_t timestamp."""
    out = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", 0))
    out += _ulog_message(b"B", bytes(8) + bytes(8) + bytes(24))  # no compat/incompat flags, no appended data
    for name, (fields, _) in topics.items():
        fmt = name + ":" + "".join(f"{t} {n};" for t, n in fields)
        out += _ulog_message(b"F", fmt.encode())
    events = []
    for msg_id, (name, (fields, rows)) in enumerate(topics.items()):
        out += _ulog_message(b"A", struct.pack("<BH", 0, msg_id) + name.encode())
        pack = "<" + "".join(ULOG_TYPES[t.split("[")[0]] * (int(t.split("[")[1][:-1]) if "[" in t else 1)
                             for t, _ in fields)
        for row in rows:
            events.append((int(row[0]), msg_id, struct.pack(pack, *[int(v) if c in "BbHhIiQq" else float(v)
                                                                    for v, c in zip(row, pack[1:], strict=True)])))
    for _, msg_id, payload in sorted(events, key=lambda e: (e[0], e[1])):
        out += _ulog_message(b"D", struct.pack("<H", msg_id) + payload)
    Path(path).write_bytes(bytes(out))


DF_STRUCT = {"B": "B", "b": "b", "H": "H", "h": "h", "I": "I", "i": "i", "Q": "Q", "q": "q", "f": "f", "d": "d",
             "c": "h", "C": "H", "e": "i", "E": "I", "L": "i", "n": "4s", "N": "16s", "Z": "64s"}
DF_SCALE = {"c": 100.0, "C": 100.0, "e": 100.0, "E": 100.0, "L": 1e7}


def _df_struct(fmt: str) -> str:
    return "<" + "".join(DF_STRUCT[c] for c in fmt)


def write_dataflash(path: Path, formats: dict[str, tuple[str, str]], rows: list[tuple[str, tuple]]) -> None:
    """formats: name -> (format characters, comma-separated columns); rows: (name, values in SI/degrees) in order."""
    out = bytearray()
    ids = {}
    fmt_struct = "<BB4s16s64s"

    def fmt_msg(type_id, name, fmt, cols):
        length = 3 + (struct.calcsize(_df_struct(fmt)) if name != "FMT" else struct.calcsize(fmt_struct))
        return b"\xa3\x95\x80" + struct.pack(fmt_struct, type_id, length, name.encode(), fmt.encode(), cols.encode())

    out += fmt_msg(0x80, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")
    for k, (name, (fmt, cols)) in enumerate(formats.items()):
        ids[name] = 130 + k
        out += fmt_msg(ids[name], name, fmt, cols)
    for name, values in rows:
        fmt = formats[name][0]
        enc = [int(round(v * DF_SCALE[c])) if c in DF_SCALE else (int(v) if c in "BbHhIiQq" else v)
               for v, c in zip(values, fmt, strict=True)]
        out += b"\xa3\x95" + bytes([ids[name]]) + struct.pack(_df_struct(fmt), *enc)
    Path(path).write_bytes(bytes(out))


def iso(unix_s: float) -> str:
    return datetime.fromtimestamp(unix_s, tz=timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-4] + "Z"


def write_flysight(path: Path, unix_t, lat, lon, h, vn, ve, vd) -> None:
    lines = ["time,lat,lon,hMSL,velN,velE,velD,hAcc,vAcc,sAcc,heading,cAcc,gpsFix,numSV",
             "(ISO8601),(deg),(deg),(m),(m/s),(m/s),(m/s),(m),(m),(m/s),(deg),(deg),,"]
    for row in zip(unix_t, lat, lon, h, vn, ve, vd, strict=True):
        t, *v = row
        lines.append(f"{iso(t)},{v[0]:.9f},{v[1]:.9f},{v[2]:.3f},{v[3]:.3f},{v[4]:.3f},{v[5]:.3f},"
                     "1.0,2.0,0.3,0.0,1.0,3,12")
    Path(path).write_text("\n".join(lines) + "\n")


def write_eol(path: Path, z, wx, wy, temperature_k=None) -> None:
    """An EOL sounding (descending dropsonde), levels top down; -999 where a value is missing."""
    head = ["Data Type/Direction:                       AVAPS SOUNDING DATA, Channel 1/Descending",
            "File Format/Version:                       EOL Sounding Format/1.1",
            "Project Name/Platform:                     TEST/C-130",
            "UTC Launch Time (y,m,d,h,m,s):             2026, 12, 16, 12:00:00",
            "/", "/", "/", "/", "/", "/", "/",
            " Time  -- UTC  --   Press    Temp   Dewpt    RH    Uwind   Vwind   Wspd     Dir    dZ   GeoPoAlt    Lon"
            "         Lat       GPSAlt",
            "  sec  hh mm   ss     mb      C       C       %     m/s     m/s     m/s     deg    m/s      m        deg"
            "         deg         m",
            "------ -- -- ----- ------- ------- ------- ------- ------- ------- ------- ------- ----- -------- --------"
            "--- ---------- --------"]
    rows = []
    order = np.argsort(z)[::-1]
    for k, i in enumerate(order):
        t_c = -999.0 if temperature_k is None else temperature_k[i] - 273.15
        p = 1013.25 * (1 - 2.25577e-5 * z[i]) ** 5.25588
        rows.append(f"{k * 0.5:6.2f} 12 00 {k * 0.5 % 60:05.2f} {p:7.2f} {t_c:7.2f} -999.00   50.00 {wx[i]:7.2f} "
                    f"{wy[i]:7.2f} {np.hypot(wx[i], wy[i]):7.2f}  180.00 -10.0 {z[i]:8.1f} -117.000000  35.000000 "
                    f"{z[i]:8.2f}")
    Path(path).write_text("\n".join(head + rows) + "\n")


def write_uwyo(path: Path, z, wx, wy, temperature_k) -> None:
    """A Wyoming text sounding (fixed 7-character columns), levels bottom up."""
    lines = ["<H2>72376 FGZ Flagstaff Observations at 12Z 16 Dec 2026</H2>", "<PRE>",
             "-" * 77,
             "   PRES   HGHT   TEMP   DWPT   RELH   MIXR   DRCT   SKNT   THTA   THTE   THTV",
             "    hPa     m      C      C      %    g/kg    deg   knot     K      K      K ",
             "-" * 77]
    for i in np.argsort(z):
        p = 1013.25 * (1 - 2.25577e-5 * z[i]) ** 5.25588
        speed = np.hypot(wx[i], wy[i]) / 0.514444
        frm = np.degrees(np.arctan2(-wx[i], -wy[i])) % 360
        lines.append(f"{p:7.1f}{z[i]:7.0f}{temperature_k[i] - 273.15:7.1f}{-10.0:7.1f}{50:7d}{1.0:7.2f}"
                     f"{frm:7.0f}{speed:7.0f}{290.0:7.1f}{300.0:7.1f}{291.0:7.1f}")
    lines += ["</PRE><H3>Station information and sounding indices</H3><PRE>", "   Station number: 72376"]
    Path(path).write_text("\n".join(lines) + "\n")


# -- a drop log written out as logger files ---------------------------------------------------------------------

TARGET = (35.0, -117.0)
BOOT_S = 250.0  # logger clock at full inflation
PWM = (1000.0, 2000.0)


def geodetic(log, z_ground: float):
    """lat, lon of the rows of a drop log with a GPS fix."""
    tr = log.trajectory
    g = np.isfinite(tr["x"])
    lat, lon, _ = pymap3d.enu2geodetic(tr["x"][g], tr["y"][g], np.zeros(g.sum()), TARGET[0], TARGET[1], z_ground)
    return g, np.asarray(lat), np.asarray(lon)


def drop_log_as_ulog(log, path: Path) -> None:
    tr = log.trajectory
    z_ground = log.meta["drop_zone_elevation_m"]
    g, lat, lon = geodetic(log, z_ground)
    us = np.round((tr["t"] + BOOT_S) * 1e6)
    gps = np.column_stack([us[g], lat, lon, tr["z"][g], tr["vy"][g], tr["vx"][g], -tr["vz"][g], np.full(g.sum(), 3)])
    imu = np.isfinite(tr["roll"])
    q = np.asarray(euler_to_quat(tr["roll"][imu], tr["pitch"][imu], tr["yaw"][imu])).T
    act = np.isfinite(tr["l1"])
    pwm = PWM[0] + (PWM[1] - PWM[0]) * np.column_stack([tr[f"l{k}"][act] for k in range(1, 5)])
    write_ulog(path, {
        "vehicle_gps_position": ([("uint64_t", "timestamp"), ("double", "latitude_deg"), ("double", "longitude_deg"),
                                  ("double", "altitude_msl_m"), ("float", "vel_n_m_s"), ("float", "vel_e_m_s"),
                                  ("float", "vel_d_m_s"), ("uint8_t", "fix_type")], gps),
        "vehicle_attitude": ([("uint64_t", "timestamp"), ("float[4]", "q")], np.column_stack([us[imu], q])),
        "sensor_combined": ([("uint64_t", "timestamp"), ("float[3]", "gyro_rad"), ("float[3]", "accelerometer_m_s2")],
                            np.column_stack([us[imu], tr["p"][imu], tr["q"][imu], tr["r"][imu], *accel(tr, imu)])),
        "actuator_outputs": ([("uint64_t", "timestamp"), ("float[4]", "output")], np.column_stack([us[act], pwm])),
    })


DF_FORMATS = {
    "GPS": ("QBBIHBcLLeffffB", "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,Yaw,U"),
    "ATT": ("QccccCCCCB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw,AEKF"),
    "IMU": ("QBffffffIIfBBHH", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz"),
    "RCOU": ("QHHHHHHHHHHHHHH", "TimeUS,C1,C2,C3,C4,C5,C6,C7,C8,C9,C10,C11,C12,C13,C14"),
}


def accel(tr: dict, rows) -> list[np.ndarray]:
    """The log's accelerometer columns at ``rows`` (hanging level, (0, 0, -9.8), where it has none)."""
    if "ax" in tr:
        return [tr[c][rows] for c in ("ax", "ay", "az")]
    n = len(tr["t"][rows])
    return [np.zeros(n), np.zeros(n), np.full(n, -9.8)]


def drop_log_as_dataflash(log, path: Path) -> None:
    tr = log.trajectory
    acc = accel(tr, np.ones(len(tr["t"]), bool))
    g, lat, lon = geodetic(log, log.meta["drop_zone_elevation_m"])
    rows = []
    gi = 0
    for i, t in enumerate(tr["t"]):
        us = int(round((t + BOOT_S) * 1e6))
        if g[i]:
            vx, vy = tr["vx"][i], tr["vy"][i]
            rows.append(("GPS", (us, 0, 3, 0, 0, 12, 1.0, lat[gi], lon[gi], tr["z"][i], float(np.hypot(vx, vy)),
                                 float(np.degrees(np.arctan2(vx, vy)) % 360), -tr["vz"][i], 0.0, 1)))
            gi += 1
        if np.isfinite(tr["roll"][i]):
            yaw = np.degrees(tr["yaw"][i]) % 360
            rows.append(("ATT", (us, 0.0, np.degrees(tr["roll"][i]), 0.0, np.degrees(tr["pitch"][i]), 0.0, yaw,
                                 0.0, 0.0, 0)))
            rows.append(("IMU", (us, 0, tr["p"][i], tr["q"][i], tr["r"][i], *(a[i] for a in acc), 0, 0, 25.0, 1, 1,
                                 400, 400)))
        if np.isfinite(tr["l1"][i]):
            pwm = [int(round(PWM[0] + (PWM[1] - PWM[0]) * tr[f"l{k}"][i])) for k in range(1, 5)]
            rows.append(("RCOU", (us, *pwm, *([1500] * 10))))
    write_dataflash(path, DF_FORMATS, rows)


ACTUATOR_MAP_ULOG = {f"l{k + 1}": {"output": f"output[{k}]", "pressurized": PWM[0], "vented": PWM[1]}
                     for k in range(4)}
ACTUATOR_MAP_DF = {f"l{k + 1}": {"output": f"C{k + 1}", "pressurized": PWM[0], "vented": PWM[1]} for k in range(4)}


def drop_log_as_csv(log, path: Path) -> None:
    """Generic CSV: time in ms on the logger clock, degrees, PWM outputs; empty where a sensor had no sample."""
    tr = log.trajectory
    g, lat, lon = geodetic(log, log.meta["drop_zone_elevation_m"])
    la, lo = np.full(len(g), np.nan), np.full(len(g), np.nan)
    la[g], lo[g] = lat, lon
    cols = {"time_ms": (tr["t"] + BOOT_S) * 1e3, "lat": la, "lon": lo, "alt": tr["z"], "vn": tr["vy"], "ve": tr["vx"],
            "vd": -tr["vz"], **{c: np.degrees(tr[c]) for c in ("roll", "pitch", "yaw", "p", "q", "r")},
            **{f"pwm{k}": PWM[0] + (PWM[1] - PWM[0]) * tr[f"l{k}"] for k in range(1, 5)},
            **{f"acc_{c}": tr[c] for c in ("ax", "ay", "az") if c in tr}}
    lines = [",".join(cols)]
    for i in range(len(g)):
        lines.append(",".join("" if not np.isfinite(v[i]) else f"{v[i]:.10f}" if c in ("lat", "lon") else f"{v[i]:.9g}"
                              for c, v in cols.items()))
    Path(path).write_text("\n".join(lines) + "\n")


CSV_MAP = {"columns": {"time": "time_ms", "time_unit": "ms", "lat": "lat", "lon": "lon", "alt_msl": "alt", "vn": "vn",
                       "ve": "ve", "vd": "vd", "roll": "roll", "pitch": "pitch", "yaw": "yaw", "p": "p", "q": "q",
                       "r": "r", "ax": "acc_ax", "ay": "acc_ay", "az": "acc_az", "angle_unit": "deg"},
           "actuators": {f"l{k}": {"output": f"pwm{k}", "pressurized": PWM[0], "vented": PWM[1]} for k in range(1, 5)}}
