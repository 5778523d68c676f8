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
* **a results cache of their own**: before anything is imported, the tests
  point ``SPMSM_CACHE_DIR`` at a new, empty temporary folder (removed at the
  end), so every run computes what it needs as a newcomer's would, and
  never reads or writes the user's own cache.  Only the compiled kernel is
  shared (``NUMBA_CACHE_DIR``, default the user's ``<cache>/numba``): it is
  keyed on content.  ``SPMSM_TEST_CACHE_DIR=DIR`` keeps the results in
  ``DIR`` instead (a developer re-running tests on purpose warm; neither
  ``make test`` nor CI sets it).
* **on every core**: ``make test`` runs the files on pytest-xdist workers
  (``--dist loadfile``: a file's tests, and so its module fixtures, stay on
  one worker).  The workers share the session's one results cache, so a
  study two files need is computed once (the other waits on its lock,
  :mod:`spmsm.studies.key_lock`); :func:`pytest_collection_modifyitems`
  says in which order the files start.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


SESSION_CACHE_VAR = "SPMSM_TEST_SESSION_CACHE"
"""Where the session's results cache is told to its xdist workers (they
inherit the environment of the process that starts them)."""


def _own_results_cache() -> Path | None:
    """Point ``SPMSM_CACHE_DIR`` at the tests' own folder (see the module
    text); return the folder to remove at the end, if it is a temporary one
    and this is the session's first process (not an xdist worker)."""
    from spmsm.base.caching import cache_root
    os.environ.setdefault("NUMBA_CACHE_DIR", str(cache_root() / "numba"))
    shared = os.environ.get(SESSION_CACHE_VAR)
    if shared and os.environ.get("PYTEST_XDIST_WORKER"):
        os.environ["SPMSM_CACHE_DIR"] = shared
        return None
    chosen = os.environ.get("SPMSM_TEST_CACHE_DIR")
    if chosen:
        os.environ["SPMSM_CACHE_DIR"] = os.environ[SESSION_CACHE_VAR] = chosen
        return None
    folder = Path(tempfile.mkdtemp(prefix="spmsm-test-cache-"))
    os.environ["SPMSM_CACHE_DIR"] = os.environ[SESSION_CACHE_VAR] = str(folder)
    return folder


TEST_CACHE = _own_results_cache()
"""The temporary results cache of this test session, to remove at its end
(None: ``SPMSM_TEST_CACHE_DIR``, or an xdist worker, whose session's first
process removes it)."""


def pytest_sessionfinish(session, exitstatus) -> None:
    if TEST_CACHE is not None:
        shutil.rmtree(TEST_CACHE, ignore_errors=True)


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


REDUCED_MAP = {"band_steps": 120, "mesh_scale": 2.0, "map_n_id": 4, "map_n_iq": 5,
               "map_n_theta": 8}
"""The flux maps' reduced test grid: rotor steps of 0.75 deg (band_steps 120),
elements twice the default's, i_d in {-1, -0.5, 0, 0.5} x iq_max, i_q in
{-1.2, -0.6, 0, 0.6, 1.2} x iq_max, 8 positions over 60 deg electrical
(7.5 deg elec apart): 160 solves of a 930-unknown model."""


@pytest.fixture(scope="session")
def fe_maps_reduced():
    """The paper's motor's flux maps on :data:`REDUCED_MAP`, through the
    book's cache (``spmsm.studies.cache.flux_maps``): about 5 s the first
    time (mesh, no-load sweep and calibration, 160 solves), a load after."""
    from spmsm.fe.parameters import FEParams
    from spmsm.model.parameters import PAPER
    from spmsm.studies import cache
    return cache.flux_maps(PAPER, FEParams(**REDUCED_MAP), workers=1)


LAST_FILES = ("test_book.py", "test_user_book.py")
"""Test files run last in a serial session: they execute every chapter on all
cores (nbval, the user's book), so they run after the kernel-cache test's
background compile has finished, and the compile overlaps the lighter tests
instead."""

FIRST_FILES_ON_WORKERS = ("test_anti_windup.py", "test_fe.py", "test_book.py",
                          "test_user_book.py")
"""The files xdist workers start with, in this order (``--dist loadfile``
hands the files out in the collected order): the first worker compiles the
kernel (a minute of one core) while the second runs the FE model, which
does not simulate; then the two longest
files (nbval of the golden book, the user's book: minutes each, their
notebooks two at a time) start early, so that the short files fill in
around them instead of one long file finishing last."""


def _on_xdist_worker() -> bool:
    return bool(os.environ.get("PYTEST_XDIST_WORKER"))


def pytest_collection_modifyitems(session, config, items) -> None:
    """Order the files (:data:`LAST_FILES` last in a serial session,
    :data:`FIRST_FILES_ON_WORKERS` first on xdist workers; a stable sort, so
    the order within each part stays).  In a serial session, also start the
    kernel-cache test's cold compile of an edited copy of the package (about
    a minute of one core) as soon as the tests are known, in a background
    process, so that it runs beside the other tests
    (``tests/test_kernel_cache.py``); on workers the test starts it itself,
    and the other worker's tests run beside it."""
    if _on_xdist_worker():
        rank = {name: i for i, name in enumerate(FIRST_FILES_ON_WORKERS)}
        items.sort(key=lambda item: rank.get(item.path.name, len(rank)))
        return
    items.sort(key=lambda item: item.path.name in LAST_FILES)
    if config.option.collectonly:
        return                                  # nothing runs: no compile to start
    if any(item.nodeid.endswith("test_an_edit_of_the_plant_recompiles_the_kernel")
           for item in items):
        from test_kernel_cache import start_edited_probe
        start_edited_probe()
