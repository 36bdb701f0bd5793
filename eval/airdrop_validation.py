"""The airdrop model against Heinrich, Noreen & Saari (1973) Sec. IV.C and two textbook methods that do not share
its assumptions (``chute validate-airdrop``; a report, not a test: tests/test_airdrop.py asserts the bounds).

Sample results: the five runs the OCR describes, each figure with the model's value and the ratio.
Cross-checks:
- Knacke's filling time, t_f = n D0 / v_s with v_s the speed at line stretch and the canopy fill constant n about 8
  for solid flat circular canopies (NWC TP 6575, 1991, ch. 5, as quoted by the open opening-shock tools listed in
  ../shared/references.md; the manual itself was not at hand). Compared at each sample case, and in its
  infinite-mass limit (a load so heavy that the speed does not change), where the model, whose inflow follows the
  airspeed as Heinrich's Eq. 40 does, fills in about a quarter of Knacke's distance (docs/airdrop.md).
- Pflanz's opening load, F = C_x X_1 q_s (C_D S)_0 (Knacke ch. 5): X_1 is the force-reduction factor of a drag area
  growing as (t / t_f)^j at constant altitude without gravity, j = 1 for the linear growth of Eq. 35, from the
  ballistic parameter A = 2 m / (rho (C_D S)_0 v_s t_f); C_x is the infinite-mass opening-load factor (about 1.7
  for a flat circular canopy). Pflanz's X_1 has no added mass: the model, with its air masses and their rate,
  should sit between X_1 and C_x X_1.
"""

from __future__ import annotations

import math

import numpy as np

from chute_env.airdrop import pointmass as pm
from chute_env.airdrop.catalogue import FT, LB, LBF, rigging
from chute_env.airdrop.drop import AirdropSpec, Weather, fly_airdrop
from chute_env.airdrop.opening import INFLATION_STEPS, INFLOW_RATIO, INFLOW_SLOPE, Air, Reefing
from chute_env.atmosphere import air_density
from chute_env.wind import WindProfile

FPS = FT  # ft/s in m/s
TOLERANCE = 0.15
KNACKE_N = {"flat_circular": 8.0}
PFLANZ_CX = 1.7
# The reefing lines of the three-stage G-11A run are not in the OCR: these ratios are inferred from that run's
# stage filling times (least squares); its stage peak forces and snatch are then the check.
G11A_REEFING = Reefing((0.159, 0.290, 0.400), (2.0, 4.0, 6.0))

CASES = (
    {"name": "T-10, 250 lb, static line, 6,000 ft, 220 ft/s",
     "spec": dict(canopy="t10", deployment="static-line", load_mass_kg=250 * LB, altitude_agl_m=6000 * FT,
                  airspeed_kt=220 * FPS / 0.514444),
     "ref": {"peak_opening_force_lb": 1868.0, "filling_time_s": [1.65], "time_to_full_open_s": 3.2}},
    {"name": "G-12D, 2,200 lb, static-line pilot chute, 6,000 ft, 220 ft/s",
     "spec": dict(canopy="g12d", deployment="pilot-chute", load_mass_kg=2200 * LB, altitude_agl_m=6000 * FT,
                  airspeed_kt=220 * FPS / 0.514444),
     "ref": {"snatch_force_lb": 8293.0, "snatch_velocity_fps": 197.0, "peak_opening_force_lb": 11847.0,
             "filling_time_s": [1.65], "oscillation_period_s": 8.0}},
    {"name": "G-11A, 3,500 lb, extraction, unreefed, 2,000 ft, 220 ft/s",
     "spec": dict(canopy="g11a", deployment="extraction", load_mass_kg=3500 * LB, altitude_agl_m=2000 * FT,
                  airspeed_kt=220 * FPS / 0.514444),
     "ref": {"snatch_force_lb": 2357.0, "snatch_velocity_fps": 160.0, "peak_opening_force_lb": 9331.0,
             "filling_time_s": [5.41]}},
    {"name": "G-11A, 3,500 lb, extraction, 3 reefed stages (cutters 2/4/6 s), 2,000 ft, 169 ft/s",
     "spec": dict(canopy="g11a", deployment="extraction", load_mass_kg=3500 * LB, altitude_agl_m=2000 * FT,
                  airspeed_kt=169 * FPS / 0.514444, reefing=G11A_REEFING),
     "ref": {"snatch_force_lb": 2078.0, "snatch_velocity_fps": 130.0, "filling_time_s": [1.68, 0.96, 0.72, 4.01],
             "stage_peak_force_lb": [3062.0, 5667.0, 6032.0, 5828.0]}},
    {"name": "G-11A, 3,500 lb, reefed-main extraction (20 ft line cut at 4 s), 2,000 ft, 220 ft/s",
     "spec": dict(canopy="g11a", deployment="reefed-main", load_mass_kg=3500 * LB, altitude_agl_m=2000 * FT,
                  airspeed_kt=220 * FPS / 0.514444),
     "ref": {"peak_opening_force_lb": 8348.0, "filling_time_s": [5.12]}},
)
# What each figure depends on most among the rebuilt equations (docs/airdrop.md says how each was rebuilt).
DRIVERS = {
    "snatch_force_lb": "Eqs. 21-27 (energy method; the line-stow restraint)",
    "snatch_velocity_fps": "Eqs. 8-20 (separation and payout)",
    "filling_time_s": "Eqs. 36-37 (inflow ratio and slope, porosity outflow)",
    "peak_opening_force_lb": "Eqs. 30-34 with 42-47 (air masses and their rate)",
    "stage_peak_force_lb": "Eqs. 30-34 with 42-47; the inferred reefing ratios",
    "time_to_full_open_s": "Eqs. 4-7 and 12 (static line), then 36-37",
    "oscillation_period_s": "the 6-DoF G-12 model of Dobrokhodov et al. (not Heinrich's descent)",
}


