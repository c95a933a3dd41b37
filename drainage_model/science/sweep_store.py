"""The finished cases of a sweep, kept on disk as they finish, so that a sweep can resume.

Layout of a sweep's output directory ``DIR`` while the sweep is not complete::

    DIR/cases/manifest.json    what the sweep is: every case's scenario fingerprint
    DIR/cases/case-000042.npz  one finished case (the task's output, see run_case)

Every file is written atomically (:mod:`drainage_model.scenario.atomic`: a temporary file in
the same directory, ``fsync``, ``os.replace``): a file under its final name is complete,
whatever moment the sweep is interrupted, killed or runs out of disk. Only the main process
writes, one file per case index, and :meth:`CaseStore.record` refuses a second record of one
index (a task that Dask ran again after losing its worker is gathered once).

The manifest records the package version, the sweep's name, its swept keys, the base scenario
(with ``[fixed]``) as flat SI values, and per case its name, the SHA-256 of its scenario as TOML
(:func:`~drainage_model.scenario.toml_io.scenario_to_toml`) and the values in which it differs
from the base. A resume compares that with the sweep file as it is now and refuses any change
(:class:`SweepMismatch` says what changed: the case count, a base value, a case's value, the
version): results of different scenarios are never mixed in one table. A case file is
checked against its manifest entry when it is read; an unreadable one is run again. When the
sweep is complete and ``sweep.csv``/``sweep.nc`` are written, the case files are deleted and
the manifest is kept, marked complete (a repeated ``--resume`` then has nothing to run).

A lock (``fcntl.flock`` on the manifest's directory lock file, POSIX) stops two sweeps from
writing into one directory at the same time.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import zipfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..scenario.atomic import atomic_open, atomic_path, remove_stale_temporaries

__all__ = ["CASES_DIR", "CaseStore", "SweepMismatch", "SweepInUse", "manifest_of",
           "timeless_results"]

PathLike = str | os.PathLike[str]

CASES_DIR = "cases"
MANIFEST = "manifest.json"
LOCK = "lock"
FORMAT = "drainage-model sweep cases 1"


class SweepMismatch(ValueError):
    """The directory holds the cases of a different sweep (the message says what differs)."""


class SweepInUse(RuntimeError):
    """Another process holds the directory's lock (a sweep running into it)."""


def _jsonable(value: Any) -> Any:
    """``value`` as JSON would give it back (tuples as lists, numpy scalars as numbers)."""
    return json.loads(json.dumps(value, default=_json_default))


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def manifest_of(spec) -> dict[str, Any]:
    """The manifest of a :class:`~drainage_model.science.sweep.SweepSpec` (see the module
    docstring)."""
    from ..scenario.csv_io import _version
    from ..scenario.toml_io import flatten_scenario, scenario_to_toml

    base = _jsonable({k: v for k, v in flatten_scenario(spec.base).items() if k != "name"})
    cases = []
    for scen in spec.scenarios:
        flat = _jsonable(flatten_scenario(scen))
        cases.append({"name": scen.name,
                      "sha256": hashlib.sha256(scenario_to_toml(scen).encode()).hexdigest(),
                      "values": {k: v for k, v in flat.items()
                                 if k != "name" and base.get(k) != v}})
    return {"format": FORMAT, "version": _version(), "sweep": spec.name,
            "swept": list(spec.swept), "base": base, "cases": cases, "complete": False}


def _show(value: Any) -> str:
    return "unset" if value is None else json.dumps(value)


def _changes(old: Mapping[str, Any], new: Mapping[str, Any], limit: int = 3) -> str:
    keys = [k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]
    text = ", ".join(f"{k}: {_show(old.get(k))} -> {_show(new.get(k))}" for k in keys[:limit])
    return text + (f" and {len(keys) - limit} more" if len(keys) > limit else "")


def mismatch(old: Mapping[str, Any], new: Mapping[str, Any]) -> str | None:
    """Why the sweep ``new`` is not the one whose cases ``old`` describes (None: it is)."""
    if old.get("format") != FORMAT:
        return f"the directory was written in another format ({old.get('format')!r})"
    if old["version"] != new["version"]:
        return (f"its cases were computed by drainage-model {old['version']}, this is "
                f"{new['version']}")
    if old["sweep"] != new["sweep"]:
        return f"it holds sweep {old['sweep']!r}, not {new['sweep']!r}"
    if old["base"] != new["base"]:
        return f"the base scenario (with [fixed]) changed: {_changes(old['base'], new['base'])}"
    n_old, n_new = len(old["cases"]), len(new["cases"])
    if n_old != n_new:
        return f"the sweep now has {n_new} cases, the directory's has {n_old}"
    for i, (a, b) in enumerate(zip(old["cases"], new["cases"], strict=True)):
        if a["name"] != b["name"]:
            return f"case {i} is now named {b['name']!r}, was {a['name']!r}"
        if a["sha256"] != b["sha256"]:
            what = _changes(a["values"], b["values"]) or "its scenario text"
            return f"case {i} ({b['name']}) changed: {what}"
    return None


