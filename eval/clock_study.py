"""How well ``chute sysid`` aligns the sensor clocks and estimates the gyro biases (a study, not a test): effect-free
campaigns of the sysid study's design with a known IMU clock offset and GPS latency and drawn gyro biases, each
through the loader, :func:`chute_env.sysid.pipeline.gyro_biases` and
:func:`chute_env.sysid.pipeline.align_clocks` only (no fit), counted against the truth.

Run: ``python -m chute_env.eval.clock_study --imu-offset 0.12 --gps-latency 0 --first-seed 8000 --campaigns 30``
(about 5 s per campaign here). Reported: on how many excited and uncontrolled drops each shift was applied, the
applied values' error (RMS and largest) against the truth, and, where the truth is zero, every application is a
false one; the gyro biases' errors, how many are significant (``--gyro-bias-std 0``: every one is a false one) and
how many truths lie inside their 95 % intervals.
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import numpy as np

from chute_env.cli_options import Parser
from chute_env.scenario import load_scenario
from chute_env.synth import SensorConfig, write_campaign
from chute_env.sysid.flight import load_flight
from chute_env.sysid.pipeline import align_clocks, find_logs, gyro_biases


def campaign_clocks(seed: int, turbulence: float, imu_offset_s: float, gps_latency_s: float, *, drops: int = 6,
                    uncontrolled: int = 2, gyro_bias_std_radps: float = 0.002) -> list[dict]:
    """One effect-free campaign (drop seeds seed * 10 + k, the first ``uncontrolled`` with neutral risers, the
    others ``excite``) with the given clock truths (s) and gyro biases drawn with ``gyro_bias_std_radps``: per
    drop, whether it is controlled, its two :class:`chute_env.sysid.compatibility.TimeShift` estimates as JSON
    and its three gyro biases (:class:`chute_env.sysid.compatibility.GyroBias`, each with its ``truth_radps``)."""
    scenario = load_scenario("sysid", {"turbulence": {"intensity_scale": turbulence}})
    sensors = SensorConfig(imu_time_offset_s=imu_offset_s, gps_latency_s=gps_latency_s,
                           rate_bias_std_radps=gyro_bias_std_radps)
    with tempfile.TemporaryDirectory() as tmp:
        write_campaign(Path(tmp) / "c", scenario, [seed * 10 + k for k in range(drops)], uncontrolled=uncontrolled,
                       sensors=sensors)
        logs = find_logs([Path(tmp) / "c"])
        flights = [load_flight(p) for p in logs]
        truth = {p.name: json.loads((p / "truth.json").read_text())["rate_bias_radps"] for p in logs}
        gyro = gyro_biases(flights)
        found, _ = align_clocks(flights)
    return [{"seed": seed, "drop": f.name, "controlled": f.controlled,
             **{k: v.to_json() for k, v in found[f.name].items()},
             "gyro_bias": [b.to_json() | {"truth_radps": t} for b, t in zip(gyro[f.name], truth[f.name], strict=True)]}
            for f in flights]


def summarize(rows: list[dict], truth: dict[str, float]) -> dict:
    """Per clock (``imu_clock``, ``gps_latency``) and drop kind: drops, applied, and the applied values' error (s)
    against ``truth`` (RMS and largest; null when none was applied); and ``gyro_bias`` over every drop's three
    gyros: axes, significant, the truths' RMS, the estimates' error (RMS and largest, rad/s) and how many truths lie
    inside the estimates' 95 % intervals."""
    out = {}
    for clock, true in truth.items():
        for kind, controlled in (("excited", True), ("uncontrolled", False)):
            got = [r[clock] for r in rows if r["controlled"] == controlled]
            err = np.array([g["value_s"] - true for g in got if g["applied"]])
            out[f"{clock}_{kind}"] = {
                "truth_s": true, "drops": len(got), "applied": int(len(err)),
                "error_rms_s": float(np.sqrt(np.mean(err**2))) if len(err) else None,
                "error_max_s": float(np.abs(err).max()) if len(err) else None}
    biases = [b for r in rows for b in r.get("gyro_bias", []) if b["se_radps"] is not None]
    if biases:
        err = np.array([b["value_radps"] - b["truth_radps"] for b in biases])
        true_b = np.array([b["truth_radps"] for b in biases])
        out["gyro_bias"] = {"axes": len(biases), "significant": int(sum(b["significant"] for b in biases)),
                            "truth_rms_radps": float(np.sqrt(np.mean(true_b**2))),
                            "error_rms_radps": float(np.sqrt(np.mean(err**2))),
                            "error_max_radps": float(np.abs(err).max()),
                            "inside_95": int(np.sum(np.abs(err) < 1.96 * np.array([b["se_radps"] for b in biases])))}
    return out


def main(argv=None) -> int:
    ap = Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--imu-offset", type=float, default=0.12, help="IMU clock ahead of GPS time (s), -2..2")
    ap.add_argument("--gps-latency", type=float, default=0.0, help="GPS fixes stamped this late (s), 0..2")
    ap.add_argument("--turbulence", type=float, default=0.3, help="fraction of the MIL-spec light level, 0..5")
    ap.add_argument("--gyro-bias-std", type=float, default=0.002, help="rate gyro bias std (rad/s), 0..0.1")
    ap.add_argument("--first-seed", type=int, default=8000)
    ap.add_argument("--campaigns", type=int, default=10)
    ap.add_argument("--json", action="store_true", help="print the per-drop rows and the summary as JSON")
    args = ap.parse_args(argv)
    ranges = (("--imu-offset", args.imu_offset, -2.0, 2.0), ("--gps-latency", args.gps_latency, 0.0, 2.0),
              ("--turbulence", args.turbulence, 0.0, 5.0), ("--campaigns", args.campaigns, 1, 10000),
              ("--gyro-bias-std", args.gyro_bias_std, 0.0, 0.1),
              ("--first-seed", args.first_seed, 0, 2**31 // 10 - 10000))
    for name, v, lo, hi in ranges:
        if not (math.isfinite(v) and lo <= v <= hi):
            ap.error(f"{name} {v}: allowed {lo}-{hi}")
    rows = [r for k in range(args.campaigns)
            for r in campaign_clocks(args.first_seed + k, args.turbulence, args.imu_offset, args.gps_latency,
                                     gyro_bias_std_radps=args.gyro_bias_std)]
    summary = summarize(rows, {"imu_clock": args.imu_offset, "gps_latency": args.gps_latency})
    if args.json:
        print(json.dumps({"rows": rows, "summary": summary}, indent=1))
        return 0
    g = summary.pop("gyro_bias", None)
    for key, s in summary.items():
        err = (f"; error RMS {s['error_rms_s']:.3f} s, largest {s['error_max_s']:.3f} s" if s["applied"] else "")
        print(f"{key} (truth {s['truth_s']:+.2f} s): applied on {s['applied']} of {s['drops']} drops{err}")
    if g:
        print(f"gyro_bias (truth RMS {g['truth_rms_radps']:.1e} rad/s): significant on {g['significant']} of "
              f"{g['axes']} axes; error RMS {g['error_rms_radps']:.1e} rad/s, largest {g['error_max_radps']:.1e}; "
              f"truth inside the 95 % interval on {g['inside_95']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
