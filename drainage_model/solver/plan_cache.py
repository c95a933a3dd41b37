"""Cache of accuracy-driven numerics plans: the pilot pair runs once per scenario and machine.

:func:`~drainage_model.solver.numerics_plan.plan_numerics` depends only on the scenario (and the
code and libraries that run the pilot pair), so its result -- the grid, the tolerance, the
companion and what the pilot measured -- can be kept: in the process (a dict, for FMU instances,
sweeps and fits that rebuild a solver from the same scenario) and on disk beside the elastic
matrices (:mod:`~drainage_model.physics.elastic_disk_cache`: ``DRAINAGE_CACHE_DIR`` or the user
cache directory, ``plans/``; ``DRAINAGE_CACHE_DIR=off`` disables both levels' disk part), for a
new process such as ``drainage run``. A hit returns the plan a recomputation would give, bit for
bit (tested); only ``pilot_wall_time`` is the look-up's.

Key: the sha256 of a canonical text of :data:`FORMAT_VERSION`, the sha256 of every source file
of the scenario, physics and solver subpackages (any code change misses), the numpy/scipy
versions, machine and CPU features (:func:`~drainage_model.physics.elastic_disk_cache.library_key`),
the scenario's ``repr`` without its name, output interval and profile times (exact floats;
the plan does not depend on them) and, for a recorded trajectory, the
sha256 of the file's bytes (a scenario whose trajectory cannot be read is not cached).

Format: ``np.savez`` without pickle, members ``key`` (the canonical text), ``grid`` and
``companion`` (float64 nodes), ``numbers`` (rtol, companion_rtol, zone_radius,
predicted_error, pilot_deformation, max_step, pilot_steps, pilot_lu_share, pilot_rtol; NaN for
None) and ``origin``. A file whose
members, key, dtypes or values do not check out is ignored and overwritten; writes are atomic
(temporary file + ``os.replace``) and nothing here raises to the caller.
"""

from __future__ import annotations

import dataclasses as dc
import hashlib
import math
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..physics.elastic_disk_cache import cache_dir, library_key, write_npz_atomically
from ..physics.radial_grid import RadialGrid

__all__ = ["FORMAT_VERSION", "clear_memory", "load_plan", "plan_key", "store_plan"]

#: Layout of the entries; bump when the members or the key text change.
FORMAT_VERSION = 4
_SUBDIR = "plans"
_MEMBERS = frozenset({"key", "grid", "companion", "numbers", "origin"})
_LE_F8 = np.dtype("<f8")
#: In-process plans by key (a few hundred bytes each plus two grids; bounded below).
_MEMORY: dict[str, dict] = {}
_MEMORY_MAX = 256


def _debug(msg: str, *args: object) -> None:
    import logging

    logging.getLogger(__name__).debug(msg, *args)


@lru_cache(maxsize=1)
def _code_key() -> str:
    """sha256 of the sources that decide a plan: the scenario, physics and solver packages."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for sub in ("scenario", "physics", "solver"):
        for path in sorted((root / sub).glob("*.py")):
            digest.update(path.name.encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def plan_key(scenario) -> str | None:
    """Canonical key text of ``scenario``'s plan, or ``None`` when it cannot be cached."""
    try:
        # the name does not change the plan, nor do the output and profile times (the pilot
        # pair runs on its own output times, without profiles)
        pr = scenario.protocol
        text = repr(dc.replace(scenario, name="-", protocol=dc.replace(
            pr, output_interval=pr.end_time, profile_times=())))
        trajectory = getattr(scenario.protocol, "trajectory", None)
        extra = ""
        if trajectory is not None:
            extra = f"trajectory={hashlib.sha256(Path(trajectory).read_bytes()).hexdigest()}\n"
        return (f"drainage-model numerics plan\nformat={FORMAT_VERSION}\ncode={_code_key()}\n"
                f"{library_key()}scenario={text}\n{extra}")
    except Exception as exc:  # noqa: BLE001  (unreadable trajectory, frozen install, ...)
        _debug("numerics plan not cached (%s: %s)", type(exc).__name__, exc)
        return None


def clear_memory() -> None:
    """Forget the in-process plans (the disk entries stay)."""
    _MEMORY.clear()


