"""The ``chute`` command line: demo, model, simulate, replay, validate, validate-airdrop, airdrop, carp, eval,
sweep, train, synth-drop, import-log, forecast, effects, sysid, bench.

Every subcommand that prints JSON keeps its keys stable (a public contract); new keys are added, never renamed.

Errors: bad input (an option, a file, a field) exits 2 with one line naming it; a failure of the system (a
disk full, a folder not writable) exits 1 with one line naming the path; Ctrl-C exits 130 and SIGTERM 143. No
traceback unless ``--debug``. Output folders appear whole or not at all (:func:`chute_env.fileio.replace_folder`).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from pathlib import Path

from chute_env.cli_options import (
    SEED,
    Parser,
    controller_options,
    executor_options,
    float_in,
    int_at_least,
    make_cli_executor,
    trust_options,
)
from chute_env.fileio import Terminated


def _cmd_model(args) -> int:
    from chute_env.apparent_mass import apparent_mass_terms
    from chute_env.mass_properties import compute_mass_properties
    from chute_env.params import SystemParams, load_system

    params = load_system(Path(args.system)) if args.system else SystemParams.default()
    if args.payload_mass is not None:
        params = params.with_payload(mass_kg=args.payload_mass)
    out = compute_mass_properties(params).as_dict()
    out["apparent"] = apparent_mass_terms(params.geometry, params.apparent, rho=args.rho)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"G-12/A-22 system: m = {out['mass_kg']:.1f} kg, z_G = {out['z_G_m']:.2f} m below the skirt plane")
    print(f"I_xx = I_yy = {out['I_xx']:,.1f} kg m^2, I_zz = {out['I_zz']:,.1f} kg m^2")
    print(f"{'component':<18}{'m (kg)':>9}{'z_i (m)':>10}{'I~aa':>11}{'I_xx^i':>13}{'I_zz^i':>10}")
    for c in out["components"]:
        print(f"{c['name']:<18}{c['mass_kg']:>9.1f}{c['z_m']:>10.2f}{c['i_aa_centroid']:>11.2f}"
              f"{c['i_xx_o']:>13.2f}{c['i_zz_o']:>10.2f}")
    a = out["apparent"]
    print(f"apparent masses at rho = {args.rho} kg/m^3: m_a = {a['m_a']:.1f} kg, alpha11 = {a['alpha11']:.1f} kg, "
          f"alpha33 = {a['alpha33']:.1f} kg, alpha44 = {a['alpha44']:.1f} kg m^2, alpha15 = {a['alpha15']:.1f} kg m, "
          f"alpha66 = {a['alpha66']:.1f} kg m^2")
    return 0


def _controller(name: str, args) -> object:
    """The controller of ``--controller`` with its ``--controller-arg`` values and the caller's trust decision."""
    from chute_env.agents import make_controller
    from chute_env.agents.base import check_controller_kwargs, trusted_kwargs
    from chute_env.params import parse_overrides

    check_controller_kwargs(name, {}, source="--controller")
    kwargs = parse_overrides(getattr(args, "controller_arg", []) or [])
    check_controller_kwargs(name, kwargs, source="--controller-arg")
    return make_controller(name, **trusted_kwargs(name, kwargs, trust=getattr(args, "trust", False),
                                                   pinned_sha256=getattr(args, "trust_sha256", []) or []))


def _simulate(scenario_name: str, controller: str, seed: int, out: Path, rrd: Path | None, args):
    from chute_env.droplog import DROP_LOG_FOLDER
    from chute_env.fileio import check_output_folder, replace_folder
    from chute_env.rollout import run_scenario, write_simulated_log
    from chute_env.scenario import load_scenario

    scenario = load_scenario(scenario_name)
    check_output_folder(out, **DROP_LOG_FOLDER)
    ctrl = _controller(controller, args)
    sim = run_scenario(scenario, ctrl, [seed], record=True)
    with replace_folder(out, **DROP_LOG_FOLDER) as tmp:
        summary = write_simulated_log(tmp, sim, 0, scenario, controller=controller, seed=seed)
        if rrd is not None:
            from chute_env.droplog import read_drop_log
            from chute_env.rerun_log import RrdFile, log_drop_log

            inside = rrd.resolve().parent == out.resolve()
            with RrdFile(tmp / rrd.name if inside else rrd) as f:  # a recording inside --out goes with the folder
                log_drop_log(f.rec, read_drop_log(tmp))
    return scenario, summary


def _simulate_cluster(args) -> int:
    import numpy as np

    from chute_env import __version__
    from chute_env.atmosphere import ATMOSPHERE_MODELS, air_density
    from chute_env.cluster import cluster_spec, drop_log_columns, fly_scenario
    from chute_env.droplog import DROP_LOG_FOLDER, drop_log_texts, write_drop_log_files
    from chute_env.fileio import check_output_folder, replace_folder
    from chute_env.scenario import load_scenario

    if args.controller != "none":
        raise ValueError(f"--controller {args.controller!r} with --system {args.system!r}: a cluster has no steerable "
                         "risers; use --controller none")
    scenario = load_scenario(args.scenario)
    rel_msl = scenario.drop_zone.elevation_m + scenario.release.altitude_agl_m
    rho = air_density(rel_msl, scenario.atmosphere.temperature_offset_k, ATMOSPHERE_MODELS[scenario.atmosphere.model])
    spec = cluster_spec(args.system, system=scenario.system, rho=rho)
    out = Path(args.out)
    check_output_folder(out, **DROP_LOG_FOLDER)
    drop, summary, wind = fly_scenario(spec, scenario, name=args.system)
    dz = scenario.drop_zone
    z = np.arange(dz.elevation_m, dz.elevation_m + scenario.release.altitude_agl_m + 100.0, 50.0)
    w = wind(z)
    meta = {"kind": "simulated", "chute_env_version": __version__, "scenario": scenario.name, "controller": "none",
            "seed": args.seed, "drop_zone_elevation_m": dz.elevation_m, "target_m": list(dz.target_m),
            "frame": "ENU: x east, y north from the target (m); z above MSL (m); positions of the payload",
            "atmosphere": scenario.atmosphere.model_dump(), "turbulence": "none",
            "log_rate_hz": scenario.sim.log_rate_hz,
            "cluster": {"system": args.system, **spec.model_dump()}, "summary": summary}
    texts = drop_log_texts(drop_log_columns(drop, wind, target_xy=dz.target_m, rate_hz=scenario.sim.log_rate_hz),
                           {"z": z, "wx": w[:, 0], "wy": w[:, 1]}, meta)
    with replace_folder(out, **DROP_LOG_FOLDER) as tmp:
        write_drop_log_files(tmp, texts)
        if args.rrd:
            from chute_env.droplog import read_drop_log
            from chute_env.rerun_log import RrdFile, log_drop_log

            inside = Path(args.rrd).resolve().parent == out.resolve()
            with RrdFile(tmp / Path(args.rrd).name if inside else Path(args.rrd)) as f:
                log_drop_log(f.rec, read_drop_log(tmp))
    summary.update({"scenario": scenario.name, "controller": "none", "seed": args.seed, "out": args.out,
                    "rrd": args.rrd})
    print(json.dumps(summary, indent=2))
    return 0


