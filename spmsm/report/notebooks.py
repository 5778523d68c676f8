"""The book's notebooks and their execution with papermill (their generated
``parameters`` cell: :mod:`spmsm.report.parameters_cell`).

* :func:`execute_all` executes the notebooks side by side (``jobs`` at a
  time, every core by default; :func:`execution_order` starts first the
  chapters that compute what others reuse).  Each one executes in a folder
  of its own and is kept in the results cache (:mod:`spmsm.studies.cache`)
  keyed on its source, its parameters, the package's source and the tools'
  versions: a notebook whose key has not changed is not executed again
  (:func:`executed_notebook`).  All or nothing: the executed notebooks and
  what they write are moved into place only when every one succeeded.
  Each executing process keeps one kernel and prepares it afresh for each
  chapter (:mod:`spmsm.report.kernels`).

The build around them (the book's pages, the HTML) is :mod:`spmsm.report.book`.
Every failure is a :class:`BookError` of one line.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import importlib.metadata
import logging
import multiprocessing
import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Sequence

#: Folder of the parameterised source notebooks, relative to the root.
SOURCE_DIR = "notebooks"

#: Tag papermill gives the cell it inserts after the ``parameters`` cell.
INJECTED_TAG = "injected-parameters"
#: Tag that leaves the injected cell out of the HTML (as the ``parameters``
#: cell is: the chapter shows its parameters as a table instead).
HIDE_TAG = "remove-cell"
KERNEL = "python3"

EXECUTE_FIRST = ("07_beyond", "07c_robustness", "07b_optimum", "fe_check", "08b_fe_in_loop")
"""Chapters started first: the longest, and those that compute studies other
chapters reuse (chapter 07's Monte Carlo and FE inductances, the FE model)."""
EXECUTE_LAST = ("intro",)
"""Chapters started last: the key findings reuse the studies of the others."""

TOOLS = ("papermill", "nbclient", "nbformat", "ipykernel", "ipython")
"""Tools whose versions are part of an executed notebook's cache key."""


class BookError(Exception):
    """A failure of the run, reported as one line.

    ``status`` is the exit status to return: 1 for a failed notebook or
    build, 2 for bad input.
    """

    def __init__(self, message: str, status: int = 1) -> None:
        super().__init__(message)
        self.status = status


def source_notebooks(root: Path) -> list[Path]:
    """The source notebooks ``notebooks/*.ipynb`` in name order."""
    found = sorted((root / SOURCE_DIR).glob("*.ipynb"))
    if not found:
        raise BookError(f"no notebooks in '{root / SOURCE_DIR}'")
    return found


# -- execution ---------------------------------------------------------------

def default_jobs() -> int:
    """Notebooks executed at a time by default: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:             # pragma: no cover (not Linux)
        return max(1, os.cpu_count() or 1)


def execution_order(notebooks: Sequence[Path]) -> list[Path]:
    """``notebooks`` in the order they are started: :data:`EXECUTE_FIRST`,
    then the others by name, then :data:`EXECUTE_LAST`.  Only the time the
    build takes depends on it, never a result."""
    def rank(nb: Path) -> tuple[int, int, str]:
        if nb.stem in EXECUTE_FIRST:
            return (0, EXECUTE_FIRST.index(nb.stem), nb.name)
        if nb.stem in EXECUTE_LAST:
            return (2, EXECUTE_LAST.index(nb.stem), nb.name)
        return (1, 0, nb.name)
    return sorted(notebooks, key=rank)


def execute_all(notebooks: Sequence[Path], dest: Path, parameters: dict[str, Any],
                root: Path, jobs: int | None = None) -> list[Path]:
    """Execute ``notebooks`` into the folder ``dest``, all or nothing.

    ``jobs`` notebooks run at a time (:func:`default_jobs`), started in the
    order of :func:`execution_order`.  Each runs in a folder of its own
    (:func:`executed_notebook`); the executed notebook and the files it
    wrote by relative path (``tables/x.csv``) are gathered in a temporary
    folder inside ``dest``, so that they land beside the executed notebook,
    where the book's links to them resolve, and where nbval, which runs a
    notebook in its own folder, finds the same paths.  ``import spmsm``
    works through ``PYTHONPATH=root``.  Only when every notebook succeeded
    is everything in the temporary folder moved into ``dest``, replacing
    what was there (a folder such as ``tables/`` is replaced whole).

    What the kernels write to stderr (their start-up chatter) goes to
    ``_build/book-execute.log`` beside ``dest``.  Returns the notebooks
    written.
    """
    jobs = default_jobs() if jobs is None else jobs
    if jobs < 1:
        raise BookError(f"option '--jobs' must be at least 1 (got {jobs})", 2)
    dest.mkdir(parents=True, exist_ok=True)
    log = dest.parent / "_build" / "book-execute.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    log.write_text("", encoding="utf-8")
    env_path = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(root), env_path) if p)
    staging = Path(tempfile.mkdtemp(prefix=".executing-", dir=dest))
    order = execution_order(notebooks)
    jobs = min(jobs, len(order))
    start = time.perf_counter()
    try:
        if jobs > 1:
            compile_kernel()
        print(f"executing {len(order)} notebooks, {jobs} at a time", flush=True)
        if jobs == 1:
            from spmsm.report import kernels
            with _stderr_to(log):
                try:
                    outcomes = (_execute_job(nb, staging, parameters, root) for nb in order)
                    failure = _report(zip(order, outcomes), root)
                finally:
                    kernels.shutdown_all()
        else:
            context = multiprocessing.get_context("spawn")
            with concurrent.futures.ProcessPoolExecutor(
                    jobs, mp_context=context, initializer=_send_stderr_to,
                    initargs=(str(log), os.getpid())) as pool:
                futures = {pool.submit(_execute_job, nb, staging, parameters, root): nb
                           for nb in order}
                done = ((futures[f], f.result())
                        for f in concurrent.futures.as_completed(futures))
                failure = _report(done, root)
                if failure:
                    for f in futures:
                        f.cancel()
        if failure:
            raise BookError(failure)
        print(f"notebooks executed in {time.perf_counter() - start:.1f} s", flush=True)
        for item in sorted(staging.iterdir()):
            target = dest / item.name
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            os.replace(item, target)
        return [dest / nb.name for nb in notebooks]
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        if env_path is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = env_path


def compile_kernel() -> float:
    """Compile the simulation kernel in this process, or load it from its
    cache (:mod:`spmsm.base.jit`), before notebooks start side by side: on
    a machine that has never compiled it, each kernel process would
    otherwise compile the same machine code at once (30-45 s each, on the
    same cores).  Returns the seconds it took (0.3 s when it was cached)."""
    t0 = time.perf_counter()
    from spmsm.model.parameters import PAPER
    from spmsm.sim.run import simulate
    simulate(PAPER)
    seconds = time.perf_counter() - t0
    if seconds > 5:
        print(f"simulation kernel compiled in {seconds:.0f} s (once per version of its code)",
              flush=True)
    return seconds


def _report(outcomes: Iterator[tuple[Path, tuple[str | None, float, bool]]],
            root: Path) -> str | None:
    """Print one line per finished notebook; return the first failure's
    message (the others are not waited for), or ``None``."""
    for nb, (error, seconds, reused) in outcomes:
        if error is not None:
            print(f"  {_show(nb, root)}: failed", flush=True)
            return error
        how = "unchanged, reused" if reused else f"{seconds:.1f} s"
        print(f"  {_show(nb, root)}: {how}", flush=True)
    return None


def _send_stderr_to(path: str, parent: int) -> None:
    """In a worker process: end with the book's process
    (:func:`spmsm.base.processes.die_with_parent`), and file descriptor 2
    (inherited by the kernels) to ``path``, for good."""
    from spmsm.base.processes import die_with_parent
    die_with_parent(parent)
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT)
    os.dup2(fd, 2)
    os.close(fd)


@contextlib.contextmanager
def _stderr_to(path: Path) -> Iterator[None]:
    """Send file descriptor 2 (inherited by the kernels) to ``path``."""
    sys.stderr.flush()
    saved = os.dup(2)
    with open(path, "ab") as fh:
        os.dup2(fh.fileno(), 2)
    try:
        yield
    finally:
        sys.stderr.flush()
        os.dup2(saved, 2)
        os.close(saved)


def _execute_job(source: Path, staging: Path, parameters: dict[str, Any],
                 root: Path) -> tuple[str | None, float, bool]:
    """:func:`execute_one` as a job: ``(error message or None, seconds,
    reused)``."""
    start = time.perf_counter()
    try:
        reused = execute_one(source, staging, parameters, root)
    except BookError as exc:
        return str(exc), time.perf_counter() - start, False
    return None, time.perf_counter() - start, reused


@dataclass
class Executed:
    """An executed notebook: its JSON text, and the files it wrote by
    relative path (``tables/x.csv``) with their bytes."""

    notebook: str
    files: dict[str, bytes]


def run_notebook(source_text: str, name: str, parameters: dict[str, Any],
                 kernel: str, tools: tuple[tuple[str, str], ...]) -> Executed:
    """Execute the notebook whose JSON text is ``source_text`` (file name
    ``name``) with papermill, in a fresh temporary folder that is its working
    directory, with ``parameters`` injected; return it and what it wrote.
    ``tools``: the versions of :data:`TOOLS` (part of the cache key only).
    The notebook runs in this process's kernel (:mod:`spmsm.report.kernels`:
    one per process, prepared afresh for each chapter).  Raises papermill's
    exceptions."""
    import papermill as pm

    from spmsm.report import kernels

    # papermill logs every unknown parameter and its own progress at INFO
    logging.getLogger("papermill").setLevel(logging.ERROR)
    with tempfile.TemporaryDirectory(prefix="spmsm-notebook-") as tmp:
        source = Path(tmp) / "source" / name
        source.parent.mkdir()
        source.write_text(source_text, encoding="utf-8")
        work = Path(tmp) / "run"
        work.mkdir()
        output = work / name
        pm.execute_notebook(
            str(source), str(output), parameters=parameters, kernel_name=kernel,
            cwd=str(work), progress_bar=False, log_output=False, report_mode=False,
            request_save_on_cell_execute=False, km=kernels.prepared(kernel, work))
        files = {str(p.relative_to(work)): p.read_bytes() for p in sorted(work.rglob("*"))
                 if p.is_file() and p != output}
        return Executed(output.read_text(encoding="utf-8"), files)


def tool_versions() -> tuple[tuple[str, str], ...]:
    """``(name, version)`` of each of :data:`TOOLS` (``-`` when missing)."""
    out = []
    for name in TOOLS:
        try:
            out.append((name, importlib.metadata.version(name)))
        except importlib.metadata.PackageNotFoundError:
            out.append((name, "-"))
    return tuple(out)


def executed_notebook(source_text: str, name: str, parameters: dict[str, Any]
                      ) -> tuple[Executed, bool]:
    """:func:`run_notebook` through the results cache
    (:func:`spmsm.studies.cache.cached`): keyed on the notebook's text, its
    name, the parameters, the kernel, :func:`tool_versions`, the package's
    source and the libraries' versions.  Returns it and whether it was
    reused (an unchanged notebook of an unchanged package is not executed
    again; its outputs would be the same)."""
    from spmsm.studies.cache import cached

    run = cached(run_notebook)
    args = (source_text, name, parameters, KERNEL, tool_versions())
    reused = run.in_cache(*args)
    return run(*args), reused


def execute_one(source: Path, staging: Path, parameters: dict[str, Any],
                root: Path) -> bool:
    """Execute one notebook (:func:`executed_notebook`) and write it, tidied
    (:func:`tidy`), and the files it wrote into ``staging``.  ``root`` only
    shortens the paths in messages.  Returns whether it was reused.

    Raises :class:`BookError` naming the notebook and the failing cell, or
    a file that another notebook wrote too.
    """
    from papermill.exceptions import PapermillExecutionError

    try:
        result, reused = executed_notebook(source.read_text(encoding="utf-8"), source.name,
                                           parameters)
    except PapermillExecutionError as exc:
        cell = _source_cell_number(source, exc.source, exc.cell_index)
        value = " ".join(str(exc.evalue).split())
        raise BookError(f"{_show(source, root)}: cell {cell + 1} (In [{exc.exec_count}]) "
                        f"raised {exc.ename}: {value}") from None
    except Exception as exc:  # kernel death, timeout, bad notebook file...
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise BookError(f"{_show(source, root)}: {type(exc).__name__}: {text}") from None
    for rel, data in result.files.items():
        target = staging / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        try:
            with open(target, "xb") as fh:    # "x": a file two notebooks write is an error
                fh.write(data)
        except FileExistsError:
            raise BookError(f"{_show(source, root)} writes {rel}, which another notebook "
                            "writes too") from None
    output = staging / source.name
    output.write_text(result.notebook, encoding="utf-8")
    tidy(output)
    return reused


def _source_cell_number(source: Path, cell_source: str, index: int) -> int:
    """Index (from 0) in the source notebook of the cell that failed."""
    import nbformat

    try:
        nb = nbformat.read(source, as_version=4)
    except Exception:
        return index
    matches = [i for i, c in enumerate(nb.cells) if c.source == cell_source]
    return matches[0] if len(matches) == 1 else index


def tidy(path: Path) -> None:
    """Tag the injected-parameters cell ``remove-cell`` and drop the
    metadata that changes from run to run (timings, temporary paths)."""
    import nbformat

    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        cell.metadata.pop("papermill", None)
        cell.metadata.pop("execution", None)
        tags = cell.metadata.get("tags", [])
        if INJECTED_TAG in tags and HIDE_TAG not in tags:
            tags.append(HIDE_TAG)
        if tags:
            cell.metadata["tags"] = tags
        else:
            cell.metadata.pop("tags", None)
    run_info = nb.metadata.pop("papermill", {})
    if run_info.get("parameters"):
        nb.metadata["papermill"] = {"parameters": run_info["parameters"]}
    nbformat.write(nb, path)


def _show(path: Path, base: Path) -> str:
    """``path`` relative to ``base`` where it lies inside it."""
    try:
        return str(path.resolve().relative_to(base))
    except ValueError:
        return str(path)

