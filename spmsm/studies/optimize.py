"""The real optimum: PI gains found continuously, under stability constraints,
beside the best point of the paper's 9 x 5 grid; and the Pareto front.

Decision variables
------------------
x = (ln a, ln b, ln rho_i, ln rho_w), with the gains

    Kpi = b Kpi_m,   Kii = b rho_i Kii_m,   Kpw = a Kpw_m,   Kiw = a rho_w Kiw_m

where ``_m`` are the matched gains (Eq. 13 and the speed-loop rule of
:mod:`spmsm.control.tuning`).  Why these rather than the four gains:

* a and b are the paper's sweep scales (Section 3.2): each sets the
  crossover, i.e. the bandwidth, of its loop, which is what the phase-margin
  constraints bound; the ratios rho = (Ki/Kp)/(Ki/Kp)_m move the PI zero
  (the integral corner) relative to the matched design -- rho_i = 1 is the
  exact cancellation of the electrical pole R_s/L_s, rho_w = 1 the corner a
  factor 3 below the speed crossover.  The variables are thus nearly
  decoupled in their effect (bandwidth vs. corner), which suits a box search.
* the paper's grid is the plane rho_i = rho_w = 1 of this space, so the
  coarse map's best point is a valid start and the comparison with the grid
  is like for like;
* logarithms make halving and doubling symmetric and keep every gain
  positive inside the box.

Constraints (:class:`spmsm.studies.constraints.Constraints`), under each reading of
``constraints.readings``: the run must settle (status ``ok`` or
``limited``), both loops must be linearly stable with phase margins >=
``min_pm_deg``, gain margins >= ``min_gm_dB`` and sensitivity peaks M_s <=
``max_ms``, and the peak q-axis current ``iq_peak_A`` must not exceed
``iq_max`` of the motor.

* :data:`ROBUST` (the default): 45 deg, 6 dB and M_s <= 2 in both loops,
  under the ``paper`` reading and the ``practice`` one (one sample of
  computation delay in both loops and an encoder's quantised speed,
  :data:`spmsm.model.parameters.READING_PRESETS`): gains a practitioner
  would ship, since a real drive has those delays.
* :data:`IDEAL`: phase margins >= 30 deg under the parameters' own reading
  only -- the optimum of the delay-free model, kept as a contrast.

The objective is evaluated under the parameters' own reading: the paper's
by default, so that it compares with the paper's grid; pass
``params.updated({"reading": "practice"})`` (``--set reading=practice`` on the
command line) to score the gains under the reading they are meant for.  The
constraints are checked under their own readings whatever the objective's.

Objectives (minimised, both divided by the grid best's value so that the
simplex tolerances mean the same for both): ``F`` of Eq. 14, or ``itae``,
the ITAE of the speed error over the load window, the ``itae_load`` metric
(integral of t |n_ref - n| dt from the load step, r/min s^2), a physically
meaningful measure of disturbance rejection with no arbitrary weights.

Two methods (``method``), both starting from a coarse map of the (a, b)
plane whose best feasible point joins the initial population:

``"penalty"`` (the default, the book's numbers so far)
    Differential evolution (Storn and Price 1997; scipy, the whole population
    simulated as one batch per generation) on the objective plus
    :data:`PENALTY` (1 + violation) for an infeasible point, then a bounded
    Nelder-Mead polish from its best point, in the box :data:`BOUNDS`.  It
    stops on its budget, not on convergence: the optimum sits on the
    constraint boundary, where the penalty's step makes both searches slow,
    and a small budget gives gains tens of percent apart for nearly the same
    objective.

``"feasibility"``
    Feasibility rules instead of a penalty, and a local method that follows
    the constraint boundary, in the box :data:`WIDE_BOUNDS`:

    1. differential evolution with the constraints as
       ``scipy.optimize.NonlinearConstraint`` (the normalised slacks of
       :func:`spmsm.studies.constraints.slacks`: margins of both loops under
       each reading, run validity, peak current).  scipy applies the
       feasibility rules of Lampinen (2002), the DE form of Deb's (2000): a
       feasible trial beats an infeasible member, two feasible ones compare by
       the objective, and an infeasible trial replaces an infeasible member
       only if it violates no constraint more (scipy's documentation of
       ``differential_evolution``, *constraints*).  The objective is
       simulated only for the feasible trials;
    2. SLSQP (Kraft 1988; ``scipy.optimize.minimize(method="SLSQP")``) from
       up to ``local_starts`` of the best, mutually distant points the
       evolution evaluated (Deb's order: feasible by objective, then
       infeasible by violation), with the same slacks as inequality
       constraints (kept :data:`LOCAL_MARGIN` inside, so that its end point
       is feasible) and forward-difference gradients (:data:`FD_STEP` in
       each ln variable, the five points of one gradient simulated as one
       batch).  The margins are smooth in the gains, and so is F under the
       paper's reading, so SLSQP converges onto the constraint boundary in
       10-20 iterations, where differential evolution would need thousands
       of simulations.  (Under the practice reading the encoder's
       quantisation makes F rough, about 1 % from point to point: the
       seeds then agree on F but not on the gains.)

    The optimum is the best feasible point of every evaluation.  Whether
    the method has converged is shown by running it from several seeds
    (:func:`optimize_seeds`): the seeds agree on the objective and the gains.

Everything is deterministic: the same inputs give the same point, bit for
bit, whatever the number of workers and of cores.  The search runs with
one BLAS thread (``threadpoolctl``): the last bits of OpenBLAS's results
depend on its thread count, and SLSQP's iterates amplify them (3e-14 in
ln gain at one iterate, 3e-9 at the next), so that the book's seed 1
ended on Kpi = 31.67 V/A under one BLAS thread and 31.60 V/A under two
(``tests/test_optimize.py`` runs a search under both).

References: R. Storn, K. Price, "Differential evolution", J. Global Optim.
11 (1997) 341-359; K. Deb, "An efficient constraint handling method for
genetic algorithms", Comput. Methods Appl. Mech. Eng. 186 (2000) 311-338;
J. Lampinen, "A constraint handling approach for the differential evolution
algorithm", Proc. CEC 2002, 1468-1473; D. Kraft, "A software package for
sequential quadratic programming", DFVLR-FB 88-28 (1988).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import pandas as pd
from scipy.optimize import NonlinearConstraint, differential_evolution, minimize
from threadpoolctl import threadpool_limits

from spmsm.paper import inputs
from spmsm.paper.compare import deviation_pct
from spmsm.control import tuning
from spmsm.model.parameters import PAPER, Parameters
from spmsm.sim import status
from spmsm.sim.batch import simulate_batch
from spmsm.sim.run import REPORTED_METRICS
# the constraints, also re-exported here for the callers of optimize.*
from spmsm.studies.constraints import (CHECKED_COLUMNS, IDEAL, MIN_PM_DEG, ROBUST,  # noqa: F401
                                      Constraints, binding_constraints, reading_params,
                                      slack_names, slacks, violation)
from spmsm.studies.stability_map import MARGIN_COLUMNS, gain_margins, stability_map

OBJECTIVES = {"F": "F", "itae": "itae_load"}
"""Objective name -> metric column."""

METHODS = ("penalty", "feasibility")
"""Constraint handling of :func:`optimize` (see the module text)."""

VARIABLES = ("speed_scale", "current_scale", "current_ratio", "speed_ratio")
"""The decision variables a, b, rho_i, rho_w (their logarithms are searched)."""

BOUNDS = {"speed_scale": (0.2, 4.0), "current_scale": (0.4, 3.0),
          "current_ratio": (0.25, 4.0), "speed_ratio": (0.25, 4.0)}
"""Box of the ``penalty`` search: the map's scale ranges and a factor 4 either
way on each integral/proportional ratio relative to matched."""

WIDE_BOUNDS = {**BOUNDS, "current_ratio": (0.25, 16.0)}
"""Box of the ``feasibility`` search.  The current-loop ratio rho_i reaches
16 instead of 4: the penalty search of the book (239 simulations) ended on
rho_i = 3.98, on the old bound, and the delay-free optimum (:data:`IDEAL`)
lies at rho_i = 7-10.  rho_i = 16 puts the current PI's zero at 16 R_s/L_q
(5,600 rad/s for the paper's motor), below the current loop's crossover
Kpi/L_q at the delay-free optimum (about 11,600 rad/s): the ratio moves the
PI's corner, the controller stays a PI.  The other bounds stay: the
optima lie inside them, and the current scale's upper bound 3 is physical,
Kpi Tsi / L_q <= 1.5 for the matched Kpi = L_q/(2 Tsi), below the delay-free
discrete stability limit of 2 (the delayed loop's limit, about 1, is the
constraints' business)."""

PENALTY = 1.0e3
"""Added to the objective of an infeasible point (objectives are ~1)."""
FAILED = 1.0e6
"""Objective of a run that does not settle."""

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

METRIC_COLUMNS = REPORTED_METRICS

PARETO_COLUMNS = ("load_drop_rpm", "overshoot_pct", "iq_peak_A")


def check_objective(objective: str) -> str:
    """The metric column of ``objective``; ValueError naming the option."""
    if objective not in OBJECTIVES:
        raise ValueError(f"option '--objective' must be one of {', '.join(OBJECTIVES)} "
                         f"(got '{objective}')")
    return OBJECTIVES[objective]


def gains_of(x: Sequence[float], base: tuning.Gains) -> tuning.Gains:
    """Gains at decision vector x = (ln a, ln b, ln rho_i, ln rho_w)."""
    a, b, ri, rw = np.exp(np.asarray(x, dtype=float))
    return tuning.Gains(Kpi=base.Kpi * b, Kii=base.Kii * b * ri,
                        Kpw=base.Kpw * a, Kiw=base.Kiw * a * rw)


@dataclass
class Evaluator:
    """Simulates and scores decision vectors, in batches, and keeps every
    evaluation (``history``) for the Pareto front and the report.

    ``method``: ``"penalty"`` scores a point by its objective plus
    :data:`PENALTY` (1 + violation) when infeasible (:meth:`evaluate`);
    ``"feasibility"`` scores it by its objective alone and gives its
    constraints as slacks (:meth:`slacks`), and computes the margins of a run
    that does not settle too (they are what leads back to the feasible set).
    ``score``: the objective divided by ``reference_value``.
    """

    params: Parameters
    objective: str
    reference_value: float
    base: tuning.Gains
    constraints: Constraints = ROBUST
    scale: dict = field(default_factory=dict)
    method: str = "penalty"
    history: list[dict] = field(default_factory=list)
    _cache: dict = field(default_factory=dict)
    _slacks: dict = field(default_factory=dict)

    def records(self, X: np.ndarray) -> list[dict]:
        """The evaluation of each row of X (shape (S, 4)), simulating those
        not seen before as one batch per reading."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        keys = [tuple(x) for x in X]
        todo = [k for k in dict.fromkeys(keys) if k not in self._cache]
        if todo:
            self._add(todo)
        return [self._cache[k] for k in keys]

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        """Score of each row of X (shape (S, 4)): penalised under
        ``"penalty"``, the objective alone under ``"feasibility"``."""
        return np.array([r["score"] for r in self.records(X)])

    def slacks(self, X: np.ndarray) -> np.ndarray:
        """Constraint slacks of each row of X, shape (S, M)
        (:func:`spmsm.studies.constraints.slacks`; >= 0 when met)."""
        recs = self.records(X)
        return np.array([self._slacks[r["_key"]] for r in recs])

    def _add(self, todo: list[tuple]) -> None:
        gains = [gains_of(k, self.base) for k in todo]
        sim = simulate_batch(self.params, gains, **self.scale)
        checks = {sfx: (sim if p == self.params else simulate_batch(p, gains, **self.scale), p)
                  for sfx, p in reading_params(self.params, self.constraints).items()}
        column = OBJECTIVES[self.objective]
        margins = (_margins_if_valid if self.method == "penalty"
                   else lambda p, g, _: gain_margins(p, g))
        for i, (k, g) in enumerate(zip(todo, gains)):
            m = sim.iloc[i]
            a, b, ri, rw = np.exp(k)
            rec = {"speed_scale": a, "current_scale": b, "current_ratio": ri,
                   "speed_ratio": rw, **g.as_dict(), "status": m["status"],
                   **{c: float(m[c]) for c in METRIC_COLUMNS},
                   **margins(self.params, g, m["status"])}
            for sfx, (sim_r, p_r) in checks.items():
                if not sfx:
                    continue
                m_r = sim_r.iloc[i]
                marg = (margins(p_r, g, m_r["status"]) if p_r != self.params
                        else {c: rec[c] for c in MARGIN_COLUMNS})
                rec.update({f"status{sfx}": m_r["status"],
                            f"iq_peak_A{sfx}": float(m_r["iq_peak_A"]),
                            **{f"{c}{sfx}": v for c, v in marg.items()}})
            v = violation(rec, self.params.motor.iq_max, self.constraints)
            rec["violation"] = v
            rec["feasible"] = v == 0.0
            objective = rec[column] / self.reference_value
            if self.method == "penalty":
                if not math.isfinite(v):
                    score = FAILED
                else:
                    score = objective
                    if v > 0:
                        score += PENALTY * (1.0 + v)
            else:
                score = objective if math.isfinite(objective) else FAILED
                self._slacks[k] = slacks(rec, self.params.motor.iq_max, self.constraints)
            rec["score"] = score
            self._cache[k] = {**rec, "_key": k}
            self.history.append(rec)

    def frame(self) -> pd.DataFrame:
        """Every evaluation so far, in order."""
        return pd.DataFrame(self.history)


def _margins_if_valid(params: Parameters, gains: tuning.Gains, run_status: str) -> dict:
    """The margins of :func:`gain_margins` for a settled run, else NaN (and
    not linearly stable)."""
    if status.is_valid(run_status):
        return gain_margins(params, gains)
    return {**{c: math.nan for c in MARGIN_COLUMNS}, "linear_stable": False}


def constrained_map(params: Parameters, speed_scales: Sequence[float],
                    current_scales: Sequence[float], constraints: Constraints,
                    **scale) -> pd.DataFrame:
    """:func:`stability_map` of ``params`` with, for each reading of
    ``constraints``, its :data:`CHECKED_COLUMNS` under the reading's suffix
    and ``violation``, ``feasible`` of each point."""
    df = stability_map(params, speed_scales, current_scales, **scale)
    for sfx, p in reading_params(params, constraints).items():
        if not sfx:
            continue
        other = df if p == params else stability_map(p, speed_scales, current_scales, **scale)
        for c in CHECKED_COLUMNS:
            df[f"{c}{sfx}"] = other[c].to_numpy()
    df["violation"] = [violation(r, params.motor.iq_max, constraints) for _, r in df.iterrows()]
    df["feasible"] = df["violation"] == 0.0
    return df


def grid_best(params: Parameters, objective: str = "F",
              speed_scales: Sequence[float] = inputs.SWEEP_SPEED_SCALES,
              current_scales: Sequence[float] = inputs.SWEEP_CURRENT_SCALES,
              constraints: Constraints = ROBUST, **scale) -> pd.Series:
    """Best point of a grid (by default the paper's 9 x 5 grid of
    :func:`spmsm.studies.tables.sweep`) under ``objective`` among settled runs, as
    the paper ranks it (no margin constraint), with its margins under each
    reading of ``constraints``, its ``violation`` and ``feasible``."""
    column = check_objective(objective)
    df = constrained_map(params, speed_scales, current_scales, constraints, **scale)
    ok = df[status.is_valid(df["status"])]
    if ok.empty:
        raise ValueError("no point of the grid settled")
    return ok.loc[ok[column].idxmin()].copy()


def coarse_start(params: Parameters, objective: str, n_speed: int = 16, n_current: int = 12,
                 constraints: Constraints = ROBUST, **scale) -> tuple[pd.Series, pd.DataFrame]:
    """Best feasible point of a coarse map over the search box (ratios 1), or
    the least infeasible one when none meets the constraints, and the map
    itself (with ``violation`` and ``feasible``)."""
    column = check_objective(objective)
    (a0, a1), (b0, b1) = BOUNDS["speed_scale"], BOUNDS["current_scale"]
    df = constrained_map(params, np.geomspace(a0, a1, n_speed),
                         np.geomspace(b0, b1, n_current), constraints, **scale)
    feas = df[df["feasible"]]
    if not feas.empty:
        return feas.loc[feas[column].idxmin()], df
    finite = df[np.isfinite(df["violation"])]
    if finite.empty:
        raise ValueError("no point of the coarse map settles under every reading")
    return finite.loc[finite["violation"].idxmin()], df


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
class _Prepared:
    """What every seed of one problem shares: the grid's best, the coarse
    start and its map."""

    grid_best: pd.Series
    start: pd.Series
    coarse_map: pd.DataFrame


_ONE_BLAS_THREAD = threadpool_limits.wrap(limits=1, user_api="blas")
"""The search and its start run with one BLAS thread (see the module text)."""


@_ONE_BLAS_THREAD
def _prepare(params: Parameters, objective: str, coarse: tuple[int, int],
             constraints: Constraints, scale: dict) -> _Prepared:
    gbest = grid_best(params, objective, constraints=constraints, **scale)
    start, cmap = coarse_start(params, objective, *coarse, constraints=constraints, **scale)
    return _Prepared(gbest, start, cmap)


def optimize(params: Parameters = PAPER, objective: str = "F", *, seed: int = 1,
             popsize: int = 10, maxiter: int = 30, polish_evals: int = 250,
             coarse: tuple[int, int] = (16, 12), constraints: Constraints = ROBUST,
             method: str = "penalty", local_starts: int = 3, **scale) -> Result:
    """Best gains under ``objective`` (``F``, Eq. 14, or ``itae``) subject to
    ``constraints`` (:data:`ROBUST` by default, :data:`IDEAL` for the
    delay-free contrast) and ``iq_peak_A <= iq_max``.  See the module text
    for the variables and the two methods.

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
    prepared = _prepare(params, objective, coarse, constraints, dict(scale))
    return _search(params, objective, prepared, t0, seed=seed, popsize=popsize,
                   maxiter=maxiter, polish_evals=polish_evals, constraints=constraints,
                   method=method, local_starts=local_starts, scale=dict(scale))


@_ONE_BLAS_THREAD
def _search(params: Parameters, objective: str, prepared: _Prepared, t0: float, *,
            seed: int, popsize: int, maxiter: int, polish_evals: int,
            constraints: Constraints, method: str, local_starts: int,
            scale: dict) -> Result:
    """The search of :func:`optimize` from its coarse start."""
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


GAIN_NAMES = ("Kpi", "Kii", "Kpw", "Kiw")


@dataclass
class SeedStudy:
    """Outcome of :func:`optimize_seeds`: the same problem from several seeds.

    ``table``: one row per seed (``seed``, the objective column, the gains
    in V/A, V/(A s), A s/rad, A/rad, the scales and ratios, ``feasible``,
    ``evaluations``, ``seconds``); ``spread``: for the objective column and
    each gain, (max - min) / median over the seeds (0.01 is 1 %);
    ``results``: the :class:`Result` of each seed; ``seconds``: wall time of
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
    prepared = _prepare(params, objective, coarse, constraints, dict(scale))
    column = OBJECTIVES[objective]
    results, rows = [], []
    for seed in seeds:
        t = time.perf_counter()
        r = _search(params, objective, prepared, t, seed=int(seed), popsize=popsize,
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
