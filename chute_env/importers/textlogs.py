"""Text logs: FlySight GPS CSV (FlySight 1 ``TRACK.CSV`` and FlySight 2 ``$``-tagged files) and a generic CSV whose
columns an import map names.

FlySight 1: a header line ``time,lat,lon,hMSL,velN,velE,velD,hAcc,vAcc,sAcc,heading,cAcc,gpsFix,numSV``, a units
line, then one row per fix with an ISO-8601 UTC time. FlySight 2: ``$FLYS``, ``$COL,GNSS,time,lat,lon,hMSL,velN,
velE,velD,...`` and ``$GNSS,...`` rows. GPS only (no attitude); fixes with ``gpsFix`` < 3 are dropped.
"""

from __future__ import annotations

import csv
import math
from datetime import datetime
from pathlib import Path

import numpy as np

from chute_env.droplog import ACCEL_COLUMNS
from chute_env.importers.records import LogImportError, RawLog, Series, read_text_lines, text_number

FLYSIGHT_FIELDS = ("time", "lat", "lon", "hMSL", "velN", "velE", "velD")


def _iso_to_unix(path: Path, line: int, text: str) -> float:
    try:
        return datetime.fromisoformat(text.strip().replace("Z", "+00:00")).timestamp()
    except ValueError:
        raise LogImportError(f"{path}: line {line}, field 'time': {text[:40]!r} is not an ISO-8601 time "
                             "(expected e.g. 2024-05-04T15:40:12.20Z)") from None



def read_flysight(path: Path) -> RawLog:
    """A FlySight 1 or 2 track (module docstring) as a :class:`RawLog`."""
    path = Path(path)
    lines = read_text_lines(path, "a text log")
    if lines and lines[0].startswith("$FLYS"):
        cols = next((ln.split(",")[2:] for ln in lines if ln.startswith("$COL,GNSS,")), None)
        if cols is None:
            raise LogImportError(f"{path}: FlySight 2 file without a '$COL,GNSS,...' line naming the GNSS fields")
        rows = [(k + 1, ln.split(",")[1:]) for k, ln in enumerate(lines) if ln.startswith("$GNSS,")]
    else:
        cols = [c.strip() for c in lines[0].split(",")] if lines else []
        rows = [(k + 1, ln.split(",")) for k, ln in enumerate(lines[2:], start=2) if ln.strip()]
    missing = [f for f in FLYSIGHT_FIELDS if f not in cols]
    if missing:
        raise LogImportError(f"{path}: not a FlySight track: header lacks {missing} (expected the fields "
                             f"{','.join(FLYSIGHT_FIELDS)},...; found {','.join(cols)[:80]!r})")
    idx = {f: cols.index(f) for f in cols}
    t, vals, dropped = [], {f: [] for f in FLYSIGHT_FIELDS[1:]}, 0
    for line, cells in rows:
        if len(cells) < len(cols):
            raise LogImportError(f"{path}: line {line}: {len(cells)} fields, the header has {len(cols)} "
                                 "(truncated?)")
        if "gpsFix" in idx and cells[idx["gpsFix"]].strip() and text_number(path, line, "gpsFix",
                                                                          cells[idx["gpsFix"]]) < 3:
            dropped += 1
            continue
        t.append(_iso_to_unix(path, line, cells[idx["time"]]))
        for f in vals:
            vals[f].append(text_number(path, line, f, cells[idx[f]]))
    if not t:
        raise LogImportError(f"{path}: no GPS fixes (rows with a 3-D fix)")
    t = np.array(t)
    gps = Series(t - t[0], {"lat_deg": np.array(vals["lat"]), "lon_deg": np.array(vals["lon"]),
                            "alt_msl_m": np.array(vals["hMSL"]), "vn": np.array(vals["velN"]),
                            "ve": np.array(vals["velE"]), "vd": np.array(vals["velD"])})
    return RawLog(path=path, format="flysight", gps=gps, utc_at_clock_zero_s=float(t[0]),
                  notes=[f"FlySight: GPS only; {dropped} rows without a 3-D fix dropped"])


