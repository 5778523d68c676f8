"""Shared fixtures-by-function for the core tests (kept out of conftest.py,
which the book's tests own)."""

from __future__ import annotations

import functools

from spmsm.studies import tables as studies
from spmsm.model.parameters import PAPER


@functools.lru_cache(maxsize=None)
def table5():
    return studies.table5(PAPER)


@functools.lru_cache(maxsize=None)
def table6():
    return studies.table6(PAPER)


@functools.lru_cache(maxsize=None)
def paper_sweep():
    return studies.sweep(PAPER)
