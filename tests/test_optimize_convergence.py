"""The optimiser converges: the feasibility-rule method
(differential evolution with the constraints as ``NonlinearConstraint``,
then SLSQP on the margins) gives the same optimum from every seed.

The test runs three seeds at a reduced budget, stated in :data:`BUDGET`:
differential evolution with 3 members per variable (12) for 2
generations, then at most 240 simulations of SLSQP from 2 starts (120
each), on a coarse start map of 8 x 6 points: about 280 simulations per
seed, each under the paper's and the practice reading (about 9 s for the
three on two cores with one BLAS thread; the margins' small matrices take
2-4 times longer with several BLAS threads on a loaded machine).

Measured at this budget (paper's motor, F, delay-robust constraints):
seeds 1-3 agree to 1.0e-5 in F and 0.30 % (Kpi), 0.09 % (Kpw), 0.04 % (Kii),
0.02 % (Kiw); five seeds (1-5) to 2.5e-5 and 0.45 % (Kpi), seeds 6-10 to
4e-5 and 0.5 %; every seed on the same two binding constraints.  The
tolerances below are a little above the five seeds' spread.  With 200
SLSQP simulations instead of 240 one seed in five ends in the other local
optimum (rho_i on its lower bound, F 6 % higher): the budget is not far
above what convergence needs.  The full budget (the command's defaults: 10
members per variable, 30 generations, 250 SLSQP simulations from 3 starts,
a 16 x 12 start map), five seeds: 3e-5 in F, 0.4 % in Kpi.
"""

from __future__ import annotations

import functools

import pytest

from spmsm.control import loops, margins, tuning
from spmsm.model.parameters import PAPER
from spmsm.sim.run import simulate
from spmsm.studies import gain_space, seed_study
from spmsm.studies import optimize as opt

SEEDS = (1, 2, 3)
BUDGET = dict(popsize=3, maxiter=2, polish_evals=240, local_starts=2, coarse=(8, 6))
"""The reduced budget of this test (see the module text)."""

F_TOLERANCE = 3e-5
"""Spread of F over the seeds, (max - min) / median, allowed at :data:`BUDGET`
(measured: 1.7e-5 for these seeds, 2.8e-5 for the book's five; the target: 1e-2)."""
GAIN_TOLERANCE = 0.007
"""Spread of each gain allowed at :data:`BUDGET` (measured: 0.50 % in Kpi, the
least determined gain, for these seeds, 0.89 % for the book's five; the
target: 5 %)."""


@functools.lru_cache(maxsize=None)
def study() -> seed_study.SeedStudy:
    return seed_study.optimize_seeds(PAPER, "F", seeds=SEEDS, method="feasibility", **BUDGET)


def test_the_seeds_agree_on_the_optimum():
    s = study()
    assert s.seeds == SEEDS and len(s.table) == len(SEEDS)
    assert s.table["feasible"].all()
    assert s.spread["F"] <= F_TOLERANCE, s.table
    for g in seed_study.GAIN_NAMES:
        assert s.spread[g] <= GAIN_TOLERANCE, (g, s.table)
    assert s.agrees()                                  # the 1 % / 5 % target
    # the same constraints bind at every seed's optimum: the current and the
    # speed loop's phase margins under the practice reading
    binding = {tuple(opt.report(r, PAPER)["optimum"]["binding_constraints"]) for r in s.results}
    assert binding == {("pm_current_deg@practice >= 45", "pm_speed_deg@practice >= 45")}


def test_converged_optimum_meets_its_constraints():
    """The first seed's optimum meets the constraints with the margins of
    margins.stability_margins and has the metrics of a fresh simulation;
    every seed's lies inside the widened box, on none of its bounds, and
    every local search that finished ended on a feasible point."""
    s = study()
    r = s.results[0]
    best = r.best
    g = tuning.Gains(*(float(best[k]) for k in seed_study.GAIN_NAMES))
    assert gain_space.search_value(simulate(PAPER, g).metrics["F"]) == best["F"]   # as the search saw it
    for reading in ("paper", "practice"):
        p = PAPER.updated({"reading": reading})
        assert simulate(p, g).status in ("ok", "limited")
        for loop, open_loop in (("current", loops.current_open_loop(p, g)),
                                ("speed", loops.speed_open_loop(p, g))):
            _, pm, _, gm = margins.stability_margins(open_loop)
            assert pm >= 45.0 - 0.05 and gm >= 6.0
            assert best[f"pm_{loop}_deg@{reading}"] >= 45.0
            assert best[f"ms_{loop}@{reading}"] <= 2.0
    for r in s.results:
        assert r.method == "feasibility" and r.bounds == gain_space.WIDE_BOUNDS
        assert opt.bounds_hit(r.best, bounds=r.bounds) == []
        assert all(loc["feasible"] for loc in r.local if loc["end"] is not None)
