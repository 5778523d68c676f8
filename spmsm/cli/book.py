"""Command ``book``: execute the notebooks and build the HTML book (the
build itself: :mod:`spmsm.report.book`).

From the book's root (the folder of ``_config.yml``) or with ``--root DIR``:

``--golden``
    Execute every ``notebooks/*.ipynb`` with the paper's parameters into
    ``book/`` (the committed, executed copies that nbval checks), then build
    the HTML in ``_build/html``.  This regenerates the golden files on
    purpose, so it takes no parameter file, and always the full study budget.

``-f my_motor.yaml [--out DIR] [--budget reduced]``
    A user's run: the book's own pages copied into ``DIR`` (default
    ``_build/user``), the notebooks executed with the parameters of the file
    into ``DIR/book/``, the HTML built in ``DIR/_build/html``.  The committed
    notebooks in ``book/`` are never written.  Without ``-f`` the paper's
    values are used.  ``--budget reduced`` makes the searches of chapter 07
    and the key findings smaller (:mod:`spmsm.studies.budget`); the pages
    say so.

``--html-only``
    Build the HTML from the notebooks already in place (``book/``, or
    ``DIR/book`` with ``--out``) without executing anything.

``--jobs N`` executes N notebooks at a time (default: every core).  Study
results and unchanged notebooks come from the results cache
(:mod:`spmsm.studies.cache`; ``SPMSM_CACHE=off`` computes everything).

Exit status: 0 on success, 1 when a notebook or the HTML build fails,
2 for a bad parameter file or bad options, 130 when interrupted.  Every
error is one line.

Nothing heavy is imported until the command runs: ``python -m spmsm
--help`` must not wait for numpy, pandas or papermill.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

USER_OUT = Path("_build") / "user"
"""Default output folder of a user's run, relative to the root."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of the ``book`` command to ``parser``."""
    from spmsm.studies.budget import BUDGETS, FULL

    parser.add_argument(
        "-f", "--params", metavar="FILE.yaml", default=None,
        help="flat YAML file of parameters (names of spmsm.parameters and of the "
             "FE model); the paper's values where a name is not given")
    parser.add_argument(
        "--out", metavar="DIR", default=None,
        help=f"output folder of a user's run (default: {USER_OUT}); the "
             "HTML goes to DIR/_build/html")
    parser.add_argument(
        "--golden", action="store_true",
        help="execute with the paper's values into book/ (regenerates the "
             "committed notebooks) and build _build/html")
    parser.add_argument(
        "--budget", choices=tuple(BUDGETS), default=FULL.name,
        help=f"size of the searches of chapter 07 and the key findings (default: "
             f"{FULL.name}; reduced: a quick look, stated on the pages)")
    parser.add_argument(
        "-j", "--jobs", metavar="N", type=int, default=None,
        help="notebooks executed at a time (default: every core)")
    parser.add_argument(
        "--html-only", action="store_true",
        help="build the HTML from the notebooks already executed, "
             "without running them")
    parser.add_argument(
        "--no-html", action="store_true",
        help="execute the notebooks but do not build the HTML")
    parser.add_argument(
        "--sync-parameters", action="store_true",
        help="rewrite the parameters cell of every source notebook from the "
             "parameter definitions, then stop")
    parser.add_argument(
        "--root", metavar="DIR", default=".",
        help="the book's root: the folder holding notebooks/, book/ and "
             "_config.yml (default: the current folder)")


def run(args: argparse.Namespace) -> int:
    """Run the ``book`` command; return the exit status (printing a failure
    as one line on stderr)."""
    from spmsm.report.book import BookError

    try:
        _run(args)
    except BookError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.status
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    return 0


def _run(args: argparse.Namespace) -> None:
    from spmsm.report import book, parameters_cell

    root = Path(args.root).resolve()
    if not (root / "_config.yml").is_file():
        raise book.BookError(f"no _config.yml in '{root}': not the book's root", 2)
    if args.sync_parameters:
        changed = parameters_cell.sync_parameter_cells(root)
        print(f"parameters cell rewritten in {len(changed)} notebook(s)")
        return
    if args.html_only and args.no_html:
        raise book.BookError("--html-only and --no-html exclude each other", 2)
    if args.jobs is not None and args.jobs < 1:
        raise book.BookError(f"option '--jobs' must be at least 1 (got {args.jobs})", 2)
    budget = book.budget_parameters(args.budget)
    if args.golden:
        if args.params is not None:
            raise book.BookError("--golden executes with the paper's values: it takes "
                                 "no parameter file (use -f FILE --out DIR for a run "
                                 "of your own)", 2)
        if args.out is not None:
            raise book.BookError("--golden writes into book/: it takes no --out", 2)
        if budget:
            raise book.BookError("--golden executes the book's own study budget: it takes "
                                 "no --budget (use --out DIR for a reduced run)", 2)
        book_root, parameters = root, {}
    else:
        parameters = book.read_parameters(args.params) if args.params else {}
        parameters.update(budget)
        out = Path(args.out) if args.out is not None else root / USER_OUT
        book_root = out.resolve()
        if book_root == root:
            raise book.BookError("--out must not be the repository root (that is "
                                 "what --golden is for)", 2)
    html = book.build(root, book_root, parameters, execute=not args.html_only,
                      html=not args.no_html, jobs=args.jobs)
    if html is not None:
        print(f"HTML book: {html / 'index.html'}")


def register(sub: argparse._SubParsersAction) -> None:
    """The ``book`` command of ``python -m spmsm``."""
    p = sub.add_parser("book", help="execute the notebooks and build the HTML book")
    add_arguments(p)
    p.set_defaults(func=run)
