"""The identification report: report.json, report.md, plots and a Rerun overlay of measured, before and after.

``report.json`` keys (a public contract; add, never rename):

- ``effects``: ``[{"name", "params": {NAME: {"value", "ci95": [lo, hi], "se", "fitted"}}}]``, empty when none is
  supported; an effect that declares signature channels also has ``signature_test``: ``{"channels", "params":
  {NAME: {"value", "se", "ci95"}}}``, its null parameters refitted in those channels alone, which decide whether it
  is told from no effect; ``not_significant``: effects the attribution kept but the final fit could not tell from
  no effect (each null value of the effect inside its 95 % interval, that of the signature test where it has
  one), dropped, listed likewise; ``factors``: the base factors k_cd0, k_cda, k_cm likewise;
- ``unexplained``: true when a significant residual structure remains that no candidate explains, with
  ``remaining`` (its signature, in words) and ``sparse_regression``;
- ``metrics``: ``before`` / ``after``, each with ``fit`` and ``heldout`` blocks of ``position_rms_m``,
  ``descent_rate_rms_mps``, ``heading_rms_deg``, ``touchdown_miss_m`` and ``innovation_rms`` (the vertical
  innovations of the gust filter, whitened by ``metric_noise_model``, the noise fitted to the final structure's
  fitting drops, for either method: about 1 where the model and the day's turbulence explain a drop);
- ``residual_tests`` (whiteness, spectral peak, command cross-correlation; before / after on the held-out drops;
  ``pooled_input_xcorr_after``: per channel and input the cross-correlation pooled over every controlled drop,
  ``{"rho", "lag_s", "band99", "explained", "drops", "same_sign"}``, which ``unexplained`` reads),
  ``attribution`` (every round's candidates and their scores), ``baseline`` (the two steps), ``drops``,
  ``loader_notes``, ``imu_time_offset_s``, ``gps_latency_s``, ``time_shifts`` (every clock estimate with its
  standard error, correlation, whether it was applied and ``pooled_from``, the drops whose campaign estimate was
  applied, 0 for the drop's own; a GPS latency also its ``reference``, accelerometers or swing, and
  ``alignment_se_s``, the alignment's error before the IMU clock's was added), ``gyro_bias`` (per drop the three
  gyros' ``axis``, ``value_radps``, ``se_radps``, ``significant``, ``reason``; reported, not removed),
  ``imu_clock_campaign`` (``value_s``, ``se_s``, ``drops``, ``chi2_p``,
  ``applied``; null with fewer than two estimates), ``temperature`` (``identifiable``, ``note`` and per drop
  the offset used, its ``source``, sonde or declared, and standard error), ``gust_swing`` (the campaign's
  turbulence ``intensity`` with its ``source``, and ``tilt_floor_rms_deg`` per uncontrolled drop: the gust swing
  under its tilt channel, :mod:`chute_env.sysid.gust_swing`), ``channel_scales``, ``thresholds``,
  ``chute_env_version``.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from chute_env import __version__
from chute_env.fileio import check_output_folder, replace_folder, temp_beside, write_file
from chute_env.sysid.fit import Dataset, Structure
from chute_env.sysid.replay import replay
from chute_env.sysid.residuals import channels, tilt_envelope

METRIC_NAMES = ("position_rms_m", "descent_rate_rms_mps", "heading_rms_deg", "touchdown_miss_m", "innovation_rms")


def replay_columns(data: Dataset, structure: Structure) -> list[dict]:
    """Drop-log-like columns of each flight's replay, horizontal position with the reconstructed wind."""
    outs = replay(data.flights, [(i, structure.effects()) for i in range(len(data.flights))])
    cols = []
    for f, o, b in zip(data.flights, outs, data.bases, strict=True):
        c = channels(f, o, b)["_wind_correction"]
        pos = o.pos_u.copy()
        pos[:, :2] += b @ c
        cols.append(_columns(f.t, pos, o.vel_u, o.euler, o.rates_b, o.lbar))
    return cols


def measured_columns(flight) -> dict:
    lb = flight.lbar if flight.lbar is not None else np.zeros((len(flight.t), 4))
    return _columns(flight.t, flight.pos_u, flight.vel_u, flight.euler, flight.rates_b, lb)


