"""Numerical weather forecasts (GFS-like fields on pressure levels) as a scenario's wind and atmosphere, through
xarray: GRIB2 with cfgrib (ecCodes), netCDF with netCDF4. The optional extra ``[weather]`` installs them.

Fields, by the names either convention uses: u and v wind (``u``/``v`` in cfgrib's GRIB names, ``ugrdprs``/
``vgrdprs`` in NOMADS netCDF, ``ua``/``va`` in CF/CMIP), temperature (``t``/``tmpprs``/``ta``) and geopotential
height (``gh``/``hgtprs``/``zg``; geopotential ``z`` in m^2/s^2 is divided by g0) on a pressure coordinate
(``isobaricInhPa``, ``lev``, ``level``, ``plev``; hPa, or Pa when the values exceed 2,000) and latitude/longitude
(0-360 or -180-180). The profile at the drop zone is the bilinear interpolation in latitude and longitude and the
linear interpolation in time (``valid_time`` or ``time``); the geopotential height is taken as the altitude above
MSL (they differ by under 0.1 % below 10 km).

The forecast error the episodes draw (:class:`chute_env.scenario.ForecastConfig`) can be set from the difference
of a forecast and a sounding of the same place and time (:func:`forecast_error`): the bias from the mean
difference, the random part from the rest, its altitude correlation from where the autocorrelation falls to 1/e.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from chute_env.importers.records import LogImportError
from chute_env.importers.sondes import isa_temperature_offset
from chute_env.params import validate_model
from chute_env.scenario import Scenario

G0 = 9.80665
NAMES = {"u": ("u", "ugrdprs", "ua", "UGRD"), "v": ("v", "vgrdprs", "va", "VGRD"), "t": ("t", "tmpprs", "ta", "TMP"),
         "gh": ("gh", "hgtprs", "zg", "HGT", "z")}
LEVELS = ("isobaricInhPa", "lev", "level", "plev", "pressure", "isobaric")
LATS, LONS, TIMES = ("latitude", "lat"), ("longitude", "lon"), ("valid_time", "time")
GRIB_SUFFIXES = (".grib2", ".grb2", ".grib", ".grb")


def _open(path: Path):
    try:
        import xarray as xr
    except ImportError:
        raise LogImportError("reading forecasts needs xarray: pip install 'chute-env[weather]'") from None
    engine = "cfgrib" if path.suffix.lower() in GRIB_SUFFIXES else None
    kw = {"backend_kwargs": {"indexpath": ""}} if engine == "cfgrib" else {}
    try:
        return xr.open_dataset(path, engine=engine, **kw)
    except (ValueError, OSError) as exc:
        raise LogImportError(f"{path}: not a readable {'GRIB' if engine else 'netCDF'} forecast ({exc}); "
                             f"GRIB needs 'chute-env[weather]' (cfgrib, ecCodes)") from None


def _find(path: Path, names, pool, what: str) -> str:
    for n in names:
        if n in pool:
            return n
    raise LogImportError(f"{path}: no {what} (looked for {list(names)}; the file has {sorted(pool)[:20]})")


def read_forecast(path: Path, lat: float, lon: float, when_unix_s: float | None = None) -> dict[str, np.ndarray]:
    """Columns z (m MSL), wx, wy (m/s), pressure_pa, temperature_k of the forecast at (lat, lon, time)."""
    path = Path(path)
    if not path.is_file():
        raise LogImportError(f"{path}: no such file")
    ds = _open(path)
    fields = {k: _find(path, v, ds.data_vars, f"{k} field") for k, v in NAMES.items()}
    coords = set(ds.coords) | set(ds.dims)
    lev, la, lo = (_find(path, n, coords, w) for n, w in ((LEVELS, "pressure coordinate"), (LATS, "latitude"),
                                                           (LONS, "longitude")))
    lons = ds[lo].values
    if lons.max() > 180.0 and lon < 0.0:
        lon += 360.0
    for name, v, grid in (("latitude", lat, ds[la].values), ("longitude", lon, lons)):
        if not grid.min() <= v <= grid.max():
            raise LogImportError(f"{path}: {name} {v:g} is outside the forecast grid [{grid.min():g}, {grid.max():g}]")
    at = {la: lat, lo: lon}
    tname = next((n for n in TIMES if n in ds.dims), None)
    if tname is not None and ds.sizes[tname] > 1:
        times = ds[tname].values.astype("datetime64[ns]").astype(np.int64) * 1e-9
        if when_unix_s is None or not times.min() <= when_unix_s <= times.max():
            raise LogImportError(f"{path}: the forecast has {ds.sizes[tname]} times, unix {times.min():.0f} to "
                                 f"{times.max():.0f}; give --time inside them (got {when_unix_s})")
        at[tname] = np.datetime64(int(when_unix_s * 1e9), "ns")
    point = ds[list(fields.values())].interp(at)
    p = np.asarray(point[lev].values, dtype=float)
    p = p if p.max() > 2000.0 else p * 100.0
    gh = np.asarray(point[fields["gh"]].values, dtype=float).ravel()
    if fields["gh"] == "z" or "m**2" in str(ds[fields["gh"]].attrs.get("units", "")):
        gh = gh / G0
    out = {"z": gh, "wx": np.asarray(point[fields["u"]].values, float).ravel(),
           "wy": np.asarray(point[fields["v"]].values, float).ravel(), "pressure_pa": p.ravel(),
           "temperature_k": np.asarray(point[fields["t"]].values, float).ravel()}
    bad = [k for k, v in out.items() if not np.all(np.isfinite(v))]
    if bad:
        raise LogImportError(f"{path}: forecast {bad} not finite at ({lat:g}, {lon:g}) (missing values there?)")
    order = np.argsort(out["z"])
    return {k: v[order] for k, v in out.items()}


def forecast_error(forecast: dict, sonde: dict) -> dict:
    """Forecast minus sounding on the sounding's levels inside both: mean (bias, per component), RMS of the
    rest, and the altitude over which that rest decorrelates (1/e of its autocorrelation); the figures for
    :class:`chute_env.scenario.ForecastConfig`."""
    z = sonde["z"][(sonde["z"] >= forecast["z"][0]) & (sonde["z"] <= forecast["z"][-1])]
    if len(z) < 5:
        raise LogImportError(f"forecast and sounding overlap on {len(z)} levels; need at least 5")
    d = np.stack([np.interp(z, forecast["z"], forecast[c]) - np.interp(z, sonde["z"], sonde[c]) for c in ("wx", "wy")],
                 axis=1)
    bias = d.mean(axis=0)
    rest = d - bias
    grid = np.arange(z[0], z[-1], 10.0)
    r = np.stack([np.interp(grid, z, rest[:, j]) for j in range(2)], axis=1)
    var = np.mean(r ** 2)
    ac = np.array([np.mean(r[:len(r) - k] * r[k:]) / var if var > 1e-12 else 1.0 for k in range(len(grid) // 2)])
    below = np.flatnonzero(ac < 1.0 / math.e)
    corr = float(10.0 * below[0]) if below.size else float(grid[-1] - grid[0])
    return {"levels": int(len(z)), "bias_mps": bias.tolist(), "bias_std_mps": float(np.sqrt(np.mean(bias ** 2))),
            "random_std_mps": float(np.sqrt(np.mean(rest ** 2))), "correlation_m": max(corr, 10.0)}


def forecast_scenario(base, forecast: dict, *, name: str, description: str, drop_zone_elevation_m: float | None,
                      error: dict | None = None):
    """``base`` (a Scenario) with the forecast's wind as a table above the drop zone, the ISA temperature offset of
    its lowest 3 km, and, given a forecast error, that error as the episodes' forecast model."""

    z_ground = base.drop_zone.elevation_m if drop_zone_elevation_m is None else drop_zone_elevation_m
    h = forecast["z"] - z_ground
    keep = (h >= -100.0) & (h <= 20000.0)
    if keep.sum() < 2:
        raise LogImportError(f"the forecast has {int(keep.sum())} levels between 100 m below and 20 km above the "
                             f"drop zone ({z_ground:g} m MSL); need 2")
    data = base.model_dump(mode="json")
    data["name"], data["description"] = name, description
    data["drop_zone"]["elevation_m"] = z_ground
    data["wind"] = {"type": "table", "z_agl_m": h[keep].tolist(), "wx_mps": forecast["wx"][keep].tolist(),
                    "wy_mps": forecast["wy"][keep].tolist()}
    dt = isa_temperature_offset(forecast, z_ground, z_ground + 3000.0)
    if dt is not None:
        data["atmosphere"]["temperature_offset_k"] = round(dt, 2)
    if error is not None:
        data["forecast"] |= {k: round(error[k], 3) for k in ("bias_std_mps", "random_std_mps", "correlation_m")}
    return validate_model(Scenario, data, source=f"forecast scenario {name}")
