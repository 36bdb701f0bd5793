"""Rerun logging of drops: the one place that knows the entity layout.

Layout (world = ENU metres, x east and y north of the target, z above the drop-zone ground):

    world/ground, world/target, world/target/ring_50, world/target/ring_100       static scene
    <drop>/trail                      the whole path of the container (static line strip)
    <drop>/system                     Transform3D per sample: body origin O and attitude R_ub
    <drop>/follow                     Transform3D per sample: the payload's position only (the close-up view's
                                      origin, so the view follows the system without turning with it)
    <drop>/system/canopy              hemispheroid of the model's shape ratio (mesh, body frame)
    <drop>/system/lines               suspension lines from the skirt to the riser tops
    <drop>/system/risers              the four PMA risers, coloured by relative length (green 0 .. red 1)
    <drop>/system/payload             the A-22 container
    <drop>/air_velocity, <drop>/wind  arrows at O (m/s, drawn 5 s long)
    <drop>/predicted_landing          point, when the log has pred_x / pred_y columns
    <drop>/cluster/canopies, risers   a cluster's canopies (spheres of the inflated diameter) and its risers from the
                                      payload, per sample (logs with canopy<k>_x/y/z columns, chute simulate --system)
    <drop>/events                     text: release, each command change, touchdown with the miss; for a whole
                                      airdrop also each phase, the snatch, stage peaks, cutters and full open
    <drop>/plots/<name>               scalars: altitude_agl, descent_rate, distance_to_target, l1..l4, action,
                                      alpha_sp_deg, roll_deg, pitch_deg, yaw_deg, wind_x, wind_y; for a whole
                                      airdrop also opening_force_kn and phase (the canopy mesh then grows with
                                      the log's canopy_diameter_m)
All time-varying data is on the ``sim_time`` timeline and sent columnar (one call per entity).
Input is the drop-log column set (docs/drop-log.md), so simulated and measured drops log the same way.
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from chute_env.droplog import PHASES
from chute_env.fileio import temp_beside
from chute_env.frames import euler_to_quat, r_ub_batch
from chute_env.mass_properties import compute_mass_properties
from chute_env.params import SystemParams

PLOTS = ("altitude_agl", "descent_rate", "distance_to_target", "l1", "l2", "l3", "l4", "action", "alpha_sp_deg",
         "roll_deg", "pitch_deg", "yaw_deg", "wind_x", "wind_y", "opening_force_kn", "phase")
PALETTE = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75)]


def _rr():
    try:
        import rerun as rr
    except ImportError as exc:  # pragma: no cover - rerun-sdk is a dependency
        raise RuntimeError("Rerun logging needs rerun-sdk>=0.41,<0.42 (pip install 'rerun-sdk>=0.41,<0.42')") from exc
    return rr


def blueprint(prefixes: Sequence[str], *, plots: bool = True, airdrop: bool = False):
    """3-D view, a top view and the main plots (with the opening force for a whole airdrop), so a file opens
    ready to read."""
    import rerun.blueprint as rrb

    top = rrb.Spatial3DView(name="top view", origin="/", eye_controls=rrb.EyeControls3D(
        position=[0.0, 0.0, 3000.0], look_target=[0.0, 0.0, 0.0], eye_up=[0.0, 1.0, 0.0]))
    # a close-up that follows the (first) system: the swing, the risers and the canopy, which in the kilometres-wide
    # scene are a speck
    close = [rrb.Spatial3DView(name="close-up (follows the payload)", origin=f"/{prefixes[0]}/follow",
                               contents=["/world/**"] + [f"/{p}/**" for p in prefixes],
                               eye_controls=rrb.EyeControls3D(position=[60.0, -60.0, 25.0],
                                                              look_target=[0.0, 0.0, 12.0], eye_up=[0.0, 0.0, 1.0]))
             ] if prefixes else []
    if not plots:
        return rrb.Blueprint(rrb.Horizontal(rrb.Spatial3DView(name="3-D", origin="/"), *close, top))
    keys = ("l1", "l2", "l3", "l4", "action")
    plot_views = [rrb.TimeSeriesView(name=name, contents=[f"/{p}/plots/{name}" for p in prefixes])
             for name in ("altitude_agl", "distance_to_target", "descent_rate")]
    risers = rrb.TimeSeriesView(name="risers and action", contents=[f"/{p}/plots/{k}" for p in prefixes for k in keys])
    attitude = rrb.TimeSeriesView(name="attitude (deg)",
                                  contents=[f"/{p}/plots/{k}" for p in prefixes
                                            for k in ("roll_deg", "pitch_deg", "alpha_sp_deg")])
    if airdrop:
        plot_views.insert(0, rrb.TimeSeriesView(name="opening force (kN) and phase", contents=[
            f"/{p}/plots/{k}" for p in prefixes for k in ("opening_force_kn", "phase")]))
    return rrb.Blueprint(rrb.Horizontal(
        rrb.Vertical(rrb.Spatial3DView(name="3-D", origin="/"), *close, top),
        rrb.Vertical(*plot_views, risers, attitude),
        rrb.TextLogView(name="events", origin="/"),
        column_shares=[3, 3, 1]))


class RrdFile:
    """A recording written to ``path`` atomically: data goes to a temporary file, renamed when closed."""

    def __init__(self, path: str | Path, prefixes: Sequence[str] = ("drop",), app_id: str = "chute_env",
                 plots: bool = True, airdrop: bool = False) -> None:
        rr = _rr()
        self.path = Path(path)
        self._tmp = temp_beside(self.path, suffix=".rrd")
        self.rec = rr.RecordingStream(app_id)
        self.rec.save(str(self._tmp), default_blueprint=blueprint(prefixes, plots=plots, airdrop=airdrop))
        log_static_scene(self.rec)

    def close(self) -> Path:
        self.rec.flush()
        self.rec.disconnect()
        os.replace(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        self.rec.disconnect()
        if os.path.exists(self._tmp):
            os.unlink(self._tmp)

    def __enter__(self) -> RrdFile:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def _circle(r: float, n: int = 96) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, n)
    return np.stack([r * np.cos(a), r * np.sin(a), np.zeros(n)], axis=1)


def log_static_scene(rec) -> None:
    rr = _rr()
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("world/ground", rr.Boxes3D(centers=[[0.0, 0.0, -0.5]], half_sizes=[[1500.0, 1500.0, 0.5]],
                                       colors=[(120, 160, 90, 80)]), static=True)
    rec.log("world/target", rr.Points3D([[0.0, 0.0, 0.0]], radii=3.0, colors=[(200, 0, 0)]), static=True)
    rec.log("world/target/ring_50", rr.LineStrips3D([_circle(50.0)], colors=[(0, 160, 0)]), static=True)
    rec.log("world/target/ring_100", rr.LineStrips3D([_circle(100.0)], colors=[(220, 120, 0)]), static=True)


def _system_geometry(system: SystemParams) -> dict:
    """Canopy mesh, line and riser segments and the container, in {b} (m)."""
    mp = compute_mass_properties(system)
    g = system.geometry
    r_p, eps, a = mp.inflated_radius_m, g.canopy_shape_ratio, g.payload_size_m
    gam = mp.cone_half_angle_rad
    th, ph = np.meshgrid(np.linspace(0, np.pi / 2, 9), np.linspace(0, 2 * np.pi, 33), indexing="ij")
    verts = np.stack([r_p * np.sin(th) * np.cos(ph), r_p * np.sin(th) * np.sin(ph), -eps * r_p * np.cos(th)],
                     axis=-1).reshape(-1, 3)
    nt, nphi = th.shape
    tri = []
    for i in range(nt - 1):
        for j in range(nphi - 1):
            k = i * nphi + j
            tri += [[k, k + nphi, k + 1], [k + 1, k + nphi, k + nphi + 1]]
    psi = math.radians(system.control.riser_azimuth_deg) + np.arange(4) * math.pi / 2
    z_top = g.suspension_line_length_m * math.cos(gam)
    r_top = a / math.sqrt(2) + g.pma_length_pressurized_m * math.sin(gam)
    tops = np.stack([r_top * np.cos(psi), r_top * np.sin(psi), np.full(4, z_top)], axis=1)
    z_box_top = mp.components[3].z_m - a / 2
    corners = np.stack([a / math.sqrt(2) * np.cos(psi), a / math.sqrt(2) * np.sin(psi), np.full(4, z_box_top)], axis=1)
    lines = []
    for k in range(4):
        for d in (-33.75, -11.25, 11.25, 33.75):
            ang = psi[k] + math.radians(d)
            lines.append([[r_p * math.cos(ang), r_p * math.sin(ang), 0.0], tops[k]])
    return {"verts": verts, "tri": np.array(tri), "lines": np.array(lines),
            "risers": np.stack([tops, corners], axis=1), "payload_z": mp.components[3].z_m, "a": a, "r_p": r_p}


def _riser_colors(l: np.ndarray) -> np.ndarray:
    """(T, 4) relative lengths -> (T*4, 3) uint8 colours, green pressurized .. red vented."""
    l = np.clip(np.nan_to_num(l, nan=0.0), 0.0, 1.0).reshape(-1)
    return np.stack([255 * l, 200 * (1 - l), 40 * np.ones_like(l)], axis=1).astype(np.uint8)


def log_drop(rec, cols: dict, *, z_ground: float, system: SystemParams | None = None, prefix: str = "drop",
             color=None, wind_profile=None, miss_m: float | None = None, events=None,
             canopy_radius_m: float = 6.3) -> None:
    """Log one drop given drop-log columns (t, x, y, z, ... as in docs/drop-log.md; x/y from the target);
    ``events``: a whole airdrop's meta events ({t_s, event, value})."""
    rr = _rr()
    system = system or SystemParams.default()
    color = color or PALETTE[0]
    t = np.asarray(cols["t"], dtype=float)
    times = [rr.TimeColumn("sim_time", duration=t)]
    geo = _system_geometry(system)
    missing = np.full(len(t), np.nan)  # a measured log may lack whole channels
    pos = np.stack([cols.get("x", missing), cols.get("y", missing), np.asarray(cols.get("z", missing)) - z_ground],
                   axis=1).astype(float)
    ok = np.all(np.isfinite(pos), axis=1)
    rec.log(f"{prefix}/trail", rr.LineStrips3D([pos[ok]], colors=[color], radii=0.6), static=True)

    cluster = [k for k in range(1, 9) if f"canopy{k}_x" in cols]
    att = None if cluster else _attitude_rows(cols, t, ok)  # a cluster is drawn canopy by canopy, not as one G-12
    if cluster:
        _log_cluster(rec, prefix, cols, t, pos, ok, cluster, z_ground, canopy_radius_m, color)
    if att is not None:
        _log_attitude(rec, prefix, cols, t, pos, ok, att, geo, color, z_ground, wind_profile)
    _scalars(rec, f"{prefix}/plots/altitude_agl", t[ok], pos[ok, 2])
    _scalars(rec, f"{prefix}/plots/distance_to_target", t[ok], np.hypot(pos[ok, 0], pos[ok, 1]))
    if "vz" in cols:
        _scalars(rec, f"{prefix}/plots/descent_rate", t, -np.asarray(cols["vz"], dtype=float))
    for k in range(1, 5):
        if f"l{k}" in cols:
            _scalars(rec, f"{prefix}/plots/l{k}", t, np.asarray(cols[f"l{k}"], dtype=float))
    if "pred_x" in cols and "pred_y" in cols:
        p = np.stack([cols["pred_x"], cols["pred_y"], np.zeros(len(t))], axis=1)
        rec.send_columns(f"{prefix}/predicted_landing", indexes=times, columns=rr.Points3D.columns(positions=p))
    if "force_n" in cols:
        _scalars(rec, f"{prefix}/plots/opening_force_kn", t, np.asarray(cols["force_n"], dtype=float) / 1e3)
    if "phase" in cols:
        _scalars(rec, f"{prefix}/plots/phase", t, np.asarray(cols["phase"], dtype=float))
    if att is not None and "canopy_diameter_m" in cols:  # the canopy grows through inflation
        d = np.asarray(cols["canopy_diameter_m"], dtype=float)
        m = np.isfinite(d)
        scale = np.clip(d[m] / (2.0 * geo["r_p"]), 0.02, 2.0)
        rec.send_columns(f"{prefix}/system/canopy", indexes=[rr.TimeColumn("sim_time", duration=t[m])],
                         columns=rr.Transform3D.columns(scale=np.repeat(scale[:, None], 3, axis=1)))
    _log_events(rec, prefix, t, cols, miss_m, events)