def _cmd_simulate(args) -> int:
    if args.system:
        return _simulate_cluster(args)
    scenario, summary = _simulate(args.scenario, args.controller, args.seed, Path(args.out),
                                  Path(args.rrd) if args.rrd else None, args)
    summary.update({"scenario": scenario.name, "controller": args.controller, "seed": args.seed, "out": args.out,
                    "rrd": args.rrd})
    print(json.dumps(summary, indent=2))
    return 0


def _cmd_demo(args) -> int:
    print(f"chute demo: one drop of the default G-12/A-22 system, scenario 'default', controller 'heuristic', "
          f"seed {args.seed}")
    rrd = Path(args.out) / "drop.rrd"
    scenario, s = _simulate("default", "heuristic", args.seed, Path(args.out), rrd, args)
    vx, vy, vz = s["touchdown_velocity_mps"]
    print(f"  release {scenario.release.altitude_agl_m:.0f} m above a drop zone at "
          f"{scenario.drop_zone.elevation_m:.0f} m MSL, wind {scenario.wind.speed_ref_mps:.0f} m/s aloft, "
          f"{scenario.turbulence.severity} turbulence")
    print(f"  miss distance      {s['miss_distance_m']:8.1f} m")
    print(f"  flight time        {s['flight_time_s']:8.1f} s")
    print(f"  touchdown velocity {vx:+6.2f} E {vy:+6.2f} N {vz:+6.2f} U m/s")
    print(f"  riser actuations   {s['actuations']:8d}")
    print(f"  drop log written to {args.out}/ (trajectory.csv, wind.csv, meta.json); Rerun recording {rrd}")
    print(f"  replay it: chute replay {rrd}")
    return 0


def _cmd_bench(args) -> int:
    from chute_env.eval.bench import run_bench

    res = run_bench(batch_size=args.batch, batch_seconds=args.seconds, repeats=args.repeats,
                    progress=lambda msg: print(f"chute bench: {msg}", file=sys.stderr, flush=True))
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        print(f"single default drop: {res['single_drop_wall_s'] * 1e3:.1f} ms wall for "
              f"{res['single_drop_flight_s']:.0f} s of flight ({res['realtime_factor']:.0f}x real time)")
        print(f"batched: {res['batched_physics_steps_per_s'] / 1e6:.2f} M physics steps/s for "
              f"{res['batch_size']} drops on {res['threads']} threads "
              f"({res['batched_swing_physics_steps_per_s'] / 1e6:.2f} M with the container swinging)")
        print(f"whole airdrop, ramp to touchdown from 1,500 m: G-12D {res['airdrop_g12d_pilot_chute_wall_s'] * 1e3:.1f}"
              f" ms (6-DoF descent), G-11A {res['airdrop_g11a_extraction_wall_s'] * 1e3:.1f} ms (point mass); "
              f"the opening alone {res['airdrop_opening_wall_s'] * 1e3:.1f} ms")
        print(f"cluster drops from 1,500 m: g12x2 {res['cluster_g12x2_wall_s'] * 1e3:.1f} ms, g12x3 "
              f"{res['cluster_g12x3_wall_s'] * 1e3:.1f} ms, orion2 {res['cluster_orion2_wall_s'] * 1e3:.1f} ms; "
              f"g12x2 batched (64 at once) {res['cluster_g12x2_batched_drops_per_s']:.0f} drops/s")
    return 0


def _cmd_validate(args) -> int:
    from chute_env.eval.model_validation import validation_report

    r = validation_report(args.drops)
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    mp, d, psd = r["mass_properties"], r["descent"], r["attitude_psd_peak"]
    print(f"z_G {mp['z_G_m']:.2f} m (paper 20.19); I_xx {mp['I_xx']:,.0f} (453,156); I_zz {mp['I_zz']:,.1f} (1,677.3)")
    print(f"descent rate at sea level {d['sea_level_mps']:.2f} m/s (8.0-9.0); ratio 2,600 m / sea level "
          f"{d['ratio']:.4f} (rho^-1/2: {d['ratio_rho_pred']:.4f})")
    print(f"roll / pitch PSD peak {psd['roll_hz']:.3f} / {psd['pitch_hz']:.3f} Hz (paper 0.109 / 0.112)")
    trim = r["attitude_psd_peak_trim_start_path_turbulence"]
    print(f"  released in trim, 'path' turbulence only: {trim['roll_hz']:.3f} / {trim['pitch_hz']:.3f} Hz")
    air = r["attitude_psd_peak_aircraft_turbulence"]
    print(f"  with the 'aircraft' turbulence model instead: {air['roll_hz']:.3f} / {air['pitch_hz']:.3f} Hz")
    yaw = ", ".join(f"{f:.3f}" for f in r["yaw_psd_local_peaks_hz"])
    print(f"  heading spectrum, strongest local maxima 0.05-1 Hz: {yaw} Hz (paper 0.12, 0.22, 0.406)")
    for level, rms in r["attitude_rms_trim_start"].items():
        print(f"  {level} turbulence, released in trim: RMS roll / pitch {rms['roll_deg']:.2f} / "
              f"{rms['pitch_deg']:.2f} deg, descent rate {rms['descent_rate_mps']:.2f} m/s (median of drops)")
    print(f"yaw over a riser transition next to a vented riser {r['yaw_in_transition_deg']:.1f} deg in the "
          f"transition window (paper 15-20), {r['yaw_whole_transition_event_deg']:.1f} deg over the whole event")
    cyc = ", ".join(f"{y:+.1f}" for y in r["yaw_per_transition_of_vent_refill_cycles_deg"])
    print(f"yaw of each transition of vent/refill cycles (riser 1 vented): {cyc} deg")
    print(f"drive ratio one riser {r['drive_one_riser']['ratio']:.3f}, two risers {r['drive_two_risers']['ratio']:.3f}")
    return 0


