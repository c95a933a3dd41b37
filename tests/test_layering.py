"""The package's layering, read from the source (ast): lower layers never import upper ones.

    scenario  <-  physics  <-  solver  <-  cosim, science  <-  cli

A module may import its own subpackage and any lower layer; ``cosim`` and ``science`` are
siblings and never import each other; the package root (the public facade) re-exports only the
scenario and solver layers. Every import counts, including those deferred inside functions, and
the module import graph has no cycles. Each subpackage's ``__init__`` docstring states the rule
it obeys ("May import: ..."), and that statement is checked against the table here.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "drainage_model"

#: layer of each subpackage; what each may import (besides itself).
LAYER = {"scenario": 0, "physics": 1, "solver": 2, "cosim": 3, "science": 3}
ALLOWED = {
    "scenario": set(),
    "physics": {"scenario"},
    "solver": {"scenario", "physics"},
    "cosim": {"scenario", "physics", "solver"},
    "science": {"scenario", "physics", "solver"},
    "cli": {"scenario", "physics", "solver", "cosim", "science"},
    "<root>": {"scenario", "solver"},
}


def module_name(path: Path, package_dir: Path) -> str:
    rel = path.relative_to(package_dir.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imported_modules(path: Path, package_dir: Path) -> set[str]:
    """Every module of the package that ``path`` imports (absolute or relative, any depth)."""
    top = package_dir.name
    name = module_name(path, package_dir)
    is_pkg = path.name == "__init__.py"
    here = name if is_pkg else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == top)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.split(".")[0] != top:
                continue
            found.add(mod)
            for alias in node.names:  # ``from pkg import module``
                sub = f"{mod}.{alias.name}"
                if (package_dir.parent / Path(*sub.split("."))).with_suffix(".py").is_file():
                    found.add(sub)
    if name == top:
        found.update(lazy_exports(path, top))
    found.discard(name)
    return found


def lazy_exports(path: Path, top: str) -> set[str]:
    """Modules named in the package root's lazy export table ``_EXPORTS`` (name -> module,
    imported by the root's ``__getattr__`` on first use): imports of the facade too."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "_EXPORTS" for t in node.targets):
            for c in ast.walk(node.value):
                if isinstance(c, ast.Constant) and isinstance(c.value, str):
                    if c.value.startswith("."):
                        found.add(top + c.value)
                    elif c.value.split(".")[0] == top:
                        found.add(c.value)
    return found


def room(module: str) -> str:
    """Subpackage of a module: "scenario", ..., "cli", or "<root>" for the package itself."""
    parts = module.split(".")
    if len(parts) == 1:
        return "<root>"
    return parts[1]


def import_graph(package_dir: Path) -> dict[str, set[str]]:
    return {module_name(p, package_dir): imported_modules(p, package_dir)
            for p in sorted(package_dir.rglob("*.py"))}


def layering_violations(graph: dict[str, set[str]]) -> list[str]:
    bad = []
    for mod, targets in graph.items():
        src = room(mod)
        for t in sorted(targets):
            dst = room(t)
            if dst == src:
                continue
            if dst == "<root>" and src != "<root>":
                bad.append(f"{mod} imports the package facade {t}")
            elif dst != "<root>" and dst not in ALLOWED[src]:
                bad.append(f"{mod} ({src}) imports {t} ({dst})")
    return bad


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_every_module_sits_in_a_known_room():
    rooms = {room(m) for m in import_graph(PACKAGE)}
    assert rooms == set(LAYER) | {"cli", "<root>"}


def test_lower_layers_never_import_upper_ones():
    assert layering_violations(import_graph(PACKAGE)) == []


def test_the_facade_lazy_export_table_is_read():
    exported = lazy_exports(PACKAGE / "__init__.py", PACKAGE.name)
    assert {"drainage_model.solver.stepper", "drainage_model.scenario.parameters"} <= exported
    assert exported <= import_graph(PACKAGE)["drainage_model"]


def test_no_import_cycles():
    assert import_cycles(import_graph(PACKAGE)) == []


@pytest.mark.parametrize("sub", sorted(LAYER))
def test_subpackage_docstring_states_the_rule(sub):
    doc = ast.get_docstring(ast.parse((PACKAGE / sub / "__init__.py").read_text()))
    assert doc, f"drainage_model/{sub}/__init__.py has no docstring"
    m = re.search(r"May import:(.*)", doc, re.S)
    assert m, f"drainage_model/{sub}/__init__.py does not say what it may import"
    stated = set(re.findall(r"\b(scenario|physics|solver|cosim|science)\b", m.group(1).split(
        "never")[0]))
    assert stated == ALLOWED[sub]


def test_fmu_scripts_import_no_science_or_cli():
    for script in sorted((ROOT / "fmu_src").glob("*.py")):
        mods = set()
        for node in ast.walk(ast.parse(script.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("drainage"):
                mods.add(node.module)
            elif isinstance(node, ast.Import):
                mods.update(a.name for a in node.names if a.name.startswith("drainage"))
        assert mods, script
        assert all(room(m) in ALLOWED["cosim"] | {"cosim"} for m in mods), (script, mods)


# ------------------------------------------------------------------ the checker itself can fail
def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    pkg = tmp_path / "drainage_model"
    for rel, text in files.items():
        f = pkg / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text)
    return pkg


def test_checker_finds_an_upward_import_and_a_cycle(tmp_path):
    pkg = _tree(tmp_path, {
        "__init__.py": "from .solver.run import go\n",
        "scenario/__init__.py": "",
        "scenario/params.py": "def f():\n    from ..solver import run\n",  # upward, deferred
        "solver/__init__.py": "",
        "solver/run.py": "from ..scenario.params import f\nfrom . import loop\ngo = 1\n",
        "solver/loop.py": "import drainage_model.solver.run\n",  # cycle run <-> loop
        "cosim/__init__.py": "",
        "cosim/fmu.py": "from drainage_model.science import plots\n",  # sibling
        "science/__init__.py": "",
        "science/plots.py": "from drainage_model import go\n",  # facade from below
    })
    (pkg / "__init__.py").write_text(  # the facade's lazy table exports from cosim
        'from .solver.run import go\n_EXPORTS = {**dict.fromkeys(("F",), ".cosim")}\n')
    graph = import_graph(pkg)
    assert graph["drainage_model.solver.run"] == {"drainage_model.scenario.params",
                                                  "drainage_model.solver",
                                                  "drainage_model.solver.loop"}
    bad = layering_violations(graph)
    assert any(b.startswith("drainage_model.scenario.params (scenario) imports "
                            "drainage_model.solver") for b in bad)
    assert any("drainage_model.cosim.fmu (cosim) imports drainage_model.science" in b
               for b in bad)
    assert any("drainage_model.science.plots imports the package facade" in b for b in bad)
    assert "drainage_model (<root>) imports drainage_model.cosim (cosim)" in bad
    # run <-> loop, and params -> run -> params through the deferred upward import
    assert import_cycles(graph) == [["drainage_model.scenario.params",
                                     "drainage_model.solver.loop", "drainage_model.solver.run"]]
