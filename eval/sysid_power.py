"""The power of the study's campaign design: how large must each library effect be to be named? (a study, not a
test): ``python -m chute_env.eval.sysid_power --effects rigging_yaw_bias --sizes 0.25,0.5,1 --seeds 3 --out DIR``.

A report that names nothing should say what "nothing" means. For each effect, :data:`FULL` gives a full-size
parameter set (the middle of the ranges the identification study draws from, :data:`chute_env.eval.sysid_study.
DRAWS`) and :data:`NULL` the values at which the effect does nothing. They define a size s >= 0: each parameter in
``NULL`` is ``null + s (full - null)`` (clipped to its bounds), and the others keep their full values. For every
size, campaigns of the study's design are simulated: six drops of the ``sysid`` scenario, two uncontrolled and four
excited, at the chosen turbulence, seeds fixed in advance. Each goes through ``chute sysid``, which is not told the
effect. Reported per effect and size: how often it was named, and what else was claimed. The detectable size is the
smallest size named in at least ``--rate`` of the campaigns, and the ones above it too.

The answer holds for this design (drop count, excitation, turbulence, sensors). A user's campaign that differs
needs its own run: ``--scenario`` takes any scenario with the same fields.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from chute_env.effects import EFFECTS
from chute_env.eval.sysid_study import run_case
from chute_env.fileio import atomic_write
from chute_env.scenario import load_scenario

FULL = {
    "breathing": {"amplitude": 0.10, "frequency_hz": 0.19, "phase_rad": 0.0},
    "vertical_air": {"w_peak_mps": 3.5, "radius_m": 1050.0, "x_m": 0.0, "y_m": 0.0},
    "pma_asymmetry": {"riser": 1.0, "tau_factor": 2.3, "drive_factor": 0.6},
    "rigging_yaw_bias": {"cn0": 3e-4},
    "control_drag": {"d1": -0.10, "d2": -0.20},
    "pendulum_instability": {"cn_alpha_per_rad": 2.25, "trim_deg": 15.0},
}
NULL = {
    "breathing": {"amplitude": 0.0},
    "vertical_air": {"w_peak_mps": 0.0},
    "pma_asymmetry": {"tau_factor": 1.0, "drive_factor": 1.0},
    "rigging_yaw_bias": {"cn0": 0.0},
    "control_drag": {"d1": 0.0, "d2": 0.0},
    "pendulum_instability": {"cn_alpha_per_rad": 0.0},
}


def sized_values(name: str, size: float) -> dict[str, float]:
    """The parameters of library effect ``name`` at ``size`` (0: none, 1: :data:`FULL`), inside its bounds."""
    if name not in FULL:
        raise ValueError(f"sysid_power: effect {name!r} has no full size; allowed {', '.join(FULL)}")
    if not (np.isfinite(size) and size >= 0.0):
        raise ValueError(f"sysid_power: size {size!r}; allowed a finite number >= 0")
    eff = EFFECTS[name]
    vals = {**FULL[name], **{k: n + size * (FULL[name][k] - n) for k, n in NULL[name].items()}}
    return eff.values({k: float(np.clip(v, *eff.params[k].bounds)) for k, v in vals.items()})


def power_task(job: tuple) -> dict:
    """One campaign of one effect at one size, as a task for any executor (chute_env.executor)."""
    name, size, seed, method, turbulence, scenario_name = job
    with tempfile.TemporaryDirectory() as tmp:
        scenario = load_scenario(scenario_name, {"turbulence": {"intensity_scale": turbulence}})
        row = run_case(name, seed, Path(tmp), scenario, method, values={name: sized_values(name, size)})
    return row | {"size": size}


def summarize(rows: list[dict], rate: float) -> dict:
    """Per effect: per size the campaigns, how many named it, what was claimed; and the detectable size (None if
    no size tried reaches ``rate``)."""
    out = {}
    for name in dict.fromkeys(r["case"] for r in rows):
        sizes = sorted({r["size"] for r in rows if r["case"] == name})
        per = []
        for s in sizes:
            rs = [r for r in rows if r["case"] == name and r["size"] == s]
            per.append({"size": s, "params": sized_values(name, s), "campaigns": len(rs),
                        "named": sum(r["named"] for r in rs), "claimed": [r["claimed"] for r in rs]})
        ok = [p["named"] >= rate * p["campaigns"] for p in per]
        first = next((k for k in range(len(per)) if all(ok[k:])), None)
        out[name] = {"sizes": per, "detectable_size": None if first is None else per[first]["size"]}
    return out


def markdown(summary: dict, rate: float) -> str:
    lines = [f"Detectable: named in at least {rate:.0%} of the campaigns at that size and every larger one tried.", "",
             "| effect | size | parameters | named | detectable size |", "|---|---|---|---|---|"]
    for name, s in summary.items():
        for p in s["sizes"]:
            params = ", ".join(f"{k}={v:.3g}" for k, v in p["params"].items())
            lines.append(f"| {name} | {p['size']:g} | {params} | {p['named']}/{p['campaigns']} | "
                         f"{s['detectable_size'] if s['detectable_size'] is not None else 'above the sizes tried'} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    from chute_env.cli_options import executor_options, float_in, int_at_least, make_cli_executor
    from chute_env.executor import progress_printer

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--effects", default=",".join(FULL), help=f"comma-separated, of {', '.join(FULL)}")
    ap.add_argument("--sizes", default="0.25,0.5,1", help="comma-separated sizes (1: the full size)")
    ap.add_argument("--seeds", type=int_at_least(1), default=3, help="campaigns per effect and size")
    ap.add_argument("--first-seed", type=int_at_least(0), default=3000)
    ap.add_argument("--rate", type=float, default=0.8, help="the share of campaigns that must name the effect")
    ap.add_argument("--method", choices=("output-error", "filter-error"), default="output-error")
    ap.add_argument("--turbulence", type=float_in(0.0, 5.0), default=0.3,
                    help="fraction of the MIL-spec light intensity (the scenario's intensity_scale, 0-5)")
    ap.add_argument("--scenario", default="sysid")
    ap.add_argument("--out", required=True)
    executor_options(ap, chunk=False)
    args = ap.parse_args(argv)
    names = args.effects.split(",")
    try:
        sizes = [float(x) for x in args.sizes.split(",")]
        for n in names:
            for s in sizes:
                sized_values(n, s)
    except ValueError as exc:
        ap.error(str(exc))
    if not 0.0 < args.rate <= 1.0:
        ap.error(f"--rate {args.rate}: allowed (0, 1]")
    jobs = [(n, s, args.first_seed + k, args.method, args.turbulence, args.scenario)
            for n in names for s in sizes for k in range(args.seeds)]
    with make_cli_executor(args) as executor:
        rows = executor.map(power_task, jobs, progress_printer("sysid power (campaigns)"))
    summary = summarize(rows, args.rate)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "power.json", json.dumps({"rows": rows, "summary": summary}, indent=2) + "\n")
    atomic_write(out / "power.md", markdown(summary, args.rate))
    print(markdown(summary, args.rate))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