# ------------------------------------------------------------------------- case files
def _case_arrays(output: Mapping[str, Any]) -> dict[str, np.ndarray]:
    arrays = {}
    for group in ("series", "profiles"):
        for key, value in (output.get(group) or {}).items():
            if key != "shape_class":
                arrays[f"{group}.{key}"] = np.asarray(value)
    return arrays


def encode_case(index: int, sha256: str, output: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The arrays of a case file (``meta``: JSON of the scalars; floats round-trip exactly:
    Python writes them with ``repr``)."""
    meta = {k: v for k, v in output.items() if k not in ("series", "profiles")}
    meta.update(index=index, sha256=sha256, has_series=output.get("series") is not None,
                has_profiles=output.get("profiles") is not None,
                profile_shape_class=list((output.get("profiles") or {}).get("shape_class",
                                                                            [])))
    return {"meta": np.array(json.dumps(meta, default=_json_default)), **_case_arrays(output)}


def decode_case(data: Mapping[str, np.ndarray]) -> tuple[int, str, dict[str, Any]]:
    """``(index, sha256, output)`` of a case file's arrays (inverse of :func:`encode_case`)."""
    meta = json.loads(str(data["meta"][()]))
    index, sha = meta.pop("index"), meta.pop("sha256")
    has_series, has_profiles = meta.pop("has_series"), meta.pop("has_profiles")
    shape_class = meta.pop("profile_shape_class")
    out: dict[str, Any] = dict(meta)
    out["series"] = {k.split(".", 1)[1]: data[k] for k in data if k.startswith("series.")} \
        if has_series else None
    if has_profiles:
        out["profiles"] = {k.split(".", 1)[1]: data[k] for k in data
                           if k.startswith("profiles.")}
        out["profiles"]["shape_class"] = shape_class
    else:
        out["profiles"] = None
    return index, sha, out


@dataclass
class CaseStore:
    """The finished cases of one sweep in ``root`` (``DIR/cases``), with its manifest.

    Nothing is created until the first case is recorded (an interrupted sweep that finished
    no case leaves no directory)."""

    root: Path
    manifest: dict[str, Any]

    def __post_init__(self) -> None:
        self.root = Path(self.root)
        self._recorded: set[int] = set()
        self._lock_fd: int | None = None
        self._manifest_written = False

    @property
    def n_cases(self) -> int:
        return len(self.manifest["cases"])

    @property
    def n_kept(self) -> int:
        """Cases finished and on disk (earlier runs and this one)."""
        return len(self._recorded)

    @property
    def n_on_disk(self) -> int:
        """Case files in :attr:`root` (what a resume will find; counts a file that an
        interrupt let :meth:`record` rename into place without noting it)."""
        return len(list(self.root.glob("case-*.npz"))) if self.root.is_dir() else 0

    def _case_path(self, index: int) -> Path:
        return self.root / f"case-{index:06d}.npz"

    # -------------------------------------------------------------------- opening
    def existing_manifest(self) -> dict[str, Any] | None:
        path = self.root / MANIFEST
        if not path.is_file():
            return None
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise SweepMismatch(f"{path} is unreadable ({exc})") from None

    def check(self, old: Mapping[str, Any] | None) -> None:
        """Raise :class:`SweepMismatch` if ``old`` (an existing manifest) is another sweep."""
        if old is not None:
            why = mismatch(old, self.manifest)
            if why:
                raise SweepMismatch(why)

    def load(self) -> dict[int, dict[str, Any]]:
        """The case outputs already on disk (index -> output), checked against the manifest;
        a file that cannot be read (or is another scenario's) is removed and its case runs
        again. Also removes temporary files that killed writers left behind."""
        remove_stale_temporaries(self.root)
        found: dict[int, dict[str, Any]] = {}
        for path in sorted(self.root.glob("case-*.npz")):
            stem = path.stem.partition("-")[2]
            if not stem.isdigit():
                continue
            i = int(stem)
            try:
                with np.load(path, allow_pickle=False) as npz:
                    index, sha, out = decode_case({k: npz[k] for k in npz.files})
            except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
                self._discard(path, f"unreadable ({' '.join(str(exc).split())})")
                continue
            if index != i or i >= self.n_cases or sha != self.manifest["cases"][i]["sha256"]:
                self._discard(path, "it belongs to another scenario")
                continue
            found[i] = out
        self._recorded = set(found)
        return found

    @staticmethod
    def _discard(path: Path, why: str) -> None:
        import warnings

        from ..scenario.errors import RunWarning

        warnings.warn(RunWarning(f"{path}: {why}: the case runs again"), stacklevel=3)
        with contextlib.suppress(OSError):
            path.unlink()

    # -------------------------------------------------------------------- writing
    def _write_manifest(self) -> None:
        with atomic_open(self.root / MANIFEST, "w", encoding="utf-8") as fh:
            json.dump(self.manifest, fh, default=_json_default)

    def _ensure(self) -> None:
        """Create the directory, take its lock and write this sweep's manifest (once)."""
        if not self._manifest_written:
            self.root.mkdir(parents=True, exist_ok=True)
            self.lock()
            self._write_manifest()
            self._manifest_written = True

    def record(self, index: int, output: Mapping[str, Any]) -> Path:
        """Write case ``index`` (atomically); refuses a second record of one case."""
        if index in self._recorded:
            raise RuntimeError(f"case {index} was recorded twice")
        self._ensure()
        path = self._case_path(index)
        sha = self.manifest["cases"][index]["sha256"]
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, **encode_case(index, sha, output))
        self._recorded.add(index)
        return path

    def finish(self) -> None:
        """The sweep's outputs are written: drop the case files, mark the manifest complete."""
        if not self.root.is_dir():
            self.root.mkdir(parents=True, exist_ok=True)
        self.manifest = {**self.manifest, "complete": True}
        self._write_manifest()
        for path in self.root.glob("case-*.npz"):
            with contextlib.suppress(OSError):
                path.unlink()

    # -------------------------------------------------------------------- locking
    def lock(self) -> None:
        """Hold the directory's lock until :meth:`unlock` (no-op where ``fcntl`` is absent);
        :class:`SweepInUse` if another process holds it."""
        if self._lock_fd is not None or not self.root.is_dir():
            return
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows
            return
        fd = os.open(self.root / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise SweepInUse(f"{self.root} is in use by another sweep") from None
        self._lock_fd = fd

    def unlock(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    @contextlib.contextmanager
    def locked(self) -> Iterator[CaseStore]:
        self.lock()
        try:
            yield self
        finally:
            self.unlock()


def outputs_equal(a: Sequence[Mapping[str, Any]], b: Sequence[Mapping[str, Any]],
                  ignore: tuple[str, ...] = ("wall_time",)) -> bool:
    """Whether two lists of case outputs hold the same results bit for bit (summary values
    except the timing ``ignore``, series and profiles; NaN equal to NaN)."""
    def same(x: Any, y: Any) -> bool:
        if isinstance(x, float) and isinstance(y, float):
            return x == y or (math.isnan(x) and math.isnan(y))
        return x == y

    for oa, ob in zip(a, b, strict=True):
        sa, sb = oa["summary"], ob["summary"]
        if any(not same(sa[k], sb[k]) for k in sa if k not in ignore):
            return False
        for group in ("series", "profiles"):
            ga, gb = oa.get(group), ob.get(group)
            if (ga is None) != (gb is None):
                return False
            for key in ga or {}:
                if not np.array_equal(np.asarray(ga[key]), np.asarray(gb[key]),
                                      equal_nan=np.asarray(ga[key]).dtype.kind == "f"):
                    return False
    return True


def timeless_results(directory: PathLike) -> tuple[list[dict[str, str]], Any]:
    """The rows of ``directory/sweep.csv`` and the ``sweep.nc`` dataset without what differs
    between two runs of one sweep (the ``wall_time`` column, the header's timing line, the
    dataset's timing attributes): equal for a resumed and an uninterrupted sweep
    (compare the rows with ``==``, the datasets with ``Dataset.equals``)."""
    import csv

    import xarray as xr

    directory = Path(directory)
    with open(directory / "sweep.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    for r in rows:
        r.pop("wall_time")
    with xr.open_dataset(directory / "sweep.nc") as ds:
        data = ds.drop_vars("wall_time").load()
    return rows, data
