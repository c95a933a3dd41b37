"""What a scene costs: three tables, printed and written to docs/performance/scene_costs.md.

1. **Rigid wall with surface forces** (Fig. 4b spring, rigid wall, h_s = 35 nm, 62 nm/s,
   accuracy 0.02 nm): ``drainage run`` end to end with and without van der Waals (A = 4e-19 J)
   -- the exact scalar ODE both -- and, with ``--grid``, the grid model's solver time on the
   vdW scene (``simulate(..., shortcuts=False)``), with contact time and estimate of each.
2. **drainage dynamic** on the half-space scene (E = 1.05 MPa, nu = 0.5, R = 19.1 mm, eta = 0.2
   Pa s, prescribed motion, p = 0 at r_max = R, 0.1 Hz, 1 nm) at D = 0.3, 1, 3 D_c: the default
   (auto: the frequency method) and the time method, G''/G''0 and G'/G''0 against the exact
   values, the error estimates and the cost per distance.
   The same scene with a free sphere (``apparatus.mass``, a 19.1 mm glass sphere, 73 g): the
   exact two-state ODE with and without van der Waals end to end, and with ``--grid`` the grid
   model's solver time on the vdW scene.
3. **Start-up**: ``drainage run`` of every shipped scenario file end to end against the floor
   ``python -c "import numpy, scipy.linalg"`` (median of ``--repeat`` runs, interleaved, warm
   disk: one unmeasured run of each first, bytecode written and reused), and the FMU's
   instantiate time (first and later instances in one process).

Usage::

    python benchmarks/bench_scene_costs.py [--repeat 5] [--grid] [--no-write]
    python benchmarks/bench_scene_costs.py --only free_sphere --grid   # print one table

BLAS is pinned to one thread (OPENBLAS_NUM_THREADS=1, also in the subprocesses). The process
leaves through ``os._exit`` (pythonfmu FMUs can crash at interpreter exit).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
PAGE = ROOT / "docs" / "performance" / "scene_costs.md"
FLOOR = [sys.executable, "-c", "import numpy, scipy.linalg"]

RIGID_TOML = """name = "{name}"
[geometry]
sphere_radius = "19.1 mm"
[coating]
model = "rigid"
[fluid]
viscosity = "0.2 Pa*s"
shifted_plane = "35 nm"
[apparatus]
spring_constant = "165.3 N/m"
initial_gap = "1974 nm"
[protocol]
drive_velocity = "62 nm/s"
end_time = "120 s"
output_interval = "0.5 s"
[numerics]
accuracy = "0.02 nm"
"""
VDW = '[surface_forces]\nhamaker_constant = "4e-19 J"\n'
#: a 19.1 mm glass sphere (2.5 g/cm^3): 4/3 pi R^3 rho = 73 g
FREE_MASS = 'mass = "73 g"\n'


#: The subprocesses write and reuse bytecode (a "warm disk" is one with the package's .pyc, as
#: an installed package has them): an environment with PYTHONDONTWRITEBYTECODE would compile
#: the package's ~40 modules in every process (0.2-0.5 s, measured), which no user pays.
_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
_ENV["PYTHONPYCACHEPREFIX"] = os.path.join(tempfile.gettempdir(), "bench_scene_costs_pyc")


def _drainage(*args: str) -> list[str]:
    return [sys.executable, "-m", "drainage_model.cli", *args]


def _wall(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=_ENV)
    elapsed = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {proc.stderr.strip()[-400:]}")
    return elapsed


def _medians(commands: dict[str, list[str]], repeat: int) -> dict[str, float]:
    """Median wall time of each command over ``repeat`` interleaved rounds (one warm-up)."""
    for cmd in commands.values():
        _wall(cmd)
    times: dict[str, list[float]] = {k: [] for k in commands}
    for _ in range(repeat):
        for key, cmd in commands.items():
            times[key].append(_wall(cmd))
    return {k: statistics.median(v) for k, v in times.items()}


def rigid_table(repeat: int, grid: bool, tmp: Path, free: bool = False) -> list[str]:
    """The rigid wall with and without van der Waals; ``free``: a free sphere of
    :data:`FREE_MASS` on the same spring."""
    files = {}
    prefix = "free_rigid" if free else "rigid"
    for name, extra in ((f"{prefix}_vdw", VDW), (f"{prefix}_no_vdw", "")):
        path = tmp / f"{name}.toml"
        text = RIGID_TOML.format(name=name)
        if free:
            text = text.replace("[protocol]", FREE_MASS + "[protocol]")
        path.write_text(text + extra)
        files[name] = path
    cmds = {k: _drainage("run", str(p), "-o", str(tmp / f"out_{k}")) for k, p in files.items()}
    cmds["floor"] = FLOOR
    med = _medians(cmds, repeat)
    from drainage_model.scenario.toml_io import load_scenario
    from drainage_model.solver.simulation import simulate

    rows = ["| scene | method | end to end (s) | solver (s) | contact (s) | estimate |",
            "|---|---|---|---|---|---|"]
    for name, path in files.items():
        sc = load_scenario(path)
        res = simulate(sc)
        est = res.error_estimate
        rows.append(f"| {name} | {est.method} | {med[name]:.3f} | "
                    f"{res.stats['wall_time']:.4f} | "
                    f"{res.contact.time if res.contact else math.nan:.4f} "
                    f"({res.contact.kind if res.contact else '-'}) | "
                    f"{est.central_gap * 1e9:.2g} nm |")
        if grid and name == f"{prefix}_vdw":
            t0 = time.perf_counter()
            g = simulate(sc, shortcuts=False)
            wall = time.perf_counter() - t0
            rows.append(f"| {name} | grid model ({g.stats['radial_nodes']} nodes, "
                        f"{g.stats['steps']} steps) | - | {wall:.2f} | "
                        f"{g.contact.time if g.contact else math.nan:.4f} "
                        f"({g.contact.kind if g.contact else '-'}) | "
                        f"{g.error_estimate.central_gap * 1e9:.2g} nm |")
    ratio = med[f"{prefix}_vdw"] / med[f"{prefix}_no_vdw"]
    rows.append("")
    rows.append(f"End to end, vdW / no vdW: **{ratio:.2f}x** (target <= 3x); the import floor "
                f"was {med['floor']:.3f} s in the same rounds.")
    return rows


def dynamic_table() -> list[str]:
    from drainage_model import Scenario
    from drainage_model.physics.oscillation_reference import crossover_distance
    from drainage_model.scenario.parameters import Apparatus, Coating, Fluid, Geometry, Numerics
    from drainage_model.science.dynamic import dynamic_response

    R, eta, f = 19.1e-3, 0.2, 0.1
    sc = Scenario(geometry=Geometry(sphere_radius=R),
                  coating=Coating(model="half_space", youngs_modulus=1.05e6, poisson_ratio=0.5),
                  fluid=Fluid(viscosity=eta, shifted_plane=0.0),
                  apparatus=Apparatus(spring_constant=math.inf, initial_gap=1e-6),
                  numerics=Numerics(outer_radius=R))
    w = 2 * math.pi * f
    d_c = crossover_distance(R, eta, w, sc.coating.reduced_modulus)
    exact = {0.3: (0.48789, 0.43529), 1.0: (0.96711, 0.16692), 3.0: (0.99874, 0.03334)}
    rows = ["| D/D_c | method | G''/G''0 | error | estimate | G'/G''0 | error | estimate | "
            "cost (s) |", "|---|---|---|---|---|---|---|---|---|"]
    for method in ("auto", "time"):
        for x, (loss_x, stor_x) in exact.items():
            t0 = time.perf_counter()
            resp = dynamic_response(sc, frequency=f, amplitude=1e-9, distances=[x * d_c],
                                    method=method)
            wall = time.perf_counter() - t0
            (p,) = resp.points
            g0 = 6 * math.pi * eta * R**2 * w / p.distance
            loss, stor = p.G_loss / g0, p.G_storage / g0
            label = method if method == "time" else f"auto = {resp.method}"
            rows.append(f"| {x:g} | {label} | {loss:.5f} | {loss - loss_x:+.1e} | "
                        f"{p.G_loss_error / g0:.1e} | {stor:.5f} | {stor - stor_x:+.1e} | "
                        f"{p.G_storage_error / g0:.1e} | {wall:.2f} |")
    lam = R / 2
    rows.append("")
    rows.append(f"The errors are against the infinite film; p = 0 at r_max = R lowers G''/G''0 "
                f"by 2D/Lambda = {2 * 0.3 * d_c / lam:.1e}, {2 * d_c / lam:.1e}, "
                f"{6 * d_c / lam:.1e} at 0.3, 1, 3 D_c (the rigid far field; D_c = "
                f"{d_c * 1e6:.3f} um), which the estimates (numerics only) do not cover.")
    return rows


#: A file whose warm-up run takes longer than this many floors is bound by its solver work,
#: not by start-up: it is timed once more, not in every round.
COMPUTE_BOUND = 5.0


def startup_table(repeat: int, tmp: Path) -> list[str]:
    files = sorted(p for p in EXAMPLES.glob("*.toml") if not p.name.startswith("sweep"))
    cmds = {p.name: _drainage("run", str(p), "-o", str(tmp / f"out_{p.stem}")) for p in files}
    floor = _wall(FLOOR)
    warm = {k: _wall(c) for k, c in cmds.items()}
    heavy = {k for k, t in warm.items() if t > COMPUTE_BOUND * floor}
    light = {k: c for k, c in cmds.items() if k not in heavy}
    light["floor"] = FLOOR
    med = _medians(light, repeat)
    med.update({k: _wall(cmds[k]) for k in sorted(heavy)})
    rows = ["| file | end to end (s) | / floor | |", "|---|---|---|---|"]
    rows.append(f"| `import numpy, scipy.linalg` (floor) | {med['floor']:.3f} | 1.00 | |")
    for p in files:
        note = "solver-bound (timed once)" if p.name in heavy else ""
        rows.append(f"| {p.name} | {med[p.name]:.3f} | {med[p.name] / med['floor']:.2f} | "
                    f"{note} |")
    return rows


def fmu_table(tmp: Path) -> list[str]:
    from drainage_model.cosim.fmu_build import build_fmus

    out = tmp / "fmus"
    out.mkdir(exist_ok=True)
    paths = build_fmus(out, ["SoftContactDrainage"], validate=False)
    fmu = next(Path(p) for p in paths if "SoftContactDrainage" in Path(p).name)
    code = f"""
