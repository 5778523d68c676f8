"""The command line, ``python -m spmsm COMMAND``: one entry point, one module
per command group (:mod:`~spmsm.cli.core`, :mod:`~spmsm.cli.optimize`,
:mod:`~spmsm.cli.robustness`, :mod:`~spmsm.cli.book`, :mod:`~spmsm.cli.fe`,
:mod:`~spmsm.cli.envelope`), shared helpers in
:mod:`~spmsm.cli.common`.

Exit status: 0 on success; 2 with one line on stderr for bad input (an
option or a parameter); a traceback and 1 for anything else, which is a bug.
"""

from __future__ import annotations

import sys
from typing import Sequence

from spmsm.cli import book, core, envelope, fe, optimize, robustness
from spmsm.cli.common import Parser, UsageError
from spmsm.model.parameters import ParameterError

GROUPS = (core, optimize, robustness, book, fe, envelope)
"""The command groups, each with ``register(subparsers)``."""


def build_parser() -> Parser:
    parser = Parser(prog="python -m spmsm",
                    description="Reproduce and extend the SPMSM parameter-matched PI study.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for group in GROUPS:
        group.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; return its exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args) or 0)
    except (UsageError, ParameterError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


__all__ = ["main", "build_parser"]
