"""The paper's box of plant perturbations (the span of Table 6's single
cases) and how the robustness studies run many plants through it.

Perturbations are factors on the plant only; the controller keeps the
nominal values of ``params`` for its decoupling.  Every batch goes through
:func:`spmsm.sim.scaleout.run_rows_chunked`, so ``workers``, ``scheduler``,
``progress`` and ``chunk_size`` (the ``**scale`` options) never change a
number.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from spmsm.paper import inputs
from spmsm.control import tuning
from spmsm.model.parameters import ParameterError, Parameters
from spmsm.sim.scaleout import run_rows_chunked
from spmsm.sim.run import (FE_SKIP_REASON, REPORTED_METRICS, Perturbation, check_perturbation,
                           replaced_by_map, scenario_rows)

METRIC_COLUMNS = REPORTED_METRICS
"""The metrics reported per scenario (:data:`spmsm.sim.run.REPORTED_METRICS`)."""



# -- the box ------------------------------------------------------------------
@dataclass(frozen=True)
class Box:
    """A box of plant perturbation factors: ``{name: (low, high)}``.

    Names are perturbation names of :mod:`spmsm.simulate` (``Ldq`` moves L_d
    and L_q together).  Factors are dimensionless multipliers of the plant's
    nominal values.
    """

    ranges: Mapping[str, tuple[float, float]]

    def __post_init__(self) -> None:
        if not self.ranges:
            raise ParameterError("a perturbation box needs at least one factor")
        for name, (lo, hi) in self.ranges.items():
            check_perturbation({name: lo})
            check_perturbation({name: hi})
            if not lo <= hi:
                raise ParameterError(f"perturbation box '{name}': low {lo} exceeds high {hi}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.ranges)

    @property
    def low(self) -> np.ndarray:
        return np.array([self.ranges[n][0] for n in self.names], dtype=float)

    @property
    def high(self) -> np.ndarray:
        return np.array([self.ranges[n][1] for n in self.names], dtype=float)

    def grid(self, points: int) -> np.ndarray:
        """Every combination of ``points`` equally spaced factors per axis,
        ends included (so the box's corners are in it); shape (points^d, d)."""
        axes = [np.linspace(lo, hi, points) for lo, hi in zip(self.low, self.high)]
        return np.array(list(itertools.product(*axes)), dtype=float).reshape(-1, len(axes))

    def corners(self) -> np.ndarray:
        """The 2^d corners of the box, shape (2^d, d)."""
        return np.array(list(itertools.product(*zip(self.low, self.high))), dtype=float)

    def clip(self, x: np.ndarray) -> np.ndarray:
        return np.clip(x, self.low, self.high)

    def perturbation(self, x: Sequence[float]) -> dict[str, float]:
        """Factors ``x`` (in the order of :attr:`names`) as a perturbation."""
        return {n: float(v) for n, v in zip(self.names, x)}

    def for_plant(self, params) -> "Box":
        """This box for the plant of ``params``: with ``plant=fe`` without
        the axes the flux map replaces (Ldq, Ld, Lq, psi_f; see
        :data:`spmsm.sim.run.FE_SKIP_REASON`), so R_s and J stay; with
        ``plant=dq`` itself."""
        if not params.plant.fe:
            return self
        kept = {n: r for n, r in self.ranges.items() if not replaced_by_map({n: r[0]})}
        if not kept:
            raise ParameterError(f"{FE_SKIP_REASON}; the box has no other axis")
        return Box(kept)

    def as_dict(self) -> dict[str, list[float]]:
        return {n: [float(lo), float(hi)] for n, (lo, hi) in self.ranges.items()}


PAPER_BOX = Box(dict(inputs.PERTURBATION_RANGES))
"""The span of Table 6's single perturbations: R_s +-20 %, L_d and L_q
together +-20 %, psi_f -10 %, J +50 % (the combined case
:data:`spmsm.studies.tables.COMBINED` is one of its corners)."""


# -- running many plants -------------------------------------------------------
def run_plants(params: Parameters, gains: Sequence[tuning.Gains],
                perturbs: Sequence[Perturbation], label: str, **scale) -> pd.DataFrame:
    rows = scenario_rows(params, list(gains), list(perturbs))
    scale.setdefault("label", label)
    return run_rows_chunked(params, rows, **scale)


def metrics_dict(row: Mapping[str, Any]) -> dict[str, Any]:
    """Status and :data:`METRIC_COLUMNS` of one result row (NaN where undefined)."""
    out: dict[str, Any] = {"status": str(row["status"])}
    for k in METRIC_COLUMNS:
        out[k] = float(row[k])
    return out


TWO_SIDED_RANGES: dict[str, tuple[float, float]] = {"Rs": (0.8, 1.2), "J": (0.5, 2.0),
                                                   "psi_f": (0.9, 1.1)}
"""The two-sided box's fixed ranges: R_s as the paper's, the inertia from half
to twice (a lighter load raises a delayed loop's crossover, a heavier one
slows it), the magnet flux +-10 % (stronger magnets too, not only weaker)."""


def two_sided_box(params: Parameters, fe_result) -> Box:
    """A box of plant perturbations on both sides of the nominal plant:
    :data:`TWO_SIDED_RANGES`, and L_d, L_q together from the open
    finite-element model's own range (``fe_result``: a
    :class:`spmsm.fe.study.FEResult` of the paper's motor, e.g.
    ``spmsm.studies.cache.run_fe(PAPER, FEParams())``; its frozen-
    permeability Ld and Lq from no load to twice the rated current on each
    axis) relative to the paper's control value, up to 1 (the controller's
    own value).  (The FE result is an argument, not looked up here, so that
    this module and the robustness studies built on it reach no cached
    study by name: they are keyed on their own code,
    :data:`spmsm.studies.cache.CLOSURE_KEYED_MODULES`.)"""
    values = [v for row in fe_result.inductance["rows"] for v in (row["Ld_H"], row["Lq_H"])]
    low = min(values) / inputs.CONTROL_INDUCTANCE
    high = max(1.0, max(values) / inputs.CONTROL_INDUCTANCE)
    return Box({**TWO_SIDED_RANGES, "Ldq": (low, high)})
