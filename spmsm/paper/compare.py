"""How a value is set beside a reference: the one deviation in % of the
project (reproduced against the paper's printed value, or a variant against
its baseline)."""

from __future__ import annotations

import numpy as np


def deviation_pct(value, reference):
    """``(value - reference) / |reference| * 100``, elementwise (floats, numpy
    arrays or pandas objects); NaN where ``reference`` is 0 or undefined."""
    ref = np.asarray(reference, dtype=float) if np.ndim(reference) else float(reference)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = (value - reference) / np.abs(np.where(ref == 0, np.nan, ref))
    if np.ndim(out) == 0:
        return float(out) * 100.0
    return out * 100.0
