"""Writing files without ever leaving a partial one: write beside the target, then rename over it."""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def _umask_mode() -> int:
    return 0o666 & ~_umask_dir()


def temp_beside(path: Path, suffix: str = "") -> Path:
    """A new empty temporary file in path's folder, with the permissions a normal open() would give."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    os.chmod(tmp, _umask_mode())
    return Path(tmp)


def write_file(path: Path, data: bytes | str) -> None:
    """Write a whole file (text as UTF-8): the writer of atomic_write and of the files put into a replace_folder."""
    with open(path, "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode("utf-8"))


def sha256_of(path: Path) -> str:
    """Hex sha256 of a file's bytes, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def atomic_write(path: str | Path, data: bytes | str) -> Path:
    """Write data to path atomically (the old file, if any, stays intact until the new one is complete)."""
    path = Path(path)
    tmp = temp_beside(path)
    try:
        write_file(tmp, data)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


class OutputFolderError(ValueError):
    """An output folder cannot be written where it was asked for; the message names the path."""


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    elif path.exists() or path.is_symlink():
        path.unlink(missing_ok=True)


def check_output_folder(path: str | Path, *, marker: str, what: str, option: str = "--out") -> Path:
    """Refuse an output folder before any work is done: an existing file, or an existing folder that holds
    something else than an earlier output of this kind (no ``marker`` file in it), would be clobbered."""
    path = Path(path)
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputFolderError(f"{option} {path}: {parent} is a file, not a folder")
            break
    if path.exists() and not path.is_dir():
        raise OutputFolderError(f"{option} {path}: exists and is not a folder")
    if path.is_dir() and any(path.iterdir()) and not (path / marker).is_file():
        raise OutputFolderError(f"{option} {path}: exists and is not {what} (no {marker}); it would be replaced as a "
                                "whole, so give a new or empty folder")
    return path


@contextmanager
def replace_folder(path: str | Path, *, marker: str, what: str, option: str = "--out") -> Iterator[Path]:
    """Build an output folder as a whole: yield a new hidden folder beside ``path`` to write into, and only when
    the block ends without an exception swap it in for ``path`` (an earlier output there is replaced whole).

    On any exception (Ctrl-C, SIGTERM via :class:`Terminated`, ENOSPC ...) the new folder is removed and ``path``
    is left exactly as it was. See :func:`check_output_folder` for what may be replaced.
    """
    path = check_output_folder(path, marker=marker, what=what, option=option)
    created = [d for d in path.parents if not d.exists()]  # deepest first; removed again if nothing is swapped in
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.new-", dir=path.parent))
    os.chmod(tmp, 0o777 & ~_umask_dir())
    old = None
    try:
        yield tmp
        if not (tmp / marker).is_file():
            raise RuntimeError(f"replace_folder: the new {path} lacks its {marker}")  # a bug, never user input
        try:
            if path.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{path.name}.old-", dir=path.parent))
                os.rename(path, old / "folder")
            os.rename(tmp, path)
        except BaseException:
            if old is not None and (old / "folder").exists() and not path.exists():
                os.rename(old / "folder", path)  # the earlier output back in place
            raise
    except BaseException:
        _remove(tmp)  # before the parents it sits in
        for d in created:
            try:
                d.rmdir()
            except OSError:
                break
        raise
    finally:
        _remove(tmp)
        if old is not None:
            _remove(old)


def _umask_dir() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that every ``finally`` (temporary files, partial folders) runs."""
