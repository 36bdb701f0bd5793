"""The drop-log folder format (docs/drop-log.md): trajectory.csv, wind.csv and meta.json.

Writers never leave a partial or mixed folder: the whole folder is written beside the target and swapped in
(:func:`chute_env.fileio.replace_folder`); they refuse values their own reader would reject. Readers accept missing
optional columns and empty cells (measured logs at other rates), and reject malformed files, and a meta.json of
another format version or kind, with an error naming the file, line and column (or key).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chute_env.fileio import replace_folder, write_file
from chute_env.params import ConfigError, SystemParams, validate_model
from chute_env.yamlio import short_repr

FORMAT_VERSION = 1
KINDS = ("simulated", "measured")
MAX_META_BYTES = 10_000_000
# How an output folder is recognised as a drop log (chute_env.fileio.replace_folder / check_output_folder).
DROP_LOG_FOLDER = {"marker": "meta.json", "what": "a drop-log folder"}
TRAJECTORY_COLUMNS = ("t", "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "p", "q", "r",
                      "l1", "l2", "l3", "l4", "action")
# True wind at the system (simulated logs only, m/s ENU); for a whole airdrop (chute airdrop) also the phase (code
# in meta "phases": 0 separation, 1 deployment, 2 inflation, 3 descent), the riser force on the load (N) and the
# canopy's projected diameter (m).
# A cluster (chute simulate --system) also logs each canopy's centre (m, ENU as x, y, z) and riser tension (N).
MAX_CLUSTER_CANOPIES = 8
CLUSTER_COLUMNS = tuple(f"canopy{k}_{c}" for k in range(1, MAX_CLUSTER_CANOPIES + 1)
                        for c in ("x", "y", "z", "tension_n"))
# Accelerometers (a measured log's IMU, on its clock): the specific force at the container, body {b} (m/s^2).
ACCEL_COLUMNS = ("ax", "ay", "az")
OPTIONAL_COLUMNS = ("wx", "wy", "wz", "phase", "force_n", "canopy_diameter_m") + ACCEL_COLUMNS + CLUSTER_COLUMNS
PHASES = ("separation", "deployment", "inflation", "descent")  # the names of the phase column's codes 0-3
HELD_COLUMNS = ("action", "phase")  # integer codes: held from their last change, never interpolated
WIND_COLUMNS = ("z", "wx", "wy")
WIND_OPTIONAL_COLUMNS = ("pressure_pa", "temperature_k", "rh")  # a sounding's thermodynamics, where it has them
# Plausible ranges per column; a value outside is an error naming file, line and column.
COLUMN_RANGES = {
    "t": (0.0, 1e5), "x": (-1e6, 1e6), "y": (-1e6, 1e6), "z": (-1000.0, 30000.0),
    "vx": (-200.0, 200.0), "vy": (-200.0, 200.0), "vz": (-200.0, 200.0),
    "roll": (-math.pi - 1e-6, math.pi + 1e-6), "pitch": (-math.pi / 2 - 1e-6, math.pi / 2 + 1e-6),
    "yaw": (-math.pi - 1e-6, math.pi + 1e-6), "p": (-50.0, 50.0), "q": (-50.0, 50.0), "r": (-50.0, 50.0),
    "l1": (-0.01, 1.01), "l2": (-0.01, 1.01), "l3": (-0.01, 1.01), "l4": (-0.01, 1.01), "action": (0, 8),
    "wx": (-100.0, 100.0), "wy": (-100.0, 100.0), "wz": (-100.0, 100.0),
    "ax": (-500.0, 500.0), "ay": (-500.0, 500.0), "az": (-500.0, 500.0),
    "phase": (0, 3), "force_n": (-1e7, 1e7), "canopy_diameter_m": (0.0, 200.0),
    "pressure_pa": (100.0, 120000.0), "temperature_k": (150.0, 350.0), "rh": (0.0, 1.05),
    **{c: ((0.0, 1e8) if c.endswith("tension_n") else (-1000.0, 30000.0) if c.endswith("_z") else (-1e6, 1e6))
       for c in CLUSTER_COLUMNS},
}


class DropLogError(ValueError):
    """A drop log cannot be read; the message names the file, line and column."""


@dataclass
class DropLog:
    """A drop log in memory: columns as float arrays (NaN where a cell was empty)."""

    trajectory: dict[str, np.ndarray]
    wind: dict[str, np.ndarray]
    meta: dict
    path: Path | None = None


def _csv_text(columns: dict[str, np.ndarray], names) -> str:
    lines = [",".join(names)]
    arrays = [np.asarray(columns[c]) for c in names]
    n = len(arrays[0])
    for i in range(n):
        cells = []
        for c, a in zip(names, arrays, strict=True):
            v = a[i]
            if c in HELD_COLUMNS:
                cells.append("" if not np.isfinite(v) else str(int(v)))
            else:
                cells.append("" if not np.isfinite(v) else f"{float(v):.9g}")
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def write_drop_log(folder: Path, trajectory: dict, wind: dict, meta: dict) -> Path:
    """Write a drop log as the folder ``folder``: built beside it and swapped in whole, replacing an earlier drop
    log there (never a folder of other files)."""
    folder = Path(folder)
    texts = drop_log_texts(trajectory, wind, meta)
    with replace_folder(folder, **DROP_LOG_FOLDER) as tmp:
        write_drop_log_files(tmp, texts)
    return folder


def drop_log_texts(trajectory: dict, wind: dict, meta: dict) -> dict[str, str]:
    """The three files' texts, checked first: required columns, every value one the reader accepts."""
    for c in TRAJECTORY_COLUMNS:
        if c not in trajectory:
            raise DropLogError(f"write_drop_log: trajectory lacks required column {c!r}")
    names = list(TRAJECTORY_COLUMNS) + [c for c in OPTIONAL_COLUMNS if c in trajectory]
    wind_names = list(WIND_COLUMNS) + [c for c in WIND_OPTIONAL_COLUMNS if c in wind]
    for file, cols, keys in (("trajectory.csv", trajectory, names), ("wind.csv", wind, wind_names)):
        for c in keys:
            v = np.asarray(cols[c], dtype=float)
            lo, hi = COLUMN_RANGES[c]
            bad = np.flatnonzero(np.isinf(v) | (np.isfinite(v) & ((v < lo) | (v > hi))))
            if bad.size:
                raise DropLogError(f"write_drop_log: {file} column {c!r} row {int(bad[0])}: {v[bad[0]]} outside the "
                                   f"range the format allows [{lo}, {hi}]")
    meta_text = json.dumps({"format_version": FORMAT_VERSION, **meta}, indent=2, default=_json_default) + "\n"
    check_meta(json.loads(meta_text), "write_drop_log: meta.json")  # what a reader of the file will see
    return {
        "trajectory.csv": _csv_text(trajectory, names),
        "wind.csv": _csv_text(wind, wind_names),
        "meta.json": meta_text,
    }


