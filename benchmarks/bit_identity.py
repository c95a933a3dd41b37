"""Bit-identity check of the solver: a digest of every output array of a list of scenes.

Run:  python benchmarks/bit_identity.py --write base.json     (at a reference revision)
      python benchmarks/bit_identity.py --compare base.json   (at the revision under test)

Each scene is run in this process and reduced to a sha256 of the bytes of every output array
(time series, optional series, profiles, kept gaps), the contact event and the integer step
counters (no wall times); ``--compare`` prints ``identical`` or ``DIFFERENT`` per scene and
exits 1 on any difference. Bit identity is a same-machine property (BLAS, CPU): write and
compare on one machine, e.g. the base in a second worktree,
``git worktree add /tmp/base <rev>`` and
``PYTHONPATH=/tmp/base python benchmarks/bit_identity.py --write base.json``.

Scenes: the six work-precision scenes (accuracy-driven plan with its pilots, the run, the
companion and the estimate), viscoelastic layers (standard linear solid, Kelvin-Voigt), surface
forces (adhesive 9-3 contact, van der Waals snap-in on the spring), a free sphere (rigid and
elastic), a motor program with an oscillation, the paper's Picard scheme, and FMU-like runs
(``advance_to`` on a communication grid, drive changes, ``get_state``/``set_state`` rollback).
The plan and elastic caches on disk are off (``DRAINAGE_CACHE_DIR=off``): every plan is
computed.
"""

from __future__ import annotations

import os

os.environ["DRAINAGE_CACHE_DIR"] = "off"
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses as dc  # noqa: E402
import hashlib  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

from work_precision import scenes as work_precision_scenes  # noqa: E402

from drainage_model.scenario.parameters import (  # noqa: E402
    Apparatus,
    Coating,
    Fluid,
    Geometry,
    Numerics,
    Oscillation,
    Protocol,
    Scenario,
    SurfaceForces,
)
from drainage_model.solver.picard_scheme import simulate_picard  # noqa: E402
from drainage_model.solver.simulation import simulate  # noqa: E402
from drainage_model.solver.stepper import DrainageSolver  # noqa: E402

#: integer counters of a run (wall times and float diagnostics are digested apart or not at all)
_COUNTERS = ("steps", "rejected_steps", "newton_iterations", "nfev", "njev",
             "lu_decompositions", "iterations", "radial_nodes", "companion_nodes",
             "accuracy_refinements")


class _Digest:
    """sha256 over named arrays and scalars, in the order they are added."""

    def __init__(self) -> None:
        self._h = hashlib.sha256()

    def add(self, name: str, value) -> None:
        self._h.update(name.encode())
        a = np.ascontiguousarray(np.asarray(value))
        self._h.update(str(a.dtype).encode() + str(a.shape).encode())
        if a.dtype == object:
            self._h.update(repr(a.tolist()).encode())
        else:
            self._h.update(a.tobytes())

    def hexdigest(self) -> str:
        return self._h.hexdigest()


def _digest_result(res) -> str:
    d = _Digest()
    for name in ("time", "central_gap", "hydrodynamic_force", "separation",
                 "spring_deflection", "motor_position", "minimum_gap", "minimum_gap_radius",
                 "central_deformation"):
        d.add(name, getattr(res, name))
    for name in sorted(res.series):
        d.add("series." + name, res.series[name])
    for i, p in enumerate(res.profiles):
        d.add(f"profile{i}", np.concatenate(([p.time], p.r, p.gap, p.pressure,
                                             p.deformation)))
    for name in sorted(res.extra):
        value = res.extra[name]
        if isinstance(value, np.ndarray) or isinstance(value, float | int):
            d.add("extra." + name, value)
    c = res.contact
    d.add("contact", np.array([math.nan, math.nan]) if c is None else
          np.array([c.time, c.radius]))
    d.add("contact_kind", "" if c is None else c.kind)
    d.add("counters", np.array([float(res.stats.get(k, -1)) for k in _COUNTERS]))
    d.add("error_estimate_stat", float(res.stats.get("error_estimate", math.nan)))
    est = res.error_estimate
    if est is not None:
        d.add("estimate", np.array([v for v in dc.asdict(est).values()
                                    if isinstance(v, float | int)], dtype=float))
    if res.rebound is not None:
        d.add("rebound", np.array([v for v in dc.asdict(res.rebound).values()
                                   if isinstance(v, float | int)], dtype=float))
    return d.hexdigest()


#: The solver on the scenario's accuracy plan, as the FMUs build it (``DrainageSolver.planned``;
#: the constructor itself at revisions without that factory).
_planned = getattr(DrainageSolver, "planned", DrainageSolver)


