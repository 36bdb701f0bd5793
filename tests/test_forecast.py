"""Forecasts in (chute forecast): GFS-like fields written as netCDF (netCDF4, the NOMADS layout) and GRIB2 (ecCodes,
from its pressure-level sample), read at a drop zone, turned into a scenario; the forecast error against a sounding."""

import json

import numpy as np
import pytest

from chute_env.cli import main
from chute_env.importers.forecast import forecast_error, read_forecast
from chute_env.importers.records import LogImportError
from chute_env.scenario import load_scenario

netCDF4 = pytest.importorskip("netCDF4")
pytest.importorskip("xarray")

LEVELS_HPA = np.array([1000.0, 925.0, 850.0, 700.0, 600.0, 500.0])
LATS, LONS = np.array([34.0, 34.5, 35.0, 35.5, 36.0]), np.array([242.0, 242.5, 243.0, 243.5, 244.0])  # 0-360


def _isa_height(p_hpa):
    return 44330.8 * (1.0 - (p_hpa / 1013.25) ** 0.190263)


def _fields(lat, lon, gh):
    """The analytic forecast: linear in latitude and longitude, so bilinear interpolation is exact."""
    u = 5.0 + 0.002 * gh + 0.4 * (lat - 35.0)
    v = -2.0 + 0.0005 * gh + 0.3 * (lon - 243.0)
    t = 288.15 - 0.0065 * gh + 4.0
    return u, v, t


def _grid():
    gh = _isa_height(LEVELS_HPA)[:, None, None] + np.zeros((1, len(LATS), len(LONS)))
    lat = LATS[None, :, None] + np.zeros_like(gh)
    lon = LONS[None, None, :] + np.zeros_like(gh)
    return gh, (*_fields(lat, lon, gh),)


def write_nomads_netcdf(path):
    gh, (u, v, t) = _grid()
    with netCDF4.Dataset(path, "w") as ds:
        ds.createDimension("time", 1)
        for name, values in (("lev", LEVELS_HPA), ("lat", LATS), ("lon", LONS)):
            ds.createDimension(name, len(values))
            var = ds.createVariable(name, "f8", (name,))
            var[:] = values
        ds["lev"].units = "millibar"
        tv = ds.createVariable("time", "f8", ("time",))
        tv.units, tv[:] = "hours since 2026-12-16 00:00:00", [12.0]
        for name, values in (("ugrdprs", u), ("vgrdprs", v), ("tmpprs", t), ("hgtprs", gh)):
            var = ds.createVariable(name, "f4", ("time", "lev", "lat", "lon"))
            var[:] = values[None]


def write_grib2(path):
    eccodes = pytest.importorskip("eccodes")
    gh, (u, v, t) = _grid()
    with open(path, "wb") as f:
        for k, level in enumerate(LEVELS_HPA):
            for short, values in (("u", u), ("v", v), ("t", t), ("gh", gh)):
                h = eccodes.codes_grib_new_from_samples("regular_ll_pl_grib2")
                for key, val in (("Ni", len(LONS)), ("Nj", len(LATS)),
                                 ("latitudeOfFirstGridPointInDegrees", LATS[-1]),
                                 ("longitudeOfFirstGridPointInDegrees", LONS[0]),
                                 ("latitudeOfLastGridPointInDegrees", LATS[0]),
                                 ("longitudeOfLastGridPointInDegrees", LONS[-1]),
                                 ("iDirectionIncrementInDegrees", 0.5), ("jDirectionIncrementInDegrees", 0.5),
                                 ("dataDate", 20261216), ("dataTime", 1200), ("typeOfLevel", "isobaricInhPa"),
                                 ("level", int(level)), ("shortName", short), ("bitsPerValue", 24)):
                    eccodes.codes_set(h, key, val)
                eccodes.codes_set_values(h, values[k][::-1].ravel())  # rows north to south
                eccodes.codes_write(h, f)
                eccodes.codes_release(h)


