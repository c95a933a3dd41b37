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
import importlib.util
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
                solver = DrainageSolver.planned(drainage_scenario(values, velocity))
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


def run_ecco(scene: Scene, h: float, tol: float) -> dict:
    """libcosim's ECCO (Sadjina & Pedersen 2020: energy-conservation-based step control, not
    iterative) on the bounce: the inertia-film power bond (velocity, force); initial step
    1e-4 s, steps in [1e-6, h]; its samples interpolated linearly to the communication points."""
    from fmpy import read_model_description
    from libcosimpy.CosimAlgorithm import CosimAlgorithm, EccoParams
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    refs = {}
    for comp in scene.components():
        md = read_model_description(str(comp.fmu))
        refs[comp.name] = {v.name: (v.valueReference, v.type) for v in md.modelVariables}
    algo = CosimAlgorithm.create_ecco_algorithm(EccoParams(
        safety_factor=0.8, step_size=1e-4, min_step_size=1e-6, max_step_size=h,
        min_change_rate=0.2, max_change_rate=1.5, abs_tolerance=tol, rel_tolerance=tol,
        p_gain=0.2, i_gain=0.15))
    ex = CosimExecution.from_algorithm(algo)
    index = {}
    defaults = _values({})
    for comp in scene.components():
        index[comp.name] = ex.add_local_slave(CosimLocalSlave(str(comp.fmu), comp.name))
        for key, value in comp.parameters.items():
            if comp.name == "drainage" and not isinstance(value, str) and value == defaults[key]:
                continue
            ref, typ = refs[comp.name][key]
            if typ == "Real":
                ex.real_initial_value(index[comp.name], ref, float(value))
            elif typ == "Integer":
                ex.integer_initial_value(index[comp.name], ref, int(value))
            elif typ == "String":
                ex.string_initial_value(index[comp.name], ref, str(value))
    iv, dv = refs["inertia"], refs["drainage"]
    i, d = index["inertia"], index["drainage"]
    ex.connect_real_variables(i, iv["velocity"][0], d, dv["drive_velocity"][0])
    ex.connect_real_variables(d, dv["hydrodynamic_force"][0], i, iv["hydrodynamic_force"][0])
    algo.add_power_bond(i, iv["velocity"][0], iv["hydrodynamic_force"][0],
                        d, dv["hydrodynamic_force"][0], dv["drive_velocity"][0])
    last = CosimObserver.create_last_value()  # exposes every variable (ECCO reads inputs)
    series = CosimObserver.create_time_series()
    ex.add_observer(last)
    ex.add_observer(series)
    for n in COMPARED:
        series.start_time_series(d, dv[n][0], CosimVariableType.REAL)
    t0 = time.perf_counter()
    if not ex.simulate_until(int(round(scene.stop * 1e9))):
        raise RuntimeError("ECCO run failed")
    wall = time.perf_counter() - t0
    grid = communication_points(0.0, scene.stop, h)
    result = {}
    for n in COMPARED:
        tt, _steps, vals = series.time_series_real_samples(d, dv[n][0], 0, 1_000_000)
        t = np.asarray(tt, dtype=float) * 1e-9
        result["drainage." + n] = np.interp(grid, t, np.asarray(vals, dtype=float))
    err = scene.error(result, h)
    row = {"scene": scene.name, "master": "libcosim ECCO", "h": h, "tol": tol, "error": err,
           "wall": wall, "steps": len(t), "rejected": 0, "trials": 0}
    print(f"{scene.name:18s} ECCO     h = {h:<7g} tol = {tol!s:7s} error {err:.3e}  "
          f"wall {wall:7.2f} s  steps {row['steps']}", flush=True)
    return row


def run_one(scene: Scene, master: str, h: float, tol: float | None) -> dict:
    """One run of ``master`` ("jacobi", "adaptive" or "iterated": adaptive with
    ``iterate=True``) at communication step ``h`` and tolerance ``tol``."""
    record = ["drainage." + n for n in COMPARED]
    t0 = time.perf_counter()
    if master == "jacobi":
        with JacobiMaster(scene.components(), scene.connections()) as m:
            result = m.run(scene.stop, h, record=record)
        stats = {}
    else:
        with AdaptiveMaster(scene.components(), scene.connections(), tolerance=tol,
                            events=scene.events(), iterate=master == "iterated") as m:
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
    "constant_velocity": {"jacobi": (1.0, 0.1, 0.01),
                          "adaptive": ((1.0, 1e-3), (0.1, 1e-4))},
    "constant_force": {"jacobi": (1.0, 0.5, 0.1, 0.05, 0.01),
                       "adaptive": ((1.0, 1e-3), (0.5, 1e-3), (0.1, 1e-4))},
    "bounce": {"jacobi": (1e-3, 5e-4, 2.5e-4, 1e-4),
               "adaptive": ((1e-3, 3e-2), (1e-3, 1e-2), (1e-3, 3e-3)),
               "iterated": ((1e-3, 1e-1), (1e-3, 3e-2)),
               "ecco": ((1e-3, 1e-7), (1e-3, 1e-8), (1e-3, 1e-9))},
}
QUICK = {
    "constant_velocity": {"jacobi": (1.0,), "adaptive": ((1.0, 1e-3),)},
    "constant_force": {"jacobi": (0.1,), "adaptive": ((0.1, 1e-3),)},
    "bounce": {"jacobi": (1e-3,), "adaptive": ((1e-3, 3e-2),), "ecco": ((1e-3, 1e-7),)},
}


