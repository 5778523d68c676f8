"""Where spmsm keeps what it computes once, and the content hashes that key it.

Two caches live under one folder, :func:`cache_root`:

* ``numba/<hash>/`` -- the compiled simulation kernel (:mod:`spmsm.base.jit`),
  keyed on the content of every module compiled code can reach
  (:func:`compiled_source_hash`);
* ``results/`` -- study results of the book (:mod:`spmsm.studies.cache`),
  keyed on their arguments and on the content of the whole package
  (:func:`package_source_hash`).

Both keys are hashes of file *contents*, never of times or paths: a copy of
the package with the same text (a wheel, a temporary copy in a test) finds
the same entries, and an edit of any file a result depends on misses them.

The folder is ``$SPMSM_CACHE_DIR`` when that is set, else
``$XDG_CACHE_HOME/spmsm``, else ``~/.cache/spmsm``.  Deleting it is always
safe: everything in it is made again on use.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import io
import os
import re
import tokenize
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent.parent
"""The folder of the ``spmsm`` package whose files are hashed."""

COMPILER_MODULE = "spmsm.base.jit"
"""The module every compiled module imports; the modules that import it are
the roots of :func:`compiled_modules`."""


def cache_root() -> Path:
    """The folder of spmsm's caches (see the module text); not created here."""
    explicit = os.environ.get("SPMSM_CACHE_DIR")
    if explicit:
        return Path(explicit).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "spmsm"


