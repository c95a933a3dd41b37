"""On-disk cache of unit-modulus elastic matrices: built once per machine, not per process.

Cold start: without it every new process -- a ``drainage run``, a Dask worker, an FMU
instance -- would rebuild the dense influence matrix (0.06-0.6 s). This module stores the
unit-modulus matrix ``S = K E*`` of :mod:`~drainage_model.physics.elastic_cache` in the user's cache
directory; the in-process LRU consults it on a miss and fills it after a build.

Location
    ``$DRAINAGE_CACHE_DIR/elastic/`` if the environment variable is set to a path, else the
    platform's user cache directory + ``drainage-model/elastic/``: ``$XDG_CACHE_HOME`` (or
    ``~/.cache``) on Linux and other POSIX systems, ``~/Library/Caches`` on macOS,
    ``%LOCALAPPDATA%`` on Windows. ``DRAINAGE_CACHE_DIR`` set to ``off``, ``0``, ``no``, ``false``
    or ``none`` (any case) disables the disk cache (nothing is read or written); an empty value
    counts as unset. The variable is read at every look-up, so it can change within a process.
    The numerics plans (:mod:`drainage_model.solver.plan_cache`) use the same rule
    (:func:`cache_dir`), in ``plans/``. Not ``platformdirs``: this module is imported inside
    the FMUs, which run in the importing tool's Python, so every runtime dependency must be
    installed in every FMU host; the three conventions are the few lines of
    ``_user_cache_root``, tested for each platform.

Key
    The file name is the sha256 of a canonical text naming everything ``S`` depends on: the
    format version :data:`FORMAT_VERSION`, the kernel version :data:`ELASTIC_KERNEL_VERSION`
    (bump it when the numerics of ``elastic_matrix.py`` or ``layered_kernel.py`` change) and,
    as a safety net for a forgotten bump, the sha256 of those two source files; the numpy and
    scipy versions, the machine type and numpy's enabled CPU features (the SIMD paths of numpy's
    ``log``/``sin`` and OpenBLAS's kernels are chosen by CPU, and may round differently, so a cache
    directory shared by unlike machines does not mix their bits); the model, ``nu`` and ``delta``
    (exact, as ``float.hex``; both omitted for ``"half_space"``, whose ``S`` depends on neither) and
    ``max_xi_points`` (``"layered"`` only: a smaller limit must still refuse the build); the node
    count and the sha256 of the nodes as float64 little-endian bytes.

Format
    ``np.savez`` (uncompressed; no pickled object) with ``S`` (float64 ``(n, n)``), ``r`` (the
    nodes) and ``key`` (the canonical text). A load (``allow_pickle=False``) is accepted only if
    the members are exactly these, ``key`` equals the expected text and ``r`` the grid byte for
    byte (so a hash collision or a stale file is never used), ``S`` has the right shape and dtype
    and is finite; the zip CRC catches a damaged payload. Anything else -- truncated, garbage,
    wrong key, NaN, unreadable -- is a miss: the matrix is rebuilt and the entry overwritten.
    Nothing here ever raises to the caller (one ``logging`` debug line per rejected file).

Writes
    To a unique temporary file in the same directory, then ``os.replace``: readers see either no
    file or a complete one, and concurrent writers of the same entry (Dask workers starting
    together) each replace it with identical content. No ``fsync``: a file cut short by a crash
    is rejected by the checks above. A missing, read-only or unwritable directory silently
    leaves the in-process cache alone in charge. Half-space grids below
    :data:`MIN_NODES_HALF_SPACE` nodes bypass the disk (their build is as fast as a load).
    Entries are never evicted: ~8 n^2 bytes each (0.33 MB at n = 201, 5.1 MB at n = 801);
    delete the directory to reclaim the space.

A matrix loaded from disk is bit-identical to a fresh build (tested), so results do not depend
on whether the cache was warm.
"""

from __future__ import annotations

import hashlib
import os
import sys
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np

