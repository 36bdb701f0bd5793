"""A whole airdrop as a drop log (docs/drop-log.md): every phase in trajectory.csv with its ``phase`` code, the
riser force and the canopy's projected diameter; the events (snatch, stage peaks, cutters, full open) in meta.

The opening's rows are written at OPENING_RATE_HZ (its forces change within tenths of a second), the descent's
at the caller's log rate.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from chute_env import __version__
from chute_env.airdrop import pointmass as pm
from chute_env.airdrop.drop import AirdropResult, Weather
from chute_env.airdrop.opening import Opening
from chute_env.droplog import DROP_LOG_FOLDER, PHASES, drop_log_texts, resample_at, write_drop_log_files
from chute_env.fileio import replace_folder

OPENING_RATE_HZ = 100.0


def canopy_diameter(op: Opening, dp_max_m: float, t: np.ndarray) -> np.ndarray:
    """Projected diameter (m) at times t: 0 before inflation, D_pmax sqrt(T) within each stage (Eqs. 35, 59),
    held at the stage's end while it coasts, D_pmax at full open. A reefed-main extraction starts at its R."""
    t = np.asarray(t, dtype=float)
    first = op.stages[0]
    d = np.where(t < first.start_s, dp_max_m * first.r_start, dp_max_m)
    for s in op.stages:
        in_stage = (t >= s.start_s) & (t <= s.start_s + s.filling_time_s)
        frac = np.clip((t - s.start_s) / s.filling_time_s, 0.0, 1.0)
        tt = s.r_start**2 + (s.r_end**2 - s.r_start**2) * frac
        d = np.where(in_stage, dp_max_m * np.sqrt(tt), d)
        d = np.where(t > s.start_s + s.filling_time_s, dp_max_m * s.r_end, d)
    return d


