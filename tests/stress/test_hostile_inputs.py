"""Hostile inputs through every door: each gets a clear, one-line message that names
the parameter. The catalogue is ``docs/hostile_inputs.md`` (door, input, expected answer,
test); inputs already covered by tests/scenario/test_parameters.py,
tests/scenario/test_scenario_io.py, tests/test_cli.py, tests/cosim/fmu/ and tests/cosim/ssp/ are
listed there by test name, not repeated here.

Doors: the Python API (dataclasses, :class:`DrainageSolver`), scenario files through the CLI
(``drainage run``/``show``, in-process like tests/test_cli.py), the SoftContactDrainage FMU
(parameters, inputs, ``fmi2SetupExperiment``/``fmi2DoStep``; errors are logged, printed on
stderr and returned as ``fmi2Fatal`` -- pythonfmu 0.7 cannot return ``fmi2Error``, see
drainage_model/cosim/fmi_support.py) and SSP archives (``drainage cosim``).
"""

from __future__ import annotations

import dataclasses as dc
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from drainage_model import cli
from drainage_model.scenario.errors import ParameterError
from drainage_model.scenario.parameters import Coating, Numerics, Protocol, Scenario
from drainage_model.solver.stepper import STATE_VERSION, DrainageSolver, DrainageSolverError

NAN, INF = math.nan, math.inf
SMALL = {"radial_nodes": 60, "rtol": 1e-5}

BUG_MINUS_INF_VELOCITY = (
    "parameters._number: lo = -inf with lo_incl = True accepts -inf, so protocol.drive_velocity "
    "= -inf passes validation (its valid range reads (-inf, inf)); `drainage run` then exits 1 "
    "with 'step size 0 s fell below the minimum at t = 0 s (min gap nan nm)'")


def small(**groups) -> Scenario:
    s = Scenario.default()
    groups.setdefault("numerics", {})
    groups["numerics"] = {**SMALL, **groups["numerics"]}
    return dc.replace(s, **{g: dc.replace(getattr(s, g), **kw) for g, kw in groups.items()})


# =================================================================================== API
@pytest.mark.parametrize(("make", "name", "fragment"), [
    (lambda: Protocol(profile_times=(10.0, NAN)), "protocol.profile_times[1]", "not NaN"),
    (lambda: Protocol(end_time=100.0, output_interval=INF), "protocol.output_interval",
     "must be <= 100 s"),
    (lambda: Coating(model="rigid", youngs_modulus=NAN), "coating.youngs_modulus", "not NaN"),
    (lambda: Coating(model="half_space", thickness=NAN), "coating.thickness", "not NaN"),
    (lambda: Numerics(atol=INF), "numerics.atol", "must be finite"),
    (lambda: Numerics(max_steps=INF), "numerics.max_steps", "must be an integer"),
    (lambda: Numerics(max_steps=2.5), "numerics.max_steps", "must be an integer"),
    (lambda: Numerics(radial_nodes=10**9), "numerics.radial_nodes", "memory limit"),
], ids=["profile_time_nan", "output_interval_inf", "rigid_ignored_modulus_nan",
        "half_space_ignored_thickness_nan", "atol_inf", "max_steps_inf", "max_steps_2.5",
        "radial_nodes_1e9"])
def test_api_constructors_name_the_parameter(make, name, fragment):
    with pytest.raises(ParameterError) as info:
        make()
    assert info.value.name == name
    message = str(info.value)
    assert message.startswith(f"{name} = ") and fragment in message and "\n" not in message


def test_api_thin_layer_is_refused_by_the_solver_with_the_reason():
    s = small(coating={"thickness": 2.9e-6})  # r_max/delta = 659, T = 0.015 > 0.01
    with pytest.raises(ParameterError) as info:
        DrainageSolver(s)
    assert info.value.name == "coating.thickness"
    assert "too thin for the full layered influence matrix" in str(info.value)
    assert "max_xi_points = 16384" in str(info.value)


@pytest.mark.parametrize("value", [NAN, INF, -INF])
def test_api_non_finite_drive_velocity_is_refused(value):
    sol = DrainageSolver(small(coating={"model": "rigid"}))
    with pytest.raises(ValueError, match=r"^drive_velocity = .* m/s is invalid: must be finite"):
        sol.set_drive_velocity(value)
    assert sol.drive_velocity == 62e-9  # unchanged