__all__ = [
    "FORMAT_VERSION",
    "ELASTIC_KERNEL_VERSION",
    "MIN_NODES_HALF_SPACE",
    "cache_dir",
    "disk_cache_dir",
    "library_key",
    "write_npz_atomically",
    "entry_key",
    "entry_path",
    "load_unit_matrix",
    "store_unit_matrix",
]

#: Layout of the ``.npz`` entries (members and key text); bump when either changes.
FORMAT_VERSION = 1
#: Version of the elastic-kernel numerics; bump when ``elastic_matrix.py`` or
#: ``layered_kernel.py`` would produce different bits.
ELASTIC_KERNEL_VERSION = 1
#: Half-space grids with fewer nodes bypass the disk: their build (< 0.9 ms) is no slower
#: than a load (~0.5 ms, the zip overhead). A layered build costs >= 45 ms at any size (its xi
#: quadrature grows with r_max/delta, not n), so layered entries are always stored.
MIN_NODES_HALF_SPACE = 32

ENV_VAR = "DRAINAGE_CACHE_DIR"
_OFF = frozenset({"off", "0", "no", "false", "none"})
_APP = "drainage-model"
_SUBDIR = "elastic"
_MEMBERS = frozenset({"S", "r", "key"})
_LE_F8 = np.dtype("<f8")


def _debug(msg: str, *args: object) -> None:
    import logging

    logging.getLogger(__name__).debug(msg, *args)


def _user_cache_root() -> Path | None:
    """The platform's per-user cache directory (``None`` if there is no home directory)."""
    try:
        if sys.platform == "win32":
            base = os.environ.get("LOCALAPPDATA") or str(Path.home() / "AppData" / "Local")
            return Path(base)
        if sys.platform == "darwin":
            return Path.home() / "Library" / "Caches"
        xdg = os.environ.get("XDG_CACHE_HOME", "")
        # XDG Base Directory spec: a relative value is invalid and must be ignored
        return Path(xdg) if os.path.isabs(xdg) else Path.home() / ".cache"
    except (RuntimeError, KeyError, OSError):  # Path.home() without HOME/USERPROFILE/pwd entry
        return None


def cache_dir(subdir: str) -> Path | None:
    """Directory ``subdir`` of the package's disk cache (``DRAINAGE_CACHE_DIR`` or the user
    cache directory, see the module doc), or ``None`` when the disk cache is off. Not created
    here (the first write creates it)."""
    value = os.environ.get(ENV_VAR, "").strip()
    if value.lower() in _OFF:
        return None
    if value:
        return Path(os.path.abspath(os.path.expanduser(value))) / subdir
    root = _user_cache_root()
    return None if root is None else root / _APP / subdir


def disk_cache_dir() -> Path | None:
    """Directory of the elastic entries, or ``None`` when the disk cache is off (see module doc).

    Not created here (the first write creates it).
    """
    return cache_dir(_SUBDIR)


def library_key() -> str:
    """numpy and scipy versions, the machine type and numpy's CPU features: what can change
    the rounding of a computation with the same code and inputs."""
    return "numpy=" + _environment_key().split("numpy=", 1)[1]


