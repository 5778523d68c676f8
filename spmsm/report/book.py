"""Execute the book's notebooks with papermill and build the HTML book.

Three ways to run it (``python -m spmsm book``), from the book's root (the
folder of ``_config.yml``) or with ``--root DIR``:

``--golden``
    Execute every ``notebooks/*.ipynb`` with the paper's parameters into
    ``book/`` (the committed, executed copies that nbval checks), then build
    the HTML in ``_build/html``.  This regenerates the golden files on
    purpose, so it takes no parameter file.

``-f my_motor.yaml [--out DIR]``
    A user's run: copy the book's own pages (``_config.yml``, ``_toc.yml``,
    ``book/`` without its notebooks) into ``DIR`` (default ``_build/user``),
    execute the notebooks with the parameters of the file into ``DIR/book/``
    and build the HTML in ``DIR/_build/html``.  The committed notebooks in
    ``book/`` are never written.  Without ``-f`` the paper's values are used.

``--html-only``
    Build the HTML from the notebooks already in place (``book/``, or
    ``DIR/book`` with ``--out``) without executing anything.

Notebooks are executed into a temporary folder and moved into place only
when every one of them succeeded; the HTML is built into a temporary folder
and moved into place only when the build succeeded.  A failure therefore
leaves the previous notebooks and the previous HTML as they were.

Exit status: 0 on success, 1 when a notebook or the HTML build fails,
2 for a bad parameter file or bad options.  Every error is one line.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Iterator, Sequence

import yaml


#: Folder of the parameterised source notebooks, relative to the root.
SOURCE_DIR = "notebooks"
#: Folder of the book's pages and executed notebooks, relative to the root.
BOOK_DIR = "book"
#: Default output folder of a user's run, relative to the root.
USER_OUT = Path("_build") / "user"
#: Files at the root that make up the book besides ``book/``.
BOOK_FILES = ("_config.yml", "_toc.yml")

#: Tag papermill gives the cell it inserts after the ``parameters`` cell.
INJECTED_TAG = "injected-parameters"
#: Tag that leaves the injected cell out of the HTML (as the ``parameters``
#: cell is: the chapter shows its parameters as a table instead).
HIDE_TAG = "remove-cell"
KERNEL = "python3"
#: Terminal colour codes, removed from the build log.
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


class BookError(Exception):
    """A failure of the run, reported as one line.

    ``status`` is the exit status to return: 1 for a failed notebook or
    build, 2 for bad input.
    """

    def __init__(self, message: str, status: int = 1) -> None:
        super().__init__(message)
        self.status = status


# -- command line ------------------------------------------------------------

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of the ``book`` command to ``parser``."""
    parser.add_argument(
        "-f", "--params", metavar="FILE.yaml", default=None,
        help="flat YAML file of parameters (names of spmsm.parameters); "
             "the paper's values where a name is not given")
    parser.add_argument(
        "--out", metavar="DIR", default=None,
        help=f"output folder of a user's run (default: {USER_OUT}); the "
             "HTML goes to DIR/_build/html")
    parser.add_argument(
        "--golden", action="store_true",
        help="execute with the paper's values into book/ (regenerates the "
             "committed notebooks) and build _build/html")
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
    """Run the ``book`` command; return the exit status."""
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
    root = Path(args.root).resolve()
    if not (root / "_config.yml").is_file():
        raise BookError(f"no _config.yml in '{root}': not the book's root", 2)
    if args.sync_parameters:
        changed = sync_parameter_cells(root)
        print(f"parameters cell rewritten in {len(changed)} notebook(s)")
        return
    if args.html_only and args.no_html:
        raise BookError("--html-only and --no-html exclude each other", 2)
    if args.golden and args.params is not None:
        raise BookError("--golden executes with the paper's values: it takes "
                        "no parameter file (use -f FILE --out DIR for a run "
                        "of your own)", 2)
    if args.golden and args.out is not None:
        raise BookError("--golden writes into book/: it takes no --out", 2)

    if args.golden:
        book_root = root
        parameters: dict[str, Any] = {}
    else:
        parameters = read_parameters(args.params) if args.params else {}
        out = Path(args.out) if args.out is not None else root / USER_OUT
        book_root = out.resolve()
        if book_root == root:
            raise BookError("--out must not be the repository root (that is "
                            "what --golden is for)", 2)
        if not args.html_only:
            copy_book_sources(root, book_root)

    if not args.html_only:
        notebooks = source_notebooks(root)
        execute_all(notebooks, book_root / BOOK_DIR, parameters, root)
    if not args.no_html:
        html = build_html(book_root, book_root / "_build" / "html")
        print(f"HTML book: {html / 'index.html'}")


