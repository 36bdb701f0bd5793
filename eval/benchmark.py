"""The seeded landing benchmark: every controller on frozen test sets of every scenario level.

A suite (``configs/eval/*.yaml``, shipped as package data; a name or a path) names the levels (scenario names),
the controllers (name plus keyword arguments), the number of drops and the first seed; drop k of a level uses seed
``seed + k``, the same for every controller, so every controller flies the same drops. Drops fly in batches on the
compiled simulator. The same suite gives the same numbers (wall time aside).
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import sys
import time
from pathlib import Path
from typing import Annotated

import numpy as np
from gymnasium.utils import seeding
from pydantic import Field, model_validator

from chute_env import config_files
from chute_env.agents import make_controller
from chute_env.agents.base import check_controller_kwargs, trusted_kwargs
from chute_env.envs.core import LandingCore
from chute_env.eval.statistics import ANCHORS, cep_interval, sign_test
from chute_env.executor import SerialExecutor, chunks, progress_printer
from chute_env.fileio import check_output_folder, replace_folder, write_file
from chute_env.params import NAME_PATTERN, ConfigError, _Frozen, read_yaml, validate_model
from chute_env.scenario import available_scenarios, load_scenario


class ControllerEntry(_Frozen):
    name: str = Field(pattern=NAME_PATTERN, max_length=100)
    label: str | None = Field(None, pattern=NAME_PATTERN, max_length=100)
    kwargs: dict = {}

    @model_validator(mode="after")
    def _check(self) -> ControllerEntry:
        check_controller_kwargs(self.name, self.kwargs, source="kwargs")
        return self


class Suite(_Frozen):
    """Levels are scenario names (never paths); controllers are registered names with constructor arguments."""

    levels: list[Annotated[str, Field(pattern=NAME_PATTERN, max_length=100)]] = Field(
        ["landing_calm", "landing", "landing_gusty"], min_length=1)
    controllers: list[ControllerEntry] = Field(
        [ControllerEntry(name="none"), ControllerEntry(name="heuristic")], min_length=1)
    drops: int = Field(200, ge=1, le=100000)
    seed: int = Field(10_000, ge=0)
    batch_size: int = Field(200, ge=1, le=100000)

    @model_validator(mode="after")
    def _check(self) -> Suite:
        labels = [c.label or c.name for c in self.controllers]
        dup = sorted({x for x in labels if labels.count(x) > 1})
        if dup:
            raise ValueError(f"controllers: label(s) {dup} used twice; give each entry its own label")
        if len(set(self.levels)) != len(self.levels):
            raise ValueError("levels: a level is listed twice")
        return self


def load_suite(name_or_path: str | Path) -> Suite:
    """Read and check a suite by name (``standard``, ``smoke``; :mod:`chute_env.config_files`) or YAML path:
    every level a known scenario, every controller and argument known."""
    path = config_files.resolve(name_or_path, "eval")
    suite = validate_model(Suite, read_yaml(path) or {}, source=str(path))
    for k, level in enumerate(suite.levels):
        if level not in available_scenarios():
            raise ConfigError(f"{path}: field 'levels.{k}' = {level!r}: unknown scenario; available "
                              f"{available_scenarios()}")
    return suite


def with_drops(suite: Suite, drops: int) -> Suite:
    """The suite with another number of drops per level (validated; the batch no larger than the drops)."""
    return validate_model(Suite, suite.model_dump() | {"drops": drops, "batch_size": min(suite.batch_size, drops)},
                          source="--drops")


def fly_test_set(level: str, entry, seeds: list[int], batch_size: int, progress=None,
                 log_rate_hz: float | None = None, overrides: dict | None = None, *, trust: bool = False,
                 pinned_sha256=()) -> dict:
    """Fly every seed once with one controller (a ControllerEntry, or a function returning a Controller);
    per-drop arrays of the end summaries (and, with log_rate_hz, each drop's drop-log columns at that rate in
    ``out["drops"]``). ``overrides``: nested scenario overrides (as for gym.make). ``trust`` / ``pinned_sha256``:
    the caller's decision for controllers that unpickle files (see :mod:`chute_env.agents.sb3_policy`)."""
    scenario = load_scenario(level, overrides)
    out = {"miss": [], "touchdown_point": [], "touchdown_velocity": [], "actuations": [], "landed": [],
           "flight_time": []}
    drops = []
    for start in range(0, len(seeds), batch_size):
        chunk = seeds[start:start + batch_size]
        n = len(chunk)
        core = LandingCore(scenario, n, record=log_rate_hz is not None)
        obs = core.reset_drops(range(n), [seeding.np_random(s)[0] for s in chunk])
        infos = [core.episode_info(i) for i in range(n)]
        ctrl = entry() if callable(entry) else make_controller(
            entry.name, **trusted_kwargs(entry.name, entry.kwargs, trust=trust, pinned_sha256=pinned_sha256))
        ctrl.reset(seed=chunk[0], infos=infos)
        results: dict[int, dict] = {}
        while len(results) < n:
            obs, _, term, trunc, ended = core.step(ctrl.act_batch(obs))
            for i, info in ended.items():
                if i not in results:
                    results[i] = info | {"landed": bool(term[i])}
        for i in range(n):
            r = results[i]
            out["miss"].append(r["miss_distance_m"])
            out["touchdown_point"].append(np.asarray(r["touchdown_point_m"]) - core.target[i])
            out["touchdown_velocity"].append(r["touchdown_velocity"])
            out["actuations"].append(r["actuations"])
            out["landed"].append(r["landed"])
            out["flight_time"].append(r["flight_time_s"])
            if log_rate_hz is not None:
                ep = core.episodes[i]
                drops.append({"seed": chunk[i], "columns": core.sim.drop_log_columns(i, ep.target_xy, log_rate_hz),
                              "z_ground": ep.setup.z_ground_msl, "system": ep.setup.system, "wind": ep.setup.wind,
                              "miss": r["miss_distance_m"]})
        if progress:
            progress(start + n)
    res = {k: np.asarray(v) for k, v in out.items()}
    if log_rate_hz is not None:
        res["drops"] = drops
    return res