def _log_cluster(rec, prefix: str, cols: dict, t, pos, ok, canopies, z_ground: float, radius: float, color) -> None:
    """Each canopy as a sphere at its centre and each riser as a line from the payload, at the log's times."""
    rr = _rr()
    c = np.stack([np.stack([cols[f"canopy{k}_x"], cols[f"canopy{k}_y"], np.asarray(cols[f"canopy{k}_z"]) - z_ground],
                           axis=1) for k in canopies], axis=1).astype(float)  # (T, N, 3)
    rows = ok & np.all(np.isfinite(c), axis=(1, 2))
    n = len(canopies)
    times = [rr.TimeColumn("sim_time", duration=t[rows])]
    rec.send_columns(f"{prefix}/follow", indexes=times, columns=rr.Transform3D.columns(translation=pos[rows]))
    rec.send_columns(f"{prefix}/cluster/canopies", indexes=times, columns=rr.Points3D.columns(
        positions=c[rows].reshape(-1, 3), radii=np.full(rows.sum() * n, radius),
        colors=np.tile([*color, 160], (rows.sum() * n, 1))).partition([n] * int(rows.sum())))
    strips = np.stack([np.repeat(pos[rows][:, None, :], n, axis=1), c[rows]], axis=2).reshape(-1, 2, 3)
    rec.send_columns(f"{prefix}/cluster/risers", indexes=times, columns=rr.LineStrips3D.columns(
        strips=strips, radii=np.full(len(strips), 0.1)).partition([n] * int(rows.sum())))