def module_name(path: Path, package_dir: Path = PACKAGE_DIR) -> str:
    """``spmsm.sim.kernel`` for ``<package_dir>/sim/kernel.py``."""
    rel = path.relative_to(package_dir.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def _modules(package_dir: Path) -> dict[str, Path]:
    """Every module of the package: name -> file."""
    return {module_name(p, package_dir): p for p in sorted(package_dir.rglob("*.py"))
            if "__pycache__" not in p.parts}


def _longest_module(name: str, known: dict[str, Path]) -> str | None:
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        prefix = ".".join(parts[:i])
        if prefix in known:
            return prefix
    return None


def _imports(path: Path, known: dict[str, Path]) -> set[str]:
    """The package's modules whose names ``path`` imports: ``import a.b`` and
    ``from a import b`` where ``a.b`` is a module give ``a.b``; ``from a.b
    import c`` where ``c`` is a name gives ``a.b``.  (A package's
    ``__init__`` that an import merely passes through is not counted: what it
    defines is not used by name.)"""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: set[str] = set()
    for node in ast.walk(tree):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            targets = [f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in known
                       else node.module for a in node.names]
        for target in targets:
            module = _longest_module(target, known)
            if module is not None:
                found.add(module)
    return found


def compiled_modules(package_dir: Path = PACKAGE_DIR) -> list[Path]:
    """The files numba may compile into the kernel: every module that
    imports :data:`COMPILER_MODULE`, and everything those import, to the
    end (a compiled function inlines functions and freezes constants of any
    module it reaches).  Sorted by name."""
    known = _modules(package_dir)
    graph: dict[str, set[str]] = {}

    def imports(name: str) -> set[str]:
        if name not in graph:
            graph[name] = _imports(known[name], known)
        return graph[name]

    # parse only the files that name the compiler module, and what they reach
    roots = [name for name, path in known.items()
             if COMPILER_MODULE in path.read_text(encoding="utf-8")
             and COMPILER_MODULE in imports(name)]
    seen: set[str] = set()
    todo = list(roots)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        todo.extend(imports(name) - seen)
    return [known[n] for n in sorted(seen)]


def source_hash(files: list[Path], base: Path) -> str:
    """SHA-256 (hex) of the relative names and contents of ``files``."""
    digest = hashlib.sha256()
    for path in sorted(files):
        digest.update(str(path.relative_to(base)).encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


_SKIPPED = frozenset({tokenize.COMMENT, tokenize.NL, tokenize.ENCODING})
_STATEMENT_START = frozenset({tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT,
                              tokenize.ENCODING})
_F_STRING = re.compile(r"[rRbBuU]*[fF]")


def _prose_spans(text: str) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """The (start, end) positions (row from 1, column) of the comments and
    docstrings of ``text``: every string literal that is a statement of its
    own, f-strings excepted (Python 3.12 tokenizes those differently)."""
    toks = list(tokenize.generate_tokens(io.StringIO(text).readline))
    spans = []
    previous = tokenize.ENCODING
    for i, tok in enumerate(toks):
        if tok.type == tokenize.COMMENT:
            spans.append((tok.start, tok.end))
        if tok.type in _SKIPPED:
            continue
        following = next((t.type for t in toks[i + 1:] if t.type not in _SKIPPED),
                         tokenize.ENDMARKER)
        if (tok.type == tokenize.STRING and not _F_STRING.match(tok.string)
                and previous in _STATEMENT_START
                and following in (tokenize.NEWLINE, tokenize.ENDMARKER)):
            spans.append((tok.start, tok.end))
        previous = tok.type
    return spans


def code_text(path: Path) -> bytes:
    """The Python file ``path`` without its comments, docstrings, blank lines
    and trailing spaces: what the interpreter runs, so that an edit of the
    prose leaves it and an edit of the code changes it."""
    text = path.read_text(encoding="utf-8")
    lines = [list(line) for line in text.splitlines()]
    for (r0, c0), (r1, c1) in _prose_spans(text):
        for r in range(r0, r1 + 1):
            row = lines[r - 1]
            lo = c0 if r == r0 else 0
            hi = c1 if r == r1 else len(row)
            row[lo:hi] = " " * (hi - lo)
    kept = ("".join(row).rstrip() for row in lines)
    return "\n".join(line for line in kept if line.strip()).encode()


def code_hash(files: list[Path], base: Path) -> str:
    """SHA-256 (hex) of the relative names of ``files`` and of their code:
    :func:`code_text` of a Python file, the bytes of any other (data)."""
    digest = hashlib.sha256()
    for path in sorted(files):
        digest.update(str(path.relative_to(base)).encode())
        digest.update(b"\0")
        digest.update(code_text(path) if path.suffix == ".py" else path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


@functools.lru_cache(maxsize=None)
def compiled_source_hash(package_dir: Path = PACKAGE_DIR) -> str:
    """The key of the compiled kernel: :func:`source_hash` of
    :func:`compiled_modules`.  Computed once per process (the compiled code
    of a process cannot change after it was loaded either)."""
    return source_hash(compiled_modules(package_dir), package_dir.parent)


def import_closure(module: str, package_dir: Path = PACKAGE_DIR,
                   opaque: tuple[str, ...] = ()) -> list[Path]:
    """The files of ``module`` (a dotted name of the package) and of every
    module of the package it imports, to the end, plus the data files of
    their folders' ``data/`` subfolders (such as the steel's B-H table).
    Sorted.

    ``opaque``: modules neither included nor followed -- modules whose
    objects the caller's results see only as values that are in their key
    anyway (the parameter dataclasses of :mod:`spmsm.model.parameters`,
    whose field values key a study; a new parameter name elsewhere in that
    file then does not change the hash of the finite-element code)."""
    known = _modules(package_dir)
    if module not in known:
        raise KeyError(f"no module {module} in {package_dir}")
    if module in opaque:
        raise ValueError(f"{module} is its own closure: it cannot be opaque")
    seen: set[str] = set(opaque)
    todo = [module]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        todo.extend(_imports(known[name], known) - seen)
    seen -= set(opaque)
    files = {known[n] for n in seen}
    for folder in {p.parent / "data" for p in files}:
        if folder.is_dir():
            files |= {p for p in folder.rglob("*") if p.is_file()
                      and "__pycache__" not in p.parts}
    return sorted(files)


@functools.lru_cache(maxsize=None)
def closure_source_hash(module: str, package_dir: Path = PACKAGE_DIR,
                        opaque: tuple[str, ...] = ()) -> str:
    """:func:`code_hash` of :func:`import_closure` of ``module`` (``opaque``
    as that takes it): the key of a result that only that code can change
    (the finite-element studies, whose cost makes recomputing them after an
    unrelated edit expensive, or after an edit of their comments and
    docstrings, which the hash leaves out)."""
    return code_hash(import_closure(module, package_dir, opaque), package_dir.parent)


@functools.lru_cache(maxsize=None)
def package_source_hash(package_dir: Path = PACKAGE_DIR) -> str:
    """The key of the study results: :func:`source_hash` of every file of the
    package (code and data, such as the steel's B-H table), so that a result
    computed by other code is never reused."""
    files = [p for p in package_dir.rglob("*")
             if p.is_file() and "__pycache__" not in p.parts and p.suffix not in (".pyc",)]
    return source_hash(files, package_dir.parent)