def _csv_cells(path: Path, reader, header: list[str], wanted: dict[str, str], iso_time: bool) -> dict[str, list]:
    """The wanted columns' cells as numbers (NaN where empty; the time required on every row)."""
    idx = {field: header.index(name) for field, name in wanted.items()}
    data = {field: [] for field in idx}
    for line, cells in enumerate(reader, start=2):
        if not cells:
            continue
        if len(cells) != len(header):
            raise LogImportError(f"{path}: line {line}: {len(cells)} cells, the header has {len(header)} "
                                 "(truncated?)")
        for field, j in idx.items():
            cell = cells[j].strip()
            if field == "time" and iso_time:
                data[field].append(_iso_to_unix(path, line, cell))
            elif cell == "":
                if field == "time":
                    raise LogImportError(f"{path}: line {line}, column {wanted['time']!r}: empty; the time is "
                                         "required on every row")
                data[field].append(math.nan)
            else:
                data[field].append(text_number(path, line, wanted[field], cell))
    return data


def read_csv(path: Path, columns) -> RawLog:
    """A generic CSV log: ``columns`` (an :class:`~chute_env.importers.maps.CsvColumns`) names the time, GPS,
    attitude, rate and actuator columns and their units; empty cells are samples a sensor did not have."""
    path = Path(path)
    lines = read_text_lines(path, "a text log")
    reader = csv.reader(lines, delimiter=columns.delimiter)
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise LogImportError(f"{path}: empty file, expected a header line") from None
    wanted = columns.named_columns()
    missing = [f"{field} = {name!r}" for field, name in wanted.items() if name not in header]
    if missing:
        raise LogImportError(f"{path}: line 1: the import map's column(s) {', '.join(missing)} are not in the header "
                             f"({','.join(header)[:100]!r})")
    data = _csv_cells(path, reader, header, wanted, columns.time_unit == "iso8601")
    arr = {f: np.array(v, dtype=float) for f, v in data.items()}
    t = arr.pop("time") * {"s": 1.0, "ms": 1e-3, "us": 1e-6, "iso8601": 1.0}[columns.time_unit]
    utc = float(t[0]) if columns.time_unit == "iso8601" else None
    if utc is not None:
        t = t - utc
    back = np.flatnonzero(np.diff(t) <= 0.0)
    if back.size:
        raise LogImportError(f"{path}: line {int(back[0]) + 3}, column {wanted['time']!r}: time "
                             f"{t[back[0] + 1]:.6f} s does not increase (previous row {t[back[0]]:.6f} s)")

    def series(fields, scale=1.0):
        present = [f for f in fields if f in arr]
        if not present:
            return None
        m = np.all([np.isfinite(arr[f]) for f in present], axis=0)
        return Series(t[m], {f: arr[f][m] * scale for f in present})

    gps = series(["lat", "lon", "alt_msl", "vn", "ve", "vd"])
    if gps is None or len(gps.t) == 0:
        raise LogImportError(f"{path}: no row has all of the GPS columns {wanted.get('lat')!r}, "
                             f"{wanted.get('lon')!r}, {wanted.get('alt_msl')!r}")
    gps.columns = {{"lat": "lat_deg", "lon": "lon_deg", "alt_msl": "alt_msl_m"}.get(c, c): v
                   for c, v in gps.columns.items()}
    angle = math.pi / 180.0 if columns.angle_unit == "deg" else 1.0
    raw = RawLog(path=path, format="csv", gps=gps, utc_at_clock_zero_s=utc,
                 attitude=series(["roll", "pitch", "yaw"], angle), rates=series(["p", "q", "r"], angle),
                 accel=series(list(ACCEL_COLUMNS)), notes=[f"CSV: columns {wanted}"])
    outputs = [f for f in arr if f.startswith("output:")]
    if outputs:
        m = np.all([np.isfinite(arr[f]) for f in outputs], axis=0)
        raw.actuators = Series(t[m], {f.split(":", 1)[1]: arr[f][m] for f in outputs})
    return raw
