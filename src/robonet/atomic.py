"""Atomic file writes: write to a temporary file beside the target, then rename over it.

Temporary names are ``.<target name>.<writer's pid>.<random><suffix>``: hidden, never
matching ``*.hdf5``, and telling :func:`remove_stale` whose they were after a crash.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = ".tmp") -> Iterator[str]:
    """Yield a temporary path beside ``path``; on success it replaces ``path``, on error it goes.

    Readers therefore see the old file or the complete new one, never a half-written one.
    ``suffix`` keeps the extension for writers that choose the format by it.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=temp_prefix(target.name), suffix=suffix, dir=target.parent)
    os.close(fd)
    try:
        yield tmp
        # mkstemp makes the file private (0600); the result should get the usual permissions.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; on success it takes ``path``'s place (a folder
    already there is removed just before), on error it goes. Its name is
    :func:`temp_prefix`'s, so :func:`remove_stale` clears it after a crash."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=temp_prefix(target.name), dir=target.parent))
    try:
        yield tmp
        if target.exists():
            shutil.rmtree(target)
        os.replace(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def is_url(path: str | os.PathLike) -> bool:
    """Whether ``path`` is an fsspec URL rather than a local path."""
    return "://" in os.fspath(path)


def process_own(path: str | os.PathLike) -> bool:
    """Whether ``path`` is on a ``memory://`` file system: this process's own, which no worker
    process (local or on a cluster) can see, so jobs on it run in this process."""
    return os.fspath(path).startswith("memory://")


def write_bytes(target: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``target`` atomically, a local path or an fsspec URL (``memory://``,
    ``s3://``...): to a temporary name beside it, then renamed over it."""
    target = os.fspath(target)
    if not is_url(target):
        with atomic_path(target) as tmp:
            Path(tmp).write_bytes(data)
        return
    import fsspec  # only for URLs: the models import this module and know no file systems

    fs, path = fsspec.core.url_to_fs(target)
    parent, name = os.path.split(path)
    fs.makedirs(parent, exist_ok=True)
    tmp = f"{parent}/{temp_prefix(name)}tmp"
    try:
        fs.pipe_file(tmp, data)
        fs.mv(tmp, path)
    except BaseException:
        with contextlib.suppress(Exception):
            fs.rm(tmp)
        raise


def temp_prefix(name: str) -> str:
    """The prefix of this process's temporary files (or folders) for ``name``."""
    return f".{name}.{os.getpid()}."


_TEMP = re.compile(r"\.(?P<name>.+)\.(?P<pid>\d+)\.[^.]+(\.\w+)?")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's process
    return True


def remove_stale(folder: str | os.PathLike) -> int:
    """Remove the temporary files and folders in ``folder`` left by writers on this machine
    that were killed (their process is gone); returns how many. Live writers' are kept."""
    removed = 0
    with contextlib.suppress(FileNotFoundError):
        for entry in os.scandir(folder):
            match = _TEMP.fullmatch(entry.name)
            if match is None or _alive(int(match["pid"])):
                continue
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(entry.path, ignore_errors=True)
            else:
                Path(entry.path).unlink(missing_ok=True)
            removed += 1
    return removed
