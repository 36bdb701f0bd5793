"""Monte Carlo sweeps over scenario fields (``chute sweep``): touchdown dispersion and CEP against, say, the wind
speed and the release altitude.

``--param KEY=a:b:n`` (repeatable) gives a scenario field by its dotted path and n values from a to b; the sweep
flies ``--drops`` seeded drops (seeds ``seed``.. ``seed + drops - 1``, the same in every cell) with one controller
in every cell of the grid of all parameters, the value set as an override (an explicit value wins over the
scenario's per-episode randomisation of that field, :func:`chute_env.scenario.apply_overrides`). Cells and their
chunks of seeds are tasks for any executor (:mod:`chute_env.executor`), so the result is the same serial, in
processes or on Ray. It writes ``sweep.json`` (every cell: its values and the benchmark metrics with bootstrap
intervals), ``sweep.csv``, ``sweep.md`` and ``sweep.png`` (CEP50 and CEP90 against the first parameter, a line per
value of the second) as one folder, swapped in whole.
"""

from __future__ import annotations

import io
import itertools
import json
import math

import numpy as np

from chute_env.eval.benchmark import ControllerEntry, fly_groups, metrics, rows_csv
from chute_env.eval.statistics import cep_interval
from chute_env.fileio import check_output_folder, replace_folder, write_file
from chute_env.params import ConfigError, deep_merge, parse_overrides
from chute_env.scenario import load_scenario

SWEEP_FOLDER = {"marker": "sweep.json", "what": "a sweep result folder"}
MAX_CELLS = 10_000


def parse_param(text: str) -> tuple[str, np.ndarray]:
    """``KEY=a:b:n`` as (dotted key, n values from a to b)."""
    key, sep, spec = text.partition("=")
    parts = spec.split(":")
    try:
        if not sep or not key or len(parts) != 3:
            raise ValueError
        a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise ConfigError(f"--param {text!r}: expected KEY=a:b:n (e.g. wind.speed_ref_mps=4:16:4)") from None
    if not (math.isfinite(a) and math.isfinite(b) and 1 <= n <= 1000):
        raise ConfigError(f"--param {text!r}: a and b finite numbers, n in [1, 1000]")
    return key, np.linspace(a, b, n)


def _override(key: str, value: float) -> dict:
    return parse_overrides([f"{key}={float(value)!r}"])


def sweep_cells(scenario: str, params: list[tuple[str, np.ndarray]]) -> list[dict]:
    """Every cell of the grid as {key: value}; each checked by loading the scenario with it (a bad key or value is
    an error naming it)."""
    keys = [k for k, _ in params]
    if len(set(keys)) != len(keys):
        raise ConfigError(f"--param: a key is given twice ({keys})")
    cells = [dict(zip(keys, (float(v) for v in vals), strict=True))
             for vals in itertools.product(*(v for _, v in params))]
    if len(cells) > MAX_CELLS:
        raise ConfigError(f"--param: {len(cells)} cells; at most {MAX_CELLS}")
    for key, values in params:
        for v in (values[0], values[-1]):
            load_scenario(scenario, _override(key, v))
    return cells or [{}]


def _overrides(cell: dict) -> dict:
    out: dict = {}
    for k, v in cell.items():
        out = deep_merge(out, _override(k, v))
    return out


def run_sweep(scenario: str, entry: ControllerEntry, params: list[tuple[str, np.ndarray]], *, drops: int, seed: int,
              out, batch_size: int = 50, chunk: int | None = None, executor=None, trust: bool = False,
              pinned_sha256=(), progress=None) -> dict:
    """The sweep (module docstring); returns the content of sweep.json."""
    out = check_output_folder(out, **SWEEP_FOLDER)
    cells = sweep_cells(scenario, params)
    flown = fly_groups([(scenario, entry, _overrides(cell)) for cell in cells], list(range(seed, seed + drops)),
                       batch_size=batch_size, chunk=chunk, executor=executor, progress=progress, trust=trust,
                       pinned=pinned_sha256)
    rows, points = [], []
    for cell, (res, wall) in zip(cells, flown, strict=True):
        row = cell | metrics(res) | {"cep50_ci95_m": cep_interval(res["miss"], 0.5),
                                     "cep90_ci95_m": cep_interval(res["miss"], 0.9),
                                     "wall_s": wall}
        rows.append(row)
        points.append(res["touchdown_point"].tolist())
    result = {"scenario": scenario, "controller": entry.model_dump(), "drops": drops, "seed": seed,
              "params": {k: v.tolist() for k, v in params}, "cells": rows, "touchdown_points_m": points}
    keys = [k for k, _ in params]
    texts = {"sweep.json": json.dumps(result, indent=2) + "\n", "sweep.csv": rows_csv(rows),
             "sweep.md": _markdown(rows, keys), "sweep.png": _plot(rows, keys)}
    with replace_folder(out, **SWEEP_FOLDER) as tmp:
        for name, data in texts.items():
            write_file(tmp / name, data)
    return result


def _markdown(rows: list[dict], keys: list[str]) -> str:
    head = "| " + " | ".join(keys) + " | CEP50 (m) | CEP50 95 % CI (m) | CEP90 (m) | <100 m | v_horiz (m/s) |"
    lines = [head, "|" + "---|" * (len(keys) + 5)]
    for r in rows:
        lo, hi = r["cep50_ci95_m"]
        lines.append("| " + " | ".join(f"{r[k]:g}" for k in keys) + f" | {r['cep50_m']:.1f} | {lo:.1f}-{hi:.1f} | "
                     f"{r['cep90_m']:.1f} | {100 * r['within_100m']:.0f} % | {r['touchdown_horizontal_mps']:.2f} |")
    return "\n".join(lines) + "\n"


def _plot(rows: list[dict], keys: list[str]) -> bytes:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    if not keys:
        ax.bar(["CEP50", "CEP90"], [rows[0]["cep50_m"], rows[0]["cep90_m"]])
    else:
        groups = dict.fromkeys(r.get(keys[1]) for r in rows) if len(keys) > 1 else {None: None}
        for g in groups:
            rs = [r for r in rows if len(keys) < 2 or r[keys[1]] == g]
            x = [r[keys[0]] for r in rs]
            tag = "" if g is None else f" ({keys[1]} = {g:g})"
            ax.plot(x, [r["cep50_m"] for r in rs], "o-", label="CEP50" + tag)
            ax.plot(x, [r["cep90_m"] for r in rs], "s--", label="CEP90" + tag)
        ax.set_xlabel(keys[0])
        ax.legend(fontsize=7)
    ax.set_ylabel("m")
    ax.grid(alpha=0.3)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()
