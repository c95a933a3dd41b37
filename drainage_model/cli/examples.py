"""``drainage examples``: list the shipped example scenario files or copy them."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import EXIT_OK, CommandError
from .options import shared_options
from .output import OutputDir


def cmd_examples(args: argparse.Namespace) -> int:
    """``drainage examples``: list the shipped example files (path and first comment line), or
    copy them into ``--output DIR`` so that an installed copy has files to run and edit."""
    from ..scenario.bundled import example_files

    files = example_files()
    if args.output is None:
        for path in files:
            lines = path.read_text(encoding="utf-8").splitlines()
            about = next((ln.lstrip("# ").strip() for ln in lines if ln.startswith("#")), "")
            print(f"{path}  {about}".rstrip())
        return EXIT_OK
    out = Path(args.output)
    clashes = [out / p.name for p in files if (out / p.name).exists()
               and (out / p.name).read_bytes() != p.read_bytes()]
    if clashes and not args.force:
        raise CommandError(f"{clashes[0]} exists and differs from the shipped "
                           f"{clashes[0].name} ({len(clashes)} such file(s) in {out}); "
                           "use --force to overwrite")
    with OutputDir(out) as output:  # a failed or interrupted copy leaves nothing of its own
        output.check()
        for path in files:
            output.file(path.name).write_bytes(path.read_bytes())
            if not args.quiet:
                print(f"wrote {out / path.name}")
    return EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``drainage examples``."""
    options = shared_options(
        output="copy the example files into DIR (created)")
    exa = sub.add_parser("examples", parents=[options],
                         help="list or copy the shipped example scenario files",
                         description="Without --output: print the path and first comment "
                                     "line of each example file shipped with the package. "
                                     "With --output DIR: copy them into DIR (created).")
    exa.add_argument("-f", "--force", action="store_true",
                     help="overwrite files in DIR that differ from the shipped ones")
    exa.set_defaults(func=cmd_examples)
