"""The space the optimiser searches: the decision variables, the box, and the
evaluation of a point (its simulation, margins, constraints and score).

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

Objectives (minimised, both divided by the grid best's value so that the
simplex tolerances mean the same for both): ``F`` of Eq. 14, or ``itae``,
the ITAE of the speed error over the load window, the ``itae_load`` metric
(integral of t |n_ref - n| dt from the load step, r/min s^2), a physically
meaningful measure of disturbance rejection with no arbitrary weights.  The
constraints are :class:`spmsm.studies.constraints.Constraints`.  The search
itself is :mod:`spmsm.studies.optimize`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import pandas as pd

from spmsm.paper import inputs
from spmsm.control import tuning
from spmsm.model.parameters import Parameters
from spmsm.sim import status
from spmsm.sim.batch import simulate_batch
from spmsm.sim.run import REPORTED_METRICS
from spmsm.studies.constraints import (CHECKED_COLUMNS, ROBUST, Constraints, reading_params,
                                      slacks, violation)
from spmsm.studies.stability_map import MARGIN_COLUMNS, gain_margins, stability_map

OBJECTIVES = {"F": "F", "itae": "itae_load"}
"""Objective name -> metric column."""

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

METRIC_COLUMNS = REPORTED_METRICS

SEARCH_DIGITS = 10
"""Significant digits of every simulated metric and margin the search sees
(:meth:`Evaluator.records`).  The search amplifies differences in the last
bits of a simulation: with the book's budget, noise of 1e-14 relative on
the metrics moves the F optimum's Kpi by 0.4 % and the number of
simulations from 264 to 274, which is how another CPU, libm or BLAS gives
other gains.  At 10 digits the five seeds of the book's convergence check
keep their paths bit for bit under noise of 1e-14 and 1e-15.  Fewer digits
starve the local search: near the optimum a forward difference of F
(:data:`spmsm.studies.optimize.FD_STEP` = 1e-4) is about 1e-8 of F, and at
8 digits one seed of five stalled 0.25 % above the others."""

def search_value(v):
    """A float as the search sees it: :data:`SEARCH_DIGITS` significant
    digits (decimal rounding, the same on every machine); other values
    (statuses, flags, NaN, inf) unchanged."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (float, np.floating)):
        return v
    v = float(v)
    return float(f"{v:.{SEARCH_DIGITS}g}") if math.isfinite(v) else v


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


_INPUT_COLUMNS = frozenset((*VARIABLES, "Kpi", "Kii", "Kpw", "Kiw"))
"""The columns of a record that are the point itself, not what was simulated."""


@dataclass
class Evaluator:
    """Simulates and scores decision vectors, in batches, and keeps every
    evaluation (``history``) for the Pareto front and the report.

    ``method``: ``"penalty"`` scores a point by its objective plus
    :data:`PENALTY` (1 + violation) when infeasible (:meth:`evaluate`);
    ``"feasibility"`` scores it by its objective alone and gives its
    constraints as slacks (:meth:`slacks`), and computes the margins of a run
    that does not settle too (they are what leads back to the feasible set).
    ``score``: the objective divided by ``reference_value``.  Every simulated
    metric and margin is kept as the search sees it (:func:`search_value`).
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
            rec = {c: (x if c in _INPUT_COLUMNS else search_value(x)) for c, x in rec.items()}
            v = violation(rec, self.params.motor.iq_max, self.constraints)
            rec["violation"] = v
            rec["feasible"] = v == 0.0
            objective = rec[column] / search_value(self.reference_value)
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
