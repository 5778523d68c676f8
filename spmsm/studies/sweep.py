"""The local gain sweep of Section 3.2 and its best point by F (Eq. 14)."""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from spmsm.control import tuning
from spmsm.model.parameters import PAPER, Parameters
from spmsm.paper import inputs
from spmsm.sim import status
from spmsm.sim.batch import simulate_batch

# -- the local gain sweep ------------------------------------------------------
SWEEP_COLUMNS = ("speed_scale", "current_scale", "Kpi", "Kii", "Kpw", "Kiw",
                 "overshoot_pct", "load_drop_rpm", "recovery_time_s",
                 "iq_error_A", "F")

WIDE_SPEED_SCALES: tuple[float, ...] = tuple(float(a) for a in np.round(np.arange(0.6, 3.0001, 0.1), 2))
"""Speed-loop scales of the wider sweep (chapter 06, the key findings): 0.6-3.0 by 0.1."""
WIDE_CURRENT_SCALES: tuple[float, ...] = tuple(float(b) for b in np.round(np.arange(0.8, 4.4001, 0.2), 2))
"""Current-loop scales of the wider sweep: 0.8-4.4 by 0.2."""


def sweep(params: Parameters = PAPER,
          speed_scales: Sequence[float] = inputs.SWEEP_SPEED_SCALES,
          current_scales: Sequence[float] = inputs.SWEEP_CURRENT_SCALES,
          base: tuning.Gains | None = None, **scale) -> pd.DataFrame:
    """The local sweep of Section 3.2: the matched gains (or ``base``) with the
    speed-loop pair scaled by each ``speed_scales`` and the current-loop pair
    by each ``current_scales``; F of Eq. 14 for each point, ``stable`` and
    ``status``, then every other metric of the run (peak current, ITAE, ...).  ``scale``: workers/scheduler options (see
    :mod:`spmsm.sim.scaleout`), which never change a result."""
    base = tuning.matched(params) if base is None else base
    grid = [(a, b) for a in speed_scales for b in current_scales]
    gains = [base.scaled(a, b) for a, b in grid]
    df = simulate_batch(params, gains, **scale)
    out = pd.DataFrame(grid, columns=["speed_scale", "current_scale"])
    out = pd.concat([out, pd.DataFrame([g.as_dict() for g in gains]), df], axis=1)
    out["stable"] = df["status"] != status.UNSTABLE
    others = [c for c in df.columns if c not in SWEEP_COLUMNS and c != "status"]
    return out[[*SWEEP_COLUMNS, "stable", "status", *others]]


def sweep_best(df: pd.DataFrame) -> pd.Series:
    """The row of a :func:`sweep` with the least F among valid runs
    (status ``ok`` or ``limited``: every metric defined)."""
    ok = df[status.is_valid(df["status"])]
    if ok.empty:
        raise ValueError("no point of the sweep settled")
    return ok.loc[ok["F"].idxmin()]
