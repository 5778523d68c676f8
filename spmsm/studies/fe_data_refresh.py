"""The shipped FE results (:mod:`spmsm.studies.fe_data`) against the code:
which are current and which stale, and their refresh
(``python -m spmsm fe-data [--refresh]``).

A file is *current* when the key the code gives its stored arguments now
(:func:`spmsm.studies.cache.shipped_key`: the study, the hash of its FE
inputs, the hash of the FE code) is the key it was computed under; else it
is *stale*, because the FE code changed or because what its arguments mean
to the FE did (a new FE parameter, another default).
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from spmsm.studies import cache, codec
from spmsm.studies.fe_data import (SHIPPED_DIR, Entry, Key, ShippedDataError, entries,
                                   one_line_error, write)

CURRENT, STALE = "current", "stale"


@dataclass(frozen=True)
class State:
    """A shipped file against the code: ``state`` is :data:`CURRENT` or
    :data:`STALE` (``why`` says which part of the key moved)."""

    path: Path
    study: str
    state: str
    why: str = ""


def _study_function(study: str) -> Callable:
    module, _, name = study.rpartition(".")
    if not module.startswith("spmsm.fe."):
        raise ShippedDataError(f"study {study} is not an FE study")
    return getattr(importlib.import_module(module), name)


def arguments_of(entry: Entry) -> dict:
    """The arguments a shipped result was computed with (read and checked)."""
    try:
        _, parts = codec.read(entry.path)
    except codec.CodecError as exc:
        raise ShippedDataError(one_line_error(exc, entry.path)) from None
    return parts["arguments"]


def current_key(study: str, arguments: dict) -> Key:
    """The key the code gives a call of ``study`` with ``arguments`` now."""
    func = _study_function(study)
    return cache.shipped_key(func, cache.key_arguments(func, (), arguments)[0])


def states(folder: Path | None = None) -> list[State]:
    """Each shipped file's :class:`State` (every file read and checked)."""
    out = []
    for entry in entries(folder):
        arguments = arguments_of(entry)
        now = current_key(entry.key.study, arguments)
        if now == entry.key:
            out.append(State(entry.path, entry.key.study, CURRENT))
        else:
            why = "FE code changed" if now.inputs_hash == entry.key.inputs_hash else \
                "FE inputs changed"
            out.append(State(entry.path, entry.key.study, STALE, why))
    return out


def refresh(folder: Path | None = None, every: bool = False,
            progress: Callable[[str], None] | None = None) -> list[State]:
    """Recompute the stale files of ``folder`` (``every``: all of them) and
    write them in place; return the states found before."""
    folder = SHIPPED_DIR if folder is None else folder
    found = states(folder)
    for st in found:
        if st.state == CURRENT and not every:
            continue
        entry = next(e for e in entries(folder) if e.path == st.path)
        arguments = arguments_of(entry)
        func = _study_function(st.study)
        keyed, _ = cache.key_arguments(func, (), arguments)
        key = cache.shipped_key(func, keyed)
        if progress:
            progress(f"computing {st.path.name} ({st.study})")
        t0 = time.perf_counter()
        result = func(**arguments)
        seconds = time.perf_counter() - t0
        if key.file_name != st.path.name:
            st.path.unlink()
        write(folder, key, arguments, result, seconds, cache.fe_inputs_view(func, keyed))
    return found
