"""The real optimum: PI gains found continuously under stability
constraints, beside the best point of the paper's 9 x 5 grid.

The space searched, its box and the evaluation of a point are
:mod:`spmsm.studies.gain_space`; the constraints (phase and gain margins,
sensitivity peaks of both loops under each reading, a settled run, the peak
current) :mod:`spmsm.studies.constraints` (:data:`ROBUST` by default,
:data:`IDEAL` the delay-free contrast).  The objective is simulated under the
parameters' own reading, the constraints under their own readings.  Two
methods, both starting from a coarse map of the (a, b) plane whose best
feasible point joins the initial population:

``"penalty"``
    Differential evolution (Storn and Price 1997; the whole population as
    one batch per generation) on the objective plus ``PENALTY`` (1 +
    violation), then a bounded Nelder-Mead polish, in the box ``BOUNDS``.
    It stops on its budget, not on convergence.

``"feasibility"``
    Differential evolution with the normalised slacks as
    ``scipy.optimize.NonlinearConstraint`` (scipy's feasibility rules, after
    Lampinen 2002 and Deb 2000), then SLSQP (Kraft 1988) from up to
    ``local_starts`` of the best, mutually distant points, with the slacks
    as inequality constraints (:data:`LOCAL_MARGIN` inside) and forward
    differences (:data:`FD_STEP`, the five points of a gradient one batch),
    in the box ``WIDE_BOUNDS``.  The margins are smooth in the gains, so
    SLSQP reaches the constraint boundary in 10-20 iterations.  Whether it
    has converged is shown by :func:`spmsm.studies.seed_study.optimize_seeds`.

Deterministic: the same inputs give the same point, bit for bit, whatever
the number of workers and cores.  The search runs with one BLAS thread
(``threadpoolctl``): OpenBLAS's last bits depend on its thread count, and
SLSQP's iterates amplify them (``tests/test_optimize.py`` runs a search
under one and two threads).

References: R. Storn, K. Price, J. Global Optim. 11 (1997) 341-359; K. Deb,
Comput. Methods Appl. Mech. Eng. 186 (2000) 311-338; J. Lampinen, Proc. CEC
2002, 1468-1473; D. Kraft, DFVLR-FB 88-28 (1988).
"""


from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.optimize import NonlinearConstraint, differential_evolution, minimize
from threadpoolctl import threadpool_limits

from spmsm.paper.compare import deviation_pct
from spmsm.control import tuning
from spmsm.model.parameters import PAPER, Parameters
from spmsm.sim import status
# the constraints, also re-exported here for the callers of optimize.*
from spmsm.studies.constraints import (IDEAL, MIN_PM_DEG, ROBUST,  # noqa: F401
                                      Constraints, binding_constraints, violation)
from spmsm.studies.gain_space import (BOUNDS, METRIC_COLUMNS, OBJECTIVES, VARIABLES,
                                      WIDE_BOUNDS, Evaluator, check_objective, coarse_start,
                                      grid_best)
from spmsm.studies.stability_map import MARGIN_COLUMNS

METHODS = ("penalty", "feasibility")
"""Constraint handling of :func:`optimize` (see the module text)."""

LOCAL_MARGIN = 1.0e-4
"""Normalised slack the local search keeps inside every constraint (3e-4 deg
of phase margin): SLSQP meets its constraints only to its tolerance, and the
optimum must be feasible without one."""
FD_STEP = 1.0e-4
"""Forward-difference step of the local search in each ln variable (a
change of 0.01 % in a gain)."""
LOCAL_SEPARATION = 0.1
"""Least distance, in the unit box of the DE population, between two starts
of the local search."""
LOCAL_FTOL = 1.0e-6
"""SLSQP's stopping tolerance on the objective (normalised, about 1)."""
LOCAL_MAXITER = 60
"""SLSQP iterations per start at most."""

@dataclass
class Result:
    """Outcome of :func:`optimize`.

    ``best``: the optimum's row (gains, scales and ratios relative to
    matched, metrics, margins, ``score``); ``grid_best``: the paper grid's
    best under the same objective; ``start``: the coarse map's best feasible
    point; ``evaluations``: every point the optimiser simulated;
    ``coarse_map``: the coarse map; ``seconds``: wall time; ``method``: the
    constraint handling (:data:`METHODS`); ``bounds``: the search box;
    ``local``: the local searches of the ``feasibility`` method, one dict
    each (start and end scales, objective, SLSQP's message, iterations,
    simulations).
    """

    objective: str
    best: pd.Series
    grid_best: pd.Series
    start: pd.Series
    evaluations: pd.DataFrame
    coarse_map: pd.DataFrame
    seconds: float
    de_message: str = ""
    constraints: Constraints = ROBUST
    method: str = "penalty"
    bounds: dict = field(default_factory=lambda: dict(BOUNDS))
    local: tuple = ()

    @property
    def min_pm_deg(self) -> float:
        """The phase-margin floor of the constraints, deg."""
        return self.constraints.min_pm_deg