def _cmd_validate_airdrop(args) -> int:
    from chute_env.eval.airdrop_validation import report_markdown, validate_airdrop

    rep = validate_airdrop()
    print(json.dumps(rep, indent=2) if args.json else report_markdown(rep), end="" if not args.json else "\n")
    return 0


def _cmd_eval(args) -> int:
    from chute_env.eval.benchmark import RESULT_FOLDER, load_suite, run_suite, with_drops
    from chute_env.fileio import check_output_folder  # before a Ray instance is started for nothing

    suite = load_suite(args.suite)
    if args.drops is not None:
        suite = with_drops(suite, args.drops)
    if args.rrd and Path(args.rrd).resolve().parent == Path(args.out).resolve():
        raise ValueError(f"--rrd {args.rrd}: give a path outside --out {args.out} (that folder is replaced whole)")
    check_output_folder(args.out, **RESULT_FOLDER)
    with make_cli_executor(args) as executor:
        result = run_suite(suite, Path(args.out), quiet=args.quiet, rrd=Path(args.rrd) if args.rrd else None,
                           trust=args.trust, pinned_sha256=args.trust_sha256, executor=executor, chunk=args.chunk)
    print((Path(args.out) / "results.md").read_text())
    print(f"wrote {args.out}/results.json, results.csv, results.md, landing.png "
          f"({len(result['results'])} rows)")
    return 0


def _cmd_sweep(args) -> int:
    from chute_env.eval.benchmark import ControllerEntry
    from chute_env.eval.sweep import SWEEP_FOLDER, parse_param, run_sweep
    from chute_env.executor import progress_printer
    from chute_env.fileio import check_output_folder
    from chute_env.params import parse_overrides

    entry = ControllerEntry(name=args.controller, kwargs=parse_overrides(args.controller_arg))
    params = [parse_param(p) for p in args.param]
    check_output_folder(args.out, **SWEEP_FOLDER)

    progress = progress_printer("chute sweep", quiet=args.quiet)
    with make_cli_executor(args) as executor:
        result = run_sweep(args.scenario, entry, params, drops=args.drops, seed=args.seed, out=Path(args.out),
                           batch_size=args.batch_size, chunk=args.chunk, executor=executor, trust=args.trust,
                           pinned_sha256=args.trust_sha256, progress=progress)
    print((Path(args.out) / "sweep.md").read_text())
    print(f"wrote {args.out}/sweep.json, sweep.csv, sweep.md, sweep.png ({len(result['cells'])} cells)")
    return 0


def _cmd_replay(args) -> int:
    from chute_env.droplog import read_drop_log
    from chute_env.rerun_log import PALETTE, RrdFile, log_drop_log, open_in_viewer

    if any(not p.strip() for p in args.paths):
        raise ValueError("replay: an empty path was given")
    paths = [Path(p) for p in args.paths]
    for p in paths:
        if not p.exists():
            raise ValueError(f"{p}: no such file or drop-log folder")
    if len(paths) == 1 and paths[0].suffix == ".rrd":
        print(open_in_viewer(paths[0], written=False) if not args.no_viewer else f"{paths[0]}")
        return 0
    if any(p.suffix == ".rrd" for p in paths):
        raise ValueError("replay: give one .rrd, or one or more drop-log folders to convert and overlay")
    logs = [read_drop_log(p) for p in paths]
    labels = [p.name or f"drop_{k}" for k, p in enumerate(paths)]
    prefixes = [f"drops/{lab}" for lab in labels]
    out = Path(args.out) if args.out else paths[0] / "replay.rrd"
    if out.is_dir():
        raise ValueError(f"--out {out}: is a folder; give the .rrd file to write")
    with RrdFile(out, prefixes=prefixes) as f:
        for k, (log, prefix) in enumerate(zip(logs, prefixes, strict=True)):
            log_drop_log(f.rec, log, prefix=prefix, color=PALETTE[k % len(PALETTE)])
    print(f"converted {len(logs)} drop log(s) to {out}")
    print(open_in_viewer(out) if not args.no_viewer else f"{out}")
    return 0


def _cmd_train(args) -> int:
    from chute_env.train.config import expand_runs, load_train_config
    from chute_env.train.runner import train

    if args.ship:
        from chute_env.agents.sb3_policy import SHIPPED_POLICY_DIR
        from chute_env.train.ship import ship_policy

        def warn(msg):
            print(f"chute train --ship: warning: {msg}", file=sys.stderr)

        dest = ship_policy(Path(args.ship), Path(args.dest) if args.dest else SHIPPED_POLICY_DIR, warn=warn)
        print(f"shipped {args.ship} to {dest}")
        return 0
    if args.resume:
        run_dir = train(resume=Path(args.resume), progress_bar=not args.no_progress, trust=args.trust)
    else:
        if not args.config:
            raise ValueError("train: give --config FILE (or --resume RUN_DIR)")
        cfg = load_train_config(args.config, args.overrides)
        runs = expand_runs(cfg)
        if len(runs) > 1 or args.ray or args.processes:
            return _train_fan_out(runs, args)
        run_dir = train(cfg, runs_root=Path(args.runs), progress_bar=not args.no_progress)
    print(f"run folder: {run_dir}")
    return 0


def _train_fan_out(runs, args) -> int:
    """Independent runs on the executor; a table of each run's folder and last held-out CEP50."""
    from chute_env.executor import progress_printer
    from chute_env.train.runner import check_config, train_task

    for cfg in runs:
        check_config(cfg)
    jobs = [(cfg.model_dump(), str(args.runs)) for cfg in runs]

    with make_cli_executor(args) as executor:
        results = executor.map(train_task, jobs, progress_printer("chute train (runs)"))
    for r in results:
        last = r["eval"][-1] if r["eval"] else {}
        print(f"{r['name']}: {r['run_dir']}  CEP50 {last.get('cep50_m', float('nan')):.1f} m at "
              f"{last.get('timesteps', '?')} steps")
    return 0


