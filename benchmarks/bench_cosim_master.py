"""Coupling error against wall time: JacobiMaster vs AdaptiveMaster on three coupled scenes.

Scenes (FMUs built from ``fmu_src/`` into a temporary folder, coarse grid: 80 radial nodes,
rtol 1e-5, as in the FMU tests):

* ``constant_velocity``: DriveMotor -> SoftContactDrainage -> CantileverSpring -> DriveMotor,
  62 nm/s for 120 s, never stopped. Reference: the direct solver advanced to the same
  communication points.
* ``constant_force``: the same loop, the motor stopped once the film force reaches 150 uN.
  Reference: :func:`drainage_model.cosim.direct_reference.constant_force_reference` (the stop at
  the crossing instant to 1e-9 s). The adaptive master is given the set point as a
  :class:`~drainage_model.cosim.event_master.Threshold`.
* ``bounce``: a free sphere (R = 5 cm, 513 g, U0 = 3.67 mm/s, E = 1 MPa half space, 1 mPa s:
  St = 40) whose inertia is the SphereInertia FMU and whose film is SoftContactDrainage with a
  rigid mount (``spring_constant = inf``) driven by the inertia's velocity; 60 ms (approach,
  rebound, exit). Reference: SoftContactDrainage's own free sphere (``spring_constant = 0``,
  mass, initial velocity: the monolithic solution) advanced to the communication points.

Error: ``max |y - y_ref| / max |y_ref|`` over the communication points, the larger of
central_gap and hydrodynamic_force. Wall time: one run each, in this process, BLAS on one
thread; the machine is shared, so compare ratios within one run only.

Usage::

    python benchmarks/bench_cosim_master.py [--scenes constant_velocity constant_force bounce]
                                            [--output docs/cosim/masters.md] [--quick]

``--quick`` runs a few points per scene (a smoke test). The process leaves through
``os._exit`` (pythonfmu FMUs can crash at interpreter exit).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402,F401  (load scipy's BLAS before limiting it)
from threadpoolctl import threadpool_limits  # noqa: E402

from drainage_model.cosim.direct_reference import constant_force_reference  # noqa: E402
from drainage_model.cosim.event_master import AdaptiveMaster, Threshold  # noqa: E402
from drainage_model.cosim.fmi_master import (  # noqa: E402
    Component,
    JacobiMaster,
    communication_points,
)
from drainage_model.cosim.fmi_support import (  # noqa: E402
    NEVER,
    drainage_parameters,
    drainage_scenario,
)
from drainage_model.cosim.fmu_build import build_fmus  # noqa: E402
from drainage_model.solver.stepper import DrainageSolver  # noqa: E402

COARSE = {"numerics.radial_nodes": 80, "numerics.rtol": 1e-5}
COMPARED = ("central_gap", "hydrodynamic_force")
STOP_FORCE = 150e-6
LOOP = [("motor.drive_velocity", "drainage.drive_velocity"),
        ("motor.motor_stop", "drainage.motor_stop"),
        ("drainage.hydrodynamic_force", "spring.hydrodynamic_force"),
        ("spring.stop_request", "motor.stop_request")]
BOUNCE_R, BOUNCE_U0 = 0.05, 3.673469e-3
BOUNCE_MASS = 4.0 / 3.0 * math.pi * BOUNCE_R**3 * 980.0
BOUNCE_LINKS = [("inertia.velocity", "drainage.drive_velocity"),
                ("drainage.hydrodynamic_force", "inertia.hydrodynamic_force")]


def _values(overrides: dict) -> dict:
    values = {p["name"]: p["start"] for p in drainage_parameters()}
    values.update(overrides)
    return values


def _bounce_values(free: bool) -> dict:
    values = _values({"geometry.sphere_radius": BOUNCE_R, "coating.model": "half_space",
                      "coating.youngs_modulus": 1e6, "coating.poisson_ratio": 0.5,
                      "fluid.viscosity": 1e-3, "fluid.shifted_plane": 0.0,
                      "apparatus.initial_gap": 10.8994e-6, "numerics.radial_nodes": 80,
                      "numerics.rtol": 1e-5, "numerics.on_contact": "continue"})
    if free:
        values.update({"apparatus.spring_constant": 0.0, "apparatus.mass": BOUNCE_MASS,
                       "apparatus.initial_velocity": BOUNCE_U0})
    else:
        values["apparatus.spring_constant"] = math.inf
    return values


class Scene:
    """Components, connections, stop time, a reference on a grid and the adaptive options."""

    def __init__(self, name: str, fmus: dict[str, Path]):
        self.name = name
        self.fmus = fmus
        self.stop = 0.06 if name == "bounce" else 120.0
        self._refs: dict[float, dict] = {}

    def components(self) -> list[Component]:
        f = self.fmus
        if self.name == "bounce":
            return [Component("inertia", f["SphereInertia"],
                              {"mass": BOUNCE_MASS, "initial_velocity": BOUNCE_U0}),
                    Component("drainage", f["SoftContactDrainage"], _bounce_values(False))]
        stop_force = STOP_FORCE if self.name == "constant_force" else NEVER
        return [Component("motor", f["DriveMotor"], {"velocity": 62e-9}),
                Component("drainage", f["SoftContactDrainage"], COARSE),
                Component("spring", f["CantileverSpring"],
                          {"spring_constant": 165.3, "stop_force": stop_force})]

    def connections(self):
        return BOUNCE_LINKS if self.name == "bounce" else LOOP

    def events(self):
        if self.name == "constant_force":
            return [Threshold("drainage.hydrodynamic_force", STOP_FORCE)]
        return []

    def reference(self, h: float) -> dict[str, np.ndarray]:
        if h not in self._refs:
            grid = communication_points(0.0, self.stop, h)
            if self.name == "constant_force":
                self._refs[h] = constant_force_reference(_values(COARSE), grid, STOP_FORCE,
                                                         COMPARED)[1]
            else:
                values = _bounce_values(True) if self.name == "bounce" else _values(COARSE)
                velocity = 0.0 if self.name == "bounce" else 62e-9
                solver = DrainageSolver(drainage_scenario(values, velocity))
                solver.set_motor_stop(False)
                rows = []
                for t in grid:
                    if t > 0.0:
                        solver.advance_to(float(t))
                    o = solver.outputs()
                    rows.append([getattr(o, n) for n in COMPARED])
                arr = np.array(rows)
                self._refs[h] = {n: arr[:, i] for i, n in enumerate(COMPARED)}
        return self._refs[h]

    def error(self, result: dict, h: float) -> float:
        ref = self.reference(h)
        errs = []
        for n in COMPARED:
            a, b = np.asarray(result["drainage." + n], float), ref[n]
            errs.append(float(np.max(np.abs(a - b)) / np.max(np.abs(b))))
        return max(errs)


def run_one(scene: Scene, master: str, h: float, tol: float | None) -> dict:
    record = ["drainage." + n for n in COMPARED]
    t0 = time.perf_counter()
    if master == "jacobi":
        with JacobiMaster(scene.components(), scene.connections()) as m:
            result = m.run(scene.stop, h, record=record)
        stats = {}
    else:
        with AdaptiveMaster(scene.components(), scene.connections(), tolerance=tol,
                            events=scene.events()) as m:
            result = m.run(scene.stop, h, record=record)
            stats = dict(m.stats)
    wall = time.perf_counter() - t0
    err = scene.error(result, h)
    row = {"scene": scene.name, "master": master, "h": h, "tol": tol, "error": err,
           "wall": wall, "steps": stats.get("accepted", int(round(scene.stop / h))),
           "rejected": stats.get("rejected", 0), "trials": stats.get("event_trials", 0)}
    print(f"{scene.name:18s} {master:8s} h = {h:<7g} tol = {tol!s:7s} error {err:.3e}  "
          f"wall {wall:7.2f} s  steps {row['steps']}  rejected {row['rejected']}", flush=True)
    return row


PLAN = {
    "constant_velocity": {"jacobi": (1.0, 0.5, 0.1, 0.05, 0.01),
                          "adaptive": ((1.0, 1e-3), (0.1, 1e-3), (0.1, 1e-5))},
    "constant_force": {"jacobi": (1.0, 0.5, 0.1, 0.05, 0.01),
                       "adaptive": ((1.0, 1e-3), (0.1, 1e-3), (0.1, 1e-5))},
    "bounce": {"jacobi": (1e-3, 5e-4, 2.5e-4, 1e-4),
               "adaptive": ((1e-3, 3e-2), (1e-3, 1e-2), (1e-3, 3e-3))},
}
QUICK = {
    "constant_velocity": {"jacobi": (1.0,), "adaptive": ((1.0, 1e-3),)},
    "constant_force": {"jacobi": (0.1,), "adaptive": ((0.1, 1e-3),)},
    "bounce": {"jacobi": (1e-3,), "adaptive": ((1e-3, 3e-2),)},
}


def table(rows: list[dict]) -> str:
    lines = ["| scene | master | h (s) | tolerance | error | wall (s) | internal steps | "
             "rejected | event trials |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        tol = "-" if r["tol"] is None else f"{r['tol']:g}"
        lines.append(f"| {r['scene']} | {r['master']} | {r['h']:g} | {tol} | {r['error']:.2e} "
                     f"| {r['wall']:.2f} | {r['steps']} | {r['rejected']} | {r['trials']} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", default=list(PLAN), choices=list(PLAN))
    ap.add_argument("--output", help="write the Markdown tables to this file")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--fmu-dir", help="use the FMUs in this folder (default: build them)")
    args = ap.parse_args(argv)
    plan = QUICK if args.quick else PLAN
    with tempfile.TemporaryDirectory() as tmp, threadpool_limits(limits=1):
        fdir = Path(args.fmu_dir) if args.fmu_dir else Path(tmp)
        if not args.fmu_dir:
            build_fmus(fdir)
        fmus = {p.stem: p for p in fdir.glob("*.fmu")}
        rows = []
        for name in args.scenes:
            scene = Scene(name, fmus)
            for h in plan[name]["jacobi"]:
                rows.append(run_one(scene, "jacobi", h, None))
            for h, tol in plan[name]["adaptive"]:
                rows.append(run_one(scene, "adaptive", h, tol))
    text = table(rows)
    print(text)
    if args.output:
        Path(args.output).parent.mkdir(parents=True, exist_ok=True)
        Path(args.output).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