def read_parameters(path: str | Path) -> dict[str, Any]:
    """Check the parameter file and return the values to inject.

    The file is read with the safe loader of
    :func:`spmsm.model.parameter_files.load_yaml` and validated like the
    ``fe`` command's: the motor names by :func:`spmsm.model.parameters.from_flat`,
    the finite-element names by :func:`spmsm.fe.parameters.fe_from_flat`, so a wrong
    name or value raises a one-line :class:`BookError` (status 2).  The
    names are those of the file (read with ``yaml.safe_load``); each value is
    the checked, converted one (``8e-3`` is a string to YAML's 1.1 rules, a
    float to the package), so the notebooks receive numbers.
    """
    from dataclasses import asdict

    from spmsm.fe.parameters import fe_from_flat, split_flat
    from spmsm.model.parameter_files import load_yaml
    from spmsm.model.parameters import ParameterError, from_flat

    try:
        motor, fe = split_flat(load_yaml(path))
        checked = {**from_flat(motor).flat(), **asdict(fe_from_flat(fe))}
    except ParameterError as exc:
        raise BookError(str(exc), 2) from None
    with open(path, encoding="utf-8") as fh:
        raw = yaml.safe_load(fh) or {}
    return {str(name): checked[str(name)] for name in raw}


PARAMETERS_TAG = "parameters"
"""Tag of the cell papermill injects the parameters after."""


FE_NOTEBOOKS = ("fe_check",)
"""Chapters whose parameters cell also holds the finite-element model's names
(:data:`spmsm.fe.parameters.FE_NAMES`)."""


def _parameter_line(name: str, default: Any, unit: str, meaning: str) -> str:
    value = f'"{default}"' if isinstance(default, str) else repr(default)
    note = f"{unit}, {meaning}" if unit else meaning
    return f"{name} = {value}".ljust(29) + f"  # {note}"


def parameters_cell_source(notebook: str | None = None) -> str:
    """The ``parameters`` cell of every notebook, generated from the parameter
    definitions (:data:`spmsm.model.parameters.DEFAULTS` and
    :data:`~spmsm.model.parameters.DESCRIPTIONS`): one line per name with the
    paper's value, its unit and meaning.  ``None`` follows the motor.  For
    the chapters of :data:`FE_NOTEBOOKS` (by file stem) the finite-element
    model's names follow (:mod:`spmsm.fe.parameters`)."""
    from spmsm.model import parameters as spar

    groups = {"motor": "Motor and inverter (Table 1)", "timing": "Timing (Section 4)",
              "scenario": "Test scenario (Section 4)",
              "reading": "Reading of the discrete controller (not stated in the paper)",
              "manual": "Manual scheme gains (Table 4 for the paper's motor)",
              "inverter": "Inverter model: the paper's average model, or switching SVPWM"}
    lines = ["# The paper's values; None follows the motor. Units and rules: spmsm.Parameters."]
    for group_field, group in zip(spar._GROUP_FIELDS, spar._GROUPS):
        lines.append(f"# {groups[group_field]}")
        for f in spar.fields(group):
            lines.append(_parameter_line(f.name, spar.DEFAULTS[f.name],
                                         *spar.DESCRIPTIONS[f.name]))
    if notebook in FE_NOTEBOOKS:
        from spmsm.fe import parameters as fepar
        lines.append("# Finite-element model: geometry, materials, winding, mesh (spmsm.fe)")
        for name in fepar.FE_NAMES:
            lines.append(_parameter_line(name, fepar.FE_DEFAULTS[name],
                                         *fepar.FE_DESCRIPTIONS[name]))
    return "\n".join(lines)