def check_method(method: str) -> str:
    """``method`` if it is one of :data:`METHODS`; ValueError naming the option."""
    if method not in METHODS:
        raise ValueError(f"option '--method' must be one of {', '.join(METHODS)} "
                         f"(got '{method}')")
    return method


@dataclass(frozen=True)
class Prepared:
    """What every seed of one problem shares: the grid's best, the coarse
    start and its map."""

    grid_best: pd.Series
    start: pd.Series
    coarse_map: pd.DataFrame


_ONE_BLAS_THREAD = threadpool_limits.wrap(limits=1, user_api="blas")
"""The search and its start run with one BLAS thread (see the module text)."""


@_ONE_BLAS_THREAD
def prepare_search(params: Parameters, objective: str, coarse: tuple[int, int],
                   constraints: Constraints, scale: dict) -> Prepared:
    """What every seed of one problem shares (:class:`Prepared`): the grid's
    best and the coarse start, with one BLAS thread."""
    gbest = grid_best(params, objective, constraints=constraints, **scale)
    start, cmap = coarse_start(params, objective, *coarse, constraints=constraints, **scale)
    return Prepared(gbest, start, cmap)


def optimize(params: Parameters = PAPER, objective: str = "F", *, seed: int = 1,
             popsize: int = 10, maxiter: int = 30, polish_evals: int = 250,
             coarse: tuple[int, int] = (16, 12), constraints: Constraints = ROBUST,
             method: str = "penalty", local_starts: int = 3, **scale) -> Result:
    """Best gains under ``objective`` (``F``, Eq. 14, or ``itae``) subject to
    ``constraints`` (:data:`ROBUST` by default, :data:`IDEAL` for the
    delay-free contrast) and ``iq_peak_A <= iq_max``: the variables of
    :mod:`spmsm.studies.gain_space`, the two methods of the module text.

    ``params``: the motor and the reading the objective is simulated under
    (``params.updated({"reading": "practice"})`` scores the gains under the
    practice reading; the constraints keep their own readings).
    ``method``: ``"penalty"`` (the default, the book's numbers so far) or
    ``"feasibility"`` (feasibility rules, then SLSQP: the one that
    converges).  ``popsize`` (times 4 variables) and ``maxiter``:
    differential evolution budget; ``polish_evals``: simulations of the
    local stage at most (Nelder-Mead for ``penalty``; all SLSQP starts
    together for ``feasibility``, their finite differences included);
    ``local_starts``: SLSQP starts at most (``feasibility`` only; each gets
    an equal share of the simulations the previous ones left);
    ``coarse``: the coarse map (speed x current points).  ``scale``:
    workers/scheduler/progress of :mod:`spmsm.sim.scaleout`.  Deterministic for
    a given ``seed``.
    """
    check_objective(objective)
    check_method(method)
    t0 = time.perf_counter()
    prepared = prepare_search(params, objective, coarse, constraints, dict(scale))
    return search(params, objective, prepared, t0, seed=seed, popsize=popsize,
                   maxiter=maxiter, polish_evals=polish_evals, constraints=constraints,
                   method=method, local_starts=local_starts, scale=dict(scale))


