"""The one way spmsm compiles: numba's ``njit`` with a cache keyed on content.

numba's own cache keys a compiled function on its own source file only.  The
kernel (:mod:`spmsm.sim.kernel`) inlines functions of the plant, the PI, the
inverter, the metrics and the oscillation test, and freezes constants of
other modules; with numba's key, an edit of ``plant.py`` would leave the old
machine code running until ``kernel.py`` changed.  Here every compiled
function of the package is cached under one folder named after the hash of
every module compiled code can reach
(:func:`spmsm.base.caching.compiled_source_hash`): an edit of any of them
is a new folder, hence a fresh compile, and an unchanged copy of the package
(the installed wheel, a test's temporary copy) finds the machine code
compiled for the checkout.

Every compiled function of the package is declared with :func:`compiled`
(never ``numba.njit`` directly: a test checks it), so that the cache locator
below is in place before the first one is defined.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable

import numba
from numba.core import caching as _numba_caching

from spmsm.base.caching import PACKAGE_DIR, cache_root, compiled_source_hash


def kernel_cache_dir() -> Path:
    """The folder of this package version's compiled code:
    ``<cache_root>/numba/<first 16 hex digits of the compiled-source hash>``,
    or ``$NUMBA_CACHE_DIR/<the same>`` when that is set (the tests point it
    at the user's ``<cache_root>/numba`` while their results cache is a
    temporary folder: machine code is keyed on content and may be shared)."""
    base = os.environ.get("NUMBA_CACHE_DIR")
    root = Path(base) if base else cache_root() / "numba"
    return root / compiled_source_hash()[:16]


class ContentKeyedLocator(_numba_caching._CacheLocator):
    """numba cache locator for the functions of this package: one folder per
    content hash (:func:`kernel_cache_dir`), the hash as the source stamp,
    and the module's path inside the package (with the line number) as the
    disambiguator, since two modules may share a file name."""

    def __init__(self, py_func: Callable, py_file: str) -> None:
        self._path = kernel_cache_dir()
        rel = Path(py_file).resolve().relative_to(PACKAGE_DIR)
        self._disambiguator = (f"{'_'.join(rel.with_suffix('').parts)}-"
                               f"{py_func.__code__.co_firstlineno}")

    def get_cache_path(self) -> str:
        return str(self._path)

    def get_source_stamp(self) -> str:
        return compiled_source_hash()

    def get_disambiguator(self) -> str:
        return self._disambiguator

    @classmethod
    def from_function(cls, py_func: Callable, py_file: str) -> "ContentKeyedLocator | None":
        try:
            Path(py_file).resolve().relative_to(PACKAGE_DIR)
        except ValueError:
            return None                       # not a module of this package
        self = cls(py_func, py_file)
        try:
            self.ensure_cache_path()
        except OSError:
            return None                       # not writable: numba's own locators decide
        return self


def _install_locator() -> None:
    """Put :class:`ContentKeyedLocator` first among numba's locators."""
    classes = _numba_caching.CacheImpl._locator_classes
    if ContentKeyedLocator not in classes:
        classes.insert(0, ContentKeyedLocator)


_install_locator()


def compiled(fn: Callable | None = None, *, inline: bool = False, parallel: bool = False
             ) -> Any:
    """Compile ``fn`` with numba in nopython mode, cached (module text).

    ``inline=True``: numba inlines the function into its compiled callers
    (``inline="always"``), so that splitting the kernel into small pieces
    costs nothing at run time; it stays callable from Python.
    ``parallel=True``: ``prange`` loops run on every core.
    Use as ``@compiled`` or ``@compiled(inline=True)``.
    """
    options: dict[str, Any] = {"cache": True}
    if inline:
        options["inline"] = "always"
    if parallel:
        options["parallel"] = True
    decorate = numba.njit(**options)
    return decorate if fn is None else decorate(fn)