@pytest.mark.parametrize("t, message", [(-1.0, r"cannot integrate backwards: t = -1\.0"),
                                        (NAN, r"t = nan s is invalid: must be a finite time")])
def test_api_target_time_before_now_or_nan_is_refused(t, message):
    sol = DrainageSolver(small(coating={"model": "rigid"}))
    sol.advance_to(1.0)
    with pytest.raises(ValueError, match=message):
        sol.advance_to(t)
    assert sol.t == 1.0


def test_api_infinite_target_time_is_refused():
    """advance_to(inf) is refused at once (it could only end at numerics.max_steps)."""
    sol = DrainageSolver(small(protocol={"drive_velocity": -62e-9}))
    with pytest.raises(ValueError, match=r"t = inf s is invalid: must be a finite time"):
        sol.advance_to(INF)
    assert sol.t == 0.0 and sol.stats["steps"] == 0


def test_api_step_budget_through_simulate():
    with pytest.raises(DrainageSolverError, match=r"^numerics\.max_steps = 3 reached at t = "):
        from drainage_model.solver.simulation import simulate

        simulate(small(numerics={"max_steps": 3}))


def test_api_minus_infinite_velocity_is_refused():
    with pytest.raises(ParameterError, match=r"^protocol\.drive_velocity = -inf m/s"):
        Protocol(drive_velocity=-INF)


def test_api_state_with_missing_entries_is_refused():
    sol = DrainageSolver(small(coating={"model": "rigid"}))
    with pytest.raises(KeyError, match="'n'"):
        sol.set_state({"version": np.array(STATE_VERSION)})


@pytest.mark.parametrize("t_eval", [[5.0, 1.0], [1.0, NAN, 5.0]], ids=["unsorted", "nan"])
def test_api_bad_output_times_are_refused(t_eval):
    sol = DrainageSolver(small(coating={"model": "half_space", "thickness": None}))
    with pytest.raises(ValueError, match="t_eval"):
        sol.integrate(10.0, t_eval)


def test_api_motor_stop_takes_a_boolean_only():
    sol = DrainageSolver(small(coating={"model": "rigid"}))
    with pytest.raises((TypeError, ValueError), match="motor_stop|stopped"):
        sol.set_motor_stop("no")


# ============================================================================= TOML / CLI
def _run_cli(tmp_path, capsys, text: str, command: str = "run") -> tuple[int, str]:
    path = tmp_path / "hostile.toml"
    path.write_text(text, encoding="utf-8")
    status = cli.main([command, "-q", str(path)] if command == "run" else [command, str(path)])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    if status != 0:
        assert out == "" and err.count("\n") == 1 and err.startswith("drainage: error: ")
    return status, err


