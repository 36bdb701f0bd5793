"""The identification study: synthetic campaigns with undeclared effects, run through ``chute sysid``.

For every case and seed a campaign of six drops (two uncontrolled, four with the open-loop excitation input) is
flown in ``configs/scenarios/sysid.yaml`` (sheared wind, Dryden turbulence at 0.3 of the MIL-spec intensity,
sensor noise and bias, an IMU clock offset, a dropsonde that differs from the truth) with the effect's parameters
drawn at random from the ranges below; the pipeline is not told the effect. Recorded per run: the effects claimed
(with their fitted parameters and intervals), those dropped as not told from no effect, whether the injected one is
among them, each injected parameter against its reported 95 % interval, the held-out
metrics before and after, and whether a residual was reported unexplained.

Run: ``python -m chute_env.eval.sysid_study --seeds 4 --out sysid-study`` (about 40 s per campaign here);
``--drops N --uncontrolled K`` flies another design (N drops, the first K uncontrolled; their seeds seed * 10 + k, so
a larger campaign holds the smaller one's first drops).
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from chute_env.effects import EFFECTS, load_effect_module
from chute_env.fileio import atomic_write
from chute_env.scenario import load_scenario
from chute_env.simulator import SimulationError
from chute_env.synth import SensorConfig, write_campaign
from chute_env.sysid.flight import FlightDataError
from chute_env.sysid.pipeline import run_sysid
from chute_env.sysid.report import public


def _sign(rng) -> float:
    return 1.0 if rng.random() < 0.5 else -1.0


# Parameter draws per library effect: strong enough to matter for a landing, inside the library bounds.
DRAWS = {
    "breathing": lambda r: {"amplitude": r.uniform(0.05, 0.15), "frequency_hz": r.uniform(0.08, 0.3),
                            "phase_rad": r.uniform(-math.pi, math.pi)},
    "vertical_air": lambda r: {"w_peak_mps": _sign(r) * r.uniform(2.5, 4.5), "radius_m": r.uniform(600, 1500),
                               "x_m": r.uniform(-300, 300), "y_m": r.uniform(-300, 300)},
    "pma_asymmetry": lambda r: {"riser": float(r.integers(1, 5)), "tau_factor": r.uniform(1.6, 3.0),
                                "drive_factor": r.uniform(0.4, 0.8)},
    "rigging_yaw_bias": lambda r: {"cn0": _sign(r) * r.uniform(1e-4, 5e-4)},
    "temperature_offset": lambda r: {"delta_t_k": _sign(r) * r.uniform(15, 30)},
    "control_drag": lambda r: {"d1": r.uniform(-0.15, -0.05), "d2": r.uniform(-0.3, -0.1)},
    "pendulum_instability": lambda r: {"cn_alpha_per_rad": r.uniform(1.5, 3.0), "trim_deg": r.uniform(10, 20)},
}
USER_MODULE = Path(__file__).resolve().parents[1] / "examples" / "user_effects.py"  # run from a checkout


# What a study row keeps of each round's candidates: the evidence every attribution rule reads.
ATTRIBUTION_KEYS = ("name", "err_heldout", "err_channel_max", "direct_share", "err_direct_by_drop", "direct_channels",
                    "f_p", "worse_p", "worse_channel", "gain_p", "gain_channel", "whittle", "claimable")
# The candidates: the package's own library (defined in chute_env.effects), whatever user module registered before
# this import (a test or a session may have loaded one).
LIBRARY = tuple(name for name, eff in EFFECTS.items() if type(eff).__module__ == "chute_env.effects")


def valid_design(drops: int, uncontrolled: int) -> bool:
    """A campaign the study can fly: 2-10 drops, of which 0 or more, and fewer than all, uncontrolled."""
    return 2 <= drops <= 10 and 0 <= uncontrolled < drops


def run_case(case: str, seed: int, work: Path, scenario, method: str = "output-error", values=None, *,
             drops: int = 6, uncontrolled: int = 2) -> dict:
    """One campaign: ``case`` is 'none', a library effect, 'A+B' (two at once) or 'user:NAME' (an effect given
    to synth-drop only, never to the candidates); identified by ``method`` (output-error or filter-error). The
    effects' parameters are drawn from :data:`DRAWS`, or given per effect name in ``values``. The campaign has
    ``drops`` drops (2-10; their seeds are seed * 10 + k), the first ``uncontrolled`` of them flown with neutral
    risers and the others with the ``excite`` input."""
    if not valid_design(drops, uncontrolled):
        raise ValueError(f"run_case: drops = {drops}, uncontrolled = {uncontrolled}; allowed 2 <= drops <= 10 and "
                         f"0 <= uncontrolled < drops")
    rng = np.random.default_rng(seed)
    names = [] if case == "none" else case.removeprefix("user:").split("+")
    effects = []
    for name in names:
        eff = EFFECTS[name]
        draw = DRAWS.get(name)
        given = (values or {}).get(name)
        effects.append((eff, eff.values(given if given is not None else draw(rng) if draw else {})))
    folder = work / f"{case.replace(':', '_')}_{seed}"
    # A temperature offset is measured, never fitted (chute_env.sysid.candidates.NOT_FITTED): its campaigns carry
    # the sonde's temperature, and it counts as named when the report says it was measured and every drop's offset
    # is within 3 standard errors (or 1 K) of the truth.
    hot = "temperature_offset" in names
    t0 = time.perf_counter()
    try:
        paths = write_campaign(folder, scenario, [seed * 10 + k for k in range(drops)], uncontrolled=uncontrolled,
                               effects=tuple(effects), sensors=SensorConfig(sonde_temperature=True) if hot else None)
        rep = public(run_sysid([folder], candidates=LIBRARY, method=method))
    except (FlightDataError, SimulationError) as e:
        # A drop the simulator cannot fly (it diverged) or the loader refuses as a user's would be refused (a hover
        # in a strong thermal read as a unit error): the campaign counts, as identified by nothing.
        return {"case": case, "seed": seed, "method": method, "drops": drops, "uncontrolled": uncontrolled,
                "injected": {e_.name: v for e_, v in effects}, "claimed": [], "named": False, "unexplained": False,
                "remaining": [], "params": [], "rejected": str(e).replace(str(folder), "CAMPAIGN")[:500],
                "wall_s": time.perf_counter() - t0}
    wall = time.perf_counter() - t0
    claimed = {e["name"]: e for e in rep["effects"]}
    params = _measured_temperature(rep, paths) if hot else []
    if hot and rep["temperature"]["identifiable"] and all(p["close"] for p in params):
        claimed["temperature_offset"] = {"params": {}}
    params += _fitted_params(effects, claimed)
    m = rep["metrics"]
    k_true = scenario.system.aero.k_cd0
    lo, hi = rep["factors"]["k_cd0"]["ci95"]
    return {"case": case, "seed": seed, "method": method, "drops": drops, "uncontrolled": uncontrolled,
            "k_cd0": {"true": k_true, "value": rep["factors"]["k_cd0"]["value"], "ci95": [lo, hi],
                      "inside": bool(lo <= k_true <= hi)},
            "injected": {e.name: v for e, v in effects}, "claimed": sorted(claimed),
            "claimed_params": {e["name"]: {k: {"value": p["value"], "ci95": p["ci95"]} for k, p in e["params"].items()}
                               for e in rep["effects"]},
            "not_significant": [e["name"] for e in rep.get("not_significant", [])],
            "named": (not claimed if case == "none" or case.startswith("user:")
                      else all(e.name in claimed for e, _ in effects)),
            "unexplained": rep["unexplained"], "remaining": rep["remaining"], "params": params,
            "heldout_before": m["before"]["heldout"], "heldout_after": m["after"]["heldout"], "wall_s": wall,
            "attribution": [[{k: c[k] for k in ATTRIBUTION_KEYS if k in c} for c in rd] for rd in rep["attribution"]]}


def _fitted_params(effects, claimed: dict) -> list[dict]:
    """Each injected parameter that the report fitted, against its 95 % interval."""
    params = []
    for eff, vals in effects:
        found = claimed.get(eff.name)
        for k, v in vals.items():
            if found and found["params"].get(k, {}).get("fitted"):
                lo, hi = found["params"][k]["ci95"]
                value = found["params"][k]["value"]
                # a phase's interval is an arc: the truth counts at its turn nearest the fitted value
                near = float(eff.params[k].nearest_turn(v, value))
                params.append({"effect": eff.name, "param": k, "true": v, "value": value,
                               "ci95": [lo, hi], "inside": bool(lo <= near <= hi)})
    return params


def _measured_temperature(rep: dict, paths: list[Path]) -> list[dict]:
    """Each drop's temperature offset as the loader measured it from the sonde, against truth.json."""
    out = []
    for p in paths:
        got = rep["temperature"]["per_drop"][p.name]
        true = json.loads((p / "truth.json").read_text())["temperature_offset_k"]
        lo, hi = got["ci95_k"] if got["ci95_k"] is not None else (-math.inf, math.inf)
        half = (hi - lo) / 2.0
        out.append({"effect": "temperature_offset", "param": "offset_k", "true": true, "value": got["offset_k"],
                    "ci95": [lo, hi], "inside": bool(lo <= true <= hi),
                    "close": bool(abs(got["offset_k"] - true) <= max(1.5 * half, 1.0))})
    return out