@pytest.mark.parametrize("fmt", ["netcdf", "grib2"])
def test_forecast_profile_at_the_drop_zone(tmp_path, fmt):
    path = tmp_path / ("gfs.nc" if fmt == "netcdf" else "gfs.grib2")
    (write_nomads_netcdf if fmt == "netcdf" else write_grib2)(path)
    lat, lon = 35.3, -116.8  # a west longitude against a 0-360 grid
    fc = read_forecast(path, lat, lon)
    gh = _isa_height(LEVELS_HPA)  # heights increase as the pressure falls
    assert np.allclose(fc["z"], gh, atol=0.05)
    u, v, t = _fields(lat, lon + 360.0, gh)
    tol = 1e-4 if fmt == "netcdf" else 2e-3  # GRIB packs 24 bits
    assert np.abs(fc["wx"] - u).max() < tol and np.abs(fc["wy"] - v).max() < tol
    assert np.abs(fc["temperature_k"] - t).max() < 10 * tol
    assert np.allclose(fc["pressure_pa"], LEVELS_HPA * 100.0)
    with pytest.raises(LogImportError, match="latitude 40 is outside the forecast grid"):
        read_forecast(path, 40.0, lon)


def test_cli_writes_a_scenario_from_a_forecast_and_its_error_from_a_sounding(tmp_path, capsys):
    from . import logfiles as lf

    write_nomads_netcdf(tmp_path / "gfs.nc")
    lat, lon = 35.3, -116.8
    fc = read_forecast(tmp_path / "gfs.nc", lat, lon)
    z = np.arange(300.0, 5000.0, 50.0)
    rng = np.random.default_rng(0)
    noise = np.cumsum(rng.normal(0, 0.1, (len(z), 2)), axis=0)
    noise -= noise.mean(axis=0)
    wx = np.interp(z, fc["z"], fc["wx"]) - 1.0 + noise[:, 0]  # the forecast is 1 m/s too strong from the west
    wy = np.interp(z, fc["z"], fc["wy"]) + 0.5 + noise[:, 1]
    lf.write_eol(tmp_path / "sonde.eol", z, wx, wy, 288.15 - 0.0065 * z + 4.0)
    out = tmp_path / "gfs_dz.yaml"
    rc = main(["forecast", str(tmp_path / "gfs.nc"), "--at", f"{lat},{lon}", "--drop-zone-elevation", "300",
               "--sonde", str(tmp_path / "sonde.eol"), "--out", str(out)])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    err = summary["forecast_error"]
    assert err["bias_mps"] == pytest.approx([1.0, -0.5], abs=0.05)
    assert err["random_std_mps"] == pytest.approx(float(np.sqrt(np.mean(noise ** 2))), rel=0.1)
    scen = load_scenario(out)
    assert scen.drop_zone.elevation_m == 300.0 and scen.wind.type == "table"
    assert scen.atmosphere.temperature_offset_k == pytest.approx(4.0, abs=0.05)
    assert scen.forecast.bias_std_mps == pytest.approx(err["bias_std_mps"], abs=1e-3)
    prof = scen.wind.profile(300.0)
    assert np.allclose(prof(fc["z"][1:4])[:, 0], fc["wx"][1:4], atol=1e-6)
    bad = ["forecast", str(tmp_path / "sonde.eol"), "--at", f"{lat},{lon}", "--out", str(tmp_path / "x.yaml")]
    assert main(bad) == 2
    assert "not a readable netCDF forecast" in capsys.readouterr().err and not (tmp_path / "x.yaml").exists()


def test_forecast_error_of_an_exact_forecast_is_zero():
    z = np.linspace(0.0, 3000.0, 31)
    fc = {"z": z, "wx": np.sin(z / 500.0), "wy": np.cos(z / 700.0)}
    err = forecast_error(fc, dict(fc))
    assert err["bias_std_mps"] < 1e-12 and err["random_std_mps"] < 1e-12