def _columns(t, pos, vel, eul, rates, lbar) -> dict:
    out = {"t": t, "x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2], "vx": vel[:, 0], "vy": vel[:, 1],
           "vz": vel[:, 2], "roll": eul[:, 0], "pitch": eul[:, 1], "yaw": np.angle(np.exp(1j * eul[:, 2])),
           "p": rates[:, 0], "q": rates[:, 1], "r": rates[:, 2]}
    for k in range(4):
        out[f"l{k + 1}"] = lbar[:, k]
    return out


def public(result) -> dict:
    """The JSON-able report of a pipeline result (:class:`chute_env.sysid.pipeline.SysidResult`)."""
    out = dict(result.report)
    out["chute_env_version"] = __version__
    return _clean(out)


def _clean(o):
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, (np.floating, np.integer)):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def _intervals(params: dict) -> str:
    return ", ".join(f"{k} {p['value']:.4g} [{p['ci95'][0]:.4g}, {p['ci95'][1]:.4g}]" for k, p in params.items())


def effect_lines(rep: dict) -> list[str]:
    """The report's effects in markdown: the claimed ones' table with the signature tests that decided them, and
    each effect the no-effect rule dropped, with the intervals that hold its null."""
    lines = []
    if rep["effects"]:
        lines += ["| effect | parameter | value | 95 % interval |", "|---|---|---|---|"]
        for e in rep["effects"]:
            for k, p in e["params"].items():
                ci = f"[{p['ci95'][0]:.4g}, {p['ci95'][1]:.4g}]" if p["fitted"] else "(fixed)"
                lines.append(f"| {e['name']} | {k} | {p['value']:.4g} | {ci} |")
        lines += [f"\n{e['name']} is told from no effect in {', '.join(e['signature_test']['channels'])} alone "
                  f"(a test; the table holds the estimates): {_intervals(e['signature_test']['params'])}."
                  for e in rep["effects"] if "signature_test" in e]
    else:
        lines.append("No candidate effect is supported by the held-out drops.")
    for e in rep.get("not_significant", []):
        test = e.get("signature_test")
        where = f" of its fit in {', '.join(test['channels'])} alone" if test else ""
        tested = test["params"] if test else {k: p for k, p in e["params"].items() if p["fitted"]}
        lines.append(f"\n{e['name']} passed the held-out tests but is not claimed: its no-effect value lies inside "
                     f"every 95 % interval{where} that tests it ({_intervals(tested)}).")
    return lines


def _shift_cell(est: dict) -> str:
    """A clock estimate as a table cell: value +- error (s), and whether it was applied."""
    if est["se_s"] is None:
        return "not estimated"
    pooled = f", the campaign's ({est['pooled_from']} drops)" if est["pooled_from"] else ""
    return f"{est['value_s']:+.3f} +- {est['se_s']:.3f} s, " + ("removed" + pooled if est["applied"] else "left")


def sensor_lines(rep: dict) -> list[str]:
    """The data-compatibility checks in markdown, one row per drop: the IMU clock against the telemetry, the GPS
    latency (and what it was aligned against), the rate gyros' biases (reported, not removed)."""
    lines = ["| drop | IMU clock ahead of telemetry | GPS latency behind the IMU | gyro biases p, q, r (rad/s) |",
             "|---|---|---|---|"]
    for name, shifts in rep["time_shifts"].items():
        gps = shifts["gps_latency"]
        ref = f" ({gps['reference']})" if gps.get("reference") else ""
        gyro = ", ".join(f"{b['value_radps']:+.1e}" + ("*" if b["significant"] else "")
                         for b in rep.get("gyro_bias", {}).get(name, []) if b["se_radps"] is not None) or "-"
        lines.append(f"| {name} | {_shift_cell(shifts['imu_clock'])} | {_shift_cell(gps)}{ref} | {gyro} |")
    lines += ["", "A clock shift is removed only when it is more than 3 standard errors from zero (docs/sysid.md, "
              "section 1); * marks a significant gyro bias."]
    return lines