def _path(directory: Path, key: str) -> Path:
    return directory / (hashlib.sha256(key.encode()).hexdigest() + ".npz")


def _number(x: float | None) -> float:
    return math.nan if x is None else float(x)


def _optional(x: float) -> float | None:
    return None if math.isnan(x) else float(x)


def load_plan(key: str | None) -> dict | None:
    """The cached plan for ``key`` (memory, then disk) as the keyword arguments of a
    :class:`~drainage_model.solver.numerics_plan.NumericsPlan` (the planner builds it, so this
    module stays below it), or ``None``. Never raises."""
    if key is None:
        return None
    plan = _MEMORY.get(key)
    if plan is not None:
        return plan
    directory = cache_dir(_SUBDIR)
    if directory is None:
        return None
    try:
        with np.load(_path(directory, key), allow_pickle=False) as z:
            if set(z.files) != _MEMBERS:
                raise ValueError(f"members {sorted(z.files)}")
            stored = z["key"]
            if stored.dtype.kind != "U" or stored.shape != () or str(stored) != key:
                raise ValueError("key mismatch")
            grid, companion, numbers = z["grid"], z["companion"], z["numbers"]
            origin = str(z["origin"])
        for name, a in (("grid", grid), ("companion", companion)):
            if a.dtype != _LE_F8 or a.ndim != 1 or a.size < 2 or not np.isfinite(a).all():
                raise ValueError(f"bad {name}")
        if numbers.dtype != _LE_F8 or numbers.shape != (9,) or origin != "accuracy":
            raise ValueError("bad numbers")
        (rtol, comp_rtol, zone, predicted, deformation, max_step, steps, lu_share,
         pilot_rtol) = (float(x) for x in numbers)
        if not (rtol > 0 and comp_rtol > 0):
            raise ValueError("bad tolerances")
        plan = dict(grid=RadialGrid(np.array(grid, dtype=np.float64)), rtol=rtol,
                    companion=RadialGrid(np.array(companion, dtype=np.float64)),
                    companion_rtol=comp_rtol, origin=origin, zone_radius=_optional(zone),
                    predicted_error=_optional(predicted),
                    pilot_deformation=_optional(deformation), max_step=_optional(max_step),
                    pilot_steps=None if math.isnan(steps) else int(steps),
                    pilot_lu_share=_optional(lu_share), pilot_rtol=_optional(pilot_rtol))
    except FileNotFoundError:
        return None
    except Exception as exc:  # noqa: BLE001  (a damaged cache must never fail a run)
        _debug("ignoring numerics plan cache entry (%s: %s)", type(exc).__name__, exc)
        return None
    _remember(key, plan)
    return plan


_FIELDS = ("grid", "rtol", "companion", "companion_rtol", "origin", "zone_radius",
           "predicted_error", "pilot_deformation", "max_step", "pilot_steps", "pilot_lu_share",
           "pilot_rtol")


def _remember(key: str, plan: dict) -> None:
    if len(_MEMORY) >= _MEMORY_MAX:
        _MEMORY.pop(next(iter(_MEMORY)))
    _MEMORY[key] = plan


def store_plan(key: str | None, plan) -> bool:
    """Keep ``plan`` (a NumericsPlan) in memory and write it to disk atomically; ``True`` if
    written."""
    if key is None or plan.origin != "accuracy":
        return False
    _remember(key, {name: getattr(plan, name) for name in _FIELDS})
    directory = cache_dir(_SUBDIR)
    if directory is None:
        return False
    try:
        numbers = np.array([plan.rtol, plan.companion_rtol, _number(plan.zone_radius),
                            _number(plan.predicted_error), _number(plan.pilot_deformation),
                            _number(plan.max_step), _number(plan.pilot_steps),
                            _number(plan.pilot_lu_share), _number(plan.pilot_rtol)],
                           dtype=_LE_F8)
        write_npz_atomically(_path(directory, key), key=np.array(key),
                             grid=np.asarray(plan.grid.r, dtype=_LE_F8),
                             companion=np.asarray(plan.companion.r, dtype=_LE_F8),
                             numbers=numbers, origin=np.array(plan.origin))
        return True
    except Exception as exc:  # noqa: BLE001  (an unwritable cache falls back to memory)
        _debug("numerics plan not written to %s (%s: %s)", directory, type(exc).__name__, exc)
        return False
