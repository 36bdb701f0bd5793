"""The whole identification loop on a seeded synthetic campaign with an effect nobody declared.

1. Fly six drops (two uncontrolled, four with the open-loop excitation input) through a 3 m/s thermal centred on
   the target, with turbulence, sensor noise and a dropsonde that differs from the truth (``chute synth-drop``).
2. Run ``chute sysid`` on the logs: baseline (two-step identification), residuals, attribution, refit.
3. Print what it found and the error before and after; the report lands in ``--out``.

    python examples/sysid_loop.py --out sysid-example
"""

import argparse
import json
from pathlib import Path

from chute_env.effects import parse_effect
from chute_env.scenario import load_scenario
from chute_env.synth import write_campaign
from chute_env.sysid.pipeline import run_sysid
from chute_env.sysid.report import METRIC_NAMES, write_report


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="sysid-example")
    ap.add_argument("--seed", type=int, default=100, help="first drop seed (six consecutive seeds)")
    args = ap.parse_args()
    out = Path(args.out)
    hidden = parse_effect("vertical_air:w_peak_mps=3,radius_m=800,x_m=0,y_m=0")
    write_campaign(out / "logs", load_scenario("sysid"), [args.seed + k for k in range(6)], effects=(hidden,))
    truth = json.loads((out / "logs" / "drop_00" / "truth.json").read_text())["effects"]
    rep = write_report(run_sysid([out / "logs"]), out / "report", rrd=False)

    print(f"hidden (truth.json, not read by sysid): {truth}")
    for e in rep["effects"]:
        params = ", ".join(f"{k} = {p['value']:.4g} [{p['ci95'][0]:.4g}, {p['ci95'][1]:.4g}]"
                           for k, p in e["params"].items() if p["fitted"])
        print(f"found: {e['name']}: {params}")
    if not rep["effects"]:
        print("found: nothing")
    print(f"unexplained residual: {rep['unexplained']} {rep['remaining']}")
    print(f"{'held-out metric':24s} {'before':>9s} {'after':>9s}")
    for k in METRIC_NAMES:
        print(f"{k:24s} {rep['metrics']['before']['heldout'][k]:9.2f} {rep['metrics']['after']['heldout'][k]:9.2f}")
    print(f"report: {out / 'report' / 'report.md'}")


if __name__ == "__main__":
    main()
