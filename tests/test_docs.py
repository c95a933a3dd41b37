"""The README and the documentation stay true: every command is listed, every code block runs.

The README's blocks run in order in one temporary directory (the FMU example builds the FMUs
there, then simulates one with fmpy). The timeout is a hang guard, not a speed test.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from markdown_blocks import REPO, RUNNABLE, blocks, run_block  # tests/ is on sys.path

from drainage_model.cli import build_parser

README = REPO / "README.md"
BLOCK_TIMEOUT = 600.0
DOCS_TIMEOUT = 1800.0


def _subcommands() -> list[str]:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return sorted(sub.choices)


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH")) if p)
    return env


def test_readme_command_table_lists_every_command():
    text = README.read_text(encoding="utf-8")
    rows = set(re.findall(r"^\| `drainage ([a-z-]+)", text, flags=re.M))
    assert rows == set(_subcommands())


def test_readme_keeps_the_two_setup_commands_that_ci_runs():
    text = README.read_text(encoding="utf-8")
    assert 'python -m pip install -e ".[test]" && drainage run\npython -m pytest -q\n' in text


def test_readme_has_no_dates_issue_numbers_or_history():
    text = README.read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 300
    months = r"(Jan|Feb|Mar|Apr|May|Jun|Jul|Aug|Sep|Oct|Nov|Dec)"
    assert not re.search(rf"\b\d{{1,2}} {months}\b|\b20\d\d-\d\d-\d\d\b", text)
    assert not re.search(r"\bissue \d+|#\d{2,}\b", text, flags=re.I)
    assert "former" not in text.lower()


def test_readme_links_point_to_files_in_the_repository():
    text = README.read_text(encoding="utf-8")
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text):
        if "://" not in target:
            assert (REPO / target).exists(), target


def test_readme_code_blocks_run(tmp_path: Path):
    runnable = [b for b in blocks(README) if b.language in RUNNABLE and not b.skip_reason]
    assert {b.language for b in runnable} == {"python", "sh", "toml"}
    outputs = [run_block(b, tmp_path, _env(), BLOCK_TIMEOUT) for b in runnable]
    printed = "".join(outputs)
    assert "wimple" in printed
    assert "central gap at 120 s: 19.10 nm" in printed
    # the summary the README quotes is today's: the Python example prints the same run
    text = README.read_text(encoding="utf-8")
    gap, err = map(float, re.search(r"central gap +([\d.]+) nm ± ([\d.]+) nm", text).groups())
    got_gap, got_err = map(float, re.search(r"h\(0\) = ([\d.]+) nm.*\n.*estimated error "
                                            r"([\d.]+) nm", printed).groups())
    assert abs(got_gap - gap) <= 0.005 and abs(got_err - err) <= 0.002


def test_readme_blocks_are_labelled():
    """Every fence names its language, so none is left out of the run by accident."""
    assert all(b.language for b in blocks(README))


def test_documentation_site_builds_without_warnings(tmp_path: Path):
    """The site builds from the sources with every warning an error; the cheap tutorials
    execute on the way (docs/conf.py lists the rest, run with DRAINAGE_DOCS_EXECUTE=all)."""
    pytest.importorskip("sphinx")
    pytest.importorskip("myst_nb")
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html",
           "-d", str(tmp_path / "doctrees"), str(REPO / "docs"), str(tmp_path / "html")]
    proc = subprocess.run(cmd, cwd=tmp_path, env=_env(), capture_output=True, text=True,
                          timeout=DOCS_TIMEOUT)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-8000:]
    html = (tmp_path / "html" / "guide" / "scenarios.html").read_text(encoding="utf-8")
    assert "sphere_radius" in html and "1 µm to 1 m" in html  # the generated key table
    assert "Possible choices" in (tmp_path / "html" / "guide" / "command_line.html").read_text(
        encoding="utf-8")


def _pages_with_examples() -> list[Path]:
    """Documentation pages whose code blocks are examples (the tutorials are executed by the
    site build; the performance pages' commands are the benchmarks that write them)."""
    docs = REPO / "docs"
    skip = {"_build", "tutorials", "performance", "jupyter_execute"}
    return sorted(p for p in docs.rglob("*.md")
                  if not skip & set(p.relative_to(docs).parts[:-1]))


@pytest.mark.parametrize("page", _pages_with_examples(),
                         ids=lambda p: str(p.relative_to(REPO / "docs")))
def test_documentation_code_blocks_run(page: Path, tmp_path: Path):
    """Each page's blocks run in order in a folder holding a copy of examples/ (as
    ``drainage examples --output examples`` makes it)."""
    shutil.copytree(REPO / "examples", tmp_path / "examples")
    for name in ("fig4b.toml", "fig4a.toml"):  # a sweep example's base, beside the sweep
        shutil.copy(REPO / "examples" / name, tmp_path / name)
    for block in blocks(page):
        if block.language in RUNNABLE and not block.skip_reason:
            run_block(block, tmp_path, _env(), BLOCK_TIMEOUT)
        else:
            assert block.language in ("text", *RUNNABLE), f"{block.label}: unlabelled block"


def test_scenario_examples_load_without_a_warning():
    """What docs/guide/scenarios.md says of the shipped scenario files."""
    from drainage_model.scenario.toml_io import load_scenario

    for path in sorted((REPO / "examples").glob("*.toml")):
        if path.name.startswith("sweep_"):
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            load_scenario(path)


def test_a_benchmark_rewrites_only_its_own_section_of_a_page(tmp_path, monkeypatch):
    """benchmarks/doc_page.py: the generated section is replaced in place, the reading guide
    around it is kept, and the machine and date are stated once at the section's top."""
    sys.path.insert(0, str(REPO / "benchmarks"))
    try:
        import doc_page
    finally:
        sys.path.remove(str(REPO / "benchmarks"))
    monkeypatch.setattr(doc_page, "PERFORMANCE", tmp_path)
    doc_page.write_section("p.md", "x.py", "python benchmarks/x.py", "first\n", title="P")
    page = tmp_path / "p.md"
    page.write_text(page.read_text() + "\n## Reading guide\n\nkept\n")
    doc_page.write_section("p.md", "x.py", "python benchmarks/x.py", "second\n",
                           figure="../x.png")
    text = page.read_text()
    assert text.startswith("# P\n") and "kept" in text
    assert "second" in text and "first" not in text and "![x](../x.png)" in text
    assert text.count("Measured with `python benchmarks/x.py` on ") == 1
    assert text.count("<!-- begin generated by benchmarks/x.py") == 1