def _scalars(rec, path: str, t: np.ndarray, v: np.ndarray) -> None:
    rr = _rr()
    v = np.asarray(v, dtype=float)
    m = np.isfinite(v)
    if m.any():
        rec.send_columns(path, indexes=[rr.TimeColumn("sim_time", duration=t[m])],
                         columns=rr.Scalars.columns(scalars=v[m]))


def _log_events(rec, prefix: str, t: np.ndarray, cols: dict, miss_m: float | None, events=None) -> None:
    rr = _rr()
    airdrop = "phase" in cols
    times, texts = [t[0]], ["release from the aircraft" if airdrop else "release (full inflation)"]
    if airdrop:
        ph = np.asarray(cols["phase"], dtype=float)
        for i in np.flatnonzero(np.isfinite(ph[1:]) & (np.diff(ph) != 0)) + 1:
            if 0 <= int(ph[i]) < len(PHASES):
                times.append(t[i])
                texts.append(f"phase: {PHASES[int(ph[i])]}")
        for e in events or []:
            if not (isinstance(e, dict) and isinstance(e.get("t_s"), (int, float)) and isinstance(e.get("event"), str)):
                continue  # a hand-edited meta: show what is well formed
            v = e.get("value") if isinstance(e.get("value"), (int, float)) else None
            unit = f" ({v / 1e3:.1f} kN)" if v is not None and ("force" in e["event"] or e["event"] == "snatch") \
                else ""
            times.append(float(e["t_s"]))
            texts.append(e["event"] + unit)
    if "action" in cols:
        a = np.asarray(cols["action"], dtype=float)
        _scalars(rec, f"{prefix}/plots/action", t, a)
        fin = np.isfinite(a)
        idx = np.flatnonzero(fin[1:] & fin[:-1] & (np.diff(np.where(fin, a, 0)) != 0)) + 1
        times += list(t[idx])
        texts += [f"command {int(a[i - 1])} -> {int(a[i])}" for i in idx]
    times.append(t[-1])
    texts.append("touchdown" + (f", miss {miss_m:.1f} m" if miss_m is not None else ""))
    order = np.argsort(np.asarray(times, dtype=float), kind="stable")
    rec.send_columns(f"{prefix}/events", indexes=[rr.TimeColumn("sim_time", duration=np.asarray(times)[order])],
                     columns=rr.TextLog.columns(text=[texts[k] for k in order]))


