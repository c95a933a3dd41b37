"""The SSP source trees and archives: one source of truth, XSD validity, connections, units,
bindings that match the FMUs, and the packing checks themselves."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

from drainage_model.cosim.fmi_support import NEVER
from drainage_model.cosim.ssp_build import (
    NS,
    PARAMETER_SETS,
    QUANTITIES,
    STOP_FORCE,
    SYSTEMS,
    check_connections,
    check_package,
    check_sources,
    component_values,
    read_ssv_values,
    ssp_source_dir,
    validate_xml,
)
from drainage_model.cosim.ssp_run import read_system

SOURCE = ssp_source_dir()

#: The paper's cases as the brief states them (SI), checked in the committed .ssv files.
PAPER = {
    "fig4a": {"geometry.sphere_radius": 15.5e-3, "coating.thickness": 147e-6,
              "coating.youngs_modulus": 1.05e6, "coating.poisson_ratio": 0.5,
              "apparatus.initial_gap": 2558e-9, "drive_velocity": 52e-9,
              "fluid.shifted_plane": 0.0},
    "fig4b": {"geometry.sphere_radius": 19.1e-3, "coating.thickness": 54e-6,
              "coating.youngs_modulus": 1.05e6, "apparatus.initial_gap": 1974e-9,
              "drive_velocity": 62e-9, "fluid.shifted_plane": 35e-9},
    "thin_coating": {"geometry.sphere_radius": 10.9e-3, "coating.thickness": 11e-6,
                     "coating.youngs_modulus": 0.95e6},
}


def _committed_values(system: str, pset: str) -> dict[str, dict]:
    out = {}
    for comp in ("motor", "contact", "spring"):
        path = SOURCE / system / "resources" / f"{pset}.{comp}.ssv"
        out[comp] = {k: v for k, (_t, v, _u) in read_ssv_values(path.read_bytes()).items()}
    return out


def _archive_files(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as zf:
        return {n: zf.read(n) for n in zf.namelist()}


# ------------------------------------------------------------------------ single source
def test_committed_tree_is_the_generator_output():
    """ssp/ is exactly what ssp_build.py generates (regenerate: python -m
    drainage_model.cosim.ssp_build write)."""
    assert check_sources() == []


@pytest.mark.parametrize("system", sorted(SYSTEMS))
@pytest.mark.parametrize("pset", sorted(PARAMETER_SETS))
def test_shared_quantities_agree_across_components(system, pset):
    """Values that reach several components come from one system-level value and agree in the
    committed .ssv files; the paper's cases carry the paper's numbers."""
    values = _committed_values(system, pset)
    assert values == component_values(system, pset)
    assert values["contact"]["apparatus.spring_constant"] == values["spring"]["spring_constant"]
    assert values["contact"]["drive_velocity"] == values["motor"]["velocity"]
    for name, expected in PAPER.get(pset, {}).items():
        assert values["contact"][name] == expected, name
    expected_stop = STOP_FORCE if system == "ConstantForceDrainage" else NEVER
    assert values["spring"]["stop_force"] == expected_stop
    if pset == "coarse":
        assert values["contact"]["numerics.radial_nodes"] == 80
        assert values["contact"]["numerics.rtol"] == 1e-5


def test_every_quantity_feeds_an_existing_connector():
    for spec in SYSTEMS.values():
        names = {c.name: {k.name for k in c.connectors} for c in spec.components}
        for q in QUANTITIES:
            for comp, var in q.targets:
                assert var in names[comp], (q.name, comp, var)


# ------------------------------------------------------------------------ XSD and structure
@pytest.mark.parametrize("system", sorted(SYSTEMS))
def test_archive_validates_against_ssp_xsd(archives, system):
    """Every .ssd (default + variants) and .ssv validates against the SSP 1.0 XSD: fmpy's copy
    (lxml) and pyssp-standard's (xmlschema); fmpy's own SSD reader accepts the archive."""
    from fmpy.ssp.ssd import read_ssd
    from pyssp_standard.ssd import SSD
    from pyssp_standard.ssv import SSV

    files = _archive_files(archives[system])
    ssds = [n for n in files if n.endswith(".ssd")]
    assert sorted(ssds) == sorted(["SystemStructure.ssd"]
                                  + [f"{p}.ssd" for p in PARAMETER_SETS])
    for name, data in files.items():
        if name.endswith(".ssd"):
            assert validate_xml(data, "ssd") == [], name
        elif name.endswith(".ssv"):
            assert validate_xml(data, "ssv") == [], name
    tmp = Path(archives[system]).parent / f"{system}_unpacked"
    with zipfile.ZipFile(archives[system]) as zf:
        zf.extractall(tmp)
    for name in ssds:
        with SSD(tmp / name) as ssd:
            ssd.__check_compliance__()
    for name in (n for n in files if n.endswith(".ssv")):
        with SSV(tmp / name) as ssv:
            ssv.__check_compliance__()
    ssd = read_ssd(str(archives[system]))  # validates against the XSD as well
    assert {c.name for c in ssd.system.elements} == {"motor", "contact", "spring"}


@pytest.mark.parametrize("system", sorted(SYSTEMS))
def test_no_unconnected_or_doubly_fed_inputs(archives, system, tmp_path):
    """Own check and pyssp-standard's check_connections. pyssp counts parameter connectors as
    destinations too: with ``unconnected_inputs=True`` it may only report parameter
    connectors, and each of those must be set by the component's ParameterBinding."""
    from pyssp_standard.ssd import SSD

    files = _archive_files(archives[system])
    for name in (n for n in files if n.endswith(".ssd")):
        assert check_connections(files[name]) == [], name
        path = tmp_path / name
        path.write_bytes(files[name])
        with SSD(path) as ssd:
            assert ssd.check_connections() == []
            assert ssd.check_connections(connector_not_in_system=True) == []
            leftovers = ssd.check_connections(unconnected_inputs=True)
        desc = read_system(archives[system], None if name == "SystemStructure.ssd"
                           else name[:-4])
        for warning in leftovers:
            assert warning.startswith("Input connector has no inbound connections: "), warning
            comp, var = warning.rsplit(": ", 1)[1].split(".", 1)
            assert desc.connectors[comp][var][0] == "parameter", warning
            assert var in desc.parameters[comp], f"{warning} (and not bound)"
        inputs = [(c, v) for c, conns in desc.connectors.items()
                  for v, (kind, _t) in conns.items() if kind == "input"]
        assert len(inputs) == 4 and len(desc.connections) == 4


