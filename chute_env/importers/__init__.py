"""Real data in: logger files and soundings as drop-log folders (``chute import-log``, docs/import.md).

One reader per logger format returns a :class:`~chute_env.importers.records.RawLog` (SI units, the logger's
clock); :func:`~chute_env.importers.build.build_drop_log` turns it into the drop-log format every other tool
reads (ENU metres around the target, the clock starting at full inflation, every assumption in meta.json).
"""

from __future__ import annotations

from pathlib import Path

from chute_env.importers.build import import_to_folder
from chute_env.importers.maps import ImportMap
from chute_env.importers.records import LogImportError, RawLog
from chute_env.importers.sondes import isa_temperature_offset, read_sonde

FORMATS = ("ulog", "dataflash", "flysight", "csv")


def read_raw(path: Path, fmt: str, *, import_map: ImportMap | None = None, allow_truncated: bool = False) -> RawLog:
    """The logger file ``path`` in format ``fmt`` (one of :data:`FORMATS`)."""
    path = Path(path)
    if not path.is_file():
        raise LogImportError(f"{path}: no such file")
    if fmt == "ulog":
        from chute_env.importers.ulog import read_ulog

        return read_ulog(path, allow_truncated=allow_truncated)
    if fmt == "dataflash":
        from chute_env.importers.dataflash import read_dataflash

        return read_dataflash(path, allow_truncated=allow_truncated)
    if fmt == "flysight":
        from chute_env.importers.textlogs import read_flysight

        return read_flysight(path)
    if fmt == "csv":
        from chute_env.importers.textlogs import read_csv

        columns = None if import_map is None else import_map.csv_columns()
        if columns is None:
            raise LogImportError(f"{path}: --format csv needs --map FILE with a 'columns' section naming the time, "
                                 "lat, lon and alt_msl columns")
        return read_csv(path, columns)
    raise LogImportError(f"--format {fmt!r}: allowed {list(FORMATS)}")


def import_log(path: Path, fmt: str, out: Path, *, target_latlon=None, drop_zone_elevation_m=None,
               release_time_s=None, sonde_path: Path | None = None, import_map: ImportMap | None = None,
               allow_truncated: bool = False) -> dict:
    """Read ``path``, build the drop log and write it as the folder ``out``; returns its meta.json content."""
    raw = read_raw(path, fmt, import_map=import_map, allow_truncated=allow_truncated)
    sonde, sonde_meta = None, None
    if sonde_path is not None:
        sonde, sonde_fmt = read_sonde(Path(sonde_path))
        sonde_meta = {"file": Path(sonde_path).name, "format": sonde_fmt, "levels": int(len(sonde["z"]))}
        alt = raw.gps.columns["alt_msl_m"]
        dt = isa_temperature_offset(sonde, float(alt.min()), float(alt.max()))
        if dt is not None:
            sonde_meta["temperature_offset_k"] = dt
    actuators = None if import_map is None else import_map.actuator_dict()
    return import_to_folder(raw, Path(out), target_latlon=target_latlon, drop_zone_elevation_m=drop_zone_elevation_m,
                            release_time_s=release_time_s, sonde=sonde, sonde_meta=sonde_meta,
                            actuator_map=actuators)
