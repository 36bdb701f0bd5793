"""Soundings as a drop log's ``wind.csv``: NCAR AVAPS dropsondes in the EOL sounding format, and radiosondes as the
University of Wyoming's text list.

EOL ("EOL Sounding Format/1.1", https://www.eol.ucar.edu/content/eol-sounding-file-format-v1.1 as described there):
header lines ``Name:  value`` up to a column header ``Time -- UTC -- Press Temp Dewpt RH Uwind Vwind Wspd Dir dZ
GeoPoAlt Lon Lat GPSAlt``, a units line and a dashed line, then whitespace-separated rows with -999 for missing
values; winds u (east), v (north) in m/s, pressure in mb, temperature in C, RH in %. Altitude: GPSAlt where valid,
else GeoPoAlt.

Wyoming (weather.uwyo.edu TEXT:LIST): between dashed lines a header ``PRES HGHT TEMP DWPT RELH MIXR DRCT SKNT ...``
and units, then fixed-width columns of 7 characters (blank = missing); wind from DRCT (deg, the direction it
blows from) at SKNT knots.

Levels are sorted by altitude; levels at the same altitude are averaged. Where the sounding has temperatures, the
ISA temperature offset of the drop's layer (mean of T - T_ISA(z) between the ground and the release) is recorded, so
it becomes the drop log's ``atmosphere.temperature_offset_k``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from chute_env.importers.records import LogImportError, read_text_lines, text_number

KT = 0.514444
EOL_NAMES = ("Press", "Temp", "Dewpt", "RH", "Uwind", "Vwind", "Wspd", "Dir", "dZ", "GeoPoAlt", "Lon", "Lat",
             "GPSAlt")
UWYO_NAMES = ("PRES", "HGHT", "TEMP", "DWPT", "RELH", "MIXR", "DRCT", "SKNT")



def read_eol(path: Path, lines: list[str] | None = None) -> dict[str, np.ndarray]:
    """Columns z (m MSL), wx, wy (m/s), pressure_pa, temperature_k, rh (0-1; NaN where missing) of an EOL file
    (``lines``: its text when already read)."""
    path = Path(path)
    lines = read_text_lines(path, "a sounding") if lines is None else lines
    head = next((k for k, ln in enumerate(lines) if ln.split()[:1] == ["Time"] and "Uwind" in ln), None)
    if head is None or not any("EOL Sounding Format" in ln for ln in lines[:head]):
        raise LogImportError(f"{path}: not an EOL sounding: no 'File Format/Version: EOL Sounding Format' line and "
                             "column header 'Time -- UTC -- Press ... Uwind Vwind ... GPSAlt'")
    names = [t for t in lines[head].split() if t not in ("Time", "--", "UTC")]
    if tuple(names) != EOL_NAMES:
        raise LogImportError(f"{path}: line {head + 1}: EOL columns {names}; expected {list(EOL_NAMES)}")
    rows = []
    for k, ln in enumerate(lines[head + 3:], start=head + 4):
        cells = ln.split()
        if not cells:
            continue
        if len(cells) != 4 + len(EOL_NAMES):
            raise LogImportError(f"{path}: line {k}: {len(cells)} fields, expected {4 + len(EOL_NAMES)} (truncated?)")
        rows.append([text_number(path, k, n, c) for n, c in zip(EOL_NAMES, cells[4:], strict=True)])
    if not rows:
        raise LogImportError(f"{path}: no data rows after the column header")
    a = np.array(rows)
    a[a <= -998.0] = np.nan
    col = {n: a[:, j] for j, n in enumerate(EOL_NAMES)}
    z = np.where(np.isfinite(col["GPSAlt"]), col["GPSAlt"], col["GeoPoAlt"])
    return _levels(path, z, col["Uwind"], col["Vwind"], col["Press"] * 100.0, col["Temp"] + 273.15,
                   col["RH"] / 100.0)


def read_uwyo(path: Path, lines: list[str] | None = None) -> dict[str, np.ndarray]:
    """The same columns from a University of Wyoming text sounding."""
    path = Path(path)
    lines = read_text_lines(path, "a sounding") if lines is None else lines
    head = next((k for k, ln in enumerate(lines) if tuple(ln.split()[:len(UWYO_NAMES)]) == UWYO_NAMES), None)
    if head is None:
        raise LogImportError(f"{path}: not a Wyoming text sounding: no column header "
                             f"'{' '.join(UWYO_NAMES)} ...' between dashed lines")
    rows = []
    for k, ln in enumerate(lines[head + 3:], start=head + 4):
        if not ln.strip() or ln.lstrip().startswith("-") or not ln[:7].strip()[:1].isdigit():
            if rows:
                break  # the station information block follows the table
            continue
        cells = [ln[7 * j:7 * j + 7].strip() for j in range(len(UWYO_NAMES))]
        rows.append([text_number(path, k, n, c) if c else math.nan for n, c in zip(UWYO_NAMES, cells, strict=True)])
    if not rows:
        raise LogImportError(f"{path}: no data rows after the column header")
    a = np.array(rows)
    col = {n: a[:, j] for j, n in enumerate(UWYO_NAMES)}
    speed, frm = col["SKNT"] * KT, np.radians(col["DRCT"])
    return _levels(path, col["HGHT"], -speed * np.sin(frm), -speed * np.cos(frm), col["PRES"] * 100.0,
                   col["TEMP"] + 273.15, col["RELH"] / 100.0)


def _levels(path: Path, z, wx, wy, p, temp, rh) -> dict[str, np.ndarray]:
    ok = np.isfinite(z) & np.isfinite(wx) & np.isfinite(wy)
    if ok.sum() < 2:
        raise LogImportError(f"{path}: {int(ok.sum())} levels with altitude and wind; need at least 2")
    z, cols = z[ok], {"wx": wx[ok], "wy": wy[ok], "pressure_pa": p[ok], "temperature_k": temp[ok], "rh": rh[ok]}
    zu, inv = np.unique(np.round(z, 1), return_inverse=True)
    out = {"z": zu}
    for c, v in cols.items():
        s = np.zeros(len(zu))
        n = np.zeros(len(zu))
        np.add.at(s, inv, np.nan_to_num(v))
        np.add.at(n, inv, np.isfinite(v))
        out[c] = np.where(n > 0, s / np.maximum(n, 1), np.nan)
    for c in ("pressure_pa", "temperature_k", "rh"):
        if not np.isfinite(out[c]).any():
            del out[c]
    return out


def isa_temperature_offset(sonde: dict, z_lo: float, z_hi: float) -> float | None:
    """Mean T - T_ISA(z) (K) of the sounding's levels in [z_lo, z_hi] m MSL."""
    from chute_env.atmosphere import measured_temperature_offset  # numba: imported only when it is needed

    if "temperature_k" not in sonde:
        return None
    m = (sonde["z"] >= z_lo) & (sonde["z"] <= z_hi)
    got = measured_temperature_offset(sonde["z"][m], sonde["temperature_k"][m])
    return None if got is None else got[0]


SONDE_FORMATS = {"eol": read_eol, "uwyo": read_uwyo}


def read_sonde(path: Path, fmt: str | None = None) -> tuple[dict, str]:
    """(columns, format) of a sounding; the format is guessed from the content when not given."""
    path = Path(path)
    lines = read_text_lines(path, "a sounding")
    if fmt is None:
        text = "\n".join(lines[:60])
        fmt = "eol" if "EOL Sounding Format" in text else "uwyo" if "PRES" in text and "SKNT" in text else None
        if fmt is None:
            raise LogImportError(f"{path}: not a sounding this tool reads (expected an EOL dropsonde file or a "
                                 f"Wyoming text list; formats: {sorted(SONDE_FORMATS)})")
    return SONDE_FORMATS[fmt](path, lines), fmt