def write_drop_log_files(folder: Path, texts: dict[str, str]) -> None:
    """Write the texts of :func:`drop_log_texts` into a new folder that the caller swaps in."""
    for name, text in texts.items():
        write_file(Path(folder) / name, text)


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _read_csv(path: Path, required: tuple[str, ...], known: tuple[str, ...]) -> dict[str, np.ndarray]:
    """A drop-log CSV as columns; any malformed byte, cell or row is a DropLogError naming file, line, column."""
    if not path.is_file():
        raise DropLogError(f"{path}: missing file")
    try:
        return _parse_csv(path, required, known)
    except UnicodeDecodeError as exc:
        raise DropLogError(f"{path}: not UTF-8 text (byte {exc.start} of a block): {exc.reason}") from None


def _csv_rows(reader, path: Path):
    while True:
        try:
            yield next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            raise DropLogError(f"{path}: line {reader.line_num}: malformed CSV: {exc}") from None


def _parse_csv(path: Path, required: tuple[str, ...], known: tuple[str, ...]) -> dict[str, np.ndarray]:
    with path.open(newline="", encoding="utf-8") as f:
        reader = _csv_rows(csv.reader(f), path)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise DropLogError(f"{path}: line 1: empty file, expected a header") from None
        for c in required:
            if c not in header:
                raise DropLogError(f"{path}: line 1: required column {c!r} missing (header: {short_repr(header)})")
        dup = {c for c in header if header.count(c) > 1}
        if dup:
            raise DropLogError(f"{path}: line 1: duplicate column(s) {short_repr(sorted(dup))}")
        unknown = [c for c in header if c not in known]
        if unknown:
            raise DropLogError(f"{path}: line 1: unknown column(s) {short_repr(unknown)}; known: {list(known)}")
        rows = []
        for lineno, row in enumerate(reader, start=2):
            if not row:
                continue
            if len(row) != len(header):
                raise DropLogError(f"{path}: line {lineno}: {len(row)} cells, header has {len(header)}")
            vals = []
            for c, cell in zip(header, row, strict=True):
                cell = cell.strip()
                if cell == "":
                    vals.append(math.nan)
                    continue
                try:
                    v = float(cell)
                except ValueError:
                    raise DropLogError(f"{path}: line {lineno}, column {c!r}: {short_repr(cell, 40)} is not a "
                                       "number") from None
                if not math.isfinite(v):
                    raise DropLogError(f"{path}: line {lineno}, column {c!r}: {cell!r} is not finite")
                lo, hi = COLUMN_RANGES.get(c, (-math.inf, math.inf))
                if not lo <= v <= hi:
                    raise DropLogError(f"{path}: line {lineno}, column {c!r}: {v} outside the plausible range "
                                       f"[{lo}, {hi}]")
                if c == "action" and v != int(v):
                    raise DropLogError(f"{path}: line {lineno}, column 'action': {cell!r} is not an integer 0-8")
                vals.append(v)
            rows.append(vals)
    data = np.array(rows, dtype=float).reshape(-1, len(header))
    return {c: data[:, j] for j, c in enumerate(header)}


