"""The output directory of a command (``--output DIR``): created only to write, and on failure
emptied of what the command created (files and the directories it made), nothing else."""

from __future__ import annotations

import errno
import os
from pathlib import Path


class OutputDir:
    """An output directory (``--output DIR``) that exists only if something was written.

    :meth:`check` (before a long run) refuses a path that cannot become a writable directory
    (a file in the way, no permission) without creating anything; :meth:`file` creates the
    missing directories on the first write and records the files that did not exist;
    :meth:`make` creates the directory for a writer that fills it itself (what it adds is new);
    :meth:`rollback` removes those files and the directories this object created, innermost
    first, and never anything that existed before. Used as a context manager, a command that
    raises (an error, Ctrl-C) rolls back on the way out. ``None`` as the path: no output
    (every method is a no-op).
    """

    def __init__(self, path: str | os.PathLike[str] | None) -> None:
        self.root = Path(path) if path is not None else None
        self._made_dirs: list[Path] = []
        self._new_files: list[Path] = []
        self._before: set[Path] | None = None  # what a tree given out by make() held

    def __enter__(self) -> OutputDir:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:  # a failed or interrupted command leaves nothing of its own
            self.rollback()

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

    def _create(self) -> None:
        assert self.root is not None
        missing = []
        d = self.root
        while not d.exists() and d != d.parent:
            missing.append(d)
            d = d.parent
        for d in reversed(missing):
            d.mkdir()
            self._made_dirs.append(d)

    def file(self, name: str) -> Path:
        """``root / name``, creating ``root`` (and its missing parents) first."""
        self._create()
        assert self.root is not None
        target = self.root / name
        if not target.exists():
            self._new_files.append(target)
        return target

    def make(self) -> Path:
        """``root``, created (with its missing parents) for a writer that fills it itself:
        on rollback everything under it that was not there now is removed."""
        assert self.root is not None
        self.check()
        if self._before is None:
            self._before = set(self.root.rglob("*")) if self.root.is_dir() else set()
        self._create()
        return self.root

    def rollback(self) -> None:
        """Remove what this object created (files first, then empty directories)."""
        added = []
        if self._before is not None and self.root is not None and self.root.is_dir():
            added = [p for p in self.root.rglob("*") if p not in self._before]
        for f in [*reversed(self._new_files), *(p for p in added if not p.is_dir())]:
            try:
                f.unlink()
            except OSError:
                pass
        made = [*sorted((p for p in added if p.is_dir()), key=lambda p: -len(p.parts)),
                *reversed(self._made_dirs)]
        for d in made:
            try:
                d.rmdir()
            except OSError:  # not empty: something else wrote there
                pass
        self._new_files.clear()
        self._made_dirs.clear()
        self._before = None