@_ONE_BLAS_THREAD
def search(params: Parameters, objective: str, prepared: Prepared, t0: float, *,
           seed: int, popsize: int, maxiter: int, polish_evals: int,
           constraints: Constraints, method: str, local_starts: int,
           scale: dict) -> Result:
    """The search of :func:`optimize` from the coarse start of ``prepared``
    (``t0``: the study's start, for :attr:`Result.seconds`)."""
    column = OBJECTIVES[objective]
    base = tuning.matched(params)
    gbest, start = prepared.grid_best, prepared.start
    ev = Evaluator(params, objective, float(gbest[column]), base, constraints, scale, method)
    box = BOUNDS if method == "penalty" else WIDE_BOUNDS
    bounds = [tuple(np.log(box[k])) for k in VARIABLES]
    x0 = np.array([math.log(start["speed_scale"]), math.log(start["current_scale"]), 0.0, 0.0])
    local: list[dict] = []
    if method == "penalty":
        de = differential_evolution(lambda X: ev.evaluate(X.T), bounds, x0=x0, seed=seed,
                                    popsize=popsize, maxiter=maxiter, tol=1e-6, polish=False,
                                    init="latinhypercube", updating="deferred",
                                    vectorized=True)
        if polish_evals > 0:
            minimize(lambda x: float(ev.evaluate(x[None, :])[0]), de.x, method="Nelder-Mead",
                     bounds=bounds, options={"maxfev": polish_evals, "xatol": 1e-4,
                                             "fatol": 1e-6})
        evals = ev.frame()
        best = evals.iloc[int(np.argmin(evals["score"].to_numpy()))]
    else:
        nlc = NonlinearConstraint(lambda X: ev.slacks(np.atleast_2d(X.T)).T
                                  if np.ndim(X) == 2 else ev.slacks(X[None, :])[0],
                                  0.0, np.inf)
        de = differential_evolution(lambda X: ev.evaluate(X.T), bounds, x0=x0, seed=seed,
                                    popsize=popsize, maxiter=maxiter, tol=1e-6, polish=False,
                                    init="latinhypercube", updating="deferred",
                                    vectorized=True, constraints=(nlc,))
        end = len(ev.history) + polish_evals
        starts = _local_starts(ev, bounds, local_starts)
        for i, x in enumerate(starts):
            # each start gets an equal share of what is left, so that a start
            # that runs into another basin leaves the next one its share
            left = end - len(ev.history)
            if left <= 0:
                break
            local.append(_local_search(ev, x, bounds,
                                       len(ev.history) + left // (len(starts) - i)))
        evals = ev.frame()
        best = _best_by_feasibility(evals)
    return Result(objective, best, gbest, start, evals, prepared.coarse_map,
                  time.perf_counter() - t0, str(de.message), constraints, method,
                  dict(box), tuple(local))


def _best_by_feasibility(evals: pd.DataFrame) -> pd.Series:
    """Deb's (2000) order on the evaluations: the feasible point of least
    score, or, when none is feasible, the one of least violation."""
    feasible = evals[evals["feasible"].to_numpy(dtype=bool)]
    if not feasible.empty:
        return feasible.loc[feasible["score"].idxmin()]
    return evals.loc[evals["violation"].idxmin()]


def _local_starts(ev: Evaluator, bounds: list[tuple[float, float]], n: int) -> list[np.ndarray]:
    """Up to ``n`` starts for the local search: the points evaluated so far
    in Deb's order (feasible by score, then infeasible by violation), each at
    least :data:`LOCAL_SEPARATION` from those taken (in the unit box of the
    search, ln variables scaled to [0, 1])."""
    df = ev.frame()
    x = np.array(list(ev._cache))            # the ln variables, in the order of history
    feasible = df["feasible"].to_numpy(dtype=bool)
    key = np.where(feasible, df["score"].to_numpy(dtype=float),
                   df["violation"].to_numpy(dtype=float))
    order = np.lexsort((np.arange(len(df)), key, ~feasible))
    lo, hi = np.array(bounds).T
    unit = (x - lo) / (hi - lo)
    chosen: list[int] = []
    for i in order:
        if len(chosen) >= n:
            break
        if all(np.linalg.norm(unit[i] - unit[j]) >= LOCAL_SEPARATION for j in chosen):
            chosen.append(int(i))
    return [x[i] for i in chosen]


class _BudgetSpent(Exception):
    """The local search has used its simulations."""


def _local_search(ev: Evaluator, x0: np.ndarray, bounds: list[tuple[float, float]],
                  budget: int) -> dict:
    """SLSQP from ``x0`` on the score with the slacks (less
    :data:`LOCAL_MARGIN`) as inequality constraints, with forward-difference
    gradients whose points are simulated as one batch (a step that would
    leave the box is taken backwards).  Stops when SLSQP does or when the
    evaluator's history reaches ``budget`` simulations."""
    lo, hi = np.array(bounds).T
    n0 = len(ev.history)

    def check() -> None:
        if len(ev.history) >= budget:
            raise _BudgetSpent

    def points(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        steps = np.where(x + FD_STEP <= hi, FD_STEP, -FD_STEP)
        return np.vstack([x, x + np.diag(steps)]), steps

    def fun(x: np.ndarray) -> float:
        check()
        return float(ev.evaluate(x[None, :])[0])

    def fun_jac(x: np.ndarray) -> np.ndarray:
        check()
        X, h = points(x)
        f = ev.evaluate(X)
        return (f[1:] - f[0]) / h

    def cons(x: np.ndarray) -> np.ndarray:
        check()
        return ev.slacks(x[None, :])[0] - LOCAL_MARGIN

    def cons_jac(x: np.ndarray) -> np.ndarray:
        check()
        X, h = points(x)
        g = ev.slacks(X)
        return ((g[1:] - g[0]) / h[:, None]).T

    out = {"start": dict(zip(VARIABLES, np.exp(x0).tolist()))}
    try:
        r = minimize(fun, x0, jac=fun_jac, method="SLSQP", bounds=list(bounds),
                     constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
                     options={"maxiter": LOCAL_MAXITER, "ftol": LOCAL_FTOL})
        x, message, nit = r.x, str(r.message), int(r.nit)
    except _BudgetSpent:
        x, message, nit = None, "simulation budget spent", -1
    rec = ev.records(x[None, :])[0] if x is not None else None
    out.update({"end": dict(zip(VARIABLES, np.exp(x).tolist())) if x is not None else None,
                "score": float(rec["score"]) if rec is not None else math.nan,
                "feasible": bool(rec["feasible"]) if rec is not None else False,
                "message": message, "iterations": nit,
                "evaluations": len(ev.history) - n0})
    return out

def bounds_hit(row: pd.Series | dict, rel: float = 0.01,
               bounds: dict[str, tuple[float, float]] = BOUNDS) -> list[str]:
    """The search-box bounds a point sits on (its variable within ``rel``
    of the bound, relative), e.g. ``"current_ratio = 4 (upper)"``;
    ``bounds``: the box (:data:`BOUNDS`, or the result's ``bounds``)."""
    out = []
    for name, (lo, hi) in bounds.items():
        x = row.get(name, math.nan)
        if abs(math.log(x / lo)) <= rel:
            out.append(f"{name} = {lo:g} (lower)")
        elif abs(math.log(x / hi)) <= rel:
            out.append(f"{name} = {hi:g} (upper)")
    return out


def report(result: Result, params: Parameters) -> dict:
    """Summary of a :class:`Result` (undefined values NaN): the optimum's gains,
    scales and ratios relative to matched, metrics, the margins of both loops
    under each reading of the constraints, the binding constraints and
    bounds; the grid's best and the coarse start likewise; improvement in %;
    the method, the search box and the local searches."""
    column = OBJECTIVES[result.objective]
    c = result.constraints

    def point(row: pd.Series) -> dict:
        out = {"gains": {k: float(row[k]) for k in ("Kpi", "Kii", "Kpw", "Kiw")},
               "scales": {k: float(row[k]) for k in ("speed_scale", "current_scale")
                          if k in row}}
        if "current_ratio" in row:
            out["scales"].update({k: float(row[k]) for k in ("current_ratio", "speed_ratio")})
        out["status"] = str(row["status"])
        out["metrics"] = {k: float(row[k]) for k in METRIC_COLUMNS}
        out["margins"] = {k: float(row[k]) for k in MARGIN_COLUMNS if k != "linear_stable"}
        out["linear_stable"] = bool(row["linear_stable"])
        if c.readings:
            out["readings"] = {r: {"status": str(row[f"status@{r}"]),
                                   "iq_peak_A": float(row[f"iq_peak_A@{r}"]),
                                   "margins": {k: float(row[f"{k}@{r}"]) for k in MARGIN_COLUMNS
                                               if k != "linear_stable"},
                                   "linear_stable": bool(row[f"linear_stable@{r}"])}
                               for r in c.readings}
        out["feasible"] = bool(violation(row, params.motor.iq_max, c) == 0.0)
        out["binding_constraints"] = binding_constraints(row, params.motor.iq_max, c)
        out["bounds_hit"] = bounds_hit(row, bounds=result.bounds) if "current_ratio" in row else []
        return out

    best, grid = result.best, result.grid_best
    return {
        "objective": result.objective, "objective_column": column,
        "constraints": {"status": list(status.VALID), **c.as_dict(),
                        "iq_peak_max_A": params.motor.iq_max},
        "matched_gains": tuning.matched(params).as_dict(),
        "optimum": point(best),
        "grid_best": point(grid),
        "coarse_start": point(result.start),
        "improvement_over_grid_pct": -deviation_pct(float(best[column]), float(grid[column])),
        "evaluations": int(len(result.evaluations)),
        "seconds": round(result.seconds, 2),
        "optimizer": result.de_message,
        "method": result.method,
        "bounds": {k: list(v) for k, v in result.bounds.items()},
        "local_searches": list(result.local),
    }