# Figures the lost constants were chosen on (docs/airdrop.md): each filling-time constant on one figure, the
# reefing ratios and the inflow slope on the reefed stage times, the line-stow restraint on the three snatch forces
# together. Every other figure is a check.
FITTED = {(0, "filling_time_s"): "chosen on (extended-skirt inflow ratio)",
          (2, "filling_time_s"): "chosen on (flat-circular inflow ratio)",
          (3, "filling_time_s"): "chosen on (reefing ratios, inflow slope)",
          (1, "snatch_force_lb"): "one constant on three", (2, "snatch_force_lb"): "one constant on three",
          (3, "snatch_force_lb"): "one constant on three"}


def oscillation_period(descent: dict) -> float | None:
    """Mean period (s) between successive maxima of the descent's pitch; None without two maxima."""
    if "pitch" not in descent:
        return None
    from scipy.signal import find_peaks

    k, _ = find_peaks(np.asarray(descent["pitch"]), prominence=math.radians(0.05))
    return float(np.mean(np.diff(descent["t"][k]))) if len(k) >= 2 else None


def _measured(res) -> dict:
    s = res.summary
    out = {"peak_opening_force_lb": s["peak_opening_force_n"] / LBF,
           "filling_time_s": [st["filling_time_s"] for st in s["stages"]],
           "stage_peak_force_lb": [st["peak_force_n"] / LBF for st in s["stages"]],
           "time_to_full_open_s": s["time_to_full_open_s"]}
    if s["snatch_force_n"] is not None:
        out["snatch_force_lb"] = s["snatch_force_n"] / LBF
        out["snatch_velocity_fps"] = s["snatch_velocity_mps"] / FPS
    period = oscillation_period(res.descent)
    if period is not None:
        out["oscillation_period_s"] = period
    return out


def sample_results() -> list[dict]:
    """Each Sec. IV.C run flown as the report did (standard atmosphere, still air): rows of figure, report value,
    model value, ratio, within the tolerance, and the rebuilt equation that drives it."""
    rows = []
    for n_case, case in enumerate(CASES):
        res = fly_airdrop(AirdropSpec(**case["spec"]), Weather())
        got = _measured(res)
        for key, ref in case["ref"].items():
            refs = ref if isinstance(ref, list) else [ref]
            vals = got.get(key)
            vals = vals if isinstance(vals, list) else [vals]
            for k, r in enumerate(refs):
                v = vals[k] if k < len(vals) else None
                label = key if len(refs) == 1 else f"{key}[{k + 1}]"
                ratio = None if v is None else v / r
                rows.append({"case": case["name"], "figure": label, "report": r, "model": v, "ratio": ratio,
                             "within": ratio is not None and abs(ratio - 1.0) <= TOLERANCE,
                             "role": FITTED.get((n_case, key), "check"), "driven_by": DRIVERS[key]})
    return rows


