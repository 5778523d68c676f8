"""Build the book: the notebooks executed with papermill, then the HTML.

The functions of the build; the ``book`` command (:mod:`spmsm.cli.book`)
calls :func:`build`.  Two kinds of run, from the book's root (the folder of
``_config.yml``):

golden
    Execute every ``notebooks/*.ipynb`` with the paper's parameters into
    ``book/`` (the committed, executed copies that nbval checks), then build
    the HTML in ``_build/html``.

a user's run
    Copy the book's own pages (``_config.yml``, ``_toc.yml``, ``book/``
    without its notebooks) into an output folder, execute the notebooks with
    the parameters of a file into ``OUT/book/`` and build the HTML in
    ``OUT/_build/html``.  The committed notebooks in ``book/`` are never
    written.

How the notebooks are executed (side by side, each cached by content) is
:mod:`spmsm.report.notebooks`.  The HTML is built into a temporary folder
and moved into place only when the build succeeded, so a failure leaves the
previous notebooks and the previous HTML as they were.  Every failure is a
:class:`BookError` of one line.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from spmsm.report.notebooks import SOURCE_DIR, BookError, execute_all, source_notebooks
from spmsm.report.parameters_cell import BUDGET_NAME

#: Folder of the book's pages and executed notebooks, relative to the root.
BOOK_DIR = "book"
#: Files at the root that make up the book besides ``book/``.
BOOK_FILES = ("_config.yml", "_toc.yml")
#: Terminal colour codes, removed from the build log.
_ANSI = re.compile(r"\x1b\[[0-9;]*m")

# -- the whole build -----------------------------------------------------------

def build(root: Path, book_root: Path, parameters: dict[str, Any], *,
          execute: bool = True, html: bool = True, jobs: int | None = None) -> Path | None:
    """Build the book of ``root`` into ``book_root``.

    ``book_root`` is ``root`` itself for the golden run (the notebooks go
    into ``root/book``), another folder for a user's run (the book's pages
    are copied there first).  ``parameters`` (flat names and values) are
    injected into every notebook.  ``execute``: run the notebooks (else
    build the HTML from those in place), then keep the results cache within
    its size (:func:`spmsm.studies.cache.trim`); ``html``: build the HTML.
    Returns the HTML folder, or ``None`` without ``html``."""
    if book_root != root and execute:
        copy_book_sources(root, book_root)
    if execute:
        from spmsm.studies import cache

        execute_all(source_notebooks(root), book_root / BOOK_DIR, parameters, root, jobs=jobs)
        cache.trim()
    if not html:
        return None
    return build_html(book_root, book_root / "_build" / "html")


def read_parameters(path: str | Path) -> dict[str, Any]:
    """Check the parameter file and return the values to inject.

    The file is read once, with the safe loader of
    :func:`spmsm.model.parameter_files.load_yaml`.  A file that gives
    finite-element names is checked by
    :func:`spmsm.fe.parameters.inputs_from_values` (the motor's names, the
    FE model's, and the FE model's rules for this motor's poles); a file of
    motor names only by the motor's rules alone (the FE chapter then shows
    the paper's motor, whose FE model the defaults describe, so the default
    FE model need not fit this motor).  A wrong name or value raises a
    one-line :class:`BookError` (status 2).  The names are those of the
    file; each value is the checked, converted one (``8e-3`` is a string to
    YAML's 1.1 rules, a float to the package), so the notebooks receive
    numbers.  With ``plant=fe`` and ``fe_maps`` unset, ``fe_maps`` is
    injected too: the folder of the FE model's maps for this motor
    (:func:`spmsm.studies.plant_maps.with_fe_maps`), so that every chapter
    simulates the same FE plant.
    """
    from dataclasses import asdict

    from spmsm.fe.parameters import FEParams, inputs_from_values, split_flat
    from spmsm.model.parameter_files import load_yaml
    from spmsm.model.parameters import ParameterError, from_flat

    try:
        values = load_yaml(path)
        motor_values, fe_values = split_flat(values)
        if fe_values:
            params, fe = inputs_from_values(values)
        else:
            params, fe = from_flat(motor_values), FEParams()
        if params.plant.fe:
            # every chapter runs on the FE model's maps: solved (or loaded) once
            # here, not by each notebook side by side; and tuned with the map's
            # inductance if the file asks for it
            from spmsm.studies.plant_maps import with_fe_maps
            given = params.plant.fe_maps
            params = with_fe_maps(params, fe, note=lambda line: print(line, file=sys.stderr))
            if given is None:
                values = {**values, "fe_maps": params.plant.fe_maps}
            if values.get("tuning_inductance") == "fe":
                values = {**values, "Ld": None, "Lq": None, "tuning_inductance": None}
    except ParameterError as exc:
        raise BookError(str(exc), 2) from None
    checked = {**params.flat(), **asdict(fe)}
    return {str(name): checked[str(name)] for name in values}


def budget_parameters(name: str) -> dict[str, Any]:
    """What to inject for the study budget ``name``
    (:mod:`spmsm.studies.budget`): nothing for the book's own, else
    ``study_budget``.  A one-line :class:`BookError` (status 2) for an
    unknown name."""
    from spmsm.model.parameters import ParameterError
    from spmsm.studies.budget import FULL, budget

    try:
        chosen = budget(name)
    except ParameterError as exc:
        raise BookError(str(exc), 2) from None
    return {} if chosen == FULL else {BUDGET_NAME: chosen.name}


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