def sync_parameter_cells(root: Path) -> list[Path]:
    """Write :func:`parameters_cell_source` into the ``parameters`` cell of
    each source notebook of ``root``; returns the notebooks changed."""
    import nbformat

    changed = []
    for path in source_notebooks(root):
        text = parameters_cell_source(path.stem)
        nb = nbformat.read(path, as_version=4)
        cells = [c for c in nb.cells if PARAMETERS_TAG in c.get("metadata", {}).get("tags", [])]
        if len(cells) != 1:
            raise BookError(f"{path.name} must have exactly one cell tagged '{PARAMETERS_TAG}'")
        if cells[0].source != text:
            cells[0].source = text
            nbformat.write(nb, path)
            changed.append(path)
    return changed


def source_notebooks(root: Path) -> list[Path]:
    """The source notebooks ``notebooks/*.ipynb`` in name order."""
    found = sorted((root / SOURCE_DIR).glob("*.ipynb"))
    if not found:
        raise BookError(f"no notebooks in '{root / SOURCE_DIR}'")
    return found


def copy_book_sources(root: Path, dest: Path) -> None:
    """Copy the book's own pages into ``dest``: the root's ``_config.yml``
    and ``_toc.yml`` (and any ``*.bib``), and the files directly in
    ``book/`` that are not executed notebooks (its sub-folders hold what the
    notebooks write, which the run makes anew)."""
    (dest / BOOK_DIR).mkdir(parents=True, exist_ok=True)
    for name in BOOK_FILES:
        shutil.copy2(root / name, dest / name)
    for bib in root.glob("*.bib"):
        shutil.copy2(bib, dest / bib.name)
    chapters = {nb.stem for nb in (root / SOURCE_DIR).glob("*.ipynb")}
    for item in (root / BOOK_DIR).iterdir():
        # pages, not what the notebooks write (tables/...): the run makes its
        # own; nor a stand-in page of a chapter that is now a notebook
        if (item.is_file() and item.suffix != ".ipynb" and not item.name.startswith(".")
                and not (item.suffix == ".md" and item.stem in chapters)):
            shutil.copy2(item, dest / BOOK_DIR / item.name)


# -- execution ---------------------------------------------------------------

def execute_all(notebooks: Sequence[Path], dest: Path,
                parameters: dict[str, Any], root: Path) -> list[Path]:
    """Execute ``notebooks`` into the folder ``dest``, all or nothing.

    The notebooks run one after the other in a temporary folder inside
    ``dest``, which is also their working directory: the files they write
    by relative path (``tables/x.csv``) land beside the executed notebook,
    where the book's links to them resolve, and where nbval, which runs a
    notebook in its own folder, finds the same paths.  ``import spmsm``
    works through ``PYTHONPATH=root``.  Only when every notebook succeeded
    is everything in the temporary folder moved into ``dest``, replacing
    what was there (a folder such as ``tables/`` is replaced whole).

    What the kernels write to stderr (their start-up chatter) goes to
    ``_build/book-execute.log`` beside ``dest``.  Returns the notebooks
    written.
    """
    dest.mkdir(parents=True, exist_ok=True)
    log = dest.parent / "_build" / "book-execute.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    log.write_text("", encoding="utf-8")
    env_path = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(root), env_path) if p)
    staging = Path(tempfile.mkdtemp(prefix=".executing-", dir=dest))
    try:
        for nb in notebooks:
            start = time.perf_counter()
            print(f"executing {_show(nb, root)} ...", end=" ", flush=True)
            try:
                with _stderr_to(log):
                    execute_one(nb, staging / nb.name, parameters, staging, root)
            except BookError:
                print("failed", flush=True)
                raise
            print(f"{time.perf_counter() - start:.1f} s", flush=True)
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


