"""SoftContactDrainage with surface forces and with a free sphere (apparatus.mass > 0): the
same integration as the direct solver, bit for bit, with a bit-identical rollback; the
surface-force output; list parameters as FMI array elements; bad values fatal and named."""

from __future__ import annotations

import math

import numpy as np
from fmpy import read_model_description
from fmu_helpers import DRAINAGE_OUTPUTS, DirectDrainage, drainage_values

from drainage_model.cosim.fmi_master import communication_points

FATAL = 4
VDW = {"surface_forces.hamaker_constant": 4e-19, "surface_forces.equilibrium_gap": 0.5e-9,
       "numerics.radial_nodes": 80, "numerics.rtol": 1e-5}


def _run_steps(s, t0: float, h: float, n: int):
    out = []
    for k in range(n):
        s.fmu.doStep(t0 + k * h, h)
        out.append(s.reals(DRAINAGE_OUTPUTS))
    return out


def _bit_identical_with_rollback(slave, params, h, n_first, n_second, name):
    s = slave("SoftContactDrainage", name).start(params)
    times = communication_points(0.0, (n_first + n_second) * h, h)
    ref = DirectDrainage(drainage_values(params)).run(times)
    got = _run_steps(s, 0.0, h, n_first)
    state = s.fmu.getFMUstate()
    first = _run_steps(s, n_first * h, h, n_second)
    s.fmu.setFMUstate(state)
    again = _run_steps(s, n_first * h, h, n_second)
    assert again == first
    rows = got + first
    for j, name_ in enumerate(DRAINAGE_OUTPUTS):
        assert [r[j] for r in rows] == [float(v) for v in ref[name_][1:]], name_
    assert not s.errors()
    return rows


def test_surface_forces_fmu_equals_the_direct_solver_and_rolls_back(slave):
    rows = _bit_identical_with_rollback(slave, VDW, 0.5, 60, 40, "vdw")
    surface = [r[DRAINAGE_OUTPUTS.index("surface_force")] for r in rows]
    assert min(surface) < -5e-8  # the attraction is there (0.1 uN at 50 s), reported apart
    hydro = [r[DRAINAGE_OUTPUTS.index("hydrodynamic_force")] for r in rows]
    assert all(f > 0 for f in hydro)


def test_free_sphere_fmu_equals_the_direct_solver_and_rolls_back(slave):
    params = {"apparatus.mass": 50.0, "numerics.radial_nodes": 80, "numerics.rtol": 1e-5}
    rows = _bit_identical_with_rollback(slave, params, 0.5, 40, 40, "heavy")
    # a 50 kg sphere on the 165 N/m spring lags the motor (the drive acts through the spring)
    massless = DirectDrainage(drainage_values({"numerics.radial_nodes": 80,
                                               "numerics.rtol": 1e-5})).run(
        communication_points(0.0, 40.0, 0.5))
    i = DRAINAGE_OUTPUTS.index("central_gap")
    lag = np.abs(np.array([r[i] for r in rows]) / massless["central_gap"][1:] - 1)
    assert lag.max() > 1e-5


def test_surface_potentials_are_fmi_array_elements(fmus):
    md = read_model_description(str(fmus["SoftContactDrainage"]))
    names = {v.name: v for v in md.modelVariables}
    for i in (1, 2):
        v = names[f"surface_forces.surface_potentials[{i}]"]
        assert v.causality == "parameter" and v.unit == "V" and float(v.start) == 0.0
    assert names["surface_force"].causality == "output"
    assert names["apparatus.mass"].unit == "kg"


def test_double_layer_through_the_array_parameters(slave):
    params = {"surface_forces.debye_length": 9.614e-9,
              "surface_forces.surface_potentials[1]": -0.05,
              "surface_forces.surface_potentials[2]": -0.05,
              "numerics.radial_nodes": 80, "numerics.rtol": 1e-5}
    s = slave("SoftContactDrainage", "edl").start(params)
    for k in range(20):
        s.fmu.doStep(k * 0.5, 0.5)
    assert s.get("surface_force") > 0  # like-charged surfaces repel
    assert not s.errors()


def test_bad_surface_force_parameter_is_fatal_and_named(slave):
    s = slave("SoftContactDrainage", "bad")
    assert s.start_status({"surface_forces.hamaker_constant": 4e-19,
                           "surface_forces.equilibrium_gap": -1e-9}) == FATAL
    assert any("surface_forces.equilibrium_gap" in e for e in s.errors()), s.messages
    s2 = slave("SoftContactDrainage", "bad2")
    assert s2.start_status({"surface_forces.debye_length": 1e-8,
                            "surface_forces.surface_potentials[1]": 1.5,
                            "surface_forces.surface_potentials[2]": 0.1}) == FATAL
    assert any("surface_potentials" in e for e in s2.errors()), s2.messages
    assert math.isnan(s2.get("central_gap"))


def test_viscoelastic_fmu_equals_the_direct_solver_and_rolls_back(slave):
    """A Kelvin-Voigt coating: the creep states q_k live in the FMU state too."""
    params = {"coating.rheology": "kelvin_voigt", "coating.retardation_time": 5.0,
              "numerics.radial_nodes": 80, "numerics.rtol": 1e-5}
    _bit_identical_with_rollback(slave, params, 0.5, 40, 40, "kv")
