"""Real data in (chute import-log): logger files written from their documented formats (tests/logfiles.py), imported,
compared with the drop log they were made from, identified by chute sysid; bad files refused with nothing written."""

import json

import numpy as np
import pytest

from chute_env.agents import make_controller
from chute_env.cli import main
from chute_env.droplog import read_drop_log
from chute_env.effects import parse_effect
from chute_env.importers import import_log
from chute_env.importers.build import detect_release
from chute_env.importers.maps import ImportMap
from chute_env.importers.records import LogImportError, RawLog, Series
from chute_env.importers.sondes import isa_temperature_offset, read_sonde
from chute_env.scenario import load_scenario
from chute_env.synth import write_synthetic_drop
from chute_env.sysid.pipeline import run_sysid

from . import logfiles as lf

FORMATS = {"ulog": ("log.ulg", {"actuators": lf.ACTUATOR_MAP_ULOG}),
           "dataflash": ("log.bin", {"actuators": lf.ACTUATOR_MAP_DF}),
           "csv": ("log.csv", lf.CSV_MAP)}


@pytest.fixture(scope="module")
def native(tmp_path_factory):
    """A measured-like drop with a rigging yaw bias, and the same drop written as ULog, DataFlash, CSV and an EOL
    sonde (the native wind.csv, at the ISA temperature)."""
    d = tmp_path_factory.mktemp("import")
    write_synthetic_drop(d / "native", load_scenario("sysid"), make_controller("excite"), "excite", 703,
                         effects=(parse_effect("rigging_yaw_bias:cn0=4e-4"),))
    (d / "native" / "truth.json").unlink()
    log = read_drop_log(d / "native")
    lf.drop_log_as_ulog(log, d / "log.ulg")
    lf.drop_log_as_dataflash(log, d / "log.bin")
    lf.drop_log_as_csv(log, d / "log.csv")
    w = log.wind
    lf.write_eol(d / "sonde.eol", w["z"], w["wx"], w["wy"], 288.15 - 0.0065 * w["z"])
    return d, log


def _import(d, log, fmt, out=None):
    name, imap = FORMATS[fmt]
    out = out or d / fmt
    import_log(d / name, fmt, out, target_latlon=lf.TARGET, drop_zone_elevation_m=log.meta["drop_zone_elevation_m"],
               release_time_s=lf.BOOT_S, sonde_path=d / "sonde.eol", import_map=ImportMap.model_validate(imap))
    return read_drop_log(out)


@pytest.mark.parametrize("fmt", list(FORMATS))
def test_import_reproduces_the_drop_log_it_was_written_from(native, fmt):
    """Same rows; positions to the formats' resolution (DataFlash: 1e-7 deg, cm), attitude to 0.01 deg, riser
    lengths to a PWM step, accelerometers to float precision; the action, which a logger does not record, rebuilt
    from telemetry on 97 % of the rows."""
    d, log = native
    imp = _import(d, log, fmt)
    a, b = log.trajectory, imp.trajectory
    assert np.array_equal(np.round(a["t"], 6), np.round(b["t"], 6))
    for c, tol in (("x", 0.02), ("y", 0.02), ("z", 0.01), ("vx", 1e-3), ("vz", 1e-3), ("roll", 2e-4), ("pitch", 2e-4),
                   ("p", 1e-6), ("r", 1e-6), ("ax", 1e-5), ("az", 1e-5), ("l1", 1e-3), ("l3", 1e-3)):
        m = np.isfinite(a[c])
        assert np.array_equal(m, np.isfinite(b[c])), c
        assert np.abs(a[c][m] - b[c][m]).max() < tol, c
    m = np.isfinite(a["yaw"])
    assert np.abs(np.angle(np.exp(1j * (a["yaw"][m] - b["yaw"][m])))).max() < 2e-4
    act = np.isfinite(a["action"]) & np.isfinite(b["action"])
    assert act.sum() > 1000 and np.mean(a["action"][act] == b["action"][act]) > 0.97
    assert np.abs(imp.wind["wx"] - log.wind["wx"]).max() < 0.006  # the EOL file's two decimals
    assert abs(imp.meta["atmosphere"]["temperature_offset_k"]) < 0.05
    assert imp.meta["kind"] == "measured" and imp.meta["import"]["format"] == fmt


