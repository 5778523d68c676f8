"""How large the book's searches are: the study budget.

Chapter 07 ("Beyond the paper's grid") and the key findings of the intro run
a stability map, an optimiser, worst-case searches and a Monte Carlo whose
sizes are a choice, not a result; the finite-element chapters run grid
checks and sweeps that a first look at a motor can leave out.  :data:`FULL` is the book's; :data:`REDUCED`
is a quick look (a user's first run of the book with another motor, the
tests), and a chapter computed with it says so on its page.  The notebooks
take the budget by name from their parameter ``study_budget``
(``python -m spmsm book --budget reduced``).
"""

from __future__ import annotations

from dataclasses import dataclass

from spmsm.model.parameters import ParameterError


@dataclass(frozen=True)
class StudyBudget:
    """Sizes of the searches of chapter 07 and the key findings (counts)."""

    name: str
    map_speed_points: int = 50
    """Speed-loop scales of the stability map, 0.2-4 evenly spaced."""
    map_current_points: int = 40
    """Current-loop scales of the stability map, 0.4-3 evenly spaced."""
    opt_popsize: int = 3
    """Differential evolution: population, members per variable."""
    opt_maxiter: int = 2
    """Differential evolution: generations at most."""
    opt_polish_evals: int = 240
    """The local search after it (SLSQP): simulations at most, shared by its starts."""
    opt_local_starts: int = 2
    """Starts of the local search."""
    opt_method: str = "feasibility"
    """Constraint handling of :func:`spmsm.studies.optimize.optimize`: feasibility rules
    (it converges: chapter 07b's five seeds agree to 3e-5 in F and 0.9 % in every
    gain at this budget; ``tests/test_optimize_convergence.py`` checks it on fewer seeds)."""
    opt_seeds: tuple[int, ...] = (1, 2, 3, 4, 5)
    """The seeds of the convergence check the chapter shows."""
    opt_coarse_speed: int = 8
    """Coarse start map of the optimiser: speed scales."""
    opt_coarse_current: int = 6
    """Coarse start map of the optimiser: current scales."""
    opt_seed: int = 1
    """Seed of the optimiser."""
    worst_points: int = 5
    """Worst-case search: grid points per axis of the perturbation box."""
    worst_starts: int = 3
    """Worst-case search: refinements started from the worst grid points."""
    worst_rounds: int = 4
    """Worst-case search: refinement rounds."""
    mc_samples: int = 2000
    """Monte Carlo: random plants per scheme."""
    mc_seed: int = 2024
    """Monte Carlo: seed of the draw."""
    fe_checks: bool = True
    """The finite-element chapters' checks: each flux map against one of twice
    its density (minutes of FE: up to 13 x 17 x 120 solves) and the FE
    model's sweeps over geometry and sampling (cogging sweep, sensitivity
    ranges, inverse calibration, load sampling)."""

    @property
    def reduced(self) -> bool:
        """True for any budget but the book's own (:data:`FULL`)."""
        return self != FULL

    def optimizer(self, seed: bool = True) -> dict:
        """The keyword arguments of :func:`spmsm.studies.optimize.optimize`
        (without ``seed`` for :func:`~spmsm.studies.seed_study.optimize_seeds`)."""
        out = dict(popsize=self.opt_popsize, maxiter=self.opt_maxiter,
                   polish_evals=self.opt_polish_evals, method=self.opt_method,
                   local_starts=self.opt_local_starts,
                   coarse=(self.opt_coarse_speed, self.opt_coarse_current))
        if seed:
            out["seed"] = self.opt_seed
        return out

    def worst_case(self) -> dict:
        """The keyword arguments of :func:`spmsm.studies.worst_case.worst_cases`."""
        return dict(points=self.worst_points, starts=self.worst_starts,
                    rounds=self.worst_rounds)

    def describe(self) -> str:
        """The sizes in words, for the note on a page computed with it."""
        return (f"a stability map of {self.map_speed_points} × {self.map_current_points} "
                f"points, differential evolution with {self.opt_popsize} members per "
                f"variable for at most {self.opt_maxiter} generations and "
                f"{self.opt_polish_evals} local-search simulations from "
                f"{self.opt_local_starts} start{'' if self.opt_local_starts == 1 else 's'}, "
                f"{len(self.opt_seeds)} seeds, worst-case grids of "
                f"{self.worst_points} points per axis with {self.worst_rounds} refinement "
                f"round{'' if self.worst_rounds == 1 else 's'}, and {self.mc_samples} "
                f"Monte Carlo plants")

    def describe_fe(self) -> str:
        """What the finite-element chapters leave out at this budget, in words."""
        return ("" if self.fe_checks else
                "without the grid checks of the flux maps (each map against one of twice "
                "its density) and without the FE sweeps over geometry and sampling (cogging "
                "sweep, sensitivity ranges, inverse calibration, load sampling)")


FULL = StudyBudget("full")
"""The book's budget: the numbers of the committed chapters."""

REDUCED = StudyBudget("reduced", map_speed_points=12, map_current_points=10,
                      opt_popsize=3, opt_maxiter=2, opt_polish_evals=40, opt_local_starts=1,
                      opt_seeds=(1, 2), opt_coarse_speed=4, opt_coarse_current=3,
                      worst_points=3, worst_starts=1, worst_rounds=1, mc_samples=200,
                      fe_checks=False)
"""A quick look, about a tenth of the work: coarser map, shorter searches,
fewer random plants, the finite-element chapters without their grid checks
and sweeps (a motor's own FE results are computed from nothing).  Its numbers are those of smaller searches, not the
book's."""

BUDGETS = {b.name: b for b in (FULL, REDUCED)}
"""The budgets by name."""


def budget(name: str) -> StudyBudget:
    """The budget called ``name`` (:data:`BUDGETS`); a one-line
    :class:`~spmsm.model.parameters.ParameterError` for another name."""
    try:
        return BUDGETS[name]
    except (KeyError, TypeError):
        raise ParameterError(f"parameter 'study_budget' must be one of "
                             f"{', '.join(BUDGETS)} (got {name!r})") from None