def metrics(res: dict) -> dict:
    miss = res["miss"]
    v = res["touchdown_velocity"]
    return {
        "drops": int(len(miss)),
        "landed": int(res["landed"].sum()),
        "mean_miss_m": float(miss.mean()),
        "median_miss_m": float(np.median(miss)),
        "cep50_m": float(np.quantile(miss, 0.5)),
        "cep90_m": float(np.quantile(miss, 0.9)),
        "within_50m": float((miss < 50.0).mean()),
        "within_100m": float((miss < 100.0).mean()),
        "touchdown_vertical_mps": float(-v[:, 2].mean()),
        "touchdown_horizontal_mps": float(np.linalg.norm(v[:, :2], axis=1).mean()),
        "actuations_per_drop": float(res["actuations"].mean()),
        "flight_time_s": float(res["flight_time"].mean()),
    }


RESULT_FILES = ("results.json", "results.csv", "results.md", "landing.png")
RESULT_FOLDER = {"marker": "results.json", "what": "a benchmark result folder"}  # how an output folder is recognised


def run_suite(suite: Suite, out: Path, *, quiet: bool = False, rrd: Path | None = None, trust: bool = False,
              pinned_sha256=(), executor=None, chunk: int | None = None) -> dict:
    """Run the suite and write the four outputs as the folder ``out`` (built beside it and swapped in whole, so an
    interrupted run leaves an earlier result folder as it was); with ``rrd`` also log every drop (2 Hz) to Rerun,
    each under ``eval/<level>/<controller>/seed_<n>``, with the touchdowns of each pair under ``.../touchdowns``.
    ``trust`` / ``pinned_sha256``: passed to the controllers that load policy files. ``executor`` / ``chunk``: where
    and in what pieces the drops fly (:func:`_fly_suite`); the result is the same for every choice."""
    out = check_output_folder(out, **RESULT_FOLDER)
    for level in suite.levels:
        load_scenario(level)
    if rrd is not None:
        from chute_env.rerun_log import RrdFile

        recording = RrdFile(rrd, prefixes=[], plots=False)  # renamed into place only if every drop was logged
    else:
        recording = contextlib.nullcontext()
    with recording as rec_file:
        rows, points, misses = _fly_suite(suite, quiet, rec_file, trust, tuple(pinned_sha256), executor, chunk)
        compare_rows(rows, misses)
        result = {"suite": suite.model_dump(), "results": rows}
        texts = dict(zip(RESULT_FILES, (json.dumps(result, indent=2) + "\n", rows_csv(rows), markdown_table(rows),
                                        landing_plot(points, suite)), strict=True))
        with replace_folder(out, **RESULT_FOLDER) as tmp:
            for name, data in texts.items():
                write_file(tmp / name, data)
    return result