def _cmd_synth_drop(args) -> int:
    from chute_env.droplog import DROP_LOG_FOLDER
    from chute_env.effects import load_effect_module, parse_effect
    from chute_env.fileio import check_output_folder
    from chute_env.scenario import load_scenario
    from chute_env.synth import write_synthetic_drop

    for module in args.effect_module:
        load_effect_module(module)
    effects = tuple(parse_effect(spec) for spec in args.effect)
    scenario = load_scenario(args.scenario)
    check_output_folder(args.out, **DROP_LOG_FOLDER)
    summary = write_synthetic_drop(Path(args.out), scenario, _controller(args.controller, args), args.controller,
                                   args.seed, effects=effects)
    print(json.dumps(summary | {"out": args.out, "scenario": scenario.name, "controller": args.controller,
                                "seed": args.seed}, indent=2))
    return 0


def _lat_lon(text: str, option: str = "--target") -> tuple[float, float]:
    try:
        lat, lon = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"{option} {text!r}: expected LAT,LON in degrees (e.g. 35.1234,-117.5678)") from None
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 360.0):
        raise ValueError(f"{option} {text!r}: latitude in [-90, 90], longitude in [-180, 360] degrees")
    return lat, lon


def _cmd_import_log(args) -> int:
    from chute_env.droplog import DROP_LOG_FOLDER
    from chute_env.fileio import check_output_folder
    from chute_env.importers import import_log
    from chute_env.importers.maps import load_import_map

    target = _lat_lon(args.target) if args.target else None
    import_map = load_import_map(Path(args.map)) if args.map else None
    check_output_folder(args.out, **DROP_LOG_FOLDER)
    meta = import_log(Path(args.file), args.format, Path(args.out), target_latlon=target,
                      drop_zone_elevation_m=args.drop_zone_elevation, release_time_s=args.release_time,
                      sonde_path=Path(args.sonde) if args.sonde else None, import_map=import_map,
                      allow_truncated=args.allow_truncated)
    imp = meta["import"]
    print(json.dumps({"out": args.out, "format": imp["format"], "release_log_time_s": imp["release_log_time_s"],
                      "touchdown_log_time_s": imp["touchdown_log_time_s"], "release_rule": imp["release_rule"],
                      "drop_zone_elevation_m": meta["drop_zone_elevation_m"], "origin": imp["origin"],
                      "assumptions": imp["assumptions"]}, indent=2))
    return 0


def _unix_time(text: str) -> float:
    from datetime import datetime, timezone

    try:
        return float(text)
    except ValueError:
        pass
    try:
        t = datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        raise ValueError(f"--time {text!r}: expected an ISO-8601 time (2026-12-16T12:00Z) or Unix seconds") from None
    return (t if t.tzinfo else t.replace(tzinfo=timezone.utc)).timestamp()


def _cmd_forecast(args) -> int:
    import yaml

    from chute_env.fileio import atomic_write
    from chute_env.importers.forecast import forecast_error, forecast_scenario, read_forecast
    from chute_env.importers.sondes import read_sonde
    from chute_env.scenario import Scenario, load_scenario

    lat, lon = _lat_lon(args.at, "--at")
    out = Path(args.out)
    if out.suffix not in (".yaml", ".yml"):
        raise ValueError(f"--out {args.out}: the scenario file must end in .yaml")
    fc = read_forecast(Path(args.file), lat, lon, None if args.time is None else _unix_time(args.time))
    error = None
    if args.sonde:
        sonde, _ = read_sonde(Path(args.sonde))
        error = forecast_error(fc, sonde)
    scen = forecast_scenario(load_scenario(args.scenario), fc, name=out.stem,
                             description=f"wind and temperature from {Path(args.file).name} at {lat:g}, {lon:g}"
                             + (f", {args.time}" if args.time else ""), drop_zone_elevation_m=args.drop_zone_elevation,
                             error=error)
    text = yaml.safe_dump(scen.model_dump(mode="json"), sort_keys=False)
    if Scenario.model_validate(yaml.safe_load(text)) != scen:  # a writer never writes what its reader would read
        raise RuntimeError(f"{out}: the scenario does not survive its YAML round trip")  # otherwise
    atomic_write(out, text)
    print(json.dumps({"out": str(out), "levels": len(scen.wind.z_agl_m), "temperature_offset_k":
                      scen.atmosphere.temperature_offset_k, "forecast_error": error}, indent=2))
    return 0


def _float_list(text: str, option: str) -> tuple[float, ...]:
    try:
        return tuple(float(x) for x in text.split(","))
    except ValueError:
        raise ValueError(f"{option} {text!r}: expected comma-separated numbers, e.g. 0.16,0.29,0.40") from None


def _airdrop_inputs(args):
    """The AirdropSpec, Weather and target of ``chute airdrop`` / ``chute carp`` options."""
    import math

    from chute_env.airdrop.catalogue import load_catalogue
    from chute_env.airdrop.drop import AirdropSpec, Weather
    from chute_env.airdrop.opening import Reefing
    from chute_env.wind import WindProfile

    weather, target = Weather(wind=WindProfile.uniform(0.0, 0.0)), (0.0, 0.0)
    if args.scenario:
        from chute_env.scenario import load_scenario

        sc = load_scenario(args.scenario)
        weather = Weather(wind=sc.wind.profile(sc.drop_zone.elevation_m), z_ground_msl=sc.drop_zone.elevation_m,
                          temperature_offset_k=sc.atmosphere.temperature_offset_k, atmosphere=sc.atmosphere.model,
                          turbulence=sc.turbulence.severity, turbulence_scale=sc.turbulence.intensity_scale,
                          turbulence_model=sc.turbulence.model)
        target = tuple(float(v) for v in sc.drop_zone.target_m)
    cat = load_catalogue()
    if args.canopy not in cat.canopies:
        raise ValueError(f"--canopy {args.canopy!r}: allowed {sorted(cat.canopies)}")
    deployment = args.deployment or next(iter(cat.canopies[args.canopy].deployments))
    reefing = None
    if args.reefing or args.cutter_delays:
        if not (args.reefing and args.cutter_delays):
            raise ValueError("--reefing and --cutter-delays go together: one cutter delay (s after line stretch) per "
                             "reefed stage")
        try:
            reefing = Reefing(_float_list(args.reefing, "--reefing"), _float_list(args.cutter_delays,
                                                                                  "--cutter-delays"))
        except ValueError as exc:
            raise ValueError(f"--reefing/--cutter-delays: {exc}") from None
    for name, v in (("--altitude-m", args.altitude_m), ("--airspeed-kt", args.airspeed_kt),
                    ("--heading-deg", args.heading_deg)):
        if not math.isfinite(v):
            raise ValueError(f"{name} {v}: need a finite number")
    spec = AirdropSpec(canopy=args.canopy, deployment=deployment, load=args.load, load_mass_kg=args.load_mass_kg,
                       altitude_agl_m=args.altitude_m, airspeed_kt=args.airspeed_kt, heading_deg=args.heading_deg,
                       release_xy_m=target, reefing=reefing)
    return spec, weather, target