@lru_cache(maxsize=1)
def _environment_key() -> str:
    """The part of the key that is fixed for the process: code and library versions, CPU."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    from . import elastic_matrix, layered_kernel

    src = hashlib.sha256()
    for mod in (elastic_matrix, layered_kernel):
        try:
            src.update(Path(mod.__file__).read_bytes())
        except (OSError, TypeError):  # no source file (frozen or zipped install)
            src.update(b"?")
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as feats
    except ImportError:  # numpy < 2
        try:
            from numpy.core._multiarray_umath import __cpu_features__ as feats
        except ImportError:
            feats = {}
    cpu = ",".join(sorted(k for k, v in feats.items() if v))
    try:  # the installed version, without importing scipy (~0.15 s)
        scipy_version = version("scipy")
    except PackageNotFoundError:
        import scipy

        scipy_version = scipy.__version__
    return (f"format={FORMAT_VERSION}\nkernel={ELASTIC_KERNEL_VERSION}\n"
            f"kernel_source={src.hexdigest()}\nnumpy={np.__version__}\n"
            f"scipy={scipy_version}\nmachine={platform.machine()}\n"
            f"cpu={hashlib.sha256(cpu.encode()).hexdigest()[:16]}\n")


def _worth_it(r: np.ndarray, model: str) -> bool:
    return model == "layered" or r.size >= MIN_NODES_HALF_SPACE


def _grid_bytes(r: np.ndarray) -> bytes:
    return np.ascontiguousarray(r, dtype=_LE_F8).tobytes()


def entry_key(r: np.ndarray, model: str, poisson_ratio: float, thickness: float | None,
              max_xi_points: int) -> str:
    """Canonical key text of the entry for these inputs (its sha256 names the file)."""
    lines = [f"drainage-model elastic unit-modulus matrix\n{_environment_key()}model={model}\n"]
    if model == "layered":
        lines.append(f"nu={float(poisson_ratio).hex()}\ndelta={float(thickness).hex()}\n"
                     f"max_xi_points={int(max_xi_points)}\n")
    lines.append(f"n={r.size}\ngrid={hashlib.sha256(_grid_bytes(r)).hexdigest()}\n")
    return "".join(lines)


def entry_path(directory: Path, key: str) -> Path:
    """``directory / <sha256 of key>.npz``."""
    return directory / (hashlib.sha256(key.encode()).hexdigest() + ".npz")


def load_unit_matrix(r: np.ndarray, model: str, poisson_ratio: float, thickness: float | None,
                     max_xi_points: int) -> np.ndarray | None:
    """``S`` from the disk cache, or ``None`` (off, absent, or any check failed). Never raises."""
    directory = disk_cache_dir()
    if directory is None or not _worth_it(r, model):
        return None
    try:
        key = entry_key(r, model, poisson_ratio, thickness, max_xi_points)
        path = entry_path(directory, key)
        with np.load(path, allow_pickle=False) as z:
            if set(z.files) != _MEMBERS:
                raise ValueError(f"members {sorted(z.files)}")
            stored_key = z["key"]
            if stored_key.dtype.kind != "U" or stored_key.shape != () or str(stored_key) != key:
                raise ValueError("key mismatch")
            rr = z["r"]
            if rr.dtype != _LE_F8 or rr.shape != r.shape or rr.tobytes() != _grid_bytes(r):
                raise ValueError("grid mismatch")
            S = z["S"]
        n = r.size
        if S.dtype != _LE_F8 or S.shape != (n, n) or not np.isfinite(S).all():
            raise ValueError(f"bad matrix (dtype {S.dtype}, shape {S.shape})")
    except FileNotFoundError:
        return None
    except Exception as exc:  # noqa: BLE001  (a damaged cache must never fail a run)
        _debug("ignoring elastic cache entry for n=%d (%s: %s); rebuilding", r.size,
               type(exc).__name__, exc)
        return None
    return np.ascontiguousarray(S, dtype=np.float64)  # no-op on little-endian machines


def store_unit_matrix(r: np.ndarray, model: str, poisson_ratio: float, thickness: float | None,
                      max_xi_points: int, S: np.ndarray) -> bool:
    """Write ``S`` atomically (temporary file + ``os.replace``); ``True`` if written.

    Never raises."""
    directory = disk_cache_dir()
    if directory is None or not _worth_it(r, model):
        return False
    try:
        key = entry_key(r, model, poisson_ratio, thickness, max_xi_points)
        write_npz_atomically(entry_path(directory, key), S=np.asarray(S, dtype=_LE_F8),
                             r=np.asarray(r, dtype=_LE_F8), key=np.array(key))
        return True
    except Exception as exc:  # noqa: BLE001  (an unwritable cache falls back to memory)
        _debug("elastic cache not written to %s (%s: %s)", directory, type(exc).__name__, exc)
        return False


def write_npz_atomically(path: Path, **members: np.ndarray) -> None:
    """``np.savez`` to a unique temporary file beside ``path``, then ``os.replace``: readers
    see no file or a complete one; concurrent writers of one entry each replace it whole. The
    directory is created; errors propagate (the temporary file is removed)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + path.stem[:16] + ".", suffix=".tmp",
                               dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **members)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