def table(rows: list[dict]) -> str:
    lines = ["| scene | master | h (s) | tolerance | error | wall (s) | internal steps | "
             "rejected | event trials |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        tol = "-" if r["tol"] is None else f"{r['tol']:g}"
        lines.append(f"| {r['scene']} | {r['master']} | {r['h']:g} | {tol} | {r['error']:.2e} "
                     f"| {r['wall']:.2f} | {r['steps']} | {r['rejected']} | {r['trials']} |")
    return "\n".join(lines)


PAGE = """# Co-simulation masters: Jacobi and adaptive

This page is written by `benchmarks/bench_cosim_master.py` (command at the end); the numbers are
one run on a shared 2-core machine, so wall times are comparable within the page only.

## The two masters

`JacobiMaster` (`drainage_model/cosim/fmi_master.py`) is the fixed-step loop every engine here
uses (libcosim's fixed step and fmpy's SSP runner do the same): at each communication point all
outputs are read, all inputs set, every FMU steps by h with its inputs held. Each feedthrough
link adds one step of lag, so the constant-force stop (force -> spring -> motor -> drainage) is
seen two to three steps late and the error is first order in h.

`AdaptiveMaster` (`drainage_model/cosim/event_master.py`) keeps the same components,
connections and rows (one per communication point) and between two points takes internal
steps that it can undo (`fmi2GetFMUstate`/`fmi2SetFMUstate`):

- the interface is settled at every point: inputs iterated to `u = y(u)` (fixed point; Newton
  with a finite-difference interface Jacobian for a Real loop whose fixed point does not settle),
  so a chain of feedthroughs acts at once;
- events: a declared `Threshold` (a connected output reaching a level) or a connected Boolean
  that changed makes it roll back and locate the instant to `event_tolerance` (default 1e-6 h):
  Illinois regula falsi on the threshold, bisection on the Boolean; it continues from the
  event;
- coupling error: error-controlled inputs are held at their extrapolated mean over the step,
  `u0 + (s/2) u0'` (exact for a linear signal: second-order coupling), and the step is rejected
  and retried when the value at the end of the step differs from `u0 + s u0'` by more than
  `tolerance` times the signal's scale (embedded extrapolation estimate); `error_estimate =
  "doubling"` compares one step with two half steps instead (three times the work).
  Error-controlled are the Real inputs that act through a state of their unit: an input that
  every output of its unit depends on directly (the spring's force) is exact at the points
  after the interface is settled. `controlled=` overrides the choice;
- `iterate=True` (master "iterated" below): for loops through states (the sphere's inertia
  and the film force), each step's held values `w` are iterated to the trapezoidal condition
  `w = (u(t) + u(t + s; w)) / 2` by Newton with the Jacobian from perturbed steps from the
  saved state (one extra step per controlled input), falling back to a fixed-point update;
  stable where the explicit hold is not (a split oscillator at omega h = 2 keeps its
  amplitude), at several steps' cost per step.

From the command line: `drainage cosim SYSTEM.ssp --master adaptive [--tolerance 1e-4]`
(`--master jacobi` for the fixed-step loop); a CantileverSpring's finite `stop_force` becomes
the threshold on the force it receives.

## What each master supports here

| | Jacobi (this package, libcosim fixed step, fmpy SSP) | AdaptiveMaster |
|---|---|---|
| communication step | fixed | internal steps between fixed output points |
| feedthrough chains | one step of lag per link | settled at each point |
| algebraic loops | not iterated | fixed point, Newton (finite differences) |
| loops through states | explicit | explicit, or iterated steps (`iterate=True`) |
| events inside a step | seen at the next point | located by rollback to `event_tolerance` |
| coupling error control | none | embedded extrapolation or step doubling |
| FMU capabilities needed | doStep | doStep, get/set FMU state |

Not done: input derivatives (`fmi2SetRealInputDerivatives`: pythonfmu does not provide
`canInterpolateInputs`, so the extrapolated hold is a constant per step), and FMI 3.0 (the
FMUs and both masters are FMI 2.0 only; FMI 3.0 FMUs with pythonfmu3 were not built).

Which master by default: `drainage cosim` keeps `--engine libcosim` (fixed-step Jacobi) as the
default, since the adaptive master is not better on every scene: with a constant input both
are exact and the adaptive one costs more (state saves at every step).

## libcosim's ECCO

libcosimpy 0.0.6 exposes libcosim's ECCO algorithm (energy-conservation-based coupling error
control, Sadjina & Pedersen 2020): non-iterative, a PI controller on the residual power of
declared power bonds (an output/input pair on each side whose product is a power). It cannot
run the SSP systems: `CosimExecution.from_ssp_file` builds a fixed-step execution, and the
motor-drainage-spring loop has no power bond (the DriveMotor takes no force, the spring's
force is a measurement). It runs the bounce, built by hand (`from_algorithm`, local slaves,
connections, one bond: inertia velocity/force with drainage force/velocity; a last-value
observer must be added or ECCO fails with "Variable with reference 3 not found in exposed
variables"). Its tolerances are on the power residual (W; the bounce exchanges up to about
4e-4 W); its samples are interpolated linearly to the communication points for the error.

## Scenes

- **constant_velocity**: DriveMotor -> SoftContactDrainage -> CantileverSpring -> DriveMotor at
  62 nm/s for 120 s (Fig. 4b scenario, 80 radial nodes, rtol 1e-5). A constant input has no
  coupling error: both masters equal the direct solver to the last bit.
- **constant_force**: the same loop, the motor stopped when the film force reaches 150 uN;
  reference: the direct solver stopped at the crossing instant (bisection to 1e-9 s).
- **bounce**: a free sphere (R = 5 cm, 513 g, U0 = 3.67 mm/s onto a 1 MPa half space in
  1 mPa s oil, St = 40) whose inertia is the SphereInertia FMU and whose film is
  SoftContactDrainage on a rigid mount driven by the inertia's velocity, 60 ms (approach,
  elastic rebound, exit). Reference: SoftContactDrainage's own free sphere (the monolithic
  solution), at the same communication points.

Error: `max |y - y_ref| / max |y_ref|` over the communication points, the larger of the central
gap and the hydrodynamic force. Internal steps: accepted steps of the adaptive master
(Jacobi: the communication steps).

## Coupling error and wall time

{table}

## Constant force at h = 0.1 s, side by side

{ratio}

Reproduce: `python benchmarks/bench_cosim_master.py --output docs/cosim/masters.md` (about
7 minutes on the shared machine; `--quick` for a smoke run).
"""


def ratio_runs(scene: Scene, repeat: int) -> tuple[list[dict], str]:
    """Jacobi and adaptive at h = 0.1 s on the constant-force scene, interleaved."""
    rows = []
    for _ in range(repeat):
        rows.append(run_one(scene, "jacobi", 0.1, None))
        rows.append(run_one(scene, "adaptive", 0.1, 1e-4))
    jac = sorted(r["wall"] for r in rows if r["master"] == "jacobi")
    ada = sorted(r["wall"] for r in rows if r["master"] == "adaptive")
    err_j = max(r["error"] for r in rows if r["master"] == "jacobi")
    err_a = max(r["error"] for r in rows if r["master"] == "adaptive")
    ratio = float(np.median(ada) / np.median(jac))
    text = (f"{repeat} interleaved runs each: Jacobi error {err_j:.2e}, median wall time "
            f"{np.median(jac):.2f} s; adaptive (tolerance 1e-4) error {err_a:.2e}, median wall "
            f"time {np.median(ada):.2f} s; ratio adaptive / Jacobi = {ratio:.2f} (target: error "
            f"<= 1e-4 at <= 3x Jacobi's wall time).")
    return rows, text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", default=list(PLAN), choices=list(PLAN))
    ap.add_argument("--output", help="write the Markdown tables to this file")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--fmu-dir", help="use the FMUs in this folder (default: build them)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="interleaved constant-force runs for the wall-time ratio (default 3)")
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
            for h, tol in plan[name].get("iterated", ()):
                rows.append(run_one(scene, "iterated", h, tol))
            if plan[name].get("ecco") and importlib.util.find_spec("libcosimpy") is not None:
                for h, tol in plan[name]["ecco"]:
                    rows.append(run_ecco(scene, h, tol))
        ratio = "(not run)"
        if "constant_force" in args.scenes and not args.quick:
            _rows, ratio = ratio_runs(Scene("constant_force", fmus), args.repeat)
    text = table(rows)
    print(text)
    print(ratio)
    if args.output:
        Path(args.output).parent.mkdir(parents=True, exist_ok=True)
        Path(args.output).write_text(PAGE.replace("{table}", text).replace("{ratio}", ratio))
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