def _path_attitude(v_rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(pitch, yaw) (rad) of a body axis along the air-relative velocity (rows m/s ENU), as in
    :func:`chute_env.airdrop.drop.full_open_attitude`."""
    s = np.linalg.norm(v_rel, axis=1)
    e = v_rel / np.where(s > 0, s, 1.0)[:, None]
    return np.arccos(np.clip(-e[:, 2], -1.0, 1.0)), np.arctan2(e[:, 0], e[:, 1])


def opening_columns(res: AirdropResult, weather: Weather) -> dict:
    """Drop-log columns of phases 1-3 (load position and velocity, path-aligned attitude, force, diameter)."""
    names = pm.TRACE_COLUMNS
    parts = []
    for code, ph in enumerate(res.opening.phases):
        cols = {n: ph.trace[:, k] for k, n in enumerate(names)}
        cols["phase"] = np.full(len(ph.trace), PHASES.index(ph.name), dtype=float)
        parts.append((code, cols))
    merged = {n: np.concatenate([c[n] for _, c in parts]) for n in list(names) + ["phase"]}
    keep = np.concatenate([[True], np.diff(merged["t"]) > 1e-9])  # phases share their boundary sample
    merged = {k: v[keep] for k, v in merged.items()}
    grid = np.arange(0.0, merged["t"][-1], 1.0 / OPENING_RATE_HZ)
    out = resample_at(merged, grid)
    w = weather.wind(out["z"])
    v_rel = np.stack([out["vx"] - w[:, 0], out["vy"] - w[:, 1], out["vz"]], axis=1)
    out["pitch"], out["yaw"] = _path_attitude(v_rel)
    zero = np.zeros(len(grid))
    out.update({"roll": zero, "p": zero, "q": zero, "r": zero, "l1": zero, "l2": zero, "l3": zero, "l4": zero,
                "action": zero, "wx": w[:, 0], "wy": w[:, 1], "wz": zero, "force_n": out.pop("force"),
                "canopy_diameter_m": canopy_diameter(res.opening, res.rig.dp_max_m, grid)})
    return out


def descent_columns(res: AirdropResult, weather: Weather, rate_hz: float) -> dict:
    """Drop-log columns of the descent from full open, at rate_hz."""
    d = dict(res.descent)
    if "force" in d:  # a point-mass descent's trace
        d["force_n"] = d.pop("force")
        w = weather.wind(d["z"])
        v_rel = np.stack([d["vx"] - w[:, 0], d["vy"] - w[:, 1], d["vz"]], axis=1)
        d["pitch"], d["yaw"] = _path_attitude(v_rel)
        zero = np.zeros(len(d["t"]))
        d.update({"roll": zero, "p": zero, "q": zero, "r": zero, "l1": zero, "l2": zero, "l3": zero, "l4": zero,
                  "action": zero, "wx": w[:, 0], "wy": w[:, 1], "wz": zero})
    else:
        d["force_n"] = np.full(len(d["t"]), np.nan)
    t0 = res.opening.t
    grid = np.concatenate([np.arange(t0, d["t"][-1], 1.0 / rate_hz), [d["t"][-1]]])
    out = resample_at(d, grid[(grid >= d["t"][0]) & (np.concatenate([np.diff(grid) > 1e-9, [True]]))])
    out["phase"] = np.full(len(out["t"]), float(PHASES.index("descent")))
    out["canopy_diameter_m"] = np.full(len(out["t"]), res.rig.dp_max_m)
    return out


def airdrop_log_columns(res: AirdropResult, weather: Weather, *, rate_hz: float = 10.0,
                        target_xy=(0.0, 0.0)) -> dict:
    """The whole drop's trajectory columns, x/y relative to the target."""
    a, b = opening_columns(res, weather), descent_columns(res, weather, rate_hz)
    b = {k: v[b["t"] > a["t"][-1] + 1e-9] for k, v in b.items()}
    out = {k: np.concatenate([a[k], b[k]]) for k in a}
    out["x"] = out["x"] - target_xy[0]
    out["y"] = out["y"] - target_xy[1]
    return out


def airdrop_log_texts(res: AirdropResult, weather: Weather, *, rate_hz: float = 10.0,
                      target_xy=(0.0, 0.0)) -> dict[str, str]:
    """The drop log's three files as checked texts (:func:`chute_env.droplog.drop_log_texts`)."""
    z = np.arange(weather.z_ground_msl, weather.z_ground_msl + res.spec.altitude_agl_m + 100.0, 50.0)
    w = weather.wind(z)
    events = [{"t_s": t, "phase": ph.name, "event": name, "value": None if math.isnan(v) else v}
              for ph in res.opening.phases for t, name, v in ph.events]
    meta = {
        "kind": "simulated",
        "chute_env_version": __version__,
        "airdrop": True,
        "canopy": res.rig.canopy,
        "deployment": res.rig.deployment,
        "drop_zone_elevation_m": weather.z_ground_msl,
        "target_m": list(target_xy),
        "frame": "ENU: x east, y north from the target (m); z above MSL (m); positions of the load",
        "atmosphere": {"model": weather.atmosphere, "temperature_offset_k": weather.temperature_offset_k},
        "turbulence": weather.turbulence,
        "log_rate_hz": rate_hz,
        "opening_log_rate_hz": OPENING_RATE_HZ,
        "phases": {str(k): name for k, name in enumerate(PHASES)},
        "events": events,
        "summary": res.summary,
    }
    return drop_log_texts(airdrop_log_columns(res, weather, rate_hz=rate_hz, target_xy=target_xy),
                          {"z": z, "wx": w[:, 0], "wy": w[:, 1]}, meta)


def write_airdrop_log(folder: Path, res: AirdropResult, weather: Weather, *, rate_hz: float = 10.0,
                      target_xy=(0.0, 0.0)) -> Path:
    """Write the drop as a drop-log folder (built beside it and swapped in whole)."""
    texts = airdrop_log_texts(res, weather, rate_hz=rate_hz, target_xy=target_xy)
    with replace_folder(Path(folder), **DROP_LOG_FOLDER) as tmp:
        write_drop_log_files(tmp, texts)
    return Path(folder)


__all__ = ["airdrop_log_columns", "airdrop_log_texts", "canopy_diameter", "write_airdrop_log"]
