"""Tests of the book: source notebooks, golden notebooks, HTML, browser.

* the source notebooks ``notebooks/*.ipynb`` are stripped, have a
  kernelspec and one ``parameters`` cell;
* the executed copies ``book/*.ipynb`` (the golden files) have the same
  code as their sources, and nbval re-executes them to the same outputs;
* the book builds with ``jupyter-book build -W -n`` and every chapter page
  has its tables, its figures and no error output;
* every page, opened in headless Chromium, loads without a JavaScript error,
  shows its tables and images and has its maths typeset by MathJax.

The book is built once per module, from a temporary copy of the repository
in which a chapter the toc lists but nobody has executed yet is a stand-in
page (``test_toc_chapters_exist`` reports it); only the real pages are
checked.
"""

from __future__ import annotations

import functools
import http.server
import json
import os
import re
import select
import shutil
import subprocess
import sys
import threading
import time
from html.parser import HTMLParser
from pathlib import Path
from typing import Any, Iterator

import nbformat
import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ROOT / "notebooks"
BOOK = ROOT / "book"
SANITIZE = ROOT / "tests" / "nbval_sanitize.cfg"
INJECTED = "injected-parameters"

sys.path.insert(0, str(ROOT))
from spmsm.report import book as spbook  # noqa: E402
from spmsm.report import notebooks as spnotebooks  # noqa: E402
from spmsm.report import parameters_cell  # noqa: E402


# -- helpers -----------------------------------------------------------------

def source_notebooks() -> list[Path]:
    """The parameterised source notebooks."""
    return sorted(SOURCES.glob("*.ipynb"))


def golden_notebooks() -> list[Path]:
    """The committed, executed notebooks."""
    return sorted(BOOK.glob("*.ipynb"))


def toc_entries(toc: dict[str, Any] | None = None) -> list[str]:
    """Every ``file`` of ``_toc.yml`` (root first), without suffix."""
    toc = toc if toc is not None else yaml.safe_load(
        (ROOT / "_toc.yml").read_text(encoding="utf-8"))
    found = [toc["root"]]

    def walk(items: list[dict[str, Any]]) -> None:
        for item in items:
            if "file" in item:
                found.append(item["file"])
            for key in ("chapters", "sections", "parts"):
                walk(item.get(key, []))

    walk([{k: v for k, v in toc.items() if k != "root"}])
    return [re.sub(r"\.(md|ipynb)$", "", f) for f in found]


def page_file(root: Path, entry: str) -> Path | None:
    """The Markdown or notebook file of a toc entry, if it exists."""
    for suffix in (".md", ".ipynb"):
        if (root / f"{entry}{suffix}").is_file():
            return root / f"{entry}{suffix}"
    return None


def code_sources(nb: nbformat.NotebookNode) -> list[str]:
    """Sources of the code cells, without papermill's injected cell."""
    return [c.source for c in nb.cells if c.cell_type == "code"
            and INJECTED not in c.metadata.get("tags", [])]


def ids(paths: list[Path]) -> list[str]:
    return [p.stem for p in paths]


# -- source notebooks --------------------------------------------------------