def execute_one(source: Path, output: Path, parameters: dict[str, Any],
                cwd: Path, root: Path) -> None:
    """Execute one notebook with papermill (working directory ``cwd``) and
    tidy the result.  ``root`` only shortens the paths in messages.

    Raises :class:`BookError` naming the notebook and the failing cell.
    """
    import papermill as pm
    from papermill.exceptions import PapermillExecutionError

    # papermill logs every unknown parameter and its own progress at INFO
    logging.getLogger("papermill").setLevel(logging.ERROR)
    try:
        pm.execute_notebook(
            str(source), str(output), parameters=parameters,
            kernel_name=KERNEL, cwd=str(cwd), progress_bar=False,
            log_output=False, report_mode=False)
    except PapermillExecutionError as exc:
        cell = _source_cell_number(source, exc.source, exc.cell_index)
        value = " ".join(str(exc.evalue).split())
        raise BookError(f"{_show(source, root)}: cell {cell + 1} (In [{exc.exec_count}]) "
                        f"raised {exc.ename}: {value}") from None
    except Exception as exc:  # kernel death, timeout, bad notebook file...
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise BookError(f"{_show(source, root)}: {type(exc).__name__}: {text}") from None
    tidy(output)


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


# -- HTML --------------------------------------------------------------------

def build_html(book_root: Path, html_dest: Path) -> Path:
    """Build the HTML book of ``book_root`` into ``html_dest``.

    Runs ``jupyter-book build -W -n --keep-going`` with its output in a
    temporary folder; ``html_dest`` is replaced only when the build
    succeeded.  The build log is kept in ``html_dest.parent/book-build.log``.
    """
    pages: dict[str, list[str]] = {}
    for page in sorted((book_root / BOOK_DIR).glob("*")):
        if page.suffix in (".md", ".ipynb"):
            pages.setdefault(page.stem, []).append(page.name)
    twice = [names for names in pages.values() if len(names) > 1]
    if twice:
        raise BookError(f"{BOOK_DIR}/{twice[0][0]} and {BOOK_DIR}/{twice[0][1]} are "
                        "one page twice: remove the stand-in .md of a chapter "
                        "that is a notebook now")
    html_dest.parent.mkdir(parents=True, exist_ok=True)
    log = html_dest.parent / "book-build.log"
    work = Path(tempfile.mkdtemp(prefix=".building-", dir=html_dest.parent))
    cmd = [sys.executable, "-c",
           "from jupyter_book.cli.main import main; main()",
           "build", str(book_root), "--path-output", str(work),
           "--builder", "html", "-W", "-n", "--keep-going"]
    print("building the HTML book ...", end=" ", flush=True)
    start = time.perf_counter()
    try:
        env = dict(os.environ, NO_COLOR="1")
        result = subprocess.run(cmd, cwd=book_root, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, env=env)
        output = _ANSI.sub("", result.stdout)
        log.write_text(output, encoding="utf-8")
        built = work / "_build" / "html"
        if result.returncode != 0 or not (built / "index.html").is_file():
            print("failed", flush=True)
            problems = [ln.strip() for ln in output.splitlines()
                        if "WARNING" in ln or "ERROR" in ln]
            first = problems[0] if problems else f"exit status {result.returncode}"
            more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
            raise BookError(f"HTML build failed: {first}{more}; log: {log}")
        print(f"{time.perf_counter() - start:.1f} s", flush=True)
        old = None
        if html_dest.exists():
            old = html_dest.with_name(f".{html_dest.name}-old")
            shutil.rmtree(old, ignore_errors=True)
            os.replace(html_dest, old)
        os.replace(built, html_dest)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return html_dest


def _show(path: Path, base: Path) -> str:
    """``path`` relative to ``base`` where it lies inside it."""
    try:
        return str(path.resolve().relative_to(base))
    except ValueError:
        return str(path)