def _check_increasing(path: Path, col: str, values: np.ndarray) -> None:
    if np.any(np.isnan(values)):
        i = int(np.argmax(np.isnan(values)))
        raise DropLogError(f"{path}: line {i + 2}, column {col!r}: empty cell; {col} is required on every row")
    bad = np.flatnonzero(np.diff(values) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise DropLogError(f"{path}: line {i + 2}, column {col!r}: {values[i]} does not increase "
                           f"(previous row {values[i - 1]})")


def read_drop_log(folder: Path) -> DropLog:
    """Read and check a drop-log folder."""
    folder = Path(folder)
    if not folder.is_dir():
        raise DropLogError(f"{folder}: not a drop-log folder")
    traj_path, wind_path, meta_path = folder / "trajectory.csv", folder / "wind.csv", folder / "meta.json"
    traj = _read_csv(traj_path, ("t",), TRAJECTORY_COLUMNS + OPTIONAL_COLUMNS)
    _check_increasing(traj_path, "t", traj["t"])
    wind = _read_csv(wind_path, WIND_COLUMNS, WIND_COLUMNS + WIND_OPTIONAL_COLUMNS)
    _check_increasing(wind_path, "z", wind["z"])
    if not meta_path.is_file():
        raise DropLogError(f"{meta_path}: missing file")
    if meta_path.stat().st_size > MAX_META_BYTES:
        raise DropLogError(f"{meta_path}: {meta_path.stat().st_size:,} bytes; meta.json is at most {MAX_META_BYTES:,}")
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise DropLogError(f"{meta_path}: line {exc.lineno}, column {exc.colno}: invalid JSON: {exc.msg}") from None
    except UnicodeDecodeError as exc:
        raise DropLogError(f"{meta_path}: not UTF-8 text (byte {exc.start})") from None
    except RecursionError:
        raise DropLogError(f"{meta_path}: nested too deep to be a drop-log meta.json") from None
    check_meta(meta, str(meta_path))
    return DropLog(traj, wind, meta, folder)


def _number(meta: dict, key: str, where: str, lo: float, hi: float) -> None:
    v = meta[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
        raise DropLogError(f"{where}: key {key!r} = {short_repr(v)}: expected a number in [{lo}, {hi}]")


def check_meta(meta: object, where: str) -> None:
    """The keys every reader relies on: format_version (this reader's), kind, and -- where present -- the drop-zone
    elevation (m MSL), the target [east, north] (m), the atmosphere and the system, with their types and ranges."""
    from chute_env.atmosphere import ATMOSPHERE_MODELS  # numba: imported only when a log is read

    if not isinstance(meta, dict):
        raise DropLogError(f"{where}: line 1: top level must be an object")
    if "format_version" not in meta:
        raise DropLogError(f"{where}: key 'format_version' is required (this reader reads version {FORMAT_VERSION})")
    fv = meta["format_version"]
    if isinstance(fv, bool) or fv != FORMAT_VERSION:
        raise DropLogError(f"{where}: format_version = {short_repr(fv)}: this reader reads version {FORMAT_VERSION} "
                           "only")
    if meta.get("kind") not in KINDS:
        raise DropLogError(f"{where}: kind = {short_repr(meta.get('kind'))}: allowed {list(KINDS)}")
    if "drop_zone_elevation_m" in meta:
        _number(meta, "drop_zone_elevation_m", where, -500.0, 9000.0)
    if "target_m" in meta:
        t = meta["target_m"]
        if not (isinstance(t, list) and len(t) == 2 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and abs(v) <= 1e6
                for v in t)):
            raise DropLogError(f"{where}: key 'target_m' = {short_repr(t)}: expected [east, north] in m, each within "
                               "+-1e6")
    if "atmosphere" in meta:
        atm = meta["atmosphere"]
        if not isinstance(atm, dict):
            raise DropLogError(f"{where}: key 'atmosphere' = {short_repr(atm)}: expected an object")
        if atm.get("model", "isa") not in ATMOSPHERE_MODELS:
            raise DropLogError(f"{where}: atmosphere.model = {short_repr(atm.get('model'))}: allowed "
                               f"{sorted(ATMOSPHERE_MODELS)}")
        if "temperature_offset_k" in atm:
            _number(atm, "temperature_offset_k", f"{where}: atmosphere", -50.0, 50.0)
    if "system" in meta:
        try:
            validate_model(SystemParams, meta["system"], source=f"{where}: system")
        except ConfigError as exc:
            raise DropLogError(str(exc)) from None


def resample(columns: dict[str, np.ndarray], rate_hz: float) -> dict[str, np.ndarray]:
    """Columns on a uniform time grid t = 0, 1/rate, ... plus the last sample (linear; angles unwrapped)."""
    t = columns["t"]
    grid = np.arange(0.0, t[-1], 1.0 / rate_hz)
    if len(grid) and t[-1] - grid[-1] < 1e-6:  # the last sample within round-off of a grid time: one row, not two
        grid = grid[:-1]
    grid = np.append(grid, t[-1])
    return resample_at(columns, grid)


def resample_at(columns: dict[str, np.ndarray], grid: np.ndarray) -> dict[str, np.ndarray]:
    """1-D columns at the times ``grid``: linear, roll and yaw unwrapped, the action held from its last change."""
    t = columns["t"]
    out = {"t": grid}
    for c, v in columns.items():
        if c == "t" or np.ndim(v) != 1:
            continue
        if c in HELD_COLUMNS:
            out[c] = v[np.clip(np.searchsorted(t, grid, side="right") - 1, 0, len(t) - 1)]
        elif c in ("roll", "yaw"):
            out[c] = np.angle(np.exp(1j * np.interp(grid, t, np.unwrap(v))))
        else:
            out[c] = np.interp(grid, t, v)
    return out