def fly_chunk(job: tuple) -> tuple[dict, float]:
    """One task: ``fly_test_set`` on one chunk of seeds of one (scenario, controller, overrides) group, and its wall
    time (s). A module-level function, so local processes and Ray workers import it by name."""
    level, entry, seeds, batch_size, log_rate_hz, trust, pinned, overrides = job
    t0 = time.perf_counter()
    res = fly_test_set(level, entry, seeds, batch_size, log_rate_hz=log_rate_hz, overrides=overrides, trust=trust,
                       pinned_sha256=pinned)
    return res, time.perf_counter() - t0


def _merge_chunks(parts: list[dict]) -> dict:
    """The chunks' results of one group joined in seed order (arrays concatenated, logged drops listed)."""
    out = {k: np.concatenate([p[k] for p in parts]) for k in parts[0] if k != "drops"}
    if "drops" in parts[0]:
        out["drops"] = [d for p in parts for d in p["drops"]]
    return out


def fly_groups(groups: list[tuple], seeds: list[int], *, batch_size: int, chunk: int | None, executor=None,
               progress=None, what: str = "the batch size", log_rate_hz: float | None = None, trust: bool = False,
               pinned=()) -> list[tuple[dict, float]]:
    """For each group (scenario, controller entry, overrides): the same ``seeds`` flown in chunks of ``chunk``
    drops over ``executor`` (default serial), joined back in seed order, with the summed wall time of its tasks.
    ``chunk`` must be a multiple of ``batch_size`` (``what`` names it in the error): a chunk flies whole batches,
    so the result does not depend on the chunking or the executor."""
    chunk = chunk or batch_size
    if chunk % batch_size:
        raise ValueError(f"--chunk {chunk}: must be a multiple of {what} {batch_size} (a chunk flies whole batches, "
                         "so the result does not depend on the chunking)")
    parts = chunks(seeds, chunk)
    jobs = [(level, entry, part, batch_size, log_rate_hz, trust, tuple(pinned), overrides)
            for level, entry, overrides in groups for part in parts]
    outputs = (executor or SerialExecutor()).map(fly_chunk, jobs, progress)
    out = []
    for g in range(len(groups)):
        mine = outputs[g * len(parts):(g + 1) * len(parts)]
        out.append((_merge_chunks([r for r, _ in mine]), sum(w for _, w in mine)))
    return out


def _fly_suite(suite: Suite, quiet: bool, rec_file, trust: bool = False, pinned=(), executor=None,
               chunk: int | None = None):
    """Every (level, controller) pair: result rows, touchdown points and per-drop misses (both keyed by (level,
    label)); drops logged to rec_file if given. The pairs fly on ``executor`` in chunks of ``chunk`` drops
    (:func:`fly_groups`)."""
    from chute_env.rerun_log import PALETTE, log_drop, log_touchdowns

    pairs = [(level, entry) for level in suite.levels for entry in suite.controllers]
    seeds = list(range(suite.seed, suite.seed + suite.drops))
    flown = fly_groups([(level, entry, None) for level, entry in pairs], seeds, batch_size=suite.batch_size,
                       chunk=chunk, executor=executor, what="the suite's batch_size",
                       progress=progress_printer(f"chute eval ({chunk or suite.batch_size} drops a task)", quiet=quiet),
                       log_rate_hz=2.0 if rec_file is not None else None, trust=trust, pinned=pinned)
    rows, points, misses = [], {}, {}
    for (level, entry), (res, wall) in zip(pairs, flown, strict=True):
        label = entry.label or entry.name
        row = {"scenario": level, "controller": label} | metrics(res) | {"wall_s": wall}
        rows.append(row)
        points[(level, label)] = res["touchdown_point"]
        misses[(level, label)] = res["miss"]
        if rec_file is not None:
            color = PALETTE[len(points) % len(PALETTE)]
            for d in res.pop("drops"):
                log_drop(rec_file.rec, d["columns"], z_ground=d["z_ground"], system=d["system"],
                         prefix=f"eval/{level}/{label}/seed_{d['seed']}", color=color, wind_profile=d["wind"],
                         miss_m=d["miss"])
            log_touchdowns(rec_file.rec, f"eval/{level}/{label}/touchdowns", res["touchdown_point"], color)
        if not quiet:
            print(f"  {level:>14} {label:>10}: CEP50 {row['cep50_m']:.1f} m", file=sys.stderr)
    return rows, points, misses


