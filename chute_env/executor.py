"""Where a sweep's chunks run: in this process (the default), in local worker processes, or as Ray tasks.

Every sweep in the project (``chute eval``, the sysid study, ``chute sweep``) cuts its work into seeded chunks and
maps one importable function over them through :func:`make_executor`; each chunk carries its own seeds, so the
result is the same whichever executor runs it and however many workers it has (tested bit for bit). Results come
back in the order of the chunks. Ctrl-C cancels what has not finished (Ray: ``ray.cancel``; processes: the pool
is terminated, running tasks included) and re-raises, so no partial result is written.

Ray (``pip install 'chute-env[ray]'``): without an address a private local instance is started
(``address="local"``, one CPU per worker, no dashboard) and shut down again; with ``--address HOST:PORT`` (or
``auto``) the sweep runs on that cluster, whose nodes must have chute-env installed (docs/scale-out.md). A task
whose worker dies is retried (up to 3 times); the chunk's seeds make the retry give the same result.
"""

from __future__ import annotations

import functools
import multiprocessing
import os
from collections.abc import Callable, Sequence

EXECUTORS = ("serial", "processes", "ray")
TASK_RETRIES = 3


class ExecutorError(ValueError):
    """An executor cannot be used as asked (Ray missing, a bad address or worker count)."""


def progress_printer(what: str, *, quiet: bool = False):
    """A progress callback (done, total) for :meth:`map`: a bar (tqdm) on a terminal, a plain line per finished
    task otherwise (logs, CI), nothing when quiet."""
    import sys

    if quiet:
        return None
    if sys.stderr.isatty():
        from tqdm import tqdm

        bar = {}

        def on_tty(done: int, total: int) -> None:
            if "bar" not in bar:
                bar["bar"] = tqdm(total=total, desc=what, unit="task", file=sys.stderr)
            bar["bar"].update(done - bar["bar"].n)
            if done == total:
                bar["bar"].close()

        return on_tty

    def plain(done: int, total: int) -> None:
        print(f"{what}: {done}/{total} tasks", file=sys.stderr, flush=True)

    return plain


def _progress(progress, done: int, total: int) -> None:
    if progress is not None:
        progress(done, total)


class _Closing:
    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class SerialExecutor(_Closing):
    kind = "serial"

    def map(self, fn: Callable, jobs: Sequence, progress=None) -> list:
        out = []
        for k, job in enumerate(jobs):
            out.append(fn(job))
            _progress(progress, k + 1, len(jobs))
        return out

    def close(self) -> None:
        pass


def _leave_ctrl_c_to_the_driver() -> None:
    """Workers ignore SIGINT (a terminal's Ctrl-C reaches the whole process group): the driver cancels the pool."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def one_thread(fn: Callable, job):
    """``fn(job)`` with the compiled kernels on one thread: a worker is one CPU of the pool (the serial run's
    batches use all cores through numba's threads; two such workers on two cores would fight for them)."""
    import numba

    numba.set_num_threads(1)
    return fn(job)


def _call_indexed(fn: Callable, item: tuple):
    k, job = item
    return k, one_thread(fn, job)


class ProcessExecutor(_Closing):
    kind = "processes"

    def __init__(self, workers: int) -> None:
        self.pool = multiprocessing.get_context("spawn").Pool(workers, initializer=_leave_ctrl_c_to_the_driver)

    def map(self, fn: Callable, jobs: Sequence, progress=None) -> list:
        out = [None] * len(jobs)
        try:
            for n, (k, result) in enumerate(self.pool.imap_unordered(functools.partial(_call_indexed, fn),
                                                                     list(enumerate(jobs))), start=1):
                out[k] = result
                _progress(progress, n, len(jobs))
        except BaseException:
            self.pool.terminate()  # the running tasks too: Ctrl-C stops the work, not only the waiting
            raise
        return out

    def close(self) -> None:
        self.pool.close()
        self.pool.join()


def _import_ray():
    try:
        import ray
    except ImportError:
        raise ExecutorError("--ray needs Ray, which is not installed: pip install 'chute-env[ray]'") from None
    return ray


class RayExecutor(_Closing):
    kind = "ray"

    def __init__(self, address: str | None = None, num_cpus: int | None = None) -> None:
        self.ray = ray = _import_ray()
        self.started = False
        if not ray.is_initialized():
            if address is None:
                os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")  # loopback only on Linux
                os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
                ray.init(address="local", num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
            else:
                try:
                    ray.init(address=address, log_to_driver=False)
                except (ConnectionError, ValueError, RuntimeError) as exc:
                    raise ExecutorError(f"--address {address}: cannot connect to a Ray cluster there: "
                                        f"{' '.join(str(exc).split())[:200]}") from None
            self.started = True

    def map(self, fn: Callable, jobs: Sequence, progress=None) -> list:
        ray = self.ray
        remote = ray.remote(num_cpus=1, max_retries=TASK_RETRIES)(one_thread)
        refs = [remote.remote(fn, job) for job in jobs]
        index = {ref: k for k, ref in enumerate(refs)}
        out, pending = [None] * len(refs), list(refs)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    out[index[ref]] = ray.get(ref)
                _progress(progress, len(refs) - len(pending), len(refs))
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
        return out

    def close(self) -> None:
        if self.started:
            self.ray.shutdown()


def make_executor(kind: str = "serial", *, workers: int | None = None, address: str | None = None):
    """An executor by name (:data:`EXECUTORS`); ``workers``: local processes or local Ray CPUs (default: all
    cores); ``address``: an existing Ray cluster. Use it as a context manager or call ``close()``."""
    if kind not in EXECUTORS:
        raise ExecutorError(f"executor {kind!r}: allowed {list(EXECUTORS)}")
    if workers is not None and not (isinstance(workers, int) and 1 <= workers <= 4096):
        raise ExecutorError(f"workers = {workers!r}: allowed an integer in [1, 4096]")
    if kind == "serial":
        return SerialExecutor()
    if kind == "processes":
        return ProcessExecutor(workers or os.cpu_count() or 1)
    return RayExecutor(address, workers)


def chunks(seq: Sequence, size: int) -> list:
    """``seq`` cut into consecutive pieces of ``size`` (the last may be shorter)."""
    if not (isinstance(size, int) and size >= 1):
        raise ExecutorError(f"chunk = {size!r}: allowed an integer >= 1")
    return [seq[k:k + size] for k in range(0, len(seq), size)]