def markdown(rep: dict) -> str:
    m = rep["metrics"]
    lines = ["# System identification report", "",
             f"Fitting drops: {', '.join(rep['drops']['fit'])}; held out: {', '.join(rep['drops']['heldout'])}"
             + (" (held-out time: the last part of the drop)" if rep["drops"]["heldout_by_time"] else "") + ".", "",
             "## Effects", ""]
    lines += effect_lines(rep)
    lines += ["", "## Base factors (Eqs. 25-26, Table 4 style)", "", "| factor | value | 95 % interval |",
              "|---|---|---|"]
    for k, p in rep["factors"].items():
        lines.append(f"| {k} | {p['value']:.4g} | [{p['ci95'][0]:.4g}, {p['ci95'][1]:.4g}] |")
    lines += ["", "## Error before and after", "", "| metric | fit, before | fit, after | held-out, before | "
              "held-out, after |", "|---|---|---|---|---|"]
    for k in METRIC_NAMES:
        lines.append(f"| {k} | {m['before']['fit'][k]:.3g} | {m['after']['fit'][k]:.3g} | "
                     f"{m['before']['heldout'][k]:.3g} | {m['after']['heldout'][k]:.3g} |")
    lines += ["", "Positions use the horizontal wind reconstructed from each drop's GPS track (docs/sysid.md). "
              "innovation_rms is that of the gust filter's vertical innovations, about 1 where the model and the "
              "day's turbulence explain the drops: the gusts' drift, which swamps the position, does not swamp it."]
    swing = rep.get("gust_swing")
    if swing:
        floors = ", ".join(f"{k} {v:.2f} deg" for k, v in swing["tilt_floor_rms_deg"].items()) or "none uncontrolled"
        lines += ["", f"Turbulence: {swing['intensity']:.2f} of the MIL-spec light intensity ({swing['source']}); the "
                  f"gust swing under the uncontrolled drops' tilt channel (RMS): {floors}."]
    lines += ["", "## Sensors: clocks and gyro biases", ""] + sensor_lines(rep)
    lines += ["", "## What remains", ""]
    if rep["unexplained"]:
        lines.append("A significant residual remains that no candidate explains:")
        lines += [f"- {r}" for r in rep["remaining"]]
    else:
        lines.append("No significant structure remains in the residual (spectral peaks, command correlation, "
                     "sparse regression).")
    lines += ["", "## Attribution (first round, by held-out evidence)", "",
              "| candidate | held-out ERR | best channel | its ERR | whitened gain p (channel) | fit ERR | claimable |",
              "|---|---|---|---|---|---|---|"]
    for c in (rep["attribution"][0] if rep["attribution"] else []):
        ch = max(c["err_heldout_by_channel"], key=c["err_heldout_by_channel"].get)
        gain = f"{c['gain_p']:.2g} ({c['gain_channel']})" if c.get("gain_channel") else "-"
        lines.append(f"| {c['name']} | {c['err_heldout']:.3f} | {ch} | {c['err_channel_max']:.3f} | {gain} | "
                     f"{c['err_fit']:.3f} | {'yes' if c.get('claimable') else 'no'} |")
    lines += ["", "## Loader notes", ""]
    for name, notes in rep["loader_notes"].items():
        lines += [f"- {name}: {n}" for n in notes] or [f"- {name}: none"]
    return "\n".join(lines) + "\n"


def replay_sets(result) -> list[tuple[Dataset, list[dict], list[dict]]]:
    """(dataset, before columns, after columns) for the fitting and the held-out drops: replayed once for both the
    plot and the overlay."""
    return [(data, replay_columns(data, result.before), replay_columns(data, result.after))
            for data in (result.split.fit, result.split.heldout)]