# A held-out innovation mean square counts as in excess of the noise model's 1 above this: about three standard
# deviations of a white mean square over two held-out drops' 600-1,200 innovations (sqrt(2 / n) = 0.04-0.06).
INNOVATION_EXCESS_MIN = 0.15


def innovation_halved(before: dict, after: dict) -> bool | None:
    """Whether the held-out vertical innovations' mean square in excess of 1 (what the model and the day's
    turbulence do not explain) is at least halved; None where there was no excess to halve (or no innovations)."""
    if "innovation_rms" not in before or "innovation_rms" not in after:
        return None
    excess0, excess1 = before["innovation_rms"] ** 2 - 1.0, after["innovation_rms"] ** 2 - 1.0
    return None if excess0 < INNOVATION_EXCESS_MIN else bool(excess1 <= 0.5 * excess0)


def summarize(rows: list[dict]) -> str:
    """Markdown table: per case, how often the injected effects were named (for 'none' and user effects: nothing
    claimed), held-out metrics before -> after (medians), runs with position RMS at least halved, runs whose
    held-out innovation excess is halved (:func:`innovation_halved`) of those that had one, parameters
    inside their 95 % intervals, runs reported unexplained, and campaigns that could not be identified (a drop the
    simulator could not fly or the loader refused: counted as runs, named in none; the metrics are over the
    others)."""
    lines = ["| case | runs | named | position RMS (m) | descent-rate RMS (m/s) | heading RMS (deg) | "
             "touchdown miss (m) | position halved | params in ci95 | k_CD0 in ci95 | innovation RMS | "
             "innovation excess halved | unexplained | not identified |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for case in dict.fromkeys(r["case"] for r in rows):
        every = [r for r in rows if r["case"] == case]
        rs = [r for r in every if "rejected" not in r]
        if not rs:
            lines.append(f"| {case} | {len(every)} | 0 |" + " - |" * 10 + f" {len(every)} |")
            continue

        def med(k, rs=rs):
            b = np.median([r["heldout_before"][k] for r in rs])
            a = np.median([r["heldout_after"][k] for r in rs])
            return f"{b:.3g} -> {a:.3g}"

        halved = sum(r["heldout_after"]["position_rms_m"] <= 0.5 * r["heldout_before"]["position_rms_m"] for r in rs)
        ps = [p for r in rs for p in r["params"]]
        k_in = sum(r["k_cd0"]["inside"] for r in rs if not r["injected"]) if "k_cd0" in rs[0] else 0
        k_of = sum(1 for r in rs if not r["injected"]) if "k_cd0" in rs[0] else 0
        nu = med("innovation_rms") if "innovation_rms" in rs[0]["heldout_after"] else "-"
        excess = [h for r in rs if (h := innovation_halved(r["heldout_before"], r["heldout_after"])) is not None]
        lines.append(f"| {case} | {len(every)} | {sum(r['named'] for r in rs)} | {med('position_rms_m')} | "
                     f"{med('descent_rate_rms_mps')} | {med('heading_rms_deg')} | {med('touchdown_miss_m')} | "
                     f"{halved} | {sum(p['inside'] for p in ps)}/{len(ps)} | {k_in}/{k_of} | {nu} | "
                     f"{sum(excess)}/{len(excess)} | "
                     f"{sum(r['unexplained'] for r in rs)} | {len(every) - len(rs)} |")
    return "\n".join(lines) + "\n"


def check_case(case: str) -> None:
    """A ValueError naming ``case`` and what is allowed unless it is 'none', a library effect, 'A+B' of library
    effects or 'user:NAME' of an effect that :data:`USER_MODULE` registers (loaded here when asked for)."""
    if case == "none":
        return
    if case.startswith("user:"):
        if USER_MODULE.is_file():
            load_effect_module(str(USER_MODULE))
        name = case.removeprefix("user:")
        if name in EFFECTS and name not in LIBRARY:
            return
        raise ValueError(f"--cases: {case!r}: no user effect {name!r}; allowed user:NAME for an effect that "
                         f"examples/{USER_MODULE.name} registers (it ships with a source checkout only)")
    unknown = [n for n in case.split("+") if n not in LIBRARY]
    if unknown:
        raise ValueError(f"--cases: {case!r}: unknown effect {unknown[0]!r}; allowed none, user:NAME, or library "
                         f"effects joined by '+': {', '.join(LIBRARY)}")


def study_task(job: tuple) -> dict:
    """One campaign as a task for any executor (chute_env.executor): its own work folder, the user effect module
    loaded in the worker that runs it."""
    case, seed, method, turbulence, drops, uncontrolled = job
    if case.startswith("user:") and USER_MODULE.is_file():
        load_effect_module(str(USER_MODULE))
    with tempfile.TemporaryDirectory() as tmp:
        scenario = load_scenario("sysid", {"turbulence": {"intensity_scale": turbulence}})
        return run_case(case, seed, Path(tmp), scenario, method, drops=drops, uncontrolled=uncontrolled)


def main(argv=None) -> int:
    from chute_env.cli_options import SEED, Parser, executor_options, float_in, int_at_least, make_cli_executor
    from chute_env.executor import progress_printer

    ap = Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int_at_least(1), default=4, help="campaigns per case")
    ap.add_argument("--first-seed", type=SEED, default=1000)
    ap.add_argument("--cases", default=",".join(["none", *DRAWS, "rigging_yaw_bias+breathing",
                                                 "user:sluggish_yaw"]))
    ap.add_argument("--method", choices=("output-error", "filter-error"), default="output-error")
    ap.add_argument("--turbulence", type=float_in(0.0, 5.0), default=0.3,
                    help="turbulence intensity as a fraction of the MIL-spec light level (the sysid scenario: 0.3)")
    ap.add_argument("--drops", type=int_at_least(2), default=6, help="drops per campaign (2-10)")
    ap.add_argument("--uncontrolled", type=int_at_least(0), default=2,
                    help="drops of each campaign flown with neutral risers (the others excited)")
    ap.add_argument("--out", required=True)
    executor_options(ap)
    args = ap.parse_args(argv)
    if not valid_design(args.drops, args.uncontrolled):
        ap.error(f"--drops {args.drops} with --uncontrolled {args.uncontrolled}: allowed 2-10 drops, more than "
                 f"--uncontrolled")
    cases = args.cases.split(",")
    try:
        for case in cases:
            check_case(case)
    except ValueError as exc:
        ap.error(str(exc))
    jobs = [(case, args.first_seed + k, args.method, args.turbulence, args.drops, args.uncontrolled)
            for case in cases for k in range(args.seeds)]

    with make_cli_executor(args) as executor:
        rows = executor.map(study_task, jobs, progress_printer("sysid study (campaigns)"))
    for row in rows:
        print(json.dumps({k: row[k] for k in ("case", "seed", "claimed", "named", "unexplained")}))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "study.json", json.dumps(rows, indent=2) + "\n")
    atomic_write(out / "study.md", summarize(rows))
    print(summarize(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
