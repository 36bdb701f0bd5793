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

The answer holds for this design (drop count, excitation, turbulence, sensors). ``--drops 3,6,10`` tries several
drop counts (``--uncontrolled`` of each flown with neutral risers, the rest excited) and ``--detect SIZE``
recommends the smallest of them whose detectable size is at most SIZE: the campaign to fly for an effect of that
size at that turbulence. A user's campaign that differs otherwise needs its own run: ``--scenario`` takes any
scenario with the same fields.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np

from chute_env.effects import EFFECTS
from chute_env.eval.sysid_study import run_case, valid_design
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
NULL = {name: EFFECTS[name].null for name in FULL}  # the library's own no-effect values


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
    name, size, seed, method, turbulence, scenario_name, drops, uncontrolled = job
    with tempfile.TemporaryDirectory() as tmp:
        scenario = load_scenario(scenario_name, {"turbulence": {"intensity_scale": turbulence}})
        row = run_case(name, seed, Path(tmp), scenario, method, values={name: sized_values(name, size)},
                       drops=drops, uncontrolled=uncontrolled)
    return row | {"size": size}


def _detectable(name: str, rows: list[dict], rate: float) -> dict:
    sizes = sorted({r["size"] for r in rows})
    per = []
    for s in sizes:
        rs = [r for r in rows if r["size"] == s]
        fitted = [p for r in rs for p in r.get("params", [])]
        per.append({"size": s, "params": sized_values(name, s), "campaigns": len(rs),
                    "named": sum(r["named"] for r in rs), "claimed": [r["claimed"] for r in rs],
                    # a claim of another effect, or of this one where none was injected (size 0)
                    "other_claims": sum(any(c != name or s == 0 for c in r["claimed"]) for r in rs),
                    "params_inside": [sum(p["inside"] for p in fitted), len(fitted)]})
    ok = [p["named"] >= rate * p["campaigns"] for p in per]
    first = next((k for k in range(len(per)) if all(ok[k:])), None)
    return {"sizes": per, "detectable_size": None if first is None else per[first]["size"]}


def summarize(rows: list[dict], rate: float, detect: float | None = None) -> dict:
    """Per effect: per size the campaigns, how many named it, what was claimed, how many claimed another effect
    (or this one at size 0, where none was injected: ``other_claims``), the fitted true parameters inside their 95 %
    intervals (``params_inside``: [inside, fitted]), and the detectable size (None if no size tried reaches
    ``rate``), of the first drop count tried; ``designs``: the same per drop count tried
    (rows without ``drops`` are the six-drop design); with ``detect``, ``recommended_drops``: the fewest drops
    whose detectable size is at most ``detect`` (None if no design tried detects it)."""
    out = {}
    for name in dict.fromkeys(r["case"] for r in rows):
        mine = [r for r in rows if r["case"] == name]
        counts = list(dict.fromkeys(r.get("drops", 6) for r in mine))
        designs = [{"drops": d, **_detectable(name, [r for r in mine if r.get("drops", 6) == d], rate)}
                   for d in counts]
        out[name] = {k: designs[0][k] for k in ("sizes", "detectable_size")} | {"designs": designs}
        if detect is not None:
            fit = sorted(d["drops"] for d in designs if d["detectable_size"] is not None
                         and d["detectable_size"] <= detect)
            out[name]["recommended_drops"] = fit[0] if fit else None
    return out


def markdown(summary: dict, rate: float, detect: float | None = None) -> str:
    lines = [f"Detectable: named in at least {rate:.0%} of the campaigns at that size and every larger one tried.", "",
             "| effect | drops | size | parameters | named | campaigns claiming another | truth in ci95 | "
             "detectable size |",
             "|---|---|---|---|---|---|---|---|"]
    for name, s in summary.items():
        for d in s["designs"]:
            found = d["detectable_size"] if d["detectable_size"] is not None else "above the sizes tried"
            for p in d["sizes"]:
                params = ", ".join(f"{k}={v:.3g}" for k, v in p["params"].items())
                inside, fitted = p["params_inside"]
                lines.append(f"| {name} | {d['drops']} | {p['size']:g} | {params} | {p['named']}/{p['campaigns']} | "
                             f"{p['other_claims']} | {inside}/{fitted} | {found} |")
    if detect is not None:
        lines.append("")
        for name, s in summary.items():
            best = s["recommended_drops"]
            lines.append(f"- {name} at size {detect:g}: " + (f"fly {best} drops" if best is not None else
                                                             "no design tried detects it: more drops or another input"))
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    from chute_env.cli_options import Parser, executor_options, float_in, int_at_least, make_cli_executor
    from chute_env.executor import progress_printer

    ap = Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--effects", default=",".join(FULL), help=f"comma-separated, of {', '.join(FULL)}")
    ap.add_argument("--sizes", default="0.25,0.5,1", help="comma-separated sizes (1: the full size)")
    ap.add_argument("--seeds", type=int_at_least(1), default=3, help="campaigns per effect and size")
    ap.add_argument("--first-seed", type=int_at_least(0), default=3000)
    ap.add_argument("--rate", type=float, default=0.8, help="the share of campaigns that must name the effect")
    ap.add_argument("--drops", default="6", help="comma-separated drop counts per campaign (2-10)")
    ap.add_argument("--uncontrolled", type=int_at_least(0), default=2,
                    help="drops of each campaign flown with neutral risers (the others excited)")
    ap.add_argument("--detect", type=float_in(0.0, 100.0), help="recommend the fewest drops that detect this size")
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
    try:
        counts = [int(x) for x in args.drops.split(",")]
    except ValueError:
        ap.error(f"--drops {args.drops!r}: allowed comma-separated integers 2-10")
    if not all(valid_design(d, args.uncontrolled) for d in counts):
        ap.error(f"--drops {args.drops} with --uncontrolled {args.uncontrolled}: allowed drop counts 2-10, each "
                 f"above --uncontrolled")
    jobs = [(n, s, args.first_seed + k, args.method, args.turbulence, args.scenario, d, args.uncontrolled)
            for n in names for d in counts for s in sizes for k in range(args.seeds)]
    with make_cli_executor(args) as executor:
        rows = executor.map(power_task, jobs, progress_printer("sysid power (campaigns)"))
    summary = summarize(rows, args.rate, args.detect)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "power.json", json.dumps({"rows": rows, "summary": summary}, indent=2) + "\n")
    atomic_write(out / "power.md", markdown(summary, args.rate, args.detect))
    print(markdown(summary, args.rate, args.detect))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