@pytest.mark.parametrize("path", source_notebooks(), ids=ids(source_notebooks()))
def test_source_notebook_is_clean(path: Path) -> None:
    """Stripped outputs, a kernelspec, exactly one ``parameters`` cell."""
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    with_outputs = [i for i, c in enumerate(nb.cells) if c.cell_type == "code"
                    and (c.outputs or c.execution_count is not None)]
    assert not with_outputs, f"{path.name}: cells {with_outputs} have outputs; strip them"
    spec = nb.metadata.get("kernelspec", {})
    assert spec.get("name"), f"{path.name}: no kernelspec in the metadata"
    tagged = [i for i, c in enumerate(nb.cells)
              if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1, f"{path.name}: {len(tagged)} cells tagged 'parameters' (need 1)"
    assert nb.cells[tagged[0]].cell_type == "code", f"{path.name}: the parameters cell is not code"
    assert nb.cells[tagged[0]].source == parameters_cell.parameters_cell_source(path.stem), (
        f"{path.name}: the parameters cell is not the one generated from the parameter "
        "definitions; run `python -m spmsm book --sync-parameters`")


SHOWN_CODE_TAGS = {"hide-input", "remove-input", "remove-cell", "hide-cell"}


@pytest.mark.parametrize("path", source_notebooks(), ids=ids(source_notebooks()))
def test_code_is_hidden_and_parameters_shown_once_as_a_table(path: Path) -> None:
    """Every code cell is hidden (with a toggle) or removed; the parameters
    cell is removed, and one cell shows the compact parameter table."""
    nb = nbformat.read(path, as_version=4)
    shown = [i for i, c in enumerate(nb.cells) if c.cell_type == "code"
             and not SHOWN_CODE_TAGS & set(c.metadata.get("tags", []))]
    assert not shown, f"{path.name}: code cells {shown} are shown; tag them hide-input"
    params = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    assert "remove-cell" in params[0].metadata["tags"], f"{path.name}: parameters cell shown"
    tables = [i for i, c in enumerate(nb.cells) if c.cell_type == "code"
              and "parameters_table(params)" in c.source]
    assert len(tables) == 1, f"{path.name}: {len(tables)} cells show the parameter table (need 1)"


def test_the_generated_parameters_cell_defines_every_name_with_the_papers_value() -> None:
    """Executing the generated cell gives exactly the parameter names, and
    the parameters they make are the paper's."""
    from spmsm.model.parameters import NAMES, PAPER, from_namespace
    namespace: dict[str, Any] = {}
    exec(parameters_cell.parameters_cell_source(), {}, namespace)
    assert sorted(namespace) == sorted(NAMES)
    assert from_namespace(namespace) == PAPER


def test_toc_lists_every_notebook() -> None:
    """Each source notebook is a chapter of the book."""
    entries = set(toc_entries())
    missing = [p.name for p in source_notebooks() if f"book/{p.stem}" not in entries]
    assert not missing, f"_toc.yml lists no chapter for: {', '.join(missing)}"


def test_toc_chapters_exist() -> None:
    """Each chapter of the toc has its page (notebooks still to be written
    or executed are a skip, not a failure, while the book grows)."""
    missing = [e for e in toc_entries() if page_file(ROOT, e) is None]
    if missing:
        pytest.skip(f"_toc.yml lists pages not there yet: {', '.join(missing)}")


def test_no_page_twice() -> None:
    """No page is in book/ both as Markdown and as a notebook (a stand-in
    ``.md`` of a chapter that became a notebook breaks the -W build)."""
    twice = sorted({p.stem for p in BOOK.glob("*.md")} & {p.stem for p in BOOK.glob("*.ipynb")})
    assert not twice, f"book/ has both X.md and X.ipynb for: {', '.join(twice)}; remove the .md"


# -- golden notebooks --------------------------------------------------------

ALL_NAMES = sorted({p.name for p in source_notebooks()} | {p.name for p in golden_notebooks()})


@pytest.mark.parametrize("name", ALL_NAMES, ids=[Path(n).stem for n in ALL_NAMES])
def test_golden_is_current(name: str) -> None:
    """``book/X.ipynb`` has the code of ``notebooks/X.ipynb``: it is not stale."""
    source, golden = SOURCES / name, BOOK / name
    if not golden_notebooks():
        pytest.skip("no executed notebooks in book/ yet (run `make book`)")
    assert source.is_file(), f"book/{name} has no source notebooks/{name}"
    assert golden.is_file(), f"notebooks/{name} has no executed copy: run `make book`"
    src = code_sources(nbformat.read(source, as_version=4))
    gold = nbformat.read(golden, as_version=4)
    assert code_sources(gold) == src, (
        f"book/{name} is stale: its code differs from notebooks/{name}; run `make book`")
    failed = [i for i, c in enumerate(gold.cells) if c.cell_type == "code"
              and any(o.get("output_type") == "error" for o in c.get("outputs", []))]
    assert not failed, f"book/{name}: cells {failed} have error outputs"
    injected = [c for c in gold.cells if INJECTED in c.metadata.get("tags", [])]
    assert not injected, f"book/{name} was executed with parameters: golden files use the paper's"


def _nbval_every_golden_notebook(tmp_path: Path, env: dict[str, str]) -> list[str]:
    """nbval of every golden notebook, on a copy of book/, one nbval process
    per notebook shared out over the cores in the build's order; returns the
    failures (empty when every output agrees)."""
    copy = tmp_path / "book"
    shutil.copytree(BOOK, copy, ignore=shutil.ignore_patterns(".*", "__pycache__"))
    env = dict(env)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    cmd = [sys.executable, "-m", "pytest", "--nbval", "--nbval-current-env",
           "--nbval-sanitize-with", str(SANITIZE), "-p", "no:cacheprovider",
           "-q", "--rootdir", str(tmp_path), "-c", os.devnull]
    queue = [p.name for p in spnotebooks.execution_order(sorted(copy.glob("*.ipynb")))]
    lock = threading.Lock()
    failures: list[str] = []

    def worker() -> None:
        while True:
            with lock:
                if not queue:
                    return
                name = queue.pop(0)
            result = subprocess.run([*cmd, name], cwd=copy, env=env, stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True, timeout=900)
            if result.returncode != 0:
                tail = "\n".join(result.stdout.splitlines()[-60:])
                with lock:
                    failures.append(f"{name}: nbval failed (exit {result.returncode}):\n{tail}")

    threads = [threading.Thread(target=worker) for _ in range(min(spnotebooks.default_jobs(),
                                                                   len(queue)))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return failures


def test_nbval_golden_notebooks(tmp_path: Path) -> None:
    """nbval re-executes every golden notebook and compares every output.

    It runs on a copy of book/, so that what the notebooks write (tables/)
    does not touch the working tree; nbval starts each kernel in the
    notebook's folder, as the runner does, and finds ``spmsm`` through
    PYTHONPATH.  The notebooks are shared out over the cores, one nbval
    process per notebook, in the build's order
    (:func:`spmsm.report.notebooks.execution_order`).  Their kernels use the
    tests' own results cache (``tests/conftest.py``: empty at the start of
    the session), so a study two chapters share is computed once, and every
    result comes from the code, or for the paper's FE motor from the
    shipped FE data (``spmsm.studies.fe_data``).
    """
    if not golden_notebooks():
        pytest.skip("no executed notebooks in book/ yet (run `make book`)")
    failures = _nbval_every_golden_notebook(tmp_path, dict(os.environ))
    assert not failures, "\n".join(failures)


PORTABILITY = {"generic_cpu": {"NUMBA_CPU_NAME": "generic"},
               "one_thread": {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                              "MKL_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}}
"""Other machine code and other threads than the build's: the golden text
must not depend on them (numbers printed only to the digits their method
supports)."""


@pytest.mark.portability
@pytest.mark.parametrize("variant", sorted(PORTABILITY))
def test_nbval_golden_notebooks_elsewhere(tmp_path: Path, variant: str) -> None:
    """nbval of every golden notebook with the kernel compiled for a generic
    CPU (a fresh numba cache), or with one thread for BLAS, OpenMP and numba,
    each with an empty results cache of its own: the text is the same as on
    the machine that built the book.  Not in the default run (a whole cold
    book each): ``pytest -m portability tests/test_book.py``."""
    if not golden_notebooks():
        pytest.skip("no executed notebooks in book/ yet (run `make book`)")
    env = dict(os.environ, **PORTABILITY[variant],
               SPMSM_CACHE_DIR=str(tmp_path / "cache"))
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba")
    failures = _nbval_every_golden_notebook(tmp_path, env)
    assert not failures, "\n".join(failures)


# -- HTML build --------------------------------------------------------------

@pytest.fixture(scope="module")
def built_book(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Build the book once from a temporary copy; return its paths."""
    copy = tmp_path_factory.mktemp("book-root")
    for name in spbook.BOOK_FILES:
        shutil.copy2(ROOT / name, copy / name)
    shutil.copytree(BOOK, copy / "book",
                    ignore=shutil.ignore_patterns(".*", "_build", "__pycache__"))
    entries = [e for e in toc_entries() if page_file(copy, e) is not None]
    for missing in set(toc_entries()) - set(entries):
        # a chapter not executed yet: a stand-in page keeps the toc and the
        # links to it whole (test_toc_chapters_exist reports it)
        (copy / f"{missing}.md").write_text(
            f"# {Path(missing).name}\n\nNot written yet.\n", encoding="utf-8")
    start = time.perf_counter()
    try:
        html = spbook.build_html(copy, copy / "_build" / "html")
    except spbook.BookError as exc:
        log = copy / "_build" / "book-build.log"
        lines = [ln for ln in log.read_text().splitlines() if "WARNING" in ln or "ERROR" in ln]
        pytest.fail(f"{exc}\n" + "\n".join(lines[:40]))
    print(f"book built in {time.perf_counter() - start:.1f} s")
    return {"root": copy, "html": html, "entries": entries}


class _PageScan(HTMLParser):
    """Collects tables, images and error-output markers of one page."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: list[str] = []
        self.images = 0
        self.classes: list[str] = []
        self._depth = 0
        self._text: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        cls = dict(attrs).get("class") or ""
        self.classes.extend(cls.split())
        if tag == "img":
            self.images += 1
        if tag == "table":
            self._depth += 1
            if self._depth == 1:
                self._text = []

    def handle_endtag(self, tag: str) -> None:
        if tag == "table" and self._depth:
            self._depth -= 1
            if self._depth == 0:
                self.tables.append(" ".join(self._text))

    def handle_data(self, data: str) -> None:
        if self._depth:
            self._text.append(data)


def test_book_builds_with_every_chapter(built_book: dict[str, Any]) -> None:
    """``-W -n`` build; each toc entry has its page; the notebook pages show
    a table of numbers and a figure and no error or stderr output."""
    html, root = built_book["html"], built_book["root"]
    assert (html / "index.html").is_file()
    assert (html / "_static" / "mathjax" / "tex-chtml.js").is_file(), "no local MathJax"
    for entry in built_book["entries"]:
        page = html / f"{entry}.html"
        assert page.is_file(), f"no page for toc entry {entry}"
        text = page.read_text(encoding="utf-8")
        scan = _PageScan()
        scan.feed(text)
        assert "Traceback" not in text, f"{entry}: a traceback in the page"
        bad = {"output_stderr", "stderr", "traceback", "ansi-red-fg", "ansi-red"} & set(scan.classes)
        assert not bad, f"{entry}: error or stderr output ({', '.join(sorted(bad))})"
        if page_file(root, entry).suffix == ".ipynb":
            assert scan.classes.count("spmsm-parameter-table") == 1, (
                f"{entry}: the parameter table is not shown exactly once")
            assert "None follows the motor" not in text, f"{entry}: the parameters cell is shown"
            numeric = [t for t in scan.tables if re.search(r"\d", t)]
            assert numeric, f"{entry}: no table with numbers"
            assert scan.images >= 1, f"{entry}: no figure"


class _LinkScan(HTMLParser):
    """Collects every ``href`` and ``src`` of a page, and its ids."""

    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for key, value in attrs:
            if key in ("href", "src") and value:
                self.links.append(value)
            if key == "id" and value:
                self.ids.add(value)


def _png_dpi(path: Path) -> float | None:
    """Resolution of a PNG from its pHYs chunk (dots per inch), if it has one."""
    import struct

    data = path.read_bytes()
    at = data.find(b"pHYs")
    if at < 0:
        return None
    x_per_m, _, unit = struct.unpack(">IIB", data[at + 4:at + 13])
    return x_per_m * 0.0254 if unit == 1 else None


def test_every_link_of_the_built_book_resolves(built_book: dict[str, Any]) -> None:
    """Every local ``href``/``src`` of every page (the CSV downloads, the
    figures, the other pages and their anchors) is a file of the built HTML;
    every figure of a chapter is a PNG drawn at the book's resolution."""
    import urllib.parse

    from spmsm.report.figures import FIGURE_DPI

    html = built_book["html"]
    scans: dict[Path, _LinkScan] = {}

    def scan(page: Path) -> _LinkScan:
        if page not in scans:
            scans[page] = _LinkScan()
            scans[page].feed(page.read_text(encoding="utf-8"))
        return scans[page]

    problems, downloads, figures = [], 0, 0
    for entry in built_book["entries"]:
        page = html / f"{entry}.html"
        for link in scan(page).links:
            parts = urllib.parse.urlsplit(link)
            if parts.scheme or parts.netloc or link.startswith(("mailto:", "javascript:")):
                continue            # off the book (listed by the browser test)
            target = (page.parent / urllib.parse.unquote(parts.path)).resolve() \
                if parts.path else page
            if not target.is_file():
                problems.append(f"{entry}: {link} -> no such file in the built book")
                continue
            downloads += "/_downloads/" in target.as_posix()
            if parts.fragment and target.suffix == ".html" and \
                    parts.fragment not in scan(target).ids:
                problems.append(f"{entry}: {link} -> no #{parts.fragment} on that page")
            if "/_images/" in target.as_posix() and target.suffix == ".png":
                figures += 1
                dpi = _png_dpi(target)
                if dpi is None or abs(dpi - FIGURE_DPI) > 1:
                    problems.append(f"{entry}: figure {target.name[:16]} at {dpi} dpi, "
                                    f"not {FIGURE_DPI}")
    assert not problems, "\n".join(problems)
    assert downloads, "no 'Download this table' link found on any page"
    assert figures, "no figure found on any page"


def test_api_page_documents_the_public_api(built_book: dict[str, Any]) -> None:
    """The "Python API" page is generated from the docstrings: every name the
    README's quick start and the documented API use has its entry, with text."""
    text = (built_book["html"] / "book" / "api.html").read_text(encoding="utf-8")
    for name in ("Motor", "Timing", "Scenario", "Reading", "ManualGains", "Parameters", "PAPER",
                 "load_parameters", "ParameterError", "Gains", "matched", "manual", "schemes",
                 "scheme", "optimized", "simulate", "Run", "simulate_batch", "sweep",
                 "sweep_best", "table4", "table5", "table6"):
        assert f'id="spmsm.{name}"' in text, f"the API page has no entry for spmsm.{name}"
    assert "not_reached" in text and "shortfall" in text       # the status table


# -- headless browser --------------------------------------------------------

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") \
    or shutil.which("google-chrome")

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu",
                  "--disable-background-networking", "--disable-component-update",
                  "--disable-sync", "--no-first-run", "--disable-default-apps",
                  "--disable-extensions", "--mute-audio", "--remote-debugging-pipe"]

PAGE_PROBE = r"""
(async () => {
  if (window.MathJax && MathJax.startup && MathJax.startup.promise) {
    await MathJax.startup.promise;
  }
  const article = document.querySelector('article') || document.body;
  const maths = [...article.querySelectorAll('.math')];
  const tables = [...article.querySelectorAll('table')];
  const images = [...article.querySelectorAll('img')];
  const para = article.querySelector('p');
  // every link and resource of the page, resolved by the browser
  const links = [];
  for (const e of document.querySelectorAll('[href], [src]')) {
    for (const v of [e.href, e.src]) {
      if (typeof v === 'string' && v) links.push(v);
    }
  }
  return {
    title: document.title,
    mathjax: (window.MathJax && MathJax.version) || null,
    maths: maths.length,
    untypeset: maths.filter(m => !m.querySelector('mjx-container')).length,
    mjx: document.querySelectorAll('mjx-container').length,
    merror: document.querySelectorAll('mjx-merror, merror, [data-mjx-error]').length,
    tables: tables.length,
    numericTables: tables.filter(t => /\d/.test(t.innerText)).length,
    // tables wider than the text column (a column would scroll off)
    wideTables: tables.filter(t => t.scrollWidth > t.parentElement.clientWidth + 1
                              && t.parentElement.clientWidth > 0)
                      .map(t => `${t.scrollWidth} px in ${t.parentElement.clientWidth} px: `
                                + t.innerText.slice(0, 60).replace(/\s+/g, ' ')),
    images: images.length,
    brokenImages: images.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.src),
    figures: images.map(i => ({src: i.src, natural: i.naturalWidth,
                               shown: i.getBoundingClientRect().width})),
    bodyPx: para ? parseFloat(getComputedStyle(para).fontSize) : null,
    links: [...new Set(links)],
  };
})()
"""


WINDOW = (1280, 900)
"""Size (CSS px) of the browser window the pages are opened in."""


class DevTools:
    """A headless Chromium driven over the DevTools protocol on a pipe
    (``--remote-debugging-pipe``: JSON messages ended by NUL, commands on
    the browser's fd 3, answers and events on its fd 4)."""

    def __init__(self, exe: str, profile: Path, log: Path) -> None:
        cmd_r, self._cmd_w = os.pipe()
        self._evt_r, evt_w = os.pipe()
        # bash places the pipe ends at fds 3 and 4 (thread-safe, unlike a
        # preexec_fn; dash takes no file descriptor above 9)
        script = f'exec "$0" "$@" 3<&{cmd_r} 4>&{evt_w} {cmd_r}<&- {evt_w}>&-'
        self._log = open(log, "wb")
        self.proc = subprocess.Popen(
            [shutil.which("bash") or "/bin/bash", "-c", script, exe, *CHROMIUM_FLAGS,
             f"--user-data-dir={profile}", "about:blank"],
            pass_fds=(cmd_r, evt_w), stdin=subprocess.DEVNULL,
            stdout=self._log, stderr=subprocess.STDOUT)
        os.close(cmd_r)
        os.close(evt_w)
        self._buf = b""
        self._next = 0
        self.events: list[dict[str, Any]] = []

    def _receive(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no answer from Chromium")
            ready, _, _ = select.select([self._evt_r], [], [], left)
            if ready:
                chunk = os.read(self._evt_r, 1 << 16)
                if not chunk:
                    raise ConnectionError("Chromium closed its DevTools pipe")
                self._buf += chunk
        raw, self._buf = self._buf.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method: str, params: dict[str, Any] | None = None,
             session: str | None = None, timeout: float = 30) -> dict[str, Any]:
        """Send a command and wait for its result (events are kept)."""
        self._next += 1
        msg: dict[str, Any] = {"id": self._next, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._cmd_w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            answer = self._receive(deadline)
            if answer.get("id") == self._next:
                if "error" in answer:
                    raise RuntimeError(f"{method}: {answer['error'].get('message')}")
                return answer.get("result", {})
            self.events.append(answer)

    def wait_event(self, method: str, session: str, timeout: float = 30) -> None:
        """Wait until the event ``method`` of ``session`` arrived."""
        deadline = time.monotonic() + timeout
        while not any(e.get("method") == method and e.get("sessionId") == session
                      for e in self.events):
            self.events.append(self._receive(deadline))

    def close(self) -> None:
        """Close the browser (politely, then by force)."""
        try:
            self.call("Browser.close", timeout=5)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._cmd_w)
        os.close(self._evt_r)
        self._log.close()

    def open_page(self, url: str, timeout: float = 60) -> tuple[dict[str, Any], list[str]]:
        """Load ``url`` in a new tab; return the probe's findings and the
        JavaScript errors (exceptions, console errors, failed loads)."""
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.call("Target.attachToTarget",
                            {"targetId": target, "flatten": True})["sessionId"]
        try:
            for domain in ("Page", "Runtime", "Log"):
                self.call(f"{domain}.enable", session=session)
            # a reader's desktop window: the figures' text sizes are checked at it
            self.call("Emulation.setDeviceMetricsOverride",
                      {"width": WINDOW[0], "height": WINDOW[1], "deviceScaleFactor": 1,
                       "mobile": False}, session=session)
            nav = self.call("Page.navigate", {"url": url}, session=session)
            if nav.get("errorText"):
                return {}, [f"navigation failed: {nav['errorText']}"]
            self.wait_event("Page.loadEventFired", session, timeout)
            probe = self.call("Runtime.evaluate",
                              {"expression": PAGE_PROBE, "awaitPromise": True,
                               "returnByValue": True},
                              session=session, timeout=timeout)
            if "exceptionDetails" in probe:
                return {}, [f"probe failed: {probe['exceptionDetails'].get('text')}"]
            return probe["result"]["value"], self._errors(session)
        finally:
            self.call("Target.closeTarget", {"targetId": target})

    def _errors(self, session: str) -> list[str]:
        errors = []
        for event in self.events:
            if event.get("sessionId") != session:
                continue
            method, params = event.get("method"), event.get("params", {})
            if method == "Runtime.exceptionThrown":
                details = params.get("exceptionDetails", {})
                desc = details.get("exception", {}).get("description") or details.get("text")
                errors.append(f"exception: {desc}")
            elif method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
                args = " ".join(str(a.get("value", a.get("description", ""))) for a in params.get("args", []))
                errors.append(f"console.{params['type']}: {args}")
            elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
                entry = params["entry"]
                if entry.get("url", "").endswith("/favicon.ico"):
                    continue  # the browser asks for it by itself; the book has none
                errors.append(f"{entry.get('source')}: {entry.get('text')} {entry.get('url', '')}")
        return errors


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002
        pass


@pytest.fixture(scope="module")
def served_book(built_book: dict[str, Any]) -> Iterator[str]:
    """The built HTML served on 127.0.0.1; yields its base URL."""
    handler = functools.partial(_QuietHandler, directory=str(built_book["html"]))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine "
                    "(apt-get install chromium) to open the book in a browser")
def test_pages_in_headless_browser(built_book: dict[str, Any], served_book: str,
                                   tmp_path: Path) -> None:
    """Every page loads without JavaScript errors, shows its tables and
    images, and MathJax typesets all its maths without an error; every link
    and resource (``href``, ``src``) of every page resolves on the served book
    (no 404, anchors included: the CSV downloads, the images, the pages);
    every figure's smallest text is shown at 80 % of the body text or more;
    and no table is wider than the text column, at a 1280 px wide window."""
    browser = DevTools(CHROMIUM, tmp_path / "profile", tmp_path / "chromium.log")
    problems: list[str] = []
    links: dict[str, str] = {}      # every link and resource, the first page it is on
    external: set[str] = set()
    try:
        for entry in built_book["entries"]:
            found, errors = browser.open_page(f"{served_book}/{entry}.html")
            problems += [f"{entry}: {e}" for e in errors]
            if not found:
                continue
            if found["maths"]:
                if not found["mathjax"]:
                    problems.append(f"{entry}: MathJax did not load")
                if found["untypeset"]:
                    problems.append(f"{entry}: {found['untypeset']} of {found['maths']} "
                                    "maths not typeset")
            if found["merror"]:
                problems.append(f"{entry}: {found['merror']} MathJax errors")
            if found["brokenImages"]:
                problems.append(f"{entry}: images not loaded: {found['brokenImages']}")
            if page_file(built_book["root"], entry).suffix == ".ipynb":
                if not found["numericTables"]:
                    problems.append(f"{entry}: no table with numbers shown")
                if not found["images"]:
                    problems.append(f"{entry}: no image shown")
            problems += [f"{entry}: table wider than the page, {t}" for t in found["wideTables"]]
            problems += [f"{entry}: {p}" for p in _figure_text_problems(found)]
            for link in found["links"]:
                links.setdefault(link, entry)
    finally:
        browser.close()
    problems += _dead_links(links, served_book, external)
    if external:
        print(f"{len(external)} external link(s) not followed: " + ", ".join(sorted(external)))
    assert not problems, "\n".join(problems)


def _figure_text_problems(found: dict[str, Any]) -> list[str]:
    """The figures of a page (PNGs of the notebooks, in ``_images/``) whose
    smallest text (:data:`spmsm.report.figures.MIN_FONT_PT` at
    :data:`~spmsm.report.figures.FIGURE_DPI`) is shown smaller than 80 % of
    the page's body text, or that are shown larger than they were drawn."""
    from spmsm.report import figures

    problems = []
    body = found.get("bodyPx") or 16.0
    for fig in found.get("figures", []):
        if "/_images/" not in fig["src"] or not fig["natural"]:
            continue
        scale = fig["shown"] / fig["natural"]
        text_px = figures.MIN_FONT_PT * figures.FIGURE_DPI / 72.0 * scale
        name = fig["src"].rsplit("/", 1)[-1][:16]
        if text_px < 0.8 * body:
            problems.append(f"figure {name}: smallest text {text_px:.1f} px on the page, "
                            f"below 80 % of the {body:g} px body text (shown at "
                            f"{fig['shown']:.0f} of {fig['natural']} px)")
        if scale > 1.0001:
            problems.append(f"figure {name}: shown at {fig['shown']:.0f} px, wider than its "
                            f"{fig['natural']} px (blurred)")
    return problems


def _dead_links(links: dict[str, str], base: str, external: set[str]) -> list[str]:
    """Fetch every link of the book's pages from the served book; return one
    line per link that does not resolve (HTTP error, or an ``#anchor`` that
    the target page does not have).  Links off the book are put into
    ``external``, not followed."""
    import urllib.error
    import urllib.parse
    import urllib.request

    problems: list[str] = []
    pages: dict[str, str | None] = {}
    for link, entry in sorted(links.items()):
        scheme = urllib.parse.urlsplit(link).scheme
        if scheme in ("data", "javascript", "mailto", "about", "blob"):
            continue
        if not link.startswith(base + "/"):
            external.add(link)
            continue
        url, _, anchor = link.partition("#")
        if url not in pages:
            try:
                with urllib.request.urlopen(url, timeout=30) as answer:
                    body = answer.read()
                    kind = answer.headers.get_content_type()
                pages[url] = body.decode("utf-8", "replace") if kind == "text/html" else ""
            except urllib.error.HTTPError as exc:
                pages[url] = None
                problems.append(f"{entry}: dead link {link[len(base):]} (HTTP {exc.code})")
            except urllib.error.URLError as exc:
                pages[url] = None
                problems.append(f"{entry}: link {link[len(base):]} not fetched ({exc.reason})")
        text = pages[url]
        if anchor and text and not re.search(
                r'\bid=["\']' + re.escape(urllib.parse.unquote(anchor)) + r'["\']', text):
            problems.append(f"{entry}: link {link[len(base):]}: no #{anchor} on that page")
    return problems