def _replace(s: Scenario, **sections) -> Scenario:
    """``dataclasses.replace`` per section, not ``Scenario.replace``: this script also runs
    at revisions that predate it."""
    return dc.replace(s, **{k: dc.replace(getattr(s, k), **v) for k, v in sections.items()})


def _fmu_like(scenario: Scenario, dt: float, steps: int, *, changes=None) -> str:
    """An FMU's doStep loop: ``advance_to(t0 + k dt)``, outputs each step, drive changes at
    given steps (``changes``: ``{k: ("velocity"|"stop", value)}``), and a rollback: the state
    at step ``steps // 2`` is restored after the end and the second half is run again; both
    halves must agree bit for bit (asserted) and go into the digest."""
    d = _Digest()
    sol = _planned(scenario)
    changes = changes or {}
    saved = None
    first, again = [], []

    def step(k: int, out: list) -> None:
        what = changes.get(k)
        if what is not None:
            if what[0] == "velocity":
                sol.set_drive_velocity(what[1])
            else:
                sol.set_motor_stop(what[1])
        sol.advance_to(k * dt)
        o = sol.outputs()
        out.append([o.time, o.central_gap, o.hydrodynamic_force, o.separation,
                    o.spring_deflection, o.minimum_gap, o.central_deformation,
                    o.sphere_velocity])

    half = steps // 2
    for k in range(1, steps + 1):
        if k == half + 1:
            saved = sol.get_state()
        step(k, first)
    end_state = sol.get_state()
    sol.set_state(saved)
    for k in range(half + 1, steps + 1):
        step(k, again)
    if np.array(first[half:]).tobytes() != np.array(again).tobytes():
        raise AssertionError("rollback did not reproduce the run bit for bit")
    d.add("outputs", np.array(first))
    for name in sorted(end_state):
        d.add("state." + name, end_state[name])
    d.add("stats", np.array([float(sol.stats[k]) for k in sorted(sol.stats)]))
    return d.hexdigest()


