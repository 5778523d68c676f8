"""The optimiser's convergence test: one problem of
:func:`spmsm.studies.optimize.optimize` from several seeds, and how far
their optima lie apart (the book prints the gains and F to that spread)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd

from spmsm.model.parameters import PAPER, Parameters
from spmsm.studies.constraints import ROBUST, Constraints
from spmsm.studies.gain_space import OBJECTIVES, VARIABLES, check_objective
from spmsm.studies.optimize import Result, check_method, prepare_search, search

GAIN_NAMES = ("Kpi", "Kii", "Kpw", "Kiw")


@dataclass
class SeedStudy:
    """Outcome of :func:`optimize_seeds`: the same problem from several seeds.

    ``table``: one row per seed (``seed``, the objective column, the gains
    in V/A, V/(A s), A s/rad, A/rad, the scales and ratios, ``feasible``,
    ``evaluations``, ``seconds``); ``spread``: for the objective column and
    each gain, (max - min) / median over the seeds (0.01 is 1 %);
    ``results``: the :class:`~spmsm.studies.optimize.Result` of each seed; ``seconds``: wall time of
    the whole study.
    """

    objective: str
    seeds: tuple[int, ...]
    results: list[Result]
    table: pd.DataFrame
    spread: dict[str, float]
    seconds: float

    def agrees(self, objective_rel: float = 0.01, gains_rel: float = 0.05) -> bool:
        """Whether the seeds agree: the objective's spread at most
        ``objective_rel`` and each gain's at most ``gains_rel``, and every
        seed's optimum feasible."""
        col = OBJECTIVES[self.objective]
        return (bool(self.table["feasible"].all()) and self.spread[col] <= objective_rel
                and all(self.spread[g] <= gains_rel for g in GAIN_NAMES))


def relative_spread(values: Sequence[float]) -> float:
    """(max - min) / |median| of ``values`` (NaN if the median is 0)."""
    v = np.asarray(values, dtype=float)
    med = float(np.median(v))
    return float((v.max() - v.min()) / abs(med)) if med != 0.0 else math.nan


def optimize_seeds(params: Parameters = PAPER, objective: str = "F", *,
                   seeds: Sequence[int] = (1, 2, 3, 4, 5), method: str = "feasibility",
                   popsize: int = 10, maxiter: int = 30, polish_evals: int = 250,
                   coarse: tuple[int, int] = (16, 12), constraints: Constraints = ROBUST,
                   local_starts: int = 3, **scale) -> SeedStudy:
    """:func:`optimize` of one problem from each of ``seeds``, and how far
    their optima lie apart: the convergence test of the optimiser (the
    target: the objective within 1 % and each gain within 5 %,
    :meth:`SeedStudy.agrees`).  The grid's best and the coarse start do not
    depend on the seed and are computed once; each seed's result is the one
    :func:`optimize` gives with that seed.  Other arguments as
    :func:`optimize`.
    """
    check_objective(objective)
    check_method(method)
    t0 = time.perf_counter()
    prepared = prepare_search(params, objective, coarse, constraints, dict(scale))
    column = OBJECTIVES[objective]
    results, rows = [], []
    for seed in seeds:
        t = time.perf_counter()
        r = search(params, objective, prepared, t, seed=int(seed), popsize=popsize,
                    maxiter=maxiter, polish_evals=polish_evals, constraints=constraints,
                    method=method, local_starts=local_starts, scale=dict(scale))
        results.append(r)
        b = r.best
        rows.append({"seed": int(seed), column: float(b[column]),
                     **{g: float(b[g]) for g in GAIN_NAMES},
                     **{k: float(b[k]) for k in VARIABLES},
                     "feasible": bool(b["feasible"]), "evaluations": int(len(r.evaluations)),
                     "seconds": r.seconds})
    table = pd.DataFrame(rows)
    spread = {c: relative_spread(table[c]) for c in (column, *GAIN_NAMES)}
    return SeedStudy(objective, tuple(int(s) for s in seeds), results, table, spread,
                     time.perf_counter() - t0)
