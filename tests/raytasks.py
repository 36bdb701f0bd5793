"""Task functions for the Ray tests, importable on the workers (the tests ship this folder as ``py_modules``)."""

import os
from pathlib import Path

from chute_env.eval.benchmark import fly_chunk


def die_once_then_fly(job):
    """The first call in the whole cluster kills its worker process (as a crash would); every later one flies."""
    marker = Path(os.environ["CHUTE_TEST_DIE_ONCE"])
    try:
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return fly_chunk(job)
    os.close(fd)
    os._exit(1)


def node_and_fly(job):
    """The Ray node this task ran on, with the chunk flown there (after a pause, so that tasks spread)."""
    import time

    import ray

    time.sleep(1.0)
    return ray.get_runtime_context().get_node_id(), fly_chunk(job)