def _mutate(ssd: bytes, edit) -> bytes:
    root = ET.fromstring(ssd)
    edit(root)
    return ET.tostring(root)


def test_connection_check_finds_problems(archives):
    files = _archive_files(archives["ConstantForceDrainage"])
    ssd = files["SystemStructure.ssd"]

    def drop_first(root):
        conns = root.find("ssd:System/ssd:Connections", NS)
        conns.remove(conns.find("ssd:Connection", NS))

    def feed_twice(root):
        conns = root.find("ssd:System/ssd:Connections", NS)
        ET.SubElement(conns, f"{{{NS['ssd']}}}Connection", {
            "startElement": "contact", "startConnector": "central_gap",
            "endElement": "contact", "endConnector": "drive_velocity"})

    problems = check_connections(_mutate(ssd, drop_first))
    assert problems == ["input contact.drive_velocity is not connected"]
    problems = check_connections(_mutate(ssd, feed_twice))
    assert any("contact.drive_velocity is fed by motor.drive_velocity, contact.central_gap"
               in p for p in problems)
    assert any("type/unit" in p for p in problems)  # m -> m/s


def test_package_check_finds_binding_and_unit_errors(archives):
    files = _archive_files(archives["ConstantForceDrainage"])
    assert check_package(files) == []
    bad = dict(files)
    name = "resources/fig4b.contact.ssv"
    bad[name] = files[name].replace(b'name="fluid.viscosity"', b'name="fluid.viscosty"')
    assert any("fluid.viscosty: not a variable" in p for p in check_package(bad))
    bad = dict(files)
    bad[name] = files[name].replace(b'unit="Pa.s"', b'unit="Pa"', 1)
    assert any("fluid.viscosity" in p and "does not match" in p for p in check_package(bad))
    bad = dict(files)
    bad["SystemStructure.ssd"] = files["SystemStructure.ssd"].replace(
        b'<ssc:Real unit="N/m" />', b'<ssc:Real unit="N" />', 1)
    assert any("connector" in p and "!= FMU variable" in p for p in check_package(bad))


def test_declared_units_and_default_experiment(archives):
    for system, path in archives.items():
        files = _archive_files(path)
        for name in (n for n in files if n.endswith(".ssd")):
            root = ET.fromstring(files[name])
            declared = {u.get("name") for u in root.findall("ssd:Units/ssc:Unit", NS)}
            reals = root.findall(".//ssd:Connector/ssc:Real", NS)
            assert reals and all(r.get("unit") in declared for r in reals)
            pset = "fig4b" if name == "SystemStructure.ssd" else name[:-4]
            desc = read_system(path, None if name == "SystemStructure.ssd" else pset)
            assert desc.stop_time == PARAMETER_SETS[pset].stop_time[system]
            assert desc.start_time == 0.0 and desc.step_hint == 0.1
            assert desc.parameter_set == pset
            for comp in ("motor", "contact", "spring"):
                bindings = root.findall(f"ssd:System/ssd:Elements/ssd:Component[@name="
                                        f"'{comp}']/ssd:ParameterBindings/ssd:ParameterBinding",
                                        NS)
                assert [b.get("source") for b in bindings] == [
                    f"resources/{pset}.{comp}.ssv"]
        # the FMUs are in the archive, unchanged
        for fmu in ("DriveMotor", "SoftContactDrainage", "CantileverSpring"):
            assert zipfile.ZipFile(io.BytesIO(files[f"resources/{fmu}.fmu"])).testzip() is None


def test_build_refuses_an_edited_tree(tmp_path, ssp_fmu_dir):
    from drainage_model.cosim.ssp_build import build_ssp, write_sources

    write_sources(tmp_path / "src")
    ssv = tmp_path / "src" / "ConstantForceDrainage" / "resources" / "fig4a.spring.ssv"
    ssv.write_text(ssv.read_text().replace('value="165.3"', 'value="160.0"'))
    with pytest.raises(RuntimeError, match="fig4a.spring.ssv: differs"):
        build_ssp(tmp_path / "out", ssp_fmu_dir, source_dir=tmp_path / "src")