def _cmd_airdrop(args) -> int:
    import dataclasses

    import numpy as np

    from chute_env.airdrop.carp import solve_carp
    from chute_env.airdrop.drop import check_spec, fly_airdrop
    from chute_env.droplog import DROP_LOG_FOLDER
    from chute_env.fileio import check_output_folder, replace_folder

    spec, weather, target = _airdrop_inputs(args)
    check_spec(spec, weather)
    if args.out:
        check_output_folder(Path(args.out), **DROP_LOG_FOLDER)
    if args.at_carp:
        carp = solve_carp(spec, weather, target)
        spec = dataclasses.replace(spec, release_xy_m=tuple(float(v) for v in carp.release_xy_m))
    res = fly_airdrop(spec, weather, target_xy=target, rng=np.random.default_rng(args.seed), record=bool(args.out))
    out = dict(res.summary, release_point_m=list(spec.release_xy_m), target_m=list(target), out=args.out)
    if args.out:
        from chute_env.airdrop.log import airdrop_log_texts
        from chute_env.droplog import write_drop_log_files

        texts = airdrop_log_texts(res, weather, target_xy=target)
        with replace_folder(Path(args.out), **DROP_LOG_FOLDER) as tmp:
            write_drop_log_files(tmp, texts)
            if args.rrd:
                from chute_env.droplog import read_drop_log
                from chute_env.rerun_log import RrdFile, log_drop_log

                with RrdFile(tmp / Path(args.rrd).name, airdrop=True) as f:
                    log_drop_log(f.rec, read_drop_log(tmp))
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    lbf = 4.4482216152605
    print(f"chute airdrop: {res.rig.canopy} by {res.rig.deployment}, {res.rig.m_load_kg:.0f} kg load, "
          f"{spec.altitude_agl_m:.0f} m above the drop zone at {spec.airspeed_kt:.0f} kt")
    if out["snatch_force_n"] is not None:
        print(f"  snatch             {out['snatch_force_n'] / 1e3:8.1f} kN ({out['snatch_force_n'] / lbf:,.0f} lb) at "
              f"{out['snatch_velocity_mps']:.1f} m/s")
    for k, st in enumerate(out["stages"], 1):
        print(f"  inflation stage {k}  {st['filling_time_s']:8.2f} s, peak {st['peak_force_n'] / 1e3:.1f} kN "
              f"(R {st['reefing_ratio_start']:.2f} -> {st['reefing_ratio_end']:.2f})")
    th = out["forward_throw_m"]
    print(f"  full open          {out['time_to_full_open_s']:8.2f} s after release, {out['altitude_lost_m']:.0f} m "
          f"lower, thrown {th['along_track']:.0f} m along and {th['cross_track']:+.0f} m across track")
    print(f"  touchdown          {out['flight_time_s']:8.1f} s, miss {out['miss_distance_m']:.1f} m "
          f"({out['descent_model']} descent)")
    if args.out:
        print(f"  drop log written to {args.out}/")
    return 0


def _cmd_carp(args) -> int:
    from chute_env.airdrop.carp import solve_carp
    from chute_env.airdrop.drop import check_spec

    spec, weather, target = _airdrop_inputs(args)
    check_spec(spec, weather)
    sol = solve_carp(spec, weather, target).as_dict()
    sol.update({"canopy": spec.canopy, "deployment": spec.deployment, "target_m": list(target),
                "altitude_agl_m": spec.altitude_agl_m, "airspeed_kt": spec.airspeed_kt,
                "heading_deg": spec.heading_deg})
    if args.json:
        print(json.dumps(sol, indent=2))
        return 0
    x, y = sol["release_point_m"]
    fx, fy = sol["full_open_only_release_point_m"]
    print(f"chute carp: release at ({x:.0f} E, {y:.0f} N) m from the target ({sol['flights']} flights, predicted "
          f"miss {sol['predicted_miss_m']:.2f} m)")
    print(f"  full open {sol['time_to_full_open_s']:.1f} s after release, {sol['altitude_lost_m']:.0f} m lower, "
          f"thrown {sol['forward_throw_m']['total']:.0f} m")
    print(f"  the full-open-only CARP ({fx:.0f} E, {fy:.0f} N) m is {sol['difference_to_full_open_only_m']:.0f} m off")
    return 0


def _cluster_modes(args) -> int:
    from chute_env.atmosphere import air_density
    from chute_env.cluster import cluster_modes, cluster_spec

    if args.effect or args.payload_mass is not None or args.plot:
        raise ValueError(f"--system {args.system}: --effect, --payload-mass and --plot are for single canopies")
    spec = cluster_spec(args.system, rho=air_density(args.altitude_m, 0.0, 0))
    y, ms = cluster_modes(spec, args.altitude_m)
    rep = {"system": args.system, "altitude_m": args.altitude_m,
           "trim": {"speed_mps": float(-y[5]), "alpha_deg": None, "glide": False}, "modes": [m.as_dict() for m in ms],
           "lester": None}
    if args.json:
        print(json.dumps(rep, indent=2))
        return 0
    print(f"chute modes: cluster {args.system} at {args.altitude_m:.0f} m MSL, steady descent at {-y[5]:.2f} m/s")
    print(f"  {'mode':<48}{'freq (Hz)':>10}{'period (s)':>12}{'damping':>9}")
    for m in rep["modes"]:
        per = "-" if m["period_s"] is None else f"{m['period_s']:.2f}"
        print(f"  {m['name']:<48}{m['frequency_hz']:>10.4f}{per:>12}{m['damping_ratio']:>9.3f}")
    return 0