CLI_CASES = [
    # (id, file text, exit status, fragments of the one-line message)
    ("radial_nodes_huge", "[numerics]\nradial_nodes = 100000\n", 2,
     ["numerics.radial_nodes = 100000 is invalid: must be <= 4000",
      "memory limit: the solver stores dense N x N float64 matrices", "128 MB per matrix"]),
    ("radial_nodes_fraction", "[numerics]\nradial_nodes = 200.5\n", 2,
     ["numerics.radial_nodes = 200.5 is invalid: must be an integer"]),
    ("profile_time_after_end", '[protocol]\nprofile_times = ["200 s"]\n', 2,
     ["protocol.profile_times[0] = 200.0 s is invalid: must be <= 120 s",
      "within [0, protocol.end_time]"]),
    ("output_interval_negative", '[protocol]\noutput_interval = "-0.5 s"\n', 2,
     ["protocol.output_interval = -0.5 s is invalid: must be > 0 s"]),
    ("output_interval_after_end", '[protocol]\nend_time = "10 s"\nprofile_times = []\n'
     'output_interval = "20 s"\n', 2,
     ["protocol.output_interval = 20.0 s is invalid: must be <= 10 s", "protocol.end_time"]),
    ("end_time_overflow", '[protocol]\nend_time = "1e400 s"\n', 2,
     ["protocol.end_time = inf s is invalid: must be finite"]),
    ("drive_velocity_nan", "[protocol]\ndrive_velocity = nan\n", 2,
     ["protocol.drive_velocity = nan m/s is invalid: must be a number, not NaN"]),
    ("drive_velocity_plus_inf", '[protocol]\ndrive_velocity = "inf nm/s"\n', 2,
     ["protocol.drive_velocity = inf m/s is invalid: must be finite"]),
    ("rtol_with_unit", '[numerics]\nrtol = "1e-6 m"\n', 2,
     ["numerics.rtol = '1e-6 m' is invalid", "expected a dimensionless number"]),
    ("atol_zero", '[numerics]\natol = "0 nm"\n', 2,
     ["numerics.atol = 0.0 m is invalid: must be > 0 m"]),
    ("radius_boolean", "[geometry]\nsphere_radius = true\n", 2,
     ["geometry.sphere_radius = True is invalid", "must be a number or a quantity string"]),
    ("outer_radius_beyond_sphere", '[numerics]\nouter_radius = "1 m"\n', 2,
     ["numerics.outer_radius = 1.0 m is invalid: must be <= geometry.sphere_radius"]),
    ("on_contact_unknown", '[numerics]\non_contact = "ignore"\n', 2,
     ["numerics.on_contact = 'ignore' is invalid", "'stop' | 'continue'"]),
    ("slip_length_wrong_dimension", '[fluid]\nslip_length = "3 s"\n', 2,
     ["fluid.slip_length = '3 s' is invalid", "expected a length"]),
    ("thin_layer_cost_bound", '[coating]\nthickness = "2.9 um"\n', 2,
     ["coating.thickness = 2.9e-06 m is too thin for the full layered influence matrix"]),
    ("step_budget", "[numerics]\nmax_steps = 3\nradial_nodes = 60\n", 1,
     ["solver failed: numerics.max_steps = 3 reached at t = "]),
]

#: Prescribed motion into a 100 GPa half-space without slip: the film closes at a diverging
#: speed (row 50 of docs/hostile_inputs.md).
SINGULAR_STIFF = ('[coating]\nmodel = "half_space"\nyoungs_modulus = "100 GPa"\n[fluid]\n'
                  'shifted_plane = "0 nm"\n[apparatus]\nspring_constant = "inf"\n[protocol]\n'
                  'end_time = "60 s"\nprofile_times = []\n')


CLI_PARAMS = [pytest.param(*c[1:], id=c[0]) for c in CLI_CASES] + [
    pytest.param('[protocol]\ndrive_velocity = "-inf nm/s"\n', 2,
                 ["protocol.drive_velocity = -inf m/s is invalid: must be finite"],
                 id="drive_velocity_minus_inf"),
]


@pytest.mark.parametrize(("text", "status", "fragments"), CLI_PARAMS)
def test_cli_hostile_scenario_file(tmp_path, capsys, text, status, fragments):
    got, err = _run_cli(tmp_path, capsys, text)
    assert got == status, err
    for fragment in fragments:
        assert fragment in err, err


def test_cli_singular_stiff_coating_ends_at_a_contact(tmp_path, capsys):
    """It used to end with exit 1, "solver failed: step size ... fell below the minimum" at a
    0.03 nm film; the collapse of the film below a molecular diameter is the contact it is:
    exit 0, the contact time and radius printed (the sphere then carries the Hertz load of
    its ~1 um indentation through the trapped film, ~26 N)."""
    path = tmp_path / "stiff.toml"
    path.write_text(SINGULAR_STIFF, encoding="utf-8")
    assert cli.main(["run", str(path)]) == 0
    out, err = capsys.readouterr()
    assert "Traceback" not in err and "error" not in err
    (line,) = [x for x in out.splitlines() if x.strip().startswith("contact")]
    assert "at t = " in line and " r = " in line


def test_cli_show_refuses_the_same_inputs(tmp_path, capsys):
    status, err = _run_cli(tmp_path, capsys, '[fluid]\nviscosity = "-1 mPa*s"\n', "show")
    assert status == 2
    assert "fluid.viscosity = -0.001 Pa*s is invalid: must be > 0 Pa*s" in err


def test_cli_scenario_path_is_a_directory(tmp_path, capsys):
    assert cli.main(["run", "-q", str(tmp_path)]) == 2
    out, err = capsys.readouterr()
    assert err == f"drainage: error: Is a directory: {tmp_path}\n" and out == ""


