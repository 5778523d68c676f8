"""What the tests share.

* :func:`run_cli` runs ``python -m spmsm ARGS`` in this process, through
  :func:`spmsm.cli.main`, with its stdout and stderr captured: the same
  parser, checks, exit status and files as a new process, without the cost
  of starting one (0.1 s to 1.5 s each, most of it imports).  A few tests
  still start real processes, where the process boundary is what they check
  (``tests/test_cli.py``, ``tests/test_packaging.py``, the book's).
* the ``cli`` fixture is the same as a function argument.
* expensive results shared across test modules live in ``tests/helpers.py``
  (computed once per session); the FE model, the built book and the wheel
  are module fixtures of the only modules that use them.
"""

from __future__ import annotations

import contextlib
import io
import os
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@dataclass
class CliResult:
    """What a command gave: its exit status and what it printed."""

    returncode: int
    stdout: str
    stderr: str


def run_cli(*args: str, cwd: str | os.PathLike | None = None) -> CliResult:
    """``python -m spmsm *args`` in this process (working directory ``cwd``
    during the call, if given)."""
    from spmsm.cli import main

    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main([str(a) for a in args])
            except SystemExit as exc:          # --help, --version
                code = exc.code if isinstance(exc.code, int) else 1
    finally:
        os.chdir(here)
    return CliResult(code, out.getvalue(), err.getvalue())


@pytest.fixture
def cli():
    """:func:`run_cli` as a fixture."""
    return run_cli