def _cmd_modes(args) -> int:
    from chute_env.cluster import cluster_names
    from chute_env.effects import parse_effect
    from chute_env.fileio import atomic_write
    from chute_env.modes import modes_report, plot_modes_vs_altitude
    from chute_env.params import SystemParams, load_system

    if args.system in cluster_names():
        return _cluster_modes(args)
    if args.system in (None, "g12"):
        system, name = SystemParams.default(), "g12"
    elif args.system.endswith((".yaml", ".yml")):
        system, name = load_system(Path(args.system)), args.system
    else:
        raise ValueError(f"--system {args.system!r}: allowed 'g12' (the G-12/A-22 of the paper), a cluster "
                         f"({', '.join(cluster_names())}) or a system YAML path")
    if args.payload_mass is not None:
        system = system.with_payload(mass_kg=args.payload_mass)
    effects = tuple(parse_effect(e) for e in args.effect)
    rep = modes_report(system, args.altitude_m, name=name, effects=effects)
    if args.plot:
        import io

        buf = io.BytesIO()
        plot_modes_vs_altitude(system, buf, effects=effects)
        atomic_write(Path(args.plot), buf.getvalue())
        rep["plot"] = args.plot
    if args.json:
        print(json.dumps(rep, indent=2))
        return 0
    t = rep["trim"]
    kind = f"a glide at {t['alpha_deg']:.1f} deg" if t["glide"] else "a vertical descent"
    print(f"chute modes: {name} at {args.altitude_m:.0f} m MSL, trim {kind} at {t['speed_mps']:.2f} m/s")
    print(f"  {'mode':<32}{'freq (Hz)':>10}{'period (s)':>12}{'damping':>9}{'t_half (s)':>12}  shape")
    for m in rep["modes"]:
        per = "-" if m["period_s"] is None else f"{m['period_s']:.2f}"
        half = "-" if m["time_to_half_s"] is None else f"{m['time_to_half_s']:.2f}"
        shape = ", ".join(f"{k} {v:.2f}" for k, v in list(m["shape"].items())[:3])
        print(f"  {m['name']:<32}{m['frequency_hz']:>10.4f}{per:>12}{m['damping_ratio']:>9.3f}{half:>12}  {shape}")
    if rep["lester"] is not None:
        le = rep["lester"]
        print(f"  Lester (1962) Eq. 47 under his assumptions: {'stable' if le['stable'] else 'UNSTABLE'}, pendulum "
              f"{le['pendulum_frequency_hz']:.4f} Hz")
    return 0


def _cmd_effects(args) -> int:
    from chute_env.effects import EFFECTS, load_effect_module

    for module in args.effect_module:
        load_effect_module(module)
    lib = [e.describe() for e in EFFECTS.values()]
    if args.json:
        print(json.dumps(lib, indent=2))
    else:
        for e in lib:
            params = ", ".join(f"{k}={p['default']} [{p['bounds'][0]}, {p['bounds'][1]}] {p['unit']}"
                               for k, p in e["params"].items())
            print(f"{e['name']}: {e['description']}\n    {params}")
    return 0


