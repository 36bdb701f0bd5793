"""Import speed of a long flight-controller log (a benchmark, not a test): ``python -m tests.bench_import``.

A 30-minute log at 50 Hz (GPS, attitude, gyro and actuator outputs, 90,000 samples each): 5 minutes on the ground,
a climb, level flight at 60 m/s, the release, a 4 s opening, the descent at 8.5 m/s, and the ground until the
end. Written as ULog, DataFlash and CSV by tests/logfiles.py, then timed through ``import_log`` (release detected).
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np

from chute_env.droplog import DropLog
from chute_env.importers import import_log
from chute_env.importers.maps import ImportMap

from . import logfiles as lf

RATE_HZ, DURATION_S, Z_GROUND = 50.0, 1800.0, 150.0


def flight_log() -> DropLog:
    """The 30-minute flight as a drop-log-like table (t from 0, every sensor on every row)."""
    t = np.arange(0.0, DURATION_S, 1.0 / RATE_HZ)
    t_climb, t_release, v_descent = 300.0, 1500.0, 8.5
    z_top = Z_GROUND + 1500.0
    climb_end = t_climb + (z_top - Z_GROUND) / 5.0
    fall = t - t_release
    vz_open = -v_descent + (-25.0 + v_descent) * np.exp(-2.0 * np.maximum(fall - 2.5, 0.0))
    vz = np.select([t < t_climb, t < climb_end, t < t_release, fall < 2.5], [0.0, 5.0, 0.0, -9.8 * fall], vz_open)
    z = Z_GROUND + np.cumsum(vz) / RATE_HZ
    landed = z <= Z_GROUND
    landed[: int(t_release * RATE_HZ)] = False
    first = int(np.argmax(landed))
    vz[first:], z[first:] = 0.0, Z_GROUND
    vx = np.where((t >= t_climb) & (t < t_release), 60.0, np.where(t >= t_release, 6.0, 0.0))
    vx[first:] = 0.0
    x = np.cumsum(vx) / RATE_HZ - 60.0 * (t_release - t_climb)
    n = len(t)
    tr = {"t": t, "x": x, "y": np.zeros(n), "z": z, "vx": vx, "vy": np.zeros(n), "vz": vz,
          "roll": 0.02 * np.sin(0.7 * t), "pitch": 0.02 * np.cos(0.7 * t), "yaw": np.angle(np.exp(0.01j * t)),
          "p": 0.014 * np.cos(0.7 * t), "q": -0.014 * np.sin(0.7 * t), "r": np.full(n, 0.01),
          **{f"l{k}": np.zeros(n) for k in range(1, 5)}}
    return DropLog(tr, {}, {"drop_zone_elevation_m": Z_GROUND})


def main() -> None:
    log = flight_log()
    out = {"samples_per_sensor": len(log.trajectory["t"]), "duration_s": DURATION_S, "rate_hz": RATE_HZ}
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        lf.drop_log_as_ulog(log, d / "long.ulg")
        lf.drop_log_as_dataflash(log, d / "long.bin")
        lf.drop_log_as_csv(log, d / "long.csv")
        for fmt, name, imap in (("ulog", "long.ulg", {"actuators": lf.ACTUATOR_MAP_ULOG}),
                                ("dataflash", "long.bin", {"actuators": lf.ACTUATOR_MAP_DF}), ("csv", "long.csv",
                                                                                               lf.CSV_MAP)):
            t0 = time.perf_counter()
            meta = import_log(d / name, fmt, d / f"out_{fmt}", import_map=ImportMap.model_validate(imap))
            out[f"{fmt}_import_s"] = round(time.perf_counter() - t0, 2)
            out[f"{fmt}_file_mb"] = round((d / name).stat().st_size / 1e6, 1)
            out[f"{fmt}_release_log_time_s"] = meta["import"]["release_log_time_s"] - lf.BOOT_S
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