def plot(heldout: tuple[Dataset, list[dict], list[dict]], path: Path) -> None:
    """Measured, before and after for every held-out drop: altitude error, descent rate, heading, tilt."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data, before, after = heldout
    n = len(data.flights)
    fig, ax = plt.subplots(4, n, figsize=(5 * n, 10), squeeze=False, sharex="col")
    for j, f in enumerate(data.flights):
        meas = measured_columns(f)
        for c, lab, col in ((before[j], "before", "tab:red"), (after[j], "after", "tab:green")):
            ax[0, j].plot(f.t, meas["z"] - c["z"], color=col, label=lab)
            ax[1, j].plot(f.t, -c["vz"], color=col, label=lab)
            ax[2, j].plot(f.t, np.degrees(np.unwrap(c["yaw"])), color=col, label=lab)
            ax[3, j].plot(f.t, np.degrees(tilt_envelope(np.stack([c["roll"], c["pitch"], c["yaw"]], 1))),
                          color=col, label=lab)
        ax[1, j].plot(f.t, -meas["vz"], color="k", lw=0.8, label="measured")
        ax[2, j].plot(f.t, np.degrees(np.unwrap(meas["yaw"])), color="k", lw=0.8, label="measured")
        ax[3, j].plot(f.t, np.degrees(tilt_envelope(f.euler)), color="k", lw=0.8, label="measured")
        ax[0, j].set_title(f.name)
        for a, y in zip(ax[:, j], ("altitude error (m)", "descent rate (m/s)", "heading (deg)", "tilt RMS (deg)"),
                        strict=True):
            a.set_ylabel(y)
            a.grid(alpha=0.3)
        ax[3, j].set_xlabel("t (s)")
    ax[1, 0].legend()
    fig.tight_layout()
    tmp = temp_beside(path, suffix=".png")
    try:
        fig.savefig(tmp, dpi=90)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)


def rerun_overlay(sets: list[tuple[Dataset, list[dict], list[dict]]], path: Path) -> Path:
    """Measured, before and after of every drop in one recording (prefixes measured/, before/, after/)."""
    from chute_env.rerun_log import PALETTE, RrdFile, log_drop

    prefixes = []
    for data, _, _ in sets:
        for f in data.flights:
            prefixes += [f"measured/{f.name}", f"before/{f.name}", f"after/{f.name}"]
    with RrdFile(path, prefixes=prefixes[:9], app_id="chute_sysid") as rrd:
        for data, b, a in sets:
            for j, f in enumerate(data.flights):
                for prefix, cols, color in ((f"measured/{f.name}", measured_columns(f), PALETTE[0]),
                                            (f"before/{f.name}", b[j], PALETTE[1]),
                                            (f"after/{f.name}", a[j], PALETTE[2])):
                    log_drop(rrd.rec, cols, z_ground=f.z_ground_msl, system=f.system, prefix=prefix, color=color)
    return path


REPORT_FOLDER = {"marker": "report.json", "what": "a sysid report folder"}  # how an output folder is recognised


def write_report(result, out: Path, *, plots: bool = True, rrd: bool = True) -> dict:
    """Write report.json, report.md, residuals.png, sysid.rrd and (filter error) wind_estimate/DROP.csv into
    ``out``; returns the public report."""
    out = check_output_folder(out, **REPORT_FOLDER)
    rep = public(result)
    sets = replay_sets(result) if plots or rrd else []
    with replace_folder(out, **REPORT_FOLDER) as tmp:
        write_file(tmp / "report.json", json.dumps(rep, indent=2) + "\n")
        write_file(tmp / "report.md", markdown(rep))
        if plots:
            plot(sets[1], tmp / "residuals.png")
        if rrd:
            rerun_overlay(sets, tmp / "sysid.rrd")
        if result.wind:
            (tmp / "wind_estimate").mkdir()
        for name, cols in result.wind.items():
            write_file(tmp / "wind_estimate" / f"{name}.csv", wind_csv(cols))
    return rep


WIND_COLUMNS = ("t", "z", "wx", "wy", "w_up", "sd_wx", "sd_wy", "sd_w_up")


def wind_csv(cols: dict) -> str:
    """The filter-error method's smoothed wind of one drop (:func:`chute_env.sysid.filter_error.smoothed_wind`)
    as CSV: t (s), z (m MSL), wx, wy, w_up and their standard deviations (m/s, ENU)."""
    rows = np.stack([cols[c] for c in WIND_COLUMNS], axis=1)
    return ",".join(WIND_COLUMNS) + "\n" + "".join(",".join(f"{v:.4f}" for v in r) + "\n" for r in rows)
