"""The Pareto front of the optimiser's evaluations: the gain sets no other
beats in every one of the load drop, the overshoot and the peak q-axis
current at once (chapter 07b)."""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

PARETO_COLUMNS = ("load_drop_rpm", "overshoot_pct", "iq_peak_A")


def pareto_front(df: pd.DataFrame, columns: Sequence[str] = PARETO_COLUMNS) -> pd.DataFrame:
    """The non-dominated rows of ``df`` when every one of ``columns`` is to be
    minimised (rows with a missing value in them are left out).

    Row j dominates row i if it is no worse in every column and better in at
    least one; rows with equal values do not dominate each other, so all of
    them stay.  Returns the front's rows (original index), sorted by the
    first column.
    """
    cols = list(columns)
    sub = df.dropna(subset=cols)
    v = sub[cols].to_numpy(dtype=float)
    n = len(v)
    dominated = np.zeros(n, dtype=bool)
    step = 512
    for i0 in range(0, n, step):
        blk = v[i0:i0 + step]                                   # (m, c)
        le = (v[None, :, :] <= blk[:, None, :]).all(axis=2)     # (m, n): j no worse than i
        lt = (v[None, :, :] < blk[:, None, :]).any(axis=2)      # j better somewhere
        dominated[i0:i0 + step] = (le & lt).any(axis=1)
    return sub[~dominated].sort_values(cols[0])


def dominates(p: np.ndarray, q: np.ndarray) -> bool:
    """Whether point p dominates point q (all no worse, one better; minimised)."""
    return bool(np.all(p <= q) and np.any(p < q))
