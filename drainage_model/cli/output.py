"""The output directory of a command (``--output DIR``): created only to write, removed again
(what it created, nothing else) when the command fails."""

from __future__ import annotations

import errno
import os
from pathlib import Path


class OutputDir:
    """An output directory (``--output DIR``) that exists only if something was written.

    :meth:`check` (before a long run) refuses a path that cannot become a writable directory
    (a file in the way, no permission) without creating anything; :meth:`file` creates the
    missing directories on the first write and records the files that did not exist;
    :meth:`rollback` (after a failure or Ctrl-C) removes those files and the directories this
    object created, innermost first, and never anything that existed before. ``None`` as the
    path: no output (every method is a no-op).
    """

    def __init__(self, path: str | os.PathLike[str] | None) -> None:
        self.root = Path(path) if path is not None else None
        self._made_dirs: list[Path] = []
        self._new_files: list[Path] = []

    def check(self) -> None:
        """Raise :class:`OSError` (reported as exit 2) if ``root`` cannot be written."""
        if self.root is None:
            return
        existing = self.root
        while not existing.exists() and existing != existing.parent:
            existing = existing.parent
        if not existing.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(existing))
        if not os.access(existing, os.W_OK | os.X_OK):
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(existing))

    def file(self, name: str) -> Path:
        """``root / name``, creating ``root`` (and its missing parents) first."""
        assert self.root is not None
        missing = []
        d = self.root
        while not d.exists() and d != d.parent:
            missing.append(d)
            d = d.parent
        for d in reversed(missing):
            d.mkdir()
            self._made_dirs.append(d)
        target = self.root / name
        if not target.exists():
            self._new_files.append(target)
        return target

    def rollback(self) -> None:
        """Remove what this object created (files first, then empty directories)."""
        for f in reversed(self._new_files):
            try:
                f.unlink()
            except OSError:
                pass
        for d in reversed(self._made_dirs):
            try:
                d.rmdir()
            except OSError:  # not empty: something else wrote there
                pass
        self._new_files.clear()
        self._made_dirs.clear()
