"""The README and the documentation stay true: every command is listed, every code block runs.

The README's blocks run in order in one temporary directory (the FMU example builds the FMUs
there, then simulates one with fmpy). The timeout is a hang guard, not a speed test.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from markdown_blocks import REPO, RUNNABLE, blocks, run_block  # tests/ is on sys.path

from drainage_model.cli import build_parser

README = REPO / "README.md"
BLOCK_TIMEOUT = 600.0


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


def test_readme_code_blocks_run(tmp_path: Path):
    runnable = [b for b in blocks(README) if b.language in RUNNABLE and not b.skip_reason]
    assert {b.language for b in runnable} == {"python", "sh", "toml"}
    outputs = [run_block(b, tmp_path, _env(), BLOCK_TIMEOUT) for b in runnable]
    assert "wimple" in "".join(outputs)
    assert "central gap at 120 s: 19.10 nm" in "".join(outputs)


def test_readme_blocks_are_labelled():
    """Every fence names its language, so none is left out of the run by accident."""
    assert all(b.language for b in blocks(README))
