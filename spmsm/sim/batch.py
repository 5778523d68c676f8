"""Many scenarios at once: a list of gain sets, each with its plant
perturbation, under one set of parameters (the same kernel as a single run,
so a scenario gives the same numbers in either)."""

from __future__ import annotations

from typing import Iterable, Sequence

import pandas as pd

from spmsm.control.tuning import Gains
from spmsm.model.flux_map import FluxMap
from spmsm.model.parameters import Parameters
from spmsm.sim.run import Perturbation, run_rows, scenario_rows
from spmsm.sim.scaleout import run_rows_chunked


def simulate_batch(params: Parameters, gains: Sequence[Gains],
                   perturbs: Sequence[Perturbation | None] | None = None,
                   flux_map: FluxMap | None = None, **scale) -> pd.DataFrame:
    """Simulate ``len(gains)`` scenarios; ``perturbs`` (same length) or none;
    ``flux_map`` the plant of ``plant=fe`` when not read from ``fe_maps``
    (:func:`spmsm.sim.plant_map.resolve_flux_map`).

    Returns one row of metrics per scenario, in order.  ``scale``: the
    options of :func:`spmsm.sim.scaleout.run_rows_chunked` (``workers``,
    ``scheduler``, ``progress``, ``chunk_size``); they never change a result.
    """
    rows = scenario_rows(params, gains, perturbs)
    if not scale:
        return run_rows(params, rows, flux_map=flux_map)[0]
    return run_rows_chunked(params, rows, flux_map=flux_map, **scale)


def product(gains: Iterable[Gains], perturbs: Iterable[Perturbation | None]
            ) -> tuple[list[Gains], list[Perturbation | None]]:
    """Every gain set under every perturbation, as two aligned lists."""
    gains, perturbs = list(gains), list(perturbs)
    return ([g for g in gains for _ in perturbs], [p for _ in gains for p in perturbs])