def knacke_fill_constant(canopy: str, speed_mps: float = 60.0, altitude_m: float = 1000.0) -> float:
    """The model's n = t_f v / D0 at infinite mass: a load so heavy that the speed stays v through inflation,
    flown level."""
    rig = rigging(canopy, next(iter(_deployments(canopy))))
    air = Air.of(WindProfile.uniform(0.0, 0.0), z_lo=0.0, z_hi=altitude_m + 500.0)
    heavy = 1e9
    t_f = pm.inflate(0.0, np.array([0.0, 0.0, altitude_m]), np.array([speed_mps, 0.0, 0.0]), 0.0, 1.0, heavy, heavy,
                     rig.cds_load_m2, rig.cds_full_m2, rig.volume_m3, rig.d0_m, rig.dp_max_m, rig.suspension_m,
                     rig.porosity_mps, INFLOW_RATIO[rig.shape], INFLOW_SLOPE, *air.args, INFLATION_STEPS)[0]
    return t_f * speed_mps / rig.d0_m


def _unreefed_runs():
    """(case, result) of the sample cases that inflate in one stage from zero."""
    for case in CASES:
        spec = AirdropSpec(**case["spec"])
        if spec.reefing is None and spec.deployment != "reefed-main":
            yield case, fly_airdrop(spec, Weather(), record=False)


def knacke_check() -> list[dict]:
    """Knacke's t_f = 8 D0 / v_s against the model's and the report's filling time, for the unreefed flat circular
    and extended-skirt sample cases (v_s: the snatch speed, or the speed at static-line stretch)."""
    rows = []
    for case, res in _unreefed_runs():
        v_s = res.opening.snatch_velocity_mps
        if math.isnan(v_s):
            v_s = float(np.linalg.norm(res.opening.phases[-1].trace[0, 4:7]))
        knacke = KNACKE_N["flat_circular"] * res.rig.d0_m / v_s
        model = res.opening.stages[0].filling_time_s
        rows.append({"case": case["name"], "v_s_mps": v_s, "knacke_s": knacke, "model_s": model,
                     "report_s": case["ref"]["filling_time_s"][0], "model_over_knacke": model / knacke})
    return rows


def _deployments(canopy: str):
    from chute_env.airdrop.catalogue import load_catalogue

    return load_catalogue().canopies[canopy].deployments


def pflanz_x1(ballistic: float, j: float = 1.0) -> float:
    """Pflanz's force-reduction factor X_1 = max over tau of tau^j / (1 + tau^(j+1) / ((j+1) A))^2 (drag area
    growing as tau^j, tau = t / t_f; from m dv/dt = -q (C_D S)_0 tau^j, no gravity)."""
    tau = np.linspace(0.0, 1.0, 20001)
    return float(np.max(tau**j / (1.0 + tau ** (j + 1) / ((j + 1) * ballistic)) ** 2))


def pflanz_check() -> list[dict]:
    """For every unreefed sample case: the model's peak over q_s (C_D S)_0 against X_1 and C_x X_1, with q_s and v_s
    at the start of inflation and the model's own t_f."""
    rows = []
    for case, res in _unreefed_runs():
        st = res.opening.stages[0]
        infl = res.opening.phases[-1].trace
        v_s = float(np.linalg.norm(infl[0, 4:7]))
        rho = air_density(float(infl[0, 3]), 0.0, 0)
        q = 0.5 * rho * v_s**2
        m = res.rig.m_load_kg + res.rig.m_lines_kg + res.rig.m_canopy_kg
        a = 2.0 * m / (rho * res.rig.cds_full_m2 * v_s * st.filling_time_s)
        x1 = pflanz_x1(a)
        k_model = st.peak_force_n / (q * res.rig.cds_full_m2)
        rows.append({"case": case["name"], "ballistic_parameter": a, "x1": x1, "pflanz_cx_x1": PFLANZ_CX * x1,
                     "model_force_over_q_cds": k_model, "model_over_x1": k_model / x1,
                     "between": 0.85 * x1 <= k_model <= 1.15 * PFLANZ_CX * x1})
    return rows


def validate_airdrop() -> dict:
    """The whole report (JSON-ready)."""
    n = {shape: knacke_fill_constant(c) for shape, c in (("flat_circular", "g12d"), ("extended_skirt", "t10"))}
    return {
        "tolerance": TOLERANCE,
        "sample_results": sample_results(),
        "knacke": knacke_check(),
        "knacke_fill_constant_infinite_mass": {"model": n, "knacke": KNACKE_N},
        "pflanz": pflanz_check(),
        "unfolded_drag_fraction": 0.015,
    }


