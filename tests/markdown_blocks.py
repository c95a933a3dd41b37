"""Fenced code blocks of the README and the documentation pages, and how the tests run them.

A block is run according to its language: ``python`` in a fresh interpreter, ``sh`` line by
line in bash (``drainage`` is this checkout's command), ``toml`` loaded as a scenario or a sweep
file; ``text`` and unlabelled blocks are output or diagrams, not code. A block directly after a
line ``<!-- not-run: REASON -->`` is not run (the reason says what runs it instead). The blocks
of one file run in order in one working directory, so a later block may use what an earlier one
wrote.
"""

from __future__ import annotations

import re
import subprocess
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RUNNABLE = ("python", "sh", "toml")
_FENCE = re.compile(r"^(?P<indent> {0,3})(?P<fence>```+|~~~+)\s*(?P<info>[^\n`]*)$")
_NOT_RUN = re.compile(r"^<!--\s*not-run:\s*(?P<reason>.+?)\s*-->\s*$")


@dataclass(frozen=True)
class Block:
    """One fenced block: its file, first line (1-based), language and text."""

    path: Path
    line: int
    language: str
    text: str
    skip_reason: str | None

    @property
    def label(self) -> str:
        return f"{self.path.relative_to(REPO)}:{self.line}"


def blocks(path: Path) -> list[Block]:
    """The fenced code blocks of a Markdown file, in order (MyST directives are left out)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    found: list[Block] = []
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, info = m["fence"], m["info"].strip()
        j = i + 1
        while j < len(lines) and not lines[j].strip().startswith(fence):
            j += 1
        language = info.split()[0] if info else ""
        previous = next((lines[k] for k in range(i - 1, -1, -1) if lines[k].strip()), "")
        skip = _NOT_RUN.match(previous.strip())
        if not language.startswith("{"):
            found.append(Block(path, i + 1, language, "\n".join(lines[i + 1:j]) + "\n",
                               skip["reason"] if skip else None))
        i = j + 1
    return found


def shell_prelude() -> str:
    """Bash lines that make ``drainage`` this checkout's command (also without an install)."""
    return (f'drainage() {{ "{sys.executable}" -m drainage_model.cli "$@"; }}\n'
            "export -f drainage\nset -euo pipefail\n")


def run_block(block: Block, cwd: Path, env: dict[str, str], timeout: float) -> str:
    """Run one block; raise ``AssertionError`` with its output when it fails."""
    if block.language == "toml":
        return _load_toml(block, cwd)
    if block.language == "python":
        cmd = [sys.executable, "-c", block.text]
    elif block.language == "sh":
        cmd = ["bash", "-c", shell_prelude() + block.text]
    else:
        raise ValueError(f"{block.label}: language {block.language!r} is not run")
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)
    if proc.returncode != 0:
        raise AssertionError(f"{block.label} ({block.language}) exited {proc.returncode}\n"
                             f"--- stdout\n{proc.stdout[-3000:]}\n--- stderr\n"
                             f"{proc.stderr[-3000:]}")
    return proc.stdout


def _load_toml(block: Block, cwd: Path) -> str:
    """A scenario fragment must load without a warning (a sweep file is loaded as one)."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    from drainage_model.scenario.toml_io import scenario_from_dict

    data = tomllib.loads(block.text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        if {"grid", "cases"} & data.keys():
            from drainage_model.science.sweep import sweep_from_dict

            sweep_from_dict(data, root=cwd)
        else:
            scenario_from_dict(data)
    return ""
