"""Atomic file writes: a file under its final name is always a complete one.

:func:`atomic_path` hands out a temporary path in the target's own directory (``.NAME.PID.tmp``,
hidden, never a name a reader looks for); when the block succeeds the data are flushed to the
disk (``fsync``) and the temporary file is renamed over the target with :func:`os.replace`
(atomic on POSIX and Windows within one file system), then the directory entry is synced. If
the block raises (a full disk, a read-only file system, Ctrl-C) the temporary file is removed
and the target is left as it was; a process killed outright leaves at most the hidden temporary
file. An :class:`OSError` raised while writing names the target path (a failed ``write`` carries
no file name of its own), so the user reads which file could not be written.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO

__all__ = ["TEMP_SUFFIX", "atomic_path", "atomic_open", "remove_stale_temporaries"]

PathLike = str | os.PathLike[str]

#: Suffix of the temporary files (see :func:`remove_stale_temporaries`).
TEMP_SUFFIX = ".tmp"


def _temporary(target: Path) -> Path:
    return target.with_name(f".{target.name}.{os.getpid()}{TEMP_SUFFIX}")


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(directory: Path) -> None:
    """Make the rename durable (POSIX); directories cannot be opened on Windows: skipped."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _named(exc: OSError, target: Path) -> OSError:
    """``exc`` as raised by the write, with ``target`` as its file name."""
    if exc.filename is not None and Path(exc.filename) != _temporary(target):
        return exc
    new = type(exc)(exc.errno, exc.strerror or str(exc), str(target))
    return new


@contextlib.contextmanager
def atomic_path(path: PathLike, *, durable: bool = True) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success move it to ``path`` atomically.

    For writers that take a path (``xarray.Dataset.to_netcdf``, ``numpy.savez``). With
    ``durable`` the file and its directory entry are synced to the disk before the block
    returns (the write survives a power cut, not only a killed process)."""
    target = Path(path)
    tmp = _temporary(target)
    try:
        yield tmp
        if durable:
            _fsync_file(tmp)
        os.replace(tmp, target)
    except OSError as exc:
        _discard(tmp)
        raise _named(exc, target) from None
    except BaseException:
        _discard(tmp)
        raise
    if durable:
        _fsync_dir(target.parent)


@contextlib.contextmanager
def atomic_open(path: PathLike, mode: str = "w", *, durable: bool = True,
                **kwargs) -> Iterator[IO]:
    """``open(path, mode, **kwargs)`` that writes a temporary file and renames it over
    ``path`` when the block succeeds (see :func:`atomic_path`). ``mode``: ``"w"`` or
    ``"wb"``."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open: mode = {mode!r} is invalid: must be 'w' or 'wb'")
    with atomic_path(path, durable=durable) as tmp, open(tmp, mode, **kwargs) as fh:
        yield fh
        fh.flush()


def _discard(tmp: Path) -> None:
    with contextlib.suppress(OSError):
        tmp.unlink()


def remove_stale_temporaries(directory: PathLike) -> int:
    """Remove the temporary files that killed writers left in ``directory`` (hidden files
    ending in ``.PID.tmp`` whose process no longer runs); returns how many."""
    removed = 0
    d = Path(directory)
    if not d.is_dir():
        return 0
    for f in d.glob(f".*{TEMP_SUFFIX}"):
        pid = f.name[: -len(TEMP_SUFFIX)].rpartition(".")[2]
        if not pid.isdigit() or (int(pid) != os.getpid() and _alive(int(pid))):
            continue
        with contextlib.suppress(OSError):
            f.unlink()
            removed += 1
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # exists, owned by someone else
        return True
    return True
