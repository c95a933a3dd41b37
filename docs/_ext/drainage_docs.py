"""Sphinx directives that write reference tables from the code, so nothing is documented twice.

* ``scenario-keys``: every scenario-file key with its unit, default, valid range and plausible
  band, from :func:`drainage_model.scenario.toml_io.parameter_specs`; the valid range is the
  one the validator itself reports (each key is given NaN and the ``ParameterError`` read).
* ``fmu-variables``: the variables of each FMU, read from the ``modelDescription.xml`` of FMUs
  built for the documentation (``drainage build-fmus`` into a temporary folder, once per build).
* ``ssp-systems``: the components, connections and parameter sets of the shipped SSP sources
  (``ssp/*/SystemStructure.ssd`` and their ``.ssv`` files).
* ``facade-api``: autodoc entries for every name that ``drainage_model`` exports.
"""

from __future__ import annotations

import math
import re
import tempfile
import warnings
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import directives
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective

REPO = Path(__file__).resolve().parents[2]
_FMUS = ("SoftContactDrainage", "DriveMotor", "CantileverSpring", "SphereInertia")


def _cell(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ").replace("``", "`") or " "


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    """A Markdown pipe table (the directives' content is parsed as MyST)."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return out + [""]


# ------------------------------------------------------------------ scenario keys
def _format_default(spec) -> str:
    value = spec.default
    if value is None:
        return "none"
    if isinstance(value, float) and math.isinf(value):
        return "inf"
    if isinstance(value, tuple):
        return "[" + ", ".join(f"{v:g}" for v in value) + "]" if value else "[]"
    if isinstance(value, float):
        return f"{value:g} {spec.unit}".strip()
    return repr(value) if isinstance(value, str) else str(value)


def _valid_range(spec) -> str:
    """The validator's own range text for this key (``valid`` of its ``ParameterError``)."""
    from drainage_model.scenario.errors import ParameterError
    from drainage_model.scenario.toml_io import scenario_from_flat

    if spec.kind in ("choice",):
        return " | ".join(spec.choices)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            scenario_from_flat({spec.name: float("nan")})
    except ParameterError as exc:
        valid = str(exc.valid)
        if valid == "(-inf, inf)":
            return "any finite value"
        if exc.name != spec.name:
            return f"{valid} (with ``{exc.name}``)"
        return valid
    return "any"


class ScenarioKeys(SphinxDirective):
    """``.. scenario-keys:: [SECTION]``: the keys of one table (or all) of a scenario file."""

    optional_arguments = 1

    def run(self) -> list[nodes.Node]:
        from drainage_model.scenario.toml_io import parameter_specs

        section = self.arguments[0] if self.arguments else None
        rows = []
        for spec in parameter_specs():
            if section is not None and spec.section != section.replace("top", ""):
                continue
            band = spec.plausible[2] if spec.plausible else ""
            rows.append([f"``{spec.key}``", spec.unit or "–", _format_default(spec),
                         _valid_range(spec), band, spec.description])
        if not rows:
            raise self.error(f"no scenario keys in section {section!r}")
        rst = _table(["key", "SI unit", "default", "valid", "plausible",
                      "meaning"], rows)
        container = nodes.container()
        self.state.nested_parse(StringList(rst), self.content_offset, container)
        return container.children


# ------------------------------------------------------------------ FMU variables
def _built_fmus(env) -> Path:
    """Build the FMUs once per Sphinx build into a temporary folder."""
    folder = getattr(env.app, "_drainage_fmu_dir", None)
    if folder is None:
        from drainage_model.cosim.fmu_build import build_fmus

        folder = Path(tempfile.mkdtemp(prefix="drainage-docs-fmu-"))
        build_fmus(folder)
        env.app._drainage_fmu_dir = folder
    return folder


class FmuVariables(SphinxDirective):
    """``.. fmu-variables:: NAME``: the model variables of one FMU from its model description."""

    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        name = self.arguments[0]
        if name not in _FMUS:
            raise self.error(f"unknown FMU {name!r}; one of {', '.join(_FMUS)}")
        path = _built_fmus(self.env) / f"{name}.fmu"
        with zipfile.ZipFile(path) as archive:
            root = ET.fromstring(archive.read("modelDescription.xml"))
        rows = []
        for var in root.iter("ScalarVariable"):
            typ = next(iter(var))
            rows.append([f"``{var.get('name')}``", var.get("causality", "local"),
                         var.get("variability", "continuous"), typ.tag,
                         typ.get("unit", ""), typ.get("start", ""),
                         var.get("description", "")])
        order = {"input": 0, "output": 1, "parameter": 2}
        rows.sort(key=lambda r: order.get(r[1], 3))
        head = [f"{root.get('modelName')}: FMI {root.get('fmiVersion')}, "
                f"{len(rows)} variables, generated by {root.get('generationTool')}.", ""]
        container = nodes.container()
        rst = head + _table(["name", "causality", "variability", "type", "unit", "start",
                             "description"], rows)
        self.state.nested_parse(StringList(rst), self.content_offset, container)
        return container.children


# ------------------------------------------------------------------ SSP systems
_SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
_SSC = "{http://ssp-standard.org/SSP1/SystemStructureCommon}"


class SspSystems(SphinxDirective):
    """``.. ssp-systems::``: every shipped SSP system, its components and connections."""

    def run(self) -> list[nodes.Node]:
        rst: list[str] = []
        for ssd in sorted((REPO / "ssp").glob("*/SystemStructure.ssd")):
            root = ET.parse(ssd).getroot()
            system = root.find(f"{_SSD}System")
            title = system.get("name") if system is not None else ssd.parent.name
            rst += [f"**{title}**", ""]
            desc = system.get("description") if system is not None else None
            if desc:
                rst += [desc, ""]
            comps = [[f"``{c.get('name')}``", c.get("source", "")]
                     for c in root.iter(f"{_SSD}Component")]
            rst += _table(["component", "FMU"], comps)
            conns = [[f"``{c.get('startElement')}.{c.get('startConnector')}``",
                      f"``{c.get('endElement')}.{c.get('endConnector')}``"]
                     for c in root.iter(f"{_SSD}Connection")]
            rst += _table(["from", "to"], conns)
            sets = sorted({p.name.split(".")[0] for p in (ssd.parent / "resources").glob("*.ssv")})
            experiment = next(root.iter(f"{_SSD}DefaultExperiment"), None)
            stop = experiment.get("stopTime") if experiment is not None else "?"
            rst += [f"Parameter sets: {', '.join(f'``{s}``' for s in sets)}; default stop "
                    f"time {stop} s.", ""]
        if not rst:
            raise self.error("no SSP sources under ssp/")
        container = nodes.container()
        self.state.nested_parse(StringList(rst), self.content_offset, container)
        return container.children


# ------------------------------------------------------------------ the public facade
class FacadeApi(SphinxDirective):
    """``.. facade-api::``: an autodoc entry for each name in ``drainage_model.__all__``."""

    option_spec = {"members": directives.flag}

    def run(self) -> list[nodes.Node]:
        import inspect

        import drainage_model

        rst: list[str] = []
        for name in drainage_model.__all__:
            obj = getattr(drainage_model, name)
            if inspect.isclass(obj):
                rst += ["```{eval-rst}", f".. autoclass:: drainage_model.{name}",
                        "   :members:", "```", ""]
            else:
                rst += ["```{eval-rst}", f".. autofunction:: drainage_model.{name}", "```", ""]
        container = nodes.container()
        self.state.nested_parse(StringList(rst), self.content_offset, container)
        return container.children


# ------------------------------------------------------------------ globs of pages to come
_TOCTREE = re.compile(r"^(```+|:::+)\{toctree\}")


def drop_empty_globs(app, docname: str, source: list[str]) -> None:
    """Remove toctree glob entries that match no page yet (other parts of the project add
    pages under them), so that an empty glob is not a warning of the ``-W`` build."""
    base = (Path(app.srcdir) / docname).parent
    out, fence = [], None
    for line in source[0].split("\n"):
        stripped = line.strip()
        if fence is None:
            m = _TOCTREE.match(stripped)
            fence = m.group(1) if m else None
        elif stripped == fence:
            fence = None
        elif "*" in stripped and not stripped.startswith(":"):
            if not any(base.glob(stripped + ".md")):
                continue
        out.append(line)
    source[0] = "\n".join(out)


def setup(app):
    app.connect("source-read", drop_empty_globs)
    app.add_directive("scenario-keys", ScenarioKeys)
    app.add_directive("fmu-variables", FmuVariables)
    app.add_directive("ssp-systems", SspSystems)
    app.add_directive("facade-api", FacadeApi)
    return {"version": "1", "parallel_read_safe": False, "parallel_write_safe": True}