# ================================================================================== FMU
@pytest.fixture(scope="session")
def drainage_fmu(tmp_path_factory) -> Path:
    """SoftContactDrainage.fmu, built once for this folder (tests/cosim/fmu builds its own set)."""
    from drainage_model.cosim.fmu_build import build_fmus

    return build_fmus(tmp_path_factory.mktemp("stress_fmu"), ["SoftContactDrainage"])[0]


@pytest.fixture
def fmu_slave(drainage_fmu):
    sys.path.insert(0, str(Path(__file__).parents[1] / "cosim" / "fmu"))
    from fmu_helpers import Slave

    made = []

    def make(name: str = "stress") -> Slave:
        s = Slave(drainage_fmu, name)
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()


FMU_COARSE = {"numerics.radial_nodes": 60, "numerics.rtol": 1e-5}

FMU_PARAMETER_CASES = [
    ("viscosity_nan", {"fluid.viscosity": NAN},
     "fluid.viscosity = nan Pa*s is invalid: must be a number, not NaN"),
    ("radius_inf", {"geometry.sphere_radius": INF},
     "geometry.sphere_radius = inf m is invalid: must be finite"),
    ("radial_nodes_huge", {"numerics.radial_nodes": 100000},
     "numerics.radial_nodes = 100000 is invalid: must be <= 4000 (memory limit"),
    ("outer_radius_beyond_sphere", {"numerics.outer_radius": 1.0},
     "numerics.outer_radius = 1.0 m is invalid: must be <= geometry.sphere_radius"),
    ("initial_gap_beyond_lubrication", {"apparatus.initial_gap": 2e-3},
     "apparatus.initial_gap = 0.002 m is invalid: must be <= 0.1 * geometry.sphere_radius"),
    ("thin_layer_cost_bound", {"coating.thickness": 2.9e-6},
     "coating.thickness = 2.9e-06 m is too thin for the full layered influence matrix"),
    ("on_contact_unknown", {"numerics.on_contact": "ignore"},
     "numerics.on_contact = 'ignore' is invalid"),
    ("rtol_negative", {"numerics.rtol": -1e-6}, "numerics.rtol = -1e-06 is invalid"),
]


@pytest.mark.fmu
@pytest.mark.parametrize(("params", "message"), [c[1:] for c in FMU_PARAMETER_CASES],
                         ids=[c[0] for c in FMU_PARAMETER_CASES])
def test_fmu_hostile_parameter_is_named_and_refuses_steps(fmu_slave, params, message, capfd):
    s = fmu_slave()
    # fmi2Fatal from exitInitializationMode (it used to be logged with fmi2OK, then
    # fmi2Discard on every step): the host stops there, and the message is on stderr too
    assert s.start_status({**FMU_COARSE, **params}) == 4
    errors = s.errors()
    assert errors and message in errors[0], errors
    assert message in capfd.readouterr().err


@pytest.mark.fmu
@pytest.mark.parametrize(("name", "value"), [("coating.youngs_modulus", 2e6),
                                             ("coating.model", "rigid")])
def test_fmu_fixed_parameter_change_after_initialisation(fmu_slave, name, value):
    s = fmu_slave().start(FMU_COARSE)
    assert s.step_status(0.0, 0.5) == 0
    s.set(**{name: value})
    assert s.errors() and f"'{name}' has variability 'fixed'" in s.errors()[0]
    assert s.step_status(0.5, 0.5) == 4  # fmi2Fatal at the next step


@pytest.mark.fmu
def test_fmu_non_finite_start_time(fmu_slave):
    s = fmu_slave()
    from fmu_helpers import call_status  # on sys.path through the fmu_slave fixture

    s.fmu.setupExperiment(startTime=NAN)
    s.fmu.enterInitializationMode()
    assert call_status(s.fmu.exitInitializationMode) == 4  # fmi2Fatal
    assert s.errors() and "start time nan is not finite" in s.errors()[0]


@pytest.mark.fmu
def test_fmu_step_budget_is_a_logged_error(fmu_slave):
    s = fmu_slave().start({**FMU_COARSE, "numerics.max_steps": 3})
    assert s.step_status(0.0, 0.5) == 4  # a failed step is fmi2Fatal
    assert "numerics.max_steps = 3 reached at t = " in s.errors()[0]