import os, time
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave
path = {str(fmu)!r}
md = read_model_description(path)
unzip = extract(path)
times = []
for i in range(4):
    t0 = time.perf_counter()
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=
                  md.coSimulation.modelIdentifier, instanceName=f"i{{i}}")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    times.append(time.perf_counter() - t0)
    s.terminate()
    s.freeInstance()
print(" ".join(f"{{t:.4f}}" for t in times))
os._exit(0)
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=_ENV)
    if proc.returncode != 0:
        return [f"FMU timing failed: {proc.stderr.strip()[-300:]}"]
    t = [float(x) for x in proc.stdout.split()]
    return ["| SoftContactDrainage | instantiate + initialise (s) |", "|---|---|",
            f"| first instance in the process | {t[0]:.3f} |",
            f"| later instances (median of {len(t) - 1}) | {statistics.median(t[1:]):.3f} |"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--grid", action="store_true", help="also time the grid model on the vdW "
                    "scene (~10-30 s)")
    ap.add_argument("--no-write", action="store_true", help="print only")
    ap.add_argument("--only", choices=("free_sphere",), help="print this one table only")
    args = ap.parse_args()
    free_title = "Free rigid sphere with surface forces"
    if args.only == "free_sphere":
        with tempfile.TemporaryDirectory() as d:
            rows = rigid_table(args.repeat, args.grid, Path(d), free=True)
        print("\n".join([f"## {free_title}", "", *rows]))
        sys.stdout.flush()
        os._exit(0)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        sections = [("Rigid wall with surface forces", rigid_table(args.repeat, args.grid, tmp)),
                    (free_title, rigid_table(args.repeat, args.grid, tmp, free=True)),
                    ("drainage dynamic: default and time method", dynamic_table()),
                    ("Start-up: every shipped scenario file", startup_table(args.repeat, tmp)),
                    ("FMU instantiate time", fmu_table(tmp))]
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    head = [
        "# What a scene costs",
        "",
        f"Measured {stamp} on {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()} ({platform.platform()}); one BLAS thread; the machine "
        "was shared, so absolute times are noisy and the ratios (taken in the same "
        "interleaved rounds) are what to read. Reproduce with "
        f"`python benchmarks/bench_scene_costs.py --repeat {args.repeat}"
        f"{' --grid' if args.grid else ''}`.",
        "",
    ]
    text = list(head)
    for title, rows in sections:
        text += [f"## {title}", "", *rows, ""]
    print("\n".join(text))
    if not args.no_write:
        PAGE.parent.mkdir(parents=True, exist_ok=True)
        existing = PAGE.read_text() if PAGE.exists() else ""
        marker = "<!-- derivations -->"
        tail = existing[existing.index(marker):] if marker in existing else ""
        PAGE.write_text("\n".join(text) + ("\n" + tail if tail else ""))
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
