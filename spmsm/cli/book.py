"""Command ``book``: execute the notebooks and build the HTML book
(:mod:`spmsm.report.book`)."""

from __future__ import annotations

import argparse


def _run(args) -> int:
    from spmsm.report import book
    return book.run(args)


def register(sub: argparse._SubParsersAction) -> None:
    from spmsm.report.book import add_arguments
    p = sub.add_parser("book", help="execute the notebooks and build the HTML book")
    add_arguments(p)
    p.set_defaults(func=_run)