def report_markdown(rep: dict) -> str:
    lines = ["| case | figure | report | model | ratio | within 15 % | role | driven by |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rep["sample_results"]:
        model = "-" if r["model"] is None else f"{r['model']:,.2f}"
        ratio = "-" if r["ratio"] is None else f"{r['ratio']:.3f}"
        lines.append(f"| {r['case']} | {r['figure']} | {r['report']:,.2f} | {model} | {ratio} | "
                     f"{'yes' if r['within'] else 'NO'} | {r['role']} | {r['driven_by']} |")
    lines += ["", "| case | v_s (m/s) | Knacke 8 D0/v_s (s) | model t_f (s) | report t_ff (s) | model / Knacke |",
              "|---|---|---|---|---|---|"]
    for r in rep["knacke"]:
        lines.append(f"| {r['case']} | {r['v_s_mps']:.1f} | {r['knacke_s']:.2f} | {r['model_s']:.2f} | "
                     f"{r['report_s']:.2f} | {r['model_over_knacke']:.3f} |")
    k = rep["knacke_fill_constant_infinite_mass"]
    lines += ["", f"Knacke fill constant at infinite mass: model n = {k['model']['flat_circular']:.2f} (flat circular, "
              f"G-12D), {k['model']['extended_skirt']:.2f} (extended skirt, T-10); Knacke n = 8 (solid flat circular).",
              "", "| case | A | X_1 | C_x X_1 | model F / (q_s (C_D S)_0) | between |", "|---|---|---|---|---|---|"]
    for r in rep["pflanz"]:
        lines.append(f"| {r['case']} | {r['ballistic_parameter']:.3f} | {r['x1']:.3f} | {r['pflanz_cx_x1']:.3f} | "
                     f"{r['model_force_over_q_cds']:.3f} | {'yes' if r['between'] else 'NO'} |")
    return "\n".join(lines) + "\n"


CARP_ALTITUDES_M = (300.0, 1000.0, 3000.0)
CARP_AIRSPEEDS_KT = (110.0, 130.0, 150.0)
CARP_WINDS = ((0.0, 0.0), (5.0, 45.0), (10.0, 200.0), (15.0, 300.0))  # (speed at 1,500 m AGL m/s, from deg)


def carp_grid(altitudes=CARP_ALTITUDES_M, airspeeds=CARP_AIRSPEEDS_KT, winds=CARP_WINDS, *, canopy: str = "g12d",
              deployment: str = "pilot-chute", heading_deg: float = 75.0) -> list[dict]:
    """The CARP over a grid: for each altitude, airspeed and wind (a power-law profile with 40 deg of veer, its
    speed at 1,500 m AGL and its ground direction given), the uncontrolled drop released at the computed CARP in
    the true wind (no forecast error, no turbulence), and released at the full-open-only CARP; their misses (m)."""
    import dataclasses

    from chute_env.airdrop.carp import solve_carp

    rows = []
    target = np.array([0.0, 0.0])
    for alt in altitudes:
        for kt in airspeeds:
            for speed, direction in winds:
                wind = WindProfile.power_law(z_ground_msl=150.0, speed_ref_mps=speed, ref_height_agl_m=1500.0,
                                             shear_exponent=0.25, direction_ground_deg=direction, veer_deg=40.0)
                weather = Weather(wind=wind, z_ground_msl=150.0)
                spec = AirdropSpec(canopy=canopy, deployment=deployment, altitude_agl_m=alt, airspeed_kt=kt,
                                   heading_deg=heading_deg)
                sol = solve_carp(spec, weather, target)
                miss = {}
                for name, xy in (("carp", sol.release_xy_m), ("full_open_only", sol.full_open_only_release_xy_m)):
                    res = fly_airdrop(dataclasses.replace(spec, release_xy_m=(float(xy[0]), float(xy[1]))), weather,
                                      target_xy=target, record=False)
                    miss[name] = res.summary["miss_distance_m"]
                rows.append({"altitude_agl_m": alt, "airspeed_kt": kt, "wind_mps": speed, "wind_from_deg": direction,
                             "miss_at_carp_m": miss["carp"], "miss_at_full_open_only_carp_m": miss["full_open_only"],
                             "forward_throw_m": sol.summary["forward_throw_m"]["total"],
                             "forward_throw_air_m": float(np.hypot(*sol.summary["forward_throw_air_m"].values())),
                             "flights": sol.flights})
    return rows