def compare_rows(rows: list[dict], misses: dict) -> None:
    """Add to every row the bootstrap 95 % intervals of CEP50 and CEP90 and the paired sign test against the best
    controller of its level (lowest CEP50; same drops): ``cep50_ci95_m``, ``cep90_ci95_m``, ``best_controller``,
    ``closer_than_best``, ``farther_than_best``, ``sign_test_p_vs_best`` (None for the best itself)."""
    for r in rows:
        m = misses[(r["scenario"], r["controller"])]
        r["cep50_ci95_m"] = cep_interval(m, 0.5)
        r["cep90_ci95_m"] = cep_interval(m, 0.9)
    for level in dict.fromkeys(r["scenario"] for r in rows):
        level_rows = [r for r in rows if r["scenario"] == level]
        best = min(level_rows, key=lambda r: r["cep50_m"])
        for r in level_rows:
            r["best_controller"] = best["controller"]
            if r is best:
                r["closer_than_best"] = r["farther_than_best"] = 0
                r["sign_test_p_vs_best"] = None
                continue
            t = sign_test(misses[(level, r["controller"])], misses[(level, best["controller"])])
            r["closer_than_best"], r["farther_than_best"], r["sign_test_p_vs_best"] = t["closer"], t["farther"], t["p"]


def rows_csv(rows: list[dict]) -> str:
    """Result rows as CSV text, the keys of the first row as the header."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def markdown_table(rows: list[dict]) -> str:
    """The rows as a Markdown table (with the CEP50 interval and the sign test against the level's best), then the
    published anchors."""
    head = ("| scenario | controller | mean miss (m) | median (m) | CEP50 (m) | CEP50 95 % CI (m) | CEP90 (m) | "
            "<50 m | <100 m | v_down (m/s) | v_horiz (m/s) | actuations | vs best: closer / farther, p | wall (s) |")
    lines = [head, "|" + "---|" * 14]
    for r in rows:
        lo, hi = r["cep50_ci95_m"]
        vs = ("best" if r["sign_test_p_vs_best"] is None else
              f"{r['closer_than_best']} / {r['farther_than_best']}, p {r['sign_test_p_vs_best']:.2g}")
        lines.append(f"| {r['scenario']} | {r['controller']} | {r['mean_miss_m']:.1f} | {r['median_miss_m']:.1f} | "
                     f"{r['cep50_m']:.1f} | {lo:.1f}-{hi:.1f} | {r['cep90_m']:.1f} | {100 * r['within_50m']:.0f} % | "
                     f"{100 * r['within_100m']:.0f} % | {r['touchdown_vertical_mps']:.2f} | "
                     f"{r['touchdown_horizontal_mps']:.2f} | {r['actuations_per_drop']:.1f} | {vs} | "
                     f"{r['wall_s']:.1f} |")
    lines += ["", "| anchor (Dellicker, Benney & Brown 2001) | CEP (m) |", "|---|---|"]
    lines += [f"| {name} | {cep:.0f} |" for name, cep in ANCHORS]
    return "\n".join(lines) + "\n"


def landing_plot(points: dict, suite: Suite) -> bytes:
    """PNG bytes: touchdown scatter per (level, controller) with CEP50/CEP90 circles."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    levels = suite.levels
    labels = [c.label or c.name for c in suite.controllers]
    fig = Figure(figsize=(3.2 * len(labels), 3.2 * len(levels)), dpi=90)
    canvas = FigureCanvasAgg(fig)
    axes = fig.subplots(len(levels), len(labels), squeeze=False)
    a = np.linspace(0, 2 * np.pi, 120)
    for r, level in enumerate(levels):
        for c, label in enumerate(labels):
            ax = axes[r, c]
            p = points[(level, label)]
            miss = np.linalg.norm(p, axis=1)
            lim = max(150.0, float(np.quantile(miss, 0.95)) * 1.1)
            ax.scatter(p[:, 0], p[:, 1], s=4, alpha=0.6)
            for q, style in ((0.5, "g-"), (0.9, "r--")):
                rad = float(np.quantile(miss, q))
                ax.plot(rad * np.cos(a), rad * np.sin(a), style, lw=1, label=f"CEP{int(q * 100)} {rad:.0f} m")
            ax.plot(0, 0, "k+", ms=8)
            ax.set_xlim(-lim, lim)
            ax.set_ylim(-lim, lim)
            ax.set_aspect("equal")
            ax.set_title(f"{level} / {label}", fontsize=9)
            ax.legend(fontsize=7, loc="upper right")
            ax.tick_params(labelsize=7)
    fig.tight_layout()
    buf = io.BytesIO()
    canvas.print_png(buf)
    return buf.getvalue()