@pytest.mark.slow  # about 2 minutes: two whole sysid runs
def test_sysid_on_imported_logs_matches_the_native_log(native):
    """The acceptance round trip: chute sysid on each imported log names what it names on the native one, with
    the same parameter to 5 % (measured: 1.6 %, the action being rebuilt from telemetry), the same errors before
    the fit to 1 %, and the held-out heading error after it within 2 % of the error before the fit (on one drop in
    turbulence the heading drift after the fit is the small remaining error of cn0 times a minute, so its relative
    difference grows as the fit gets better: session 34's code 8.16 against 9.42 deg, session 35's 3.97 against
    5.27 deg, of 92.4 deg before; cn0 0.66 % apart in both)."""
    d, log = native
    ref = run_sysid([d / "native"])
    assert [e["name"] for e in ref["effects"]] == ["rigging_yaw_bias"]
    for fmt in FORMATS:
        _import(d, log, fmt)
        rep = run_sysid([d / fmt])
        assert [e["name"] for e in rep["effects"]] == ["rigging_yaw_bias"], fmt
        assert rep["effects"][0]["params"]["cn0"]["value"] == pytest.approx(
            ref["effects"][0]["params"]["cn0"]["value"], rel=0.05), fmt
        for key in ("position_rms_m", "descent_rate_rms_mps", "heading_rms_deg"):
            assert rep["metrics"]["before"]["heldout"][key] == pytest.approx(
                ref["metrics"]["before"]["heldout"][key], rel=0.01), (fmt, key)
        h0, h1 = (r["metrics"]["after"]["heldout"]["heading_rms_deg"] for r in (ref, rep))
        assert abs(h1 - h0) < 0.02 * ref["metrics"]["before"]["heldout"]["heading_rms_deg"], fmt
        assert rep["unexplained"] == ref["unexplained"]


def _raw_with_exit_and_ground(log, z_ground):
    """The native GPS track with 20 s of aircraft flight and a 4 s opening before it, 15 s on the ground after."""
    tr = log.trajectory
    g = np.isfinite(tr["x"])
    t, z, vz = tr["t"][g], tr["z"][g], tr["vz"][g]
    pre_t = np.arange(-24.0, 0.0, 0.25)
    fall = np.clip(pre_t + 4.0, 0.0, None)  # s since exit
    opening = vz[0] + (-25.0 - vz[0]) * np.exp(-2.0 * np.maximum(fall - 2.5, 0.0))  # 25 m/s down to the descent
    pre_vz = np.where(fall <= 0.0, 0.0, np.where(fall < 2.5, -9.8 * fall, opening))
    pre_z = z[0] - np.cumsum(pre_vz[::-1])[::-1] * 0.25
    post_t = t[-1] + np.arange(0.25, 15.0, 0.25)
    tt = np.concatenate([pre_t, t, post_t])
    zz = np.concatenate([pre_z, z, np.full(len(post_t), z_ground + 0.3)])
    vv = np.concatenate([pre_vz, vz, np.zeros(len(post_t))])
    n = len(tt)
    cols = {"lat_deg": np.full(n, 35.0), "lon_deg": np.full(n, -117.0), "alt_msl_m": zz,
            "vn": np.zeros(n), "ve": np.zeros(n), "vd": -vv}
    return RawLog(path=lf.Path("synthetic.ulg"), format="ulog", gps=Series(tt + 100.0, cols))


def test_release_and_drop_zone_elevation_are_detected(native):
    """Aircraft flight, a fall and an opening, the descent, then the ground: full inflation is found within 1.5 s
    of where the steady descent starts, touchdown at the last descending fix."""
    _, log = native
    z_ground = log.meta["drop_zone_elevation_m"]
    raw = _raw_with_exit_and_ground(log, z_ground)
    ev = detect_release(raw)
    assert ev["release_rule"] == "detected"
    assert 100.0 - 1.5 <= ev["release_log_time_s"] <= 100.0 + 1.5
    gps_t = log.trajectory["t"][np.isfinite(log.trajectory["x"])]
    assert ev["touchdown_log_time_s"] == pytest.approx(100.0 + gps_t[-1])