@pytest.mark.fmu
def test_fmu_huge_communication_step_is_bounded(fmu_slave):
    """doStep(0, 1e300) on a retraction: no contact ends it, the step budget does."""
    s = fmu_slave().start({**FMU_COARSE, "numerics.max_steps": 200},
                          {"drive_velocity": -62e-9})
    assert s.step_status(0.0, 1e300) == 4
    assert "numerics.max_steps = 200 reached" in s.errors()[0]


@pytest.mark.fmu
def test_fmu_absurd_but_finite_velocity_ends_cleanly(fmu_slave):
    """1e10 m/s from the first step: the film closes at once; contact is reported."""
    s = fmu_slave().start(FMU_COARSE, {"drive_velocity": 1e10})
    assert s.step_status(0.0, 0.5) == 0
    assert s.get("contact") is True
    assert math.isfinite(s.get("hydrodynamic_force"))
    assert any("contact: the minimum gap reached 0" in m for _, m in s.messages)


# ================================================================================== SSP
SSP_HOSTILE = {
    "missing_fmu": "resources/CantileverSpring.fmu",
    "unknown_variable": "fluid.viscosty",
}


@pytest.fixture(scope="session")
def ssp_hostile_runs(drainage_fmu, tmp_path_factory):
    """``{(case, engine): (exit status, stderr)}`` of `drainage cosim` on two broken archives:
    ConstantVelocityApproach (set ``coarse``) without its CantileverSpring.fmu, and with
    ``fluid.viscosity`` misspelt in the contact's .ssv. Runs in child processes, two at a
    time."""
    import os
    import subprocess
    from concurrent.futures import ThreadPoolExecutor

    from drainage_model.cosim.fmu_build import FMU_NAMES, build_fmus
    from drainage_model.cosim.ssp_build import _zip_bytes, package_files
    from drainage_model.cosim.ssp_run import available_engines

    fmu_dir = drainage_fmu.parent
    given = os.environ.get("DRAINAGE_SSP_FMU_DIR")
    if given:
        fmu_dir = Path(given)
    else:
        missing = [n for n in FMU_NAMES if not (fmu_dir / f"{n}.fmu").is_file()]
        build_fmus(fmu_dir, missing)
    files = package_files("ConstantVelocityApproach", fmu_dir, ["coarse"])
    out = tmp_path_factory.mktemp("stress_ssp")
    broken = dict(files)
    del broken[SSP_HOSTILE["missing_fmu"]]
    (out / "missing_fmu.ssp").write_bytes(_zip_bytes(broken))
    broken = dict(files)
    for name in broken:
        if name.endswith(".contact.ssv"):
            broken[name] = broken[name].replace(b'name="fluid.viscosity"',
                                                b'name="fluid.viscosty"')
    (out / "unknown_variable.ssp").write_bytes(_zip_bytes(broken))

    def run(job):
        case, engine = job
        proc = subprocess.run(
            [sys.executable, "-m", "drainage_model.cli", "cosim", str(out / f"{case}.ssp"),
             "--engine", engine, "--step", "0.5 s", "--parameter-set", "coarse",
             "--stop-time", "1 s", "--quiet"],
            capture_output=True, text=True, timeout=300,
            env=dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1"))
        return job, (proc.returncode, proc.stderr)

    jobs = [(c, e) for c in SSP_HOSTILE for e in ("fmpy", "libcosim")
            if e in available_engines()]
    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(pool.map(run, jobs))


@pytest.mark.fmu
@pytest.mark.parametrize("engine", ["fmpy", "libcosim"])
@pytest.mark.parametrize("case", list(SSP_HOSTILE))
def test_ssp_hostile_archive_is_named(ssp_hostile_runs, case, engine):
    """A broken archive is refused before any engine starts: exit 2, one line naming the
    missing FMU file or the unknown variable."""
    if (case, engine) not in ssp_hostile_runs:
        pytest.skip(f"engine {engine} not installed")
    status, err = ssp_hostile_runs[(case, engine)]
    assert "Traceback" not in err
    assert err.count("\n") == 1 and err.startswith("drainage: error: ")
    assert status == 2, err
    assert SSP_HOSTILE[case] in err, err