def _log_attitude(rec, prefix: str, cols: dict, t, pos, ok, att, geo: dict, color, z_ground: float,
                  wind_profile) -> None:
    """The system's transform at the IMU's times (GPS track interpolated there), its geometry, the risers, the
    air-velocity and wind arrows, the angle of attack and the Euler angles."""
    rr = _rr()
    good, eul = att
    tg_ = t[good]
    pos_att = np.stack([np.interp(tg_, t[ok], pos[ok, j]) for j in range(3)], axis=1)  # GPS track at IMU times
    q_nb = np.array([euler_to_quat(*e) for e in eul])
    r_ub = r_ub_batch(q_nb)
    o_pos = pos_att - r_ub[:, :, 2] * geo["payload_z"]  # O lies z4 above the container centroid along z_b
    quat_xyzw = _matrix_to_quat_xyzw(r_ub)
    tg = [rr.TimeColumn("sim_time", duration=tg_)]
    rec.send_columns(f"{prefix}/system", indexes=tg,
                     columns=rr.Transform3D.columns(translation=o_pos, quaternion=quat_xyzw))
    rec.send_columns(f"{prefix}/follow", indexes=tg, columns=rr.Transform3D.columns(translation=pos_att))
    rec.log(f"{prefix}/system/canopy", rr.Mesh3D(vertex_positions=geo["verts"], triangle_indices=geo["tri"],
                                                 albedo_factor=(*color, 150)), static=True)
    rec.log(f"{prefix}/system/lines", rr.LineStrips3D(geo["lines"], colors=[(90, 90, 90)], radii=0.03),
            static=True)
    a = geo["a"]
    rec.log(f"{prefix}/system/payload", rr.Boxes3D(centers=[[0, 0, geo["payload_z"]]], half_sizes=[[a / 2] * 3],
                                                   colors=[(150, 110, 60)], fill_mode="solid"), static=True)
    _log_risers(rec, prefix, cols, t, geo)
    v_w = _velocity_and_wind(cols, t, tg_, pos_att + z_ground, wind_profile)
    if v_w is not None:
        vel, w = v_w
        v_air = vel - w
        rec.send_columns(f"{prefix}/air_velocity", indexes=tg, columns=rr.Arrows3D.columns(
            origins=o_pos, vectors=5.0 * v_air, colors=np.tile([0, 120, 255], (len(w), 1))))
        rec.send_columns(f"{prefix}/wind", indexes=tg, columns=rr.Arrows3D.columns(
            origins=o_pos, vectors=5.0 * w, colors=np.tile([0, 200, 200], (len(w), 1))))
        v_air_b = np.einsum("nji,nj->ni", r_ub, v_air)
        speed = np.linalg.norm(v_air_b, axis=1)
        alpha = np.degrees(np.arccos(np.clip(v_air_b[:, 2] / np.maximum(speed, 1e-9), -1, 1)))
        _scalars(rec, f"{prefix}/plots/alpha_sp_deg", tg_, alpha)
        _scalars(rec, f"{prefix}/plots/wind_x", tg_, w[:, 0])
        _scalars(rec, f"{prefix}/plots/wind_y", tg_, w[:, 1])
    for j, name in enumerate(("roll_deg", "pitch_deg", "yaw_deg")):
        _scalars(rec, f"{prefix}/plots/{name}", tg_, np.degrees(eul[:, j]))