def test_bad_files_are_refused_naming_file_and_expectation_and_nothing_is_written(native, tmp_path):
    d, log = native
    data = (d / "log.ulg").read_bytes()
    (tmp_path / "cut.ulg").write_bytes(data[:-7])
    (tmp_path / "text.ulg").write_text("time,lat\n1,2\n")
    lf.write_ulog(tmp_path / "nogps.ulg", {"vehicle_attitude": ([("uint64_t", "timestamp"), ("float[4]", "q")],
                                                                np.array([[1000 * k, 1, 0, 0, 0] for k in range(30)]))})
    (tmp_path / "cut.bin").write_bytes((d / "log.bin").read_bytes()[:-5])
    csv_lines = (d / "log.csv").read_text().splitlines()
    csv_lines[50], csv_lines[51] = csv_lines[51], csv_lines[50]
    (tmp_path / "back.csv").write_text("\n".join(csv_lines) + "\n")
    (tmp_path / "track.csv").write_text("time,lat,lon,height\n2026-01-01T00:00:00Z,1,2,3\n")
    tr = log.trajectory
    g, lat, lon = lf.geodetic(log, 150.0)
    ft = 1.8e9 + tr["t"][g]
    args = (lat, lon, tr["z"][g], tr["vy"][g], tr["vx"][g], -tr["vz"][g])
    lf.write_flysight(tmp_path / "fs_ok.csv", ft, *args)
    fs = (tmp_path / "fs_ok.csv").read_text()
    (tmp_path / "fs_cut.csv").write_text(fs[: len(fs) // 2 + 7])
    ft_back = ft.copy()
    ft_back[40] = ft_back[38]
    lf.write_flysight(tmp_path / "fs_back.csv", ft_back, *args)
    lf.write_flysight(tmp_path / "fs_updown.csv", ft, *args[:5], tr["vz"][g])  # velD written with the wrong sign
    lf.write_dataflash(tmp_path / "nogps.bin", {"ATT": lf.DF_FORMATS["ATT"]},
                       [("ATT", (1000 * k, 0, 1.0, 0, 2.0, 0, 90.0, 0, 0, 0)) for k in range(30)])
    us = np.arange(30) * 250_000
    us[10] = us[8]
    fields = [("uint64_t", "timestamp"), ("double", "latitude_deg"), ("double", "longitude_deg"),
              ("double", "altitude_msl_m")]
    lf.write_ulog(tmp_path / "back.ulg", {"vehicle_gps_position": (
        fields, np.column_stack([us, np.full(30, 35.0), np.full(30, -117.0), 1600.0 - 8 * np.arange(30)]))})
    cases = [("cut.ulg", "ulog", "truncated"), ("text.ulg", "ulog", "not a ULog file"), ("nogps.ulg", "ulog", "no GPS"),
             ("back.ulg", "ulog", "not strictly increasing"),
             ("cut.bin", "dataflash", "truncated"), ("log.ulg", "dataflash", "not a DataFlash log"),
             ("nogps.bin", "dataflash", "no GPS"),
             ("back.csv", "csv", "does not increase"), ("track.csv", "csv", "are not in the header"),
             ("track.csv", "flysight", "not a FlySight track"), ("fs_cut.csv", "flysight", "truncated"),
             ("fs_back.csv", "flysight", "not strictly increasing"),
             ("fs_updown.csv", "flysight", "sign, units or frame")]
    for name, fmt, words in cases:
        src = tmp_path / name if (tmp_path / name).exists() else d / name
        out = tmp_path / f"out_{name}_{fmt}"
        imap = ImportMap.model_validate(lf.CSV_MAP) if fmt == "csv" else None
        with pytest.raises(LogImportError, match=words) as err:
            import_log(src, fmt, out, drop_zone_elevation_m=150.0, import_map=imap, release_time_s=(
                None if fmt != "flysight" else 0.0))
        assert name in str(err.value)
        assert not out.exists()


def test_cli_imports_a_flysight_track(native, tmp_path, capsys):
    """FlySight GPS only: positions as the native log's GPS fixes; release given on the FlySight clock."""
    _, log = native
    tr = log.trajectory
    g, lat, lon = lf.geodetic(log, log.meta["drop_zone_elevation_m"])
    unix0 = 1.8e9
    lf.write_flysight(tmp_path / "TRACK.CSV", unix0 + tr["t"][g], lat, lon, tr["z"][g], tr["vy"][g], tr["vx"][g],
                      -tr["vz"][g])
    rc = main(["import-log", str(tmp_path / "TRACK.CSV"), "--format", "flysight", "--target",
               f"{lf.TARGET[0]},{lf.TARGET[1]}", "--drop-zone-elevation", "150", "--release-time", "0",
               "--out", str(tmp_path / "fs")])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["release_rule"] == "given" and summary["origin"] == "target"
    imp = read_drop_log(tmp_path / "fs")
    assert np.abs(imp.trajectory["x"] - tr["x"][g]).max() < 0.01
    assert imp.meta["import"]["release_utc_s"] == pytest.approx(unix0, abs=0.01)
    assert main(["import-log", str(tmp_path / "TRACK.CSV"), "--format", "flysight", "--target", "95,1",
                 "--out", str(tmp_path / "bad")]) == 2
    assert "--target '95,1'" in capsys.readouterr().err and not (tmp_path / "bad").exists()


@pytest.mark.parametrize("writer", ["eol", "uwyo"])
def test_soundings_give_wind_thermodynamics_and_the_temperature_offset(tmp_path, writer):
    z = np.linspace(200.0, 3000.0, 29)
    wx, wy = 2.0 + 0.003 * z, -1.0 + 0.001 * z
    temp = 288.15 - 0.0065 * z + 7.0
    path = tmp_path / f"sonde.{writer}"
    (lf.write_eol if writer == "eol" else lf.write_uwyo)(path, z, wx, wy, temp)
    sonde, fmt = read_sonde(path)
    assert fmt == writer
    assert np.allclose(sonde["z"], z, atol=0.5)
    tol = 0.006 if writer == "eol" else 0.3  # EOL: two decimals; Wyoming: whole knots and degrees
    assert np.abs(sonde["wx"] - wx).max() < tol and np.abs(sonde["wy"] - wy).max() < tol
    assert isa_temperature_offset(sonde, 150.0, 3100.0) == pytest.approx(7.0, abs=0.1)
    assert np.all((sonde["pressure_pa"] > 60000) & (sonde["pressure_pa"] < 100000))