def _cmd_sysid(args) -> int:
    from chute_env.sysid.pipeline import run_sysid
    from chute_env.sysid.report import REPORT_FOLDER, write_report

    if args.list_effects:  # the candidate library is the effect library
        return _cmd_effects(args)
    if not args.logs or not args.out:
        raise ValueError("sysid: give LOG_DIR... and --out DIR (or --list-effects)")
    from chute_env.fileio import check_output_folder

    check_output_folder(args.out, **REPORT_FOLDER)
    names = args.candidates.split(",") if args.candidates else None
    say = None if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    with make_cli_executor(args) as executor:
        result = run_sysid(args.logs, effect_modules=args.effect_module, candidates=names, progress=say,
                           method=args.method, executor=executor)
    rep = write_report(result, Path(args.out), plots=not args.no_plots, rrd=not args.no_rrd)
    print(json.dumps({"out": args.out, "effects": rep["effects"], "unexplained": rep["unexplained"],
                      "remaining": rep["remaining"], "metrics": rep["metrics"]}, indent=2))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``chute`` parser. Long because it is one declarative table of every subcommand and option, read top to
    bottom like the README's command table; splitting it would scatter that table."""
    from chute_env.config_files import available

    p = Parser(prog="chute", description="Guided round cargo parachute (G-12/A-22) simulator and tools")
    p.add_argument("--debug", action="store_true", help="show the traceback of an error")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)

    def add(name: str, **kw) -> argparse.ArgumentParser:
        sp = sub.add_parser(name, **kw)
        sp.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show the traceback of an error")
        return sp

    d = add("demo", help="fly one default drop with the heuristic controller; write its drop log and .rrd")
    d.add_argument("--out", default="demo-drop", help="drop-log folder to write (default: demo-drop)")
    d.add_argument("--seed", type=SEED, default=0)
    d.set_defaults(func=_cmd_demo)

    m = add("model", help="mass properties and apparent masses of the system")
    m.add_argument("--json", action="store_true", help="print JSON")
    m.add_argument("--rho", type=float, default=1.0, help="air density for the apparent masses (kg/m^3, default 1)")
    m.add_argument("--system", help="a system YAML (default: the G-12/A-22 of the paper)")
    m.add_argument("--payload-mass", type=float, help="payload mass (kg)")
    m.set_defaults(func=_cmd_model)

    s = add("simulate", help="simulate one drop and write a drop log; prints a JSON summary")
    s.add_argument("--scenario", default="default", help=f"scenario name ({', '.join(available('scenarios'))}) "
                   "or YAML path")
    controller_options(s, "none")
    s.add_argument("--seed", type=SEED, default=0)
    s.add_argument("--out", required=True, help="drop-log folder to write (replaced whole)")
    s.add_argument("--rrd", help="also write a Rerun recording of the drop to this file")
    s.add_argument("--system", help="a cluster instead of the steerable G-12: orion2, g12x2, g12x3, or g12x1 "
                   "(the scenario's G-12/A-22 as one canopy; docs/clusters.md)")
    s.set_defaults(func=_cmd_simulate)

    r = add("replay", help="open an .rrd, or convert drop-log folders (overlaid) to .rrd and open it")
    r.add_argument("paths", nargs="+", help="one .rrd file, or one or more drop-log folders")
    r.add_argument("--out", help="where to write the converted .rrd (default: FIRST_FOLDER/replay.rrd)")
    r.add_argument("--no-viewer", action="store_true", help="only convert; print the file's path")
    r.set_defaults(func=_cmd_replay)

    v = add("validate", help="measure the model against the paper's numbers (a report, not a test)")
    v.add_argument("--json", action="store_true")
    v.add_argument("--drops", type=int_at_least(1), default=16,
                   help="Monte Carlo drops for the attitude spectra (default 16)")
    v.set_defaults(func=_cmd_validate)

    va = add("validate-airdrop", help="the airdrop phases against Heinrich et al. (1973) Sec. IV.C, Knacke and "
             "Pflanz (a report)")
    va.add_argument("--json", action="store_true")
    va.set_defaults(func=_cmd_validate_airdrop)

    e = add("eval", help="run the seeded landing benchmark of a suite")
    e.add_argument("--suite", default="standard", help=f"suite name ({', '.join(available('eval'))}) or YAML "
                   "path (default standard)")
    e.add_argument("--out", required=True, help="folder for results.json/.csv/.md and landing.png (replaced whole)")
    e.add_argument("--drops", type=int_at_least(1), help="override the number of drops per level")
    e.add_argument("--quiet", action="store_true", help="no progress on stderr")
    e.add_argument("--rrd", help="also log every drop and the touchdown dispersion to this Rerun file")
    trust_options(e, "sb3 controllers of the suite")
    executor_options(e)
    e.set_defaults(func=_cmd_eval)

    sw = add("sweep", help="Monte Carlo over scenario fields: CEP and dispersion per grid cell, a table and a plot")
    sw.add_argument("--scenario", default="landing", help="scenario name or YAML path (default landing)")
    controller_options(sw, "heuristic")
    sw.add_argument("--drops", type=int_at_least(1), default=100, help="seeded drops per cell (default 100)")
    sw.add_argument("--param", action="append", default=[], metavar="KEY=a:b:n",
                    help="a scenario field and n values from a to b (repeatable), e.g. wind.speed_ref_mps=4:16:4")
    sw.add_argument("--seed", type=SEED, default=50000, help="first seed (default 50000)")
    sw.add_argument("--batch-size", type=int_at_least(1), default=50, help="drops per simulator batch (default 50)")
    sw.add_argument("--quiet", action="store_true", help="no progress on stderr")
    sw.add_argument("--out", required=True, help="folder for sweep.json/.csv/.md/.png (replaced whole)")
    executor_options(sw)
    sw.set_defaults(func=_cmd_sweep)

    y = add("synth-drop", help="a measured-like drop log (sensors, dropsonde, optional hidden effects)")
    y.add_argument("--scenario", default="default", help=f"scenario name ({', '.join(available('scenarios'))}) "
                   "or YAML path")
    controller_options(y, "heuristic")
    y.add_argument("--seed", type=SEED, default=0)
    y.add_argument("--effect", action="append", default=[], help="NAME:param=value,... (repeatable)")
    y.add_argument("--effect-module", action="append", default=[], help="import path of a module of user effects")
    y.add_argument("--out", required=True, help="drop-log folder (truth.json is written beside the log files)")
    y.set_defaults(func=_cmd_synth_drop)

    g = add("import-log", help="a flight-controller, GPS-logger or CSV file (and a sounding) as a measured drop log")
    g.add_argument("file", help="the logger file")
    g.add_argument("--format", required=True, choices=["ulog", "dataflash", "flysight", "csv"])
    g.add_argument("--target", metavar="LAT,LON", help="the target (x, y origin); default: the touchdown point")
    g.add_argument("--drop-zone-elevation", type=float_in(-500.0, 9000.0), metavar="M",
                   help="ground elevation (m MSL); default: the GPS altitude after touchdown")
    g.add_argument("--release-time", type=float_in(0.0, 1e7), metavar="S",
                   help="full inflation on the logger clock (s); default: detected from the descent")
    g.add_argument("--sonde", help="a sounding: NCAR EOL dropsonde file or Wyoming text radiosonde")
    g.add_argument("--map", help="import map YAML: actuator outputs -> risers; columns of a generic CSV")
    g.add_argument("--allow-truncated", action="store_true", help="read what is complete of a cut binary log")
    g.add_argument("--out", required=True, help="drop-log folder to write (replaced whole)")
    g.set_defaults(func=_cmd_import_log)

    w = add("forecast", help="a scenario whose wind and temperature come from a GRIB2/netCDF forecast (extra "
            "[weather]); with --sonde, its forecast error from the difference to a sounding")
    w.add_argument("file", help="GRIB2 (.grib2) or netCDF (.nc) forecast on pressure levels")
    w.add_argument("--at", required=True, metavar="LAT,LON", help="the drop zone")
    w.add_argument("--time", help="valid time (ISO-8601 UTC or Unix s); needed when the file has several")
    w.add_argument("--scenario", default="default", help="the scenario to start from (default: default)")
    w.add_argument("--drop-zone-elevation", type=float_in(-500.0, 5000.0), metavar="M",
                   help="ground elevation (m MSL; default: the scenario's)")
    w.add_argument("--sonde", help="a sounding of the same place and time: sets the scenario's forecast error")
    w.add_argument("--out", required=True, help="scenario YAML to write")
    w.set_defaults(func=_cmd_forecast)

    def airdrop_options(sp) -> None:
        sp.add_argument("--canopy", default="g12d", help="catalogue canopy: g12d, g11a, t10, g13 (default g12d)")
        sp.add_argument("--deployment", choices=["static-line", "pilot-chute", "extraction", "reefed-main"],
                        help="how it deploys (default: the canopy's first in the catalogue)")
        sp.add_argument("--load", help="catalogue load (default: the canopy's or the deployment's)")
        sp.add_argument("--load-mass-kg", type=float_in(1.0, 50_000.0), help="load mass (default: the catalogue's)")
        sp.add_argument("--altitude-m", type=float, default=1500.0, help="release height above the drop zone (m)")
        sp.add_argument("--airspeed-kt", type=float, default=130.0, help="aircraft airspeed (kt, default 130)")
        sp.add_argument("--heading-deg", type=float, default=0.0, help="aircraft heading (deg from north)")
        sp.add_argument("--reefing", metavar="R1,R2,...", help="reefed stages: ratios D_p/D_pmax, increasing")
        sp.add_argument("--cutter-delays", metavar="T1,T2,...", help="reefing cutters: s after line stretch")
        sp.add_argument("--scenario", help="take wind, drop zone, atmosphere and turbulence from a scenario")
        sp.add_argument("--json", action="store_true")

    a = add("airdrop", help="the whole airdrop from the aircraft ramp: snatch, inflation, opening force, throw, "
            "then the descent")
    airdrop_options(a)
    a.add_argument("--at-carp", action="store_true", help="release at the computed air release point")
    a.add_argument("--seed", type=SEED, default=0, help="turbulence seed of the descent")
    a.add_argument("--out", help="drop-log folder to write (replaced whole), every phase")
    a.add_argument("--rrd", help="with --out: also a Rerun recording (inside the folder)")
    a.set_defaults(func=_cmd_airdrop)

    c = add("carp", help="computed air release point of a whole airdrop (throw and height loss included)")
    airdrop_options(c)
    c.set_defaults(func=_cmd_carp)

    mo = add("modes", help="trim, linearize the compiled model and list its modes (pendulum, heave, yaw, ...)")
    mo.add_argument("--system", help="'g12' (default), a cluster (orion2, g12x2, g12x3, g12x1) or a system YAML path")
    mo.add_argument("--payload-mass", type=float, help="payload mass (kg)")
    mo.add_argument("--altitude-m", type=float_in(-500.0, 15000.0), default=1000.0, help="altitude (m MSL)")
    mo.add_argument("--effect", action="append", default=[], help="NAME:param=value,... applied to the model "
                    "(e.g. pendulum_instability)")
    mo.add_argument("--json", action="store_true")
    mo.add_argument("--plot", help="also write a PNG of frequency and damping against altitude")
    mo.set_defaults(func=_cmd_modes)

    f = add("effects", help="the effect library (names, parameters, bounds, units)")
    f.add_argument("--json", action="store_true")
    f.add_argument("--effect-module", action="append", default=[], help="also list effects from this module")
    f.set_defaults(func=_cmd_effects)

    i = add("sysid", help="identify the model from measured drop logs: baseline, residuals, the missing "
            "effect, refit, error before/after")
    i.add_argument("logs", nargs="*", metavar="LOG_DIR", help="drop-log folders (or folders of them)")
    i.add_argument("--out", help="report folder: report.json, report.md, residuals.png, sysid.rrd (replaced whole)")
    i.add_argument("--list-effects", action="store_true", help="print the candidate effect library and exit")
    i.add_argument("--json", action="store_true", help="with --list-effects: JSON")
    i.add_argument("--effect-module", action="append", default=[], help="import path of a module of user effects "
                   "(added to the candidates)")
    i.add_argument("--candidates", help="comma-separated effect names to consider (default: the whole library)")
    i.add_argument("--method", choices=("output-error", "filter-error"), default="output-error",
                   help="output error (sensor noise only) or filter error (gusts as Kalman-filter states, their "
                   "smoothed estimate written as wind_estimate/DROP.csv); default output-error")
    i.add_argument("--no-plots", action="store_true")
    i.add_argument("--no-rrd", action="store_true")
    i.add_argument("--quiet", action="store_true", help="no progress on stderr")
    executor_options(i, chunk=False)
    i.set_defaults(func=_cmd_sysid)

    t = add("train", help=f"train an SB3 policy from a YAML config ({', '.join(available('train'))})")
    t.add_argument("--config", help="training config name or YAML path")
    t.add_argument("overrides", nargs="*", help="KEY=VALUE overrides, dotted for nested keys (hyperparams.n_steps=64)")
    t.add_argument("--resume", help="continue a run folder from its latest checkpoint (unpickles it: needs --trust)")
    t.add_argument("--trust", action="store_true", help="with --resume: allow unpickling the run's checkpoint")
    t.add_argument("--runs", default="runs", help="root of run folders (default runs/)")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.add_argument("--ship", metavar="RUN_DIR", help="package a run's best model as the shipped policy")
    t.add_argument("--dest", help="with --ship: destination folder (default chute_env/policies/landing)")
    executor_options(t)
    t.set_defaults(func=_cmd_train)

    b = add("bench", help="time a single drop and a batch of drops")
    b.add_argument("--json", action="store_true")
    b.add_argument("--batch", type=int_at_least(1), default=1024, help="batch size (default 1024)")
    b.add_argument("--seconds", type=float_in(1.0, 3600.0), default=20.0,
                   help="simulated seconds per batched run (default 20)")
    b.add_argument("--repeats", type=int_at_least(1), default=3, help="timed repeats, best kept (default 3)")
    b.set_defaults(func=_cmd_bench)
    return p


