"""How well ``chute sysid`` aligns the sensor clocks (a study, not a test): effect-free campaigns of the sysid
study's design with a known IMU clock offset and GPS latency, each through the loader and
:func:`chute_env.sysid.pipeline.align_clocks` only (no fit), counted against the truth.

Run: ``python -m chute_env.eval.clock_study --imu-offset 0.12 --gps-latency 0 --first-seed 8000 --campaigns 30``
(about 5 s per campaign here). Reported: on how many excited and uncontrolled drops each shift was applied, the
applied values' error (RMS and largest) against the truth, and, where the truth is zero, every application is a
false one.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from pathlib import Path

import numpy as np

from chute_env.scenario import load_scenario
from chute_env.synth import SensorConfig, write_campaign
from chute_env.sysid.flight import load_flight
from chute_env.sysid.pipeline import align_clocks, find_logs


def campaign_clocks(seed: int, turbulence: float, imu_offset_s: float, gps_latency_s: float, *, drops: int = 6,
                    uncontrolled: int = 2) -> list[dict]:
    """One effect-free campaign (drop seeds seed * 10 + k, the first ``uncontrolled`` with neutral risers, the
    others ``excite``) with the given clock truths (s): per drop, whether it is controlled and its two
    :class:`chute_env.sysid.compatibility.TimeShift` estimates as JSON."""
    scenario = load_scenario("sysid", {"turbulence": {"intensity_scale": turbulence}})
    sensors = SensorConfig(imu_time_offset_s=imu_offset_s, gps_latency_s=gps_latency_s)
    with tempfile.TemporaryDirectory() as tmp:
        write_campaign(Path(tmp) / "c", scenario, [seed * 10 + k for k in range(drops)], uncontrolled=uncontrolled,
                       sensors=sensors)
        flights = [load_flight(p) for p in find_logs([Path(tmp) / "c"])]
        found, _ = align_clocks(flights)
    return [{"seed": seed, "drop": f.name, "controlled": f.controlled,
             **{k: v.to_json() for k, v in found[f.name].items()}} for f in flights]


def summarize(rows: list[dict], truth: dict[str, float]) -> dict:
    """Per clock (``imu_clock``, ``gps_latency``) and drop kind: drops, applied, and the applied values' error (s)
    against ``truth`` (RMS and largest; null when none was applied)."""
    out = {}
    for clock, true in truth.items():
        for kind, controlled in (("excited", True), ("uncontrolled", False)):
            got = [r[clock] for r in rows if r["controlled"] == controlled]
            err = np.array([g["value_s"] - true for g in got if g["applied"]])
            out[f"{clock}_{kind}"] = {
                "truth_s": true, "drops": len(got), "applied": int(len(err)),
                "error_rms_s": float(np.sqrt(np.mean(err**2))) if len(err) else None,
                "error_max_s": float(np.abs(err).max()) if len(err) else None}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--imu-offset", type=float, default=0.12, help="IMU clock ahead of GPS time (s), -2..2")
    ap.add_argument("--gps-latency", type=float, default=0.0, help="GPS fixes stamped this late (s), 0..2")
    ap.add_argument("--turbulence", type=float, default=0.3, help="fraction of the MIL-spec light level, 0..5")
    ap.add_argument("--first-seed", type=int, default=8000)
    ap.add_argument("--campaigns", type=int, default=10)
    ap.add_argument("--json", action="store_true", help="print the per-drop rows and the summary as JSON")
    args = ap.parse_args(argv)
    ranges = (("--imu-offset", args.imu_offset, -2.0, 2.0), ("--gps-latency", args.gps_latency, 0.0, 2.0),
              ("--turbulence", args.turbulence, 0.0, 5.0), ("--campaigns", args.campaigns, 1, 10000),
              ("--first-seed", args.first_seed, 0, 2**31 // 10 - 10000))
    for name, v, lo, hi in ranges:
        if not (math.isfinite(v) and lo <= v <= hi):
            ap.error(f"{name} {v}: allowed {lo}-{hi}")
    rows = [r for k in range(args.campaigns)
            for r in campaign_clocks(args.first_seed + k, args.turbulence, args.imu_offset, args.gps_latency)]
    summary = summarize(rows, {"imu_clock": args.imu_offset, "gps_latency": args.gps_latency})
    if args.json:
        print(json.dumps({"rows": rows, "summary": summary}, indent=1))
        return 0
    for key, s in summary.items():
        err = (f"; error RMS {s['error_rms_s']:.3f} s, largest {s['error_max_s']:.3f} s" if s["applied"] else "")
        print(f"{key} (truth {s['truth_s']:+.2f} s): applied on {s['applied']} of {s['drops']} drops{err}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
