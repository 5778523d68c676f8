"""The grid check of the low-speed ripple, on the map it runs on
(:func:`~spmsm.studies.fe_in_loop.ripple_flux_map`: the FE inputs' currents
and positions of their own, 7 x 9 x 60 for the paper's motor, since with
skew the ripple is the cogging's remainder, which 24 positions alias).
The map is compared with its half and its doubled grid (13 x 17 x 120,
every FE rotor step) as :mod:`spmsm.studies.fe_map_convergence` compares
the default map, with each run's own sensitivity to a 0.1 % change of speed
beside it: a size that moves by more than
:data:`~spmsm.studies.fe_map_convergence.CHANGE_LIMIT_PCT` under that
change is irregular, and no grid can show the bound on it.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from spmsm.fe.parameters import FEParams
from spmsm.model.flux_map import flux_map_from_table
from spmsm.model.parameters import Parameters
from spmsm.paper.compare import deviation_pct
from spmsm.studies import cache
from spmsm.studies import fe_in_loop as fl
from spmsm.studies import plant_maps
from spmsm.studies.fe_map_convergence import (CHANGE_LIMIT_PCT, RIPPLE_JUDGED, RIPPLE_METRICS,
                                              closed_loop_results, compare, ripple_case,
                                              ripple_rows)
from spmsm.studies.map_grids import doubled_grid, map_difference, shared_nodes, subsampled

DQ_RIPPLE_FLOOR_RPM = 1e-9
"""A dq-plant ripple below this (r/min) is rounding (the average inverter's):
its relative spread is left out (NaN)."""

CONDITIONING_REL = 1e-3
"""The relative change of the speed reference with which
:func:`ripple_grid_check` probes each ripple run's own sensitivity: a
result that moves by more than :data:`CHANGE_LIMIT_PCT` when the speed
moves by 0.1 % cannot show a grid change below that limit, whatever the
grid."""


def ripple_grid_check(params: Parameters, fe: FEParams | None = None,
                      skew_deg: float = fl.SKEW_ONE_SLOT_PITCH_DEG,
                      speeds_rpm: Sequence[float] = fl.LOW_SPEEDS_RPM,
                      inverters: Sequence[str] = ("average", "switching"),
                      workers: int | None = None) -> pd.DataFrame:
    """The grid check of the low-speed ripple, on the map it runs on
    (:func:`~spmsm.studies.fe_in_loop.ripple_flux_map`: ``fe``'s currents,
    :func:`~spmsm.studies.fe_in_loop.ripple_positions` positions; 7 x 9 x 60
    for the paper's motor): :func:`compare` of its half (:func:`subsampled`),
    itself and its :func:`doubled_grid` (13 x 17 x 120, every FE rotor step;
    through the results cache, 12.5 min of FE on 2 cores the first time)
    on the ripple runs, one row per (plant, case, metric: p-p and rms),
    plus the run's own sensitivity on the map itself:

    * ``conditioning_pct`` -- the largest |change| (%) of the ripple when
      the speed reference moves by +-:data:`CONDITIONING_REL`;
    * ``dq_conditioning_pct`` -- the same of the dq plant's ripple in the
      same runs (the dq plant has no map: its spread is the run's own);
    * ``regular`` -- ``conditioning_pct`` below :data:`CHANGE_LIMIT_PCT`;
    * ``below_limit`` -- for a regular run's :data:`RIPPLE_JUDGED` (rms),
      whether the change from this map to the doubled one is below
      :data:`CHANGE_LIMIT_PCT`; NA for the p-p and for an irregular run (no
      grid can show that bound on a number that moves by more when the
      speed moves by 0.1 %).

    ``attrs``: ``shapes``, ``map_difference`` (this map against the doubled
    one), ``shared_nodes``, ``doubled_fe_s``, ``doubled_solves``."""
    fe = FEParams() if fe is None else fe
    n_theta = fl.ripple_positions(fe, params.motor.p, skew_deg)
    own = fe.updated(map_n_theta=n_theta)
    base = fl.ripple_flux_map(params, fe, skew_deg)
    data = cache.flux_maps(plant_maps.map_inputs(params), doubled_grid(own), workers=workers)
    maps = {"half": subsampled(base), "default": base,
            "doubled": flux_map_from_table(data.table())}
    nominal = fl.low_speed_ripple(params, speeds_rpm=speeds_rpm, skews_deg=(0.0, skew_deg),
                                  inverters=inverters, flat=base)
    results = {k: closed_loop_results(params, v, skew_deg, speeds_rpm, inverters,
                                      parts=("ripple",))
               for k, v in maps.items() if k != "default"}
    results["default"] = pd.DataFrame(ripple_rows(nominal))       # the same runs, once
    out = compare({k: results[k] for k in maps})
    moved = [fl.low_speed_ripple(params, speeds_rpm=[n * (1 + e) for n in speeds_rpm],
                                 skews_deg=(0.0, skew_deg), inverters=inverters, flat=base)
             for e in (-CONDITIONING_REL, CONDITIONING_REL)]
    out = judge_ripple(out.join(ripple_conditioning(nominal, moved),
                                on=["plant", "case", "metric"]))
    out.attrs = {"shapes": {k: tuple(v.shape) for k, v in maps.items()},
                 "map_difference": {"default_to_doubled": map_difference(base, maps["doubled"])},
                 "shared_nodes": shared_nodes(base, maps["doubled"]),
                 "doubled_fe_s": float(data.timing["total_s"]),
                 "doubled_solves": int(data.solver["solves"])}
    return out


def ripple_conditioning(nominal: pd.DataFrame, moved: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """Each ripple run's own sensitivity: ``nominal`` a frame of
    :func:`~spmsm.studies.fe_in_loop.low_speed_ripple`, ``moved`` the same
    runs (same order) with the speed reference moved a little.  One row per
    (``plant``, ``case``, ``metric``) as :func:`closed_loop_results` names
    them (``metric`` of :data:`RIPPLE_METRICS`), with ``conditioning_pct``
    and ``dq_conditioning_pct``: the largest |change| (%) of the FE plant's
    and of the dq plant's ripple over ``moved`` (NaN where the dq ripple is
    below :data:`DQ_RIPPLE_FLOOR_RPM`)."""
    plant = np.where(nominal["skew_deg"].to_numpy() > 0, "fe_skewed", "fe")
    case = [ripple_case(n, i) for n, i in zip(nominal["n_rpm"], nominal["inverter"])]
    parts = []
    for metric in RIPPLE_METRICS:
        part = pd.DataFrame({"plant": plant, "case": case, "metric": metric})
        for col, name in ((metric, "conditioning_pct"), (f"dq_{metric}", "dq_conditioning_pct")):
            ref = nominal[col].to_numpy(float)
            spread = np.max([np.abs(deviation_pct(m[col].to_numpy(float), ref)) for m in moved],
                            axis=0)
            if col.startswith("dq_"):
                spread = np.where(ref < DQ_RIPPLE_FLOOR_RPM, np.nan, spread)
            part[name] = spread
        parts.append(part)
    return pd.concat(parts).set_index(["plant", "case", "metric"])


def judge_ripple(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` (a :func:`compare` frame of ripple runs with ``metric`` and
    ``conditioning_pct``) with ``regular`` (the size's own sensitivity below
    :data:`CHANGE_LIMIT_PCT`) and ``below_limit``: for a regular row of
    :data:`RIPPLE_JUDGED`, whether ``change_pct_default_to_doubled`` is
    below the limit; NA for the other metric and for an irregular run."""
    out = frame.copy()
    out["regular"] = out["conditioning_pct"] < CHANGE_LIMIT_PCT
    change = out["change_pct_default_to_doubled"].abs()
    judged = out["regular"] & (out["metric"] == RIPPLE_JUDGED)
    out["below_limit"] = pd.Series(np.where(judged, change < CHANGE_LIMIT_PCT, pd.NA),
                                   index=out.index, dtype="object")
    return out


__all__ = ["DQ_RIPPLE_FLOOR_RPM", "CONDITIONING_REL", "ripple_grid_check",
           "ripple_conditioning", "judge_ripple"]
