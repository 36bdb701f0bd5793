"""Serial against local processes and local Ray on one suite (a benchmark, not a test):
``python -m chute_env.eval.scale_bench [--drops 200] [--chunk 25]``.

One level (``landing``) with the MPC, the project's most expensive controller; the same drops on every executor
(the rows are checked equal), the wall time of each and the per-task overhead. The serial run uses numba's threads
on every core (the default); it is also timed on one thread (``serial_one_thread_wall_s``), the baseline a worker
process has, since each worker runs the kernels on one thread. The overhead per task is therefore the executor's
wall time minus the one-thread serial time divided by the workers, times the workers, over the number of tasks:
what the executor costs beyond perfect division of the one-thread work. ``ideal_speedup`` is that perfect
division against the default serial run (its wall time x workers / the one-thread wall time): no executor of
one-thread workers can beat it on this machine.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path

import numba

from chute_env.cli_options import Parser
from chute_env.eval.benchmark import Suite, run_suite
from chute_env.executor import make_executor


def main() -> None:
    ap = Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--drops", type=int, default=200)
    ap.add_argument("--chunk", type=int, default=25)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    suite = Suite(levels=["landing"], controllers=[{"name": "mpc"}], drops=args.drops, seed=10000,
                  batch_size=args.chunk)
    out = {"drops": args.drops, "chunk": args.chunk, "workers": args.workers}
    rows: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        threads = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            t0 = time.perf_counter()
            res = run_suite(suite, Path(tmp) / "one", quiet=True, chunk=args.chunk)
            out["serial_one_thread_wall_s"] = round(time.perf_counter() - t0, 2)
        finally:
            numba.set_num_threads(threads)
        rows["serial_one_thread"] = [{k: v for k, v in r.items() if k != "wall_s"} for r in res["results"]]
        for kind in ("serial", "processes", "ray"):
            with make_executor(kind, workers=None if kind == "serial" else args.workers) as ex:
                if kind != "serial":  # warm the workers (numba loads its kernels once per process)
                    run_suite(suite.model_copy(update={"drops": args.chunk * args.workers}), Path(tmp) / f"w{kind}",
                              quiet=True, executor=ex, chunk=args.chunk)
                t0 = time.perf_counter()
                res = run_suite(suite, Path(tmp) / kind, quiet=True, executor=ex, chunk=args.chunk)
                out[f"{kind}_wall_s"] = round(time.perf_counter() - t0, 2)
            rows[kind] = [{k: v for k, v in r.items() if k != "wall_s"} for r in res["results"]]
    out["rows_identical"] = rows["serial"] == rows["serial_one_thread"] == rows["processes"] == rows["ray"]
    tasks = -(-args.drops // args.chunk)
    for kind in ("processes", "ray"):
        out[f"{kind}_speedup"] = round(out["serial_wall_s"] / out[f"{kind}_wall_s"], 2)
        out[f"{kind}_speedup_vs_one_thread"] = round(out["serial_one_thread_wall_s"] / out[f"{kind}_wall_s"], 2)
        out[f"{kind}_overhead_per_task_s"] = round(
            (out[f"{kind}_wall_s"] - out["serial_one_thread_wall_s"] / args.workers) * args.workers / tasks, 3)
    out["serial_threads_speedup"] = round(out["serial_one_thread_wall_s"] / out["serial_wall_s"], 2)
    out["ideal_speedup"] = round(out["serial_wall_s"] * args.workers / out["serial_one_thread_wall_s"], 2)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
