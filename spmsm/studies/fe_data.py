"""Finite-element results of the paper's motor shipped as package data, with
their provenance.

The FE studies of the book (flux maps, the ripple map and its doubled grid,
the skew check, the cogging sweep, the calibration sweeps) take minutes on
two cores and depend only on the FE inputs and the FE code.  Each result
the book and the tests need for the paper's motor is a file of
:data:`SHIPPED_DIR` (:mod:`spmsm.studies.codec`: a JSON header and arrays,
no pickle) that holds

* the study and its arguments (to recompute it: :func:`refresh`);
* ``inputs_hash``, the hash of what the FE reads of those arguments (the
  same view as the results cache's key, :func:`spmsm.studies.cache._fe_view`);
* ``code_hash``, the hash of the FE code's import closure
  (:func:`spmsm.base.caching.closure_source_hash`);
* the library versions and the time it took (provenance, not key).

A cached FE study (:func:`spmsm.studies.cache.cached`) returns the shipped
result when a file's ``inputs_hash`` and ``code_hash`` are those of the
call, and computes otherwise: a user's own motor computes its own, and so
does the paper's motor after an edit of the FE code -- then with a one-line
note that the shipped file is stale.  ``python -m spmsm fe-data`` lists
the files and their state; ``--refresh`` recomputes the stale ones
(:mod:`spmsm.studies.fe_data_refresh`).
``SPMSM_FE_EXPORT=DIR`` writes every FE result a run computes or loads
into ``DIR`` as such a file (how a new one is added: run the book with it).

A corrupt, truncated or wrong-shaped file is never used: it is a
:class:`ShippedDataError` (a one-line :class:`ParameterError` naming the
file; exit status 2 on the command line).
"""

from __future__ import annotations

import functools
import importlib.metadata
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from joblib import hash as joblib_hash

from spmsm.model.parameters import ParameterError
from spmsm.studies import codec

SHIPPED_DIR = Path(__file__).resolve().parent / "shipped"
"""The folder of the shipped FE results (package data)."""

EXPORT_ENV = "SPMSM_FE_EXPORT"
"""Environment variable: a folder that every FE result of a run is written into."""

SUFFIX = ".npz"


class ShippedDataError(ParameterError):
    """A shipped data file that cannot be used as it is (one line, names the file)."""


@dataclass(frozen=True)
class Key:
    """What a shipped result answers: the study (``module.name``), the hash
    of its FE inputs and the hash of the FE code."""

    study: str
    inputs_hash: str
    code_hash: str

    @property
    def file_name(self) -> str:
        """The file's name: the study and its inputs (not the code: a
        refresh overwrites the file in place)."""
        return f"{self.study.rsplit('.', 1)[-1]}-{self.inputs_hash[:16]}{SUFFIX}"


def key_of(study: str, keyed_view: Any, code_hash: str) -> Key:
    """The :class:`Key` of a call: ``keyed_view`` is the call's arguments as
    the results cache keys them (canonical, FE view)."""
    return Key(study, joblib_hash(keyed_view), code_hash)


@dataclass(frozen=True)
class Entry:
    """One shipped file: its path, the key it was computed under, and its header."""

    path: Path
    key: Key
    header: dict


def _entries(folder: Path) -> list[Entry]:
    out = []
    for path in sorted(folder.glob(f"*{SUFFIX}")):
        try:
            meta = codec.read_header(path)
            key = Key(meta["study"], meta["inputs_hash"], meta["code_hash"])
        except (codec.CodecError, KeyError, TypeError) as exc:
            raise ShippedDataError(one_line_error(exc, path)) from None
        out.append(Entry(path, key, meta))
    return out


def one_line_error(exc: Exception, path: Path) -> str:
    """The first line of ``exc``'s message, with ``path`` in it."""
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return text if str(path) in text else f"{path}: {text}"


@functools.lru_cache(maxsize=None)
def _index(folder: str) -> tuple[Entry, ...]:
    return tuple(_entries(Path(folder)))


def entries(folder: Path | None = None) -> tuple[Entry, ...]:
    """Every shipped file's :class:`Entry` (headers read once per process)."""
    return _index(str(SHIPPED_DIR if folder is None else folder))


_NOTED: set[str] = set()


def lookup(key: Key, folder: Path | None = None) -> tuple[bool, Any]:
    """``(True, result)`` when a shipped file answers ``key``, else
    ``(False, None)``; a file for the same study and inputs but other FE code
    is stale: a one-line note on stderr (once per file and process), then
    ``(False, None)``.  A file that answers but cannot be read is a
    :class:`ShippedDataError`."""
    for entry in entries(folder):
        if entry.key == key:
            return True, load(entry.path)
        if (entry.key.study, entry.key.inputs_hash) == (key.study, key.inputs_hash):
            if str(entry.path) not in _NOTED:
                _NOTED.add(str(entry.path))
                print(f"note: shipped FE result {entry.path.name} is stale (the FE code "
                      f"changed); computing it ('python -m spmsm fe-data --refresh' "
                      f"updates the file)", file=sys.stderr)
            return False, None
    return False, None


def load(path: Path) -> Any:
    """The result stored in ``path`` (every array checked)."""
    try:
        _, parts = codec.read(path)
        return parts["result"]
    except (codec.CodecError, KeyError) as exc:
        raise ShippedDataError(one_line_error(exc, path)) from None


def _environment() -> dict[str, str]:
    out = {"python": sys.version.split()[0]}
    for name in ("numpy", "scipy", "scikit-fem", "gmsh"):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "-"
    return out


def write(folder: Path, key: Key, arguments: dict, result: Any, seconds: float | None,
          inputs: Any) -> Path:
    """Write one shipped file (atomically) into ``folder``: the study's
    ``arguments`` (to recompute it), ``inputs`` (what the FE reads of them,
    for the reader), the ``result``, and the key and provenance in the header."""
    header = {"study": key.study, "inputs_hash": key.inputs_hash, "code_hash": key.code_hash,
              "environment": _environment(), "computed_s": seconds,
              "written": time.strftime("%Y-%m-%d", time.gmtime())}
    path = codec.write(folder / key.file_name, header,
                       {"arguments": arguments, "inputs": inputs, "result": result})
    _index.cache_clear()
    return path


def export_folder() -> Path | None:
    """The folder of ``$SPMSM_FE_EXPORT``, or None."""
    where = os.environ.get(EXPORT_ENV)
    return Path(where) if where else None


def export(key: Key, arguments: dict, result: Any, inputs: Any) -> None:
    """Write ``result`` into :func:`export_folder` unless it is there already."""
    folder = export_folder()
    if folder is not None and not (folder / key.file_name).is_file():
        write(folder, key, arguments, result, None, inputs)