def scenes() -> dict[str, Callable[[], str]]:
    """Name -> a function that runs the scene and returns its digest."""
    out: dict[str, Callable[[], str]] = {}
    for name, s in work_precision_scenes().items():
        out["wp_" + name] = (lambda s=s: _digest_result(simulate(s)))
    base = Scenario.default()
    fixed = _replace(base, numerics=dict(radial_nodes=120, rtol=1e-6),
                     protocol=dict(end_time=90.0, profile_times=(60.0,)))
    sls = _replace(fixed, coating=dict(rheology="standard_linear_solid",
                                       instantaneous_modulus=3e6, relaxation_time=2.0))
    kv = _replace(fixed, coating=dict(rheology="kelvin_voigt", retardation_time=5.0))
    prony = _replace(base, coating=dict(rheology="prony",
                                        prony_terms=((2e5, 0.1), (5e5, 1.0), (1e6, 10.0))),
                     protocol=dict(end_time=90.0, profile_times=()))
    out["viscoelastic_sls"] = lambda: _digest_result(simulate(sls, error_estimate=False))
    out["viscoelastic_kv"] = lambda: _digest_result(simulate(kv, error_estimate=False))
    out["viscoelastic_prony_planned"] = lambda: _digest_result(simulate(prony))
    adhesive = _replace(base, numerics=dict(radial_nodes=200))
    adhesive = dc.replace(adhesive, surface_forces=SurfaceForces(hamaker_constant=4e-19,
                                                                 equilibrium_gap=0.5e-9))
    out["surface_adhesive"] = lambda: _digest_result(simulate(adhesive, error_estimate=False))
    snap = Scenario(geometry=Geometry(sphere_radius=19.1e-3), coating=Coating(model="rigid"),
                    fluid=Fluid(viscosity=1e-5, shifted_plane=0.0),
                    apparatus=Apparatus(spring_constant=165.3, initial_gap=60e-9),
                    surface_forces=SurfaceForces(hamaker_constant=4e-19),
                    protocol=Protocol(drive_velocity=1e-11, end_time=4000, output_interval=1.0),
                    numerics=Numerics(radial_nodes=200, on_contact="stop"))
    out["surface_snap_spring"] = lambda: _digest_result(simulate(snap, error_estimate=False))
    r, eta = 1e-3, 1e-3
    m = 2.0 * 6 * math.pi * eta * r**2 / 1e-3
    rigid_free = Scenario(geometry=Geometry(sphere_radius=r), coating=Coating(model="rigid"),
                          fluid=Fluid(viscosity=eta, shifted_plane=35e-9),
                          apparatus=Apparatus(spring_constant=None, initial_gap=5e-6, mass=m,
                                              initial_velocity=1e-3),
                          protocol=Protocol(drive_velocity=0.0, end_time=0.03,
                                            output_interval=1e-4),
                          numerics=Numerics(outer_radius=0.5 * r, radial_nodes=200, rtol=1e-8))
    out["free_sphere_rigid"] = lambda: _digest_result(simulate(rigid_free,
                                                               error_estimate=False))
    r, v0 = 0.01, 0.01
    m = 4 / 3 * math.pi * r**3 * 1000.0
    z = (m * v0**2 / (1e6 / 0.75 * math.sqrt(r))) ** 0.4
    bounce = Scenario(geometry=Geometry(sphere_radius=r),
                      coating=Coating(model="half_space", youngs_modulus=1e6, poisson_ratio=0.5),
                      fluid=Fluid(viscosity=m * v0 / (6 * math.pi * r**2 * 30.0),
                                  shifted_plane=0.0),
                      apparatus=Apparatus(spring_constant=None, initial_gap=z, mass=m,
                                          initial_velocity=v0),
                      protocol=Protocol(drive_velocity=0.0, end_time=8 * z / v0,
                                        output_interval=0.02 * z / v0),
                      numerics=Numerics(radial_nodes=120, rtol=1e-6, on_contact="continue",
                                        outer_radius=0.6 * r))
    out["free_sphere_bounce"] = lambda: _digest_result(simulate(bounce, error_estimate=False))
    program = _replace(fixed, protocol=dict(
        segments=({"velocity": "62 nm/s", "duration": "50 s"}, {"hold": "20 s"},
                  {"velocity": "-40 nm/s", "duration": "20 s"}),
        oscillation=Oscillation.from_value({"amplitude": "2 nm", "frequency": "0.5 Hz"}),
        end_time=90.0, output_interval=0.5, profile_times=()))
    out["motor_program_oscillation"] = lambda: _digest_result(simulate(program,
                                                                      error_estimate=False))
    short = _replace(base, protocol=dict(end_time=60.0, profile_times=(30.0,)))
    out["picard_adaptive"] = lambda: _digest_result(simulate_picard(short, n_nodes=200))
    out["picard_coupled"] = lambda: _digest_result(simulate_picard(short, n_nodes=150,
                                                                   relaxation="coupled"))
    fmu = _replace(base, protocol=dict(end_time=120.0, profile_times=()))
    out["fmu_elastic"] = lambda: _fmu_like(fmu, 0.5, 240, changes={
        100: ("stop", True), 140: ("stop", False), 180: ("velocity", 30e-9)})
    out["fmu_viscoelastic"] = lambda: _fmu_like(
        _replace(fmu, coating=dict(rheology="standard_linear_solid",
                                   instantaneous_modulus=3e6, relaxation_time=2.0)),
        0.5, 200, changes={120: ("velocity", 0.0)})
    out["fmu_kelvin_voigt"] = lambda: _fmu_like(
        _replace(fmu, coating=dict(rheology="kelvin_voigt", retardation_time=5.0),
                 numerics=dict(radial_nodes=100, rtol=1e-6)),
        0.5, 160, changes={100: ("stop", True)})
    out["fmu_surface"] = lambda: _fmu_like(adhesive, 1.0, 120,
                                           changes={60: ("velocity", 80e-9)})
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", type=Path, help="write the digests to this JSON file")
    group.add_argument("--compare", type=Path, help="compare with the digests in this file")
    ap.add_argument("--only", nargs="*", help="run only these scenes")
    args = ap.parse_args(argv)
    todo = scenes()
    if args.only:
        todo = {k: v for k, v in todo.items() if k in args.only}
    ref = json.loads(args.compare.read_text()) if args.compare else {}
    digests, bad = {}, 0
    for name, run in todo.items():
        t0 = time.perf_counter()
        try:
            digests[name] = run()
        except Exception as exc:  # an error is an outcome too: its type and message
            digests[name] = "error: " + type(exc).__name__ + ": " + str(exc)
        wall = time.perf_counter() - t0
        if args.compare:
            same = ref.get(name) == digests[name]
            bad += not same
            print(f"{name:28s} {'identical' if same else 'DIFFERENT'}  ({wall:.1f} s)",
                  flush=True)
        else:
            print(f"{name:28s} {digests[name][:16]}  ({wall:.1f} s)", flush=True)
    if args.write:
        args.write.write_text(json.dumps(digests, indent=1) + "\n")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
