"""Which plant inside the paper's box of perturbations gives the largest load
drop (Eq. 15) and which the longest recovery, and how much worse than the
paper's combined case they are (Section 5.2 calls the combined case "a
parameter combination rather than a strict worst case")."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import pandas as pd

from spmsm.studies import tables
from spmsm.studies.schemes import scheme
from spmsm.model.parameters import Parameters
from spmsm.sim import status
from spmsm.sim.run import replaced_by_map
from spmsm.studies.perturbation_box import PAPER_BOX, Box, metrics_dict, run_plants

OBJECTIVES = ("load_drop_rpm", "recovery_time_s")
"""What :func:`worst_case` maximises: load drop, r/min, and recovery time, s
(both of Eq. 15 / Section 4)."""


def badness(frame: pd.DataFrame, objective: str) -> np.ndarray:
    """The value to maximise for ``objective``, per row of a result frame.

    An unstable run is the worst of all (+inf) for either objective.  A run
    that does not settle after the load step has no recovery time: +inf for
    ``recovery_time_s``; its load drop, when defined, is used as it is.
    Any other undefined value is +inf as well (it can only come from a run
    that did not behave).
    """
    if objective not in OBJECTIVES:
        raise ValueError(f"unknown objective '{objective}' (known: {', '.join(OBJECTIVES)})")
    v = frame[objective].to_numpy(dtype=float).copy()
    v[~np.isfinite(v)] = np.inf
    v[(frame["status"] == status.UNSTABLE).to_numpy()] = np.inf
    return v


# -- worst case ------------------------------------------------------------------
@dataclass
class WorstCase:
    """The worst plant found in a box for one scheme and one objective.

    ``factors``: the perturbation factors there; ``metrics``: status and
    :data:`METRIC_COLUMNS` there (NaN where undefined); ``value``: the
    objective there (r/min or s; inf when unstable or not settled);
    ``grid_factors`` / ``grid_value``: the worst point of the coarse grid;
    ``combined``: factors and metrics of the paper's combined case;
    ``nominal``: metrics of the unperturbed plant; ``evaluations``: scenarios
    simulated for this objective (the grid is shared between objectives);
    ``grid_unstable`` / ``grid_not_settled``: grid points that are unstable /
    not settled or not reached.
    """

    scheme: str
    objective: str
    factors: dict[str, float]
    metrics: dict[str, Any]
    value: float
    grid_factors: dict[str, float]
    grid_value: float
    combined: dict[str, Any]
    nominal: dict[str, Any]
    evaluations: int
    grid_unstable: int
    grid_not_settled: int
    method: str = ""

    def as_dict(self) -> dict[str, Any]:
        def num(v: float) -> float:
            return float(v)
        return {
            "factors": self.factors, "status": self.metrics["status"],
            "value": num(self.value), "metrics": self.metrics,
            "combined": self.combined, "nominal": self.nominal,
            "grid_worst": {"factors": self.grid_factors, "value": num(self.grid_value)},
            "evaluations": self.evaluations, "grid_unstable": self.grid_unstable,
            "grid_not_settled": self.grid_not_settled,
        }


WORST_CASE_METHOD = (
    "coarse grid of {points} factors per axis (ends included, so every corner), "
    "then from the {starts} worst distinct grid points a batched shrinking local "
    "grid: {rounds} rounds of the 3^d points centre +-step per axis, clipped to the "
    "box, the step starting at half the grid spacing and halving each round, the "
    "centre moving to the worst point found")


def worst_cases(params: Parameters, scheme_name: str,
                objectives: Sequence[str] = OBJECTIVES, box: Box = PAPER_BOX, *,
                points: int = 5, starts: int = 3, rounds: int = 4,
                **scale) -> dict[str, WorstCase]:
    """:func:`worst_case` for several objectives, sharing the coarse grid."""
    gains = scheme(scheme_name, params)
    for obj in objectives:
        badness(pd.DataFrame({obj: [], "status": []}), obj)   # check the name
    if points < 2 or starts < 1 or rounds < 0:
        raise ValueError("worst_case needs points >= 2, starts >= 1 and rounds >= 0")

    box = box.for_plant(params)                    # plant=fe: without the map's axes
    combined_factors = {n: f for n, f in tables.COMBINED.items()
                        if not (params.plant.fe and replaced_by_map({n: f}))}
    grid = box.grid(points)
    extra = [combined_factors, {}]
    res = run_plants(params, [gains] * (len(grid) + 2),
                      [box.perturbation(x) for x in grid] + extra,
                      f"worst case {scheme_name}: grid", **scale)
    combined_row, nominal_row = res.iloc[-2], res.iloc[-1]
    grid_res = res.iloc[:-2].reset_index(drop=True)
    combined = {"factors": combined_factors, "metrics": metrics_dict(combined_row)}
    nominal = metrics_dict(nominal_row)
    n_unst = int((grid_res["status"] == status.UNSTABLE).sum())
    n_ns = int(grid_res["status"].isin([status.NOT_SETTLED, status.NOT_REACHED]).sum())
    spacing = (box.high - box.low) / (points - 1)
    method = WORST_CASE_METHOD.format(points=points, starts=starts, rounds=rounds)

    out: dict[str, WorstCase] = {}
    for obj in objectives:
        bad = badness(grid_res, obj)
        order = np.argsort(-bad, kind="stable")        # worst first, ties by grid order
        g_best = int(order[0])
        best_x, best_v, best_row = grid[g_best], bad[g_best], grid_res.iloc[g_best]
        evaluations = 0
        if math.isfinite(best_v) and rounds > 0:
            centres = [grid[i] for i in order[:starts]]
            values = [bad[i] for i in order[:starts]]
            step = spacing / 2.0
            offsets = np.array(list(itertools.product((-1.0, 0.0, 1.0), repeat=len(box.names))))
            for _ in range(rounds):
                cands = [box.clip(c + offsets * step) for c in centres]
                flat = np.concatenate(cands)
                r = run_plants(params, [gains] * len(flat),
                                [box.perturbation(x) for x in flat],
                                f"worst case {scheme_name}: {obj} refinement", **scale)
                evaluations += len(flat)
                b = badness(r, obj)
                k = len(offsets)
                for s in range(len(centres)):
                    j = int(np.argmax(b[s * k:(s + 1) * k]))
                    if b[s * k + j] > values[s]:
                        centres[s], values[s] = flat[s * k + j], b[s * k + j]
                    if b[s * k + j] > best_v:
                        best_x, best_v, best_row = flat[s * k + j], b[s * k + j], r.iloc[s * k + j]
                if not math.isfinite(best_v):
                    break                                  # nothing is worse than unstable
                step = step / 2.0
        out[obj] = WorstCase(
            scheme=scheme_name, objective=obj, factors=box.perturbation(best_x),
            metrics=metrics_dict(best_row), value=float(best_v),
            grid_factors=box.perturbation(grid[g_best]), grid_value=float(bad[g_best]),
            combined=combined, nominal=nominal, evaluations=len(grid) + 2 + evaluations,
            grid_unstable=n_unst, grid_not_settled=n_ns, method=method)
    return out


def worst_case(params: Parameters, scheme_name: str, objective: str,
               box: Box = PAPER_BOX, **scale) -> WorstCase:
    """The plant in ``box`` that maximises ``objective`` for a scheme.

    ``objective``: ``load_drop_rpm`` (r/min, Eq. 15) or ``recovery_time_s``
    (s).  ``scheme_name``: a Table 4 scheme (``manual``, ``matched``,
    ``optimized``), its gains from ``params``.

    Method: a batch over a grid of 5 factors per axis, ends included (625
    plants for the paper's 4-axis box, so every one of its 16 corners is
    evaluated), then a bounded local refinement from the 3 worst grid points
    by a batched shrinking local grid (pattern search): 4 rounds, each
    simulating the 3^4 = 81 points centre +- step on every axis, clipped to
    the box, with the step starting at half the grid spacing and halving
    every round, and the centre moving to the worst point seen.  The final
    resolution is 1/64 of each range.  A grid rather than a gradient method
    because the recovery time of a sustained band (Section 4) jumps when
    a speed oscillation leaves or re-enters the band, so it is not smooth in
    the factors; and every round is one batch, which the ``scale`` options
    spread over workers or a cluster.  The result is at least as bad as
    every grid point, corners included, by construction.

    Unstable runs count as infinitely bad for either objective; runs that
    do not settle after the load step count as infinitely bad recovery.  If
    the worst grid point is one of these it is reported as it is (``value``
    inf, ``metrics['status']`` says which) and no refinement is done.

    ``scale``: ``workers``, ``scheduler``, ``progress``, ``chunk_size`` of
    :func:`spmsm.sim.scaleout.run_rows_chunked`; also ``points``, ``starts``,
    ``rounds`` of the search.
    """
    return worst_cases(params, scheme_name, (objective,), box, **scale)[objective]