MAX_MESSAGE = 600  # characters of an error line


def describe_error(exc: BaseException) -> tuple[int, str]:
    """Exit code and one-line message for an exception: 2 for bad input, 1 for a failure of the system or a bug."""
    from chute_env.agents.sb3_policy import UntrustedFileError

    if isinstance(exc, (ValueError, UntrustedFileError, FileNotFoundError, NotADirectoryError, IsADirectoryError)):
        code, msg = 2, str(exc)
        if isinstance(exc, OSError) and exc.filename is not None and str(exc.filename) not in msg:
            msg = f"{exc.filename}: {exc.strerror or msg}"
    elif isinstance(exc, OSError):
        where = exc.filename if exc.filename is not None else "output"
        code, msg = 1, f"{where}: {exc.strerror or exc}"
    elif isinstance(exc, RecursionError):
        code, msg = 2, "input nested too deep"
    else:
        code, msg = 1, (f"internal error {type(exc).__name__}: {exc} (run with --debug for the traceback, and "
                        "please report it)")
    msg = " ".join(msg.split())
    return code, msg if len(msg) <= MAX_MESSAGE else msg[:MAX_MESSAGE] + " ..."


def _raise_terminated(signum, frame):
    raise Terminated()


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    handler = None
    if threading.current_thread() is threading.main_thread():
        handler = signal.signal(signal.SIGTERM, _raise_terminated)  # so every cleanup runs on SIGTERM too
    try:
        return args.func(args)
    except KeyboardInterrupt as exc:
        terminated = isinstance(exc, Terminated)
        print(f"chute {args.command}: {'terminated (SIGTERM)' if terminated else 'interrupted'}", file=sys.stderr)
        return 143 if terminated else 130
    except Exception as exc:
        if args.debug:
            raise
        code, msg = describe_error(exc)
        print(f"chute {args.command}: error: {msg}", file=sys.stderr)
        return code
    finally:
        if handler is not None:
            signal.signal(signal.SIGTERM, handler)


if __name__ == "__main__":
    sys.exit(main())