def _attitude_rows(cols: dict, t: np.ndarray, gps: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """(mask, Euler angles) of the rows where the IMU has an attitude inside the GPS track's time span: a measured
    log samples GPS and IMU at their own times, so the position is interpolated there; None without both."""
    if not all(c in cols for c in ("roll", "pitch", "yaw")) or gps.sum() < 1:
        return None
    eul = np.stack([cols["roll"], cols["pitch"], cols["yaw"]], axis=1).astype(float)
    t_gps = t[gps]
    good = np.all(np.isfinite(eul), axis=1) & (t >= t_gps[0]) & (t <= t_gps[-1])
    if not good.any():
        return None
    return good, eul[good]


def _log_risers(rec, prefix: str, cols: dict, t: np.ndarray, geo: dict) -> None:
    """The risers coloured by their telemetered lengths, at the telemetry's own times."""
    rr = _rr()
    if not all(f"l{k}" in cols for k in range(1, 5)):
        return
    lb = np.stack([cols[f"l{k}"] for k in range(1, 5)], axis=1).astype(float)
    rows = np.all(np.isfinite(lb), axis=1)
    if not rows.any():
        return
    lb = lb[rows]
    strips = np.tile(geo["risers"][None], (len(lb), 1, 1, 1)).reshape(-1, 2, 3)
    rec.send_columns(f"{prefix}/system/risers", indexes=[rr.TimeColumn("sim_time", duration=t[rows])],
                     columns=rr.LineStrips3D.columns(strips=strips, colors=_riser_colors(lb),
                                                     radii=np.full(len(strips), 0.12)).partition([4] * len(lb)))


def _interp_rows(cols: dict, names, t: np.ndarray, at: np.ndarray) -> np.ndarray | None:
    """Columns ``names`` interpolated at times ``at`` over the rows where all of them are finite."""
    if not all(c in cols for c in names):
        return None
    v = np.stack([np.asarray(cols[c], dtype=float) for c in names], axis=1)
    rows = np.all(np.isfinite(v), axis=1)
    if rows.sum() < 1 or at.min() < t[rows][0] - 1e-9 or at.max() > t[rows][-1] + 1e-9:
        return None
    return np.stack([np.interp(at, t[rows], v[rows, j]) for j in range(len(names))], axis=1)


def _velocity_and_wind(cols: dict, t: np.ndarray, at: np.ndarray, pos_msl: np.ndarray, wind_profile):
    """Inertial velocity and wind (m/s, ENU) at the times ``at``; None when the log has no velocity or wind."""
    vel = _interp_rows(cols, ("vx", "vy", "vz"), t, at)
    if vel is None:
        return None
    w = _interp_rows(cols, ("wx", "wy"), t, at)
    if w is not None:
        wz = _interp_rows(cols, ("wz",), t, at)
        w = np.column_stack([w, np.zeros(len(at)) if wz is None else wz[:, 0]])
    elif wind_profile is not None:
        w = wind_profile(pos_msl[:, 2])
    else:
        return None
    return vel, w


def _matrix_to_quat_xyzw(r: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(r).as_quat()  # scalar last, as Rerun expects


def log_touchdowns(rec, path: str, points_xy: np.ndarray, color) -> None:
    """Touchdown dispersion (static points on the ground)."""
    rr = _rr()
    p = np.column_stack([points_xy, np.zeros(len(points_xy))])
    rec.log(path, rr.Points3D(p, radii=2.0, colors=[color]), static=True)


def system_from_meta(meta: dict) -> SystemParams:
    if "system" in meta:
        return SystemParams.model_validate(meta["system"])
    return SystemParams.default()


def log_drop_log(rec, log, *, prefix: str = "drop", color=None) -> None:
    """Log a drop-log folder's content (a :class:`chute_env.droplog.DropLog`)."""
    from chute_env.wind import WindProfile

    meta = log.meta
    wind = None
    if len(log.wind.get("z", [])) >= 1:
        wind = WindProfile(log.wind["z"], np.stack([log.wind["wx"], log.wind["wy"]], axis=1))
    miss = (meta.get("summary") or {}).get("miss_distance_m")
    radius = 6.3
    cl = meta.get("cluster")
    if isinstance(cl, dict) and isinstance((cl.get("canopy") or {}).get("reference_area_m2"), (int, float)):
        radius = 0.648 * math.sqrt(cl["canopy"]["reference_area_m2"] / math.pi)  # the inflated canopy's radius
    events = meta.get("events") if isinstance(meta.get("events"), list) else None
    log_drop(rec, log.trajectory, z_ground=float(meta.get("drop_zone_elevation_m", 0.0)),
             system=None if isinstance(cl, dict) else system_from_meta(meta), prefix=prefix, color=color,
             wind_profile=wind, miss_m=miss, events=events, canopy_radius_m=radius)


class EpisodeRecorder:
    """Records whole episodes of a LandingEnv into one .rrd each (or all into one file), every n-th episode."""

    def __init__(self, folder: str | Path = "rerun-episodes", every: int = 1) -> None:
        self.folder, self.every, self.count = Path(folder), max(1, int(every)), 0

    def log_simulator(self, sim, i: int, episode) -> Path | None:
        self.count += 1
        if (self.count - 1) % self.every:
            return None
        cols = sim.drop_log_columns(i, episode.target_xy, log_rate_hz=10.0)
        path = self.folder / f"episode_{self.count:06d}.rrd"
        summary = sim.summary(i, episode.target_xy)
        with RrdFile(path) as f:
            log_drop(f.rec, cols, z_ground=episode.setup.z_ground_msl, system=episode.setup.system,
                     wind_profile=episode.setup.wind, miss_m=summary["miss_distance_m"])
        return path


def open_in_viewer(path: Path, *, written: bool = True) -> str:
    """Open an .rrd in the Rerun viewer if a display is available; otherwise say how to view it (``written``: the
    file was just written by this command). Returns the message printed."""
    import subprocess
    import sys

    exe = shutil.which("rerun")
    has_display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or sys.platform == "darwin"
    if exe and has_display:
        subprocess.Popen([exe, str(path)], start_new_session=True)
        return f"opened {path} in the Rerun viewer"
    return (f"{path}{' written' if written else ''}. No display here: view it with `rerun {path}` on a machine "
            f"with a display (copy the file there), or in a browser with `rerun --web-viewer {path}`.")
