"""Writing files without ever leaving a partial one: write beside the target, then rename over it."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def temp_beside(path: Path, suffix: str = "") -> Path:
    """A new empty temporary file in path's folder, with the permissions a normal open() would give."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    os.chmod(tmp, _umask_mode())
    return Path(tmp)


def atomic_write(path: str | Path, data: bytes | str) -> Path:
    """Write data to path atomically (the old file, if any, stays intact until the new one is complete)."""
    path = Path(path)
    tmp = temp_beside(path)
    try:
        with open(tmp, "wb" if isinstance(data, bytes) else "w") as f:
            f.write(data)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
