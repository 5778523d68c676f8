"""Robustness beyond Table 6: worst case in the perturbation box, Monte Carlo
over it, and the finite-element inductances.

The paper perturbs one plant value at a time (Table 6) plus one "combined"
case, and says itself that the combination "is treated as a parameter
combination rather than a strict worst case" (Section 5.2).  This module asks
the questions that sentence leaves open:

* :func:`worst_case` — which plant inside the paper's box of perturbations
  gives the largest load drop (Eq. 15) and which the longest recovery, and
  how much worse than the combined case are they;
* :func:`montecarlo` — how the Table 5 metrics are distributed when the plant
  is drawn at random from that box;
* :func:`fe_inductance_study` — what happens with the inductances the paper's
  own Maxwell check gives (Table 3: L_d = 13.0 mH, L_q = 14.1 mH), first with
  the controllers tuned for 8.2 mH, then with controllers re-tuned for them.

Perturbations are factors on the plant only (see :mod:`spmsm.simulate`); the
controller keeps the nominal values of ``params`` for its decoupling.  Every
batch goes through :func:`spmsm.sim.scaleout.run_rows_chunked`, so ``workers``,
``scheduler``, ``progress`` and ``chunk_size`` (the ``**scale`` options) never
change a number.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from spmsm.paper import inputs
from spmsm.studies import tables as studies
from spmsm.control import tuning
from spmsm.studies.schemes import SCHEMES, scheme
from spmsm.model.parameters import ParameterError, Parameters
from spmsm.sim.scaleout import run_rows_chunked
from spmsm.sim import status
from spmsm.sim.run import (REPORTED_METRICS, TABLE5_METRICS, Perturbation, check_perturbation,
                           scenario_rows)

METRIC_COLUMNS = REPORTED_METRICS
"""The metrics reported per scenario (:data:`spmsm.sim.run.REPORTED_METRICS`)."""

OBJECTIVES = ("load_drop_rpm", "recovery_time_s")
"""What :func:`worst_case` maximises: load drop, r/min, and recovery time, s
(both of Eq. 15 / Section 4)."""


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

    def as_dict(self) -> dict[str, list[float]]:
        return {n: [float(lo), float(hi)] for n, (lo, hi) in self.ranges.items()}


PAPER_BOX = Box(dict(inputs.PERTURBATION_RANGES))
"""The span of Table 6's single perturbations: R_s +-20 %, L_d and L_q
together +-20 %, psi_f -10 %, J +50 % (the combined case
:data:`spmsm.studies.tables.COMBINED` is one of its corners)."""


# -- running many plants -------------------------------------------------------
def _run_plants(params: Parameters, gains: Sequence[tuning.Gains],
                perturbs: Sequence[Perturbation], label: str, **scale) -> pd.DataFrame:
    rows = scenario_rows(params, list(gains), list(perturbs))
    scale.setdefault("label", label)
    return run_rows_chunked(params, rows, **scale)


def _metrics_dict(row: Mapping[str, Any]) -> dict[str, Any]:
    """Status and :data:`METRIC_COLUMNS` of one result row (NaN where undefined)."""
    out: dict[str, Any] = {"status": str(row["status"])}
    for k in METRIC_COLUMNS:
        out[k] = float(row[k])
    return out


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

    grid = box.grid(points)
    extra = [dict(studies.COMBINED), {}]
    res = _run_plants(params, [gains] * (len(grid) + 2),
                      [box.perturbation(x) for x in grid] + extra,
                      f"worst case {scheme_name}: grid", **scale)
    combined_row, nominal_row = res.iloc[-2], res.iloc[-1]
    grid_res = res.iloc[:-2].reset_index(drop=True)
    combined = {"factors": dict(studies.COMBINED), "metrics": _metrics_dict(combined_row)}
    nominal = _metrics_dict(nominal_row)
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
                r = _run_plants(params, [gains] * len(flat),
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
            metrics=_metrics_dict(best_row), value=float(best_v),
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


# -- Monte Carlo -------------------------------------------------------------------
def distribution(box: Box = PAPER_BOX) -> str:
    """The Monte Carlo distribution over ``box``, in words."""
    axes = ", ".join(f"{n} ~ U({lo:g}, {hi:g})" for n, (lo, hi) in box.ranges.items())
    return (f"independent uniform factors over each range of the box: {axes} "
            f"(Ldq: one factor for L_d and L_q together); all drawn up front as one "
            f"(samples x {len(box.names)}) array by numpy.random.default_rng(seed)"
            f".uniform, row by row; the same plants for every scheme")


MC_DISTRIBUTION = distribution(PAPER_BOX)
"""For the paper's box: Rs ~ U(0.8, 1.2), Ldq ~ U(0.8, 1.2), psi_f ~
U(0.9, 1.0), J ~ U(1.0, 1.5), independent."""

SUMMARY_STATS = ("p5", "median", "p95")


@dataclass
class MonteCarlo:
    """A Monte Carlo run.

    ``frame``: one row per (scheme, sample) — ``sample``, ``scheme``, the
    box's factors, ``status`` and :data:`METRIC_COLUMNS`, NaN where undefined;
    ``summary``: per scheme the 5th percentile, median and 95th percentile
    of every metric over the runs where it is defined, and the shares of
    unstable and not-settled runs (see :func:`summarise`).
    """

    frame: pd.DataFrame
    summary: dict[str, Any]
    wall_time_s: float = field(default=math.nan)


def draw_plants(samples: int, seed: int, box: Box = PAPER_BOX) -> np.ndarray:
    """The Monte Carlo plants: shape (samples, len(box.names)), see
    :func:`distribution`.  Rows are drawn in order, so the first ``k``
    plants of a larger draw with the same seed are the plants of a draw of
    ``k``."""
    check_samples(samples)
    check_seed(seed)
    rng = np.random.default_rng(seed)
    d = len(box.names)
    return rng.uniform(box.low, box.high, size=(samples, d))


def check_samples(samples: Any) -> int:
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ParameterError(f"option 'samples' must be a whole number >= 1 (got {samples!r})")
    return int(samples)


def check_seed(seed: Any) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"option 'seed' must be a whole number >= 0 (got {seed!r})")
    return int(seed)


def montecarlo(params: Parameters, samples: int, seed: int, box: Box = PAPER_BOX,
               schemes: Sequence[str] = SCHEMES, **scale) -> MonteCarlo:
    """``samples`` random plants from ``box`` (:func:`distribution`), each
    under every scheme of ``schemes`` (gains from ``params``).

    The plants are drawn before anything runs and the runs are independent,
    so the same seed gives the same frame whatever ``workers``,
    ``scheduler`` or ``chunk_size``.  Returns a :class:`MonteCarlo`; its
    frame is ordered by scheme, then sample.
    """
    x = draw_plants(samples, seed, box)
    gains = [scheme(name, params) for name in schemes]
    perturbs = [box.perturbation(row) for row in x]
    t0 = time.perf_counter()
    res = _run_plants(params, [g for g in gains for _ in perturbs], perturbs * len(gains),
                      "monte carlo", **scale)
    wall = time.perf_counter() - t0
    head = pd.DataFrame({"sample": np.tile(np.arange(samples), len(gains)),
                         "scheme": np.repeat(list(schemes), samples)})
    facs = pd.DataFrame(np.tile(x, (len(gains), 1)), columns=list(box.names))
    frame = pd.concat([head, facs, res[["status", *METRIC_COLUMNS]]], axis=1)
    summary = summarise(frame)
    summary.update({"samples": samples, "seed": seed, "runs": len(frame),
                    "distribution": distribution(box), "box": box.as_dict()})
    return MonteCarlo(frame, summary, wall)


def summarise(frame: pd.DataFrame, metrics: Sequence[str] = METRIC_COLUMNS) -> dict[str, Any]:
    """Per scheme: ``share_limited``, ``share_not_settled``, ``share_not_reached``,
    ``share_unstable`` (fractions of the runs) and for each metric
    ``{"p5", "median", "p95"}`` over the runs where it is defined (NaN if it
    is defined nowhere), plus ``n`` of them.
    Percentiles by linear interpolation (``numpy.percentile``)."""
    out: dict[str, Any] = {"schemes": {}}
    for name, g in frame.groupby("scheme", sort=False):
        s: dict[str, Any] = {
            "runs": len(g),
            **{f"share_{name}": float((g["status"] == name).mean())
               for name in status.STATUSES if name != status.OK},
        }
        for m in metrics:
            v = g[m].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            if len(v):
                p5, med, p95 = np.percentile(v, [5, 50, 95])
                s[m] = {"p5": float(p5), "median": float(med), "p95": float(p95), "n": len(v)}
            else:
                s[m] = {"p5": math.nan, "median": math.nan, "p95": math.nan, "n": 0}
        out["schemes"][str(name)] = s
    return out


# -- the finite-element inductances ------------------------------------------------
FE_VARIANTS = ("paper", "fe_plant", "fe_retuned")
"""``paper``: plant and controllers at the parameters' inductances (8.2 mH);
``fe_plant``: plant with the Maxwell values, controllers as tuned for
8.2 mH (tuning and decoupling), a pure plant mismatch; ``fe_retuned``:
parameters with the Maxwell values, so matched gains (Eq. 13) and the
decoupling follow them."""


@dataclass
class FEStudy:
    """Tables 5 and 6 under each of :data:`FE_VARIANTS`.

    ``table5``: index (``variant``, ``scheme``), columns ``status`` and the
    Table 5 metrics; ``table6``: index (``variant``, ``case``), Table 6's
    columns; ``gains``: index (``variant``, ``scheme``), Kpi V/A, Kii V/(A s),
    Kpw A s/rad, Kiw A/rad; ``Ld``, ``Lq``: the Maxwell values used, H.
    """

    table5: pd.DataFrame
    table6: pd.DataFrame
    gains: pd.DataFrame
    Ld: float
    Lq: float


def _compose(a: Perturbation, b: Perturbation) -> dict[str, float]:
    """Two perturbations applied together (their factors multiply)."""
    fa, fb = check_perturbation(a), check_perturbation(b)
    return {k: fa.get(k, 1.0) * fb.get(k, 1.0) for k in sorted(set(fa) | set(fb))}


def fe_inductance_study(params: Parameters, Ld: float | None = None,
                        Lq: float | None = None) -> FEStudy:
    """Tables 5 and 6 with the Maxwell inductances of Table 3 (H).

    ``Ld``, ``Lq`` default to the motor's own inductances times the paper's
    Maxwell-to-control ratios (:data:`spmsm.paper.inputs.MAXWELL_RATIO`:
    13.0/8.2 and 14.1/8.2), which are the Maxwell values themselves for the
    paper's motor.

    (a) ``fe_plant``: the plant's L_d, L_q multiplied by ``Ld / params.Ld``
    and ``Lq / params.Lq`` (13.0/8.2 and 14.1/8.2 for the paper), the
    controllers unchanged; Table 6's cases are applied on top of that plant.
    (b) ``fe_retuned``: ``params`` with L_d, L_q set to the Maxwell values,
    so the matched current gains of Eq. 13 become Kpi = 0.5 L_q/Tsi
    (70.5 V/A) and Kii = Kpi R_s/L_q = 0.5 R_s/Tsi (14250 V/(A s),
    unchanged), the speed-loop gains (J, K_t only) stay, and the
    decoupling of Eq. 5-6 uses the new values; the optimised scheme is the
    matched one times the paper's sweep scales.  The plant is salient
    (L_d < L_q), and the plant keeps the reluctance term of Eq. 7; with
    i_d ~ 0 it contributes little.  ``paper``: the baseline at ``params``.

    What it means for the paper's conclusions.  Computed with this function
    at the paper's parameters (``tests/test_robustness.py`` checks the
    ordering claims through :func:`fe_findings`):

    * ``fe_plant``: the 8.2 mH controllers on the 13.0/14.1 mH plant stay
      stable and settled, and Table 5's ranking holds (matched beats manual,
      optimised beats matched, on load drop and on recovery).  The load drops
      grow: manual 191.3 -> 200.2 r/min (+4.7 %), matched 109.6 -> 118.0
      (+7.6 %), optimised 93.6 -> 104.6 (+11.7 %); recovery gets slightly
      shorter (matched 7.74 -> 7.30 ms) and the i_q error larger (matched
      0.146 -> 0.207 A).  The current loop tuned for 8.2 mH has only
      8.2/14.1 = 0.58 of its design crossover on this plant.
    * ``fe_retuned`` (matched Kpi 41 -> 70.5 V/A): the matched drop comes
      back only part of the way, to 114.7 r/min (+4.6 % over ``paper``),
      optimised 102.8 (+9.9 %).  The reason is the voltage limit, not the
      tuning: the matched and optimised controllers already reach the
      linear-SVPWM limit Vdc/sqrt(3) = 311.8 V in the load transient
      (``u_peak_V``), and 1.7 times the inductance needs 1.7 times the
      voltage for the same di/dt.  (With Vdc raised to 2000 V the re-tuned
      matched drop is 107.10 r/min against 107.15 for 8.2 mH.)  The manual
      scheme changes only through its decoupling: 200.2 vs 199.9 r/min.
    * Table 6's conclusion (matched keeps the smaller drop and the shorter
      recovery in every case) holds in all three variants.

    So the paper's comparative conclusions do not depend on which of its two
    inductance values is right, while its absolute drops would be 5-12 %
    larger with the Maxwell values, more so for the faster schemes because
    they are the ones that meet the voltage limit.
    """
    Ld = params.motor.Ld * inputs.MAXWELL_RATIO["Ld"] if Ld is None else Ld
    Lq = params.motor.Lq * inputs.MAXWELL_RATIO["Lq"] if Lq is None else Lq
    for name, v in (("Ld", Ld), ("Lq", Lq)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ParameterError(f"parameter '{name}' must be a positive inductance in H (got {v!r})")
    m = params.motor
    fe = {"Ld": Ld / m.Ld, "Lq": Lq / m.Lq}
    retuned = params.updated({"Ld": Ld, "Lq": Lq})

    t5 = {
        "paper": studies.table5(params),
        "fe_plant": studies.schemes_metrics(params, fe)[["status", *TABLE5_METRICS]],
        "fe_retuned": studies.table5(retuned),
    }
    t6 = {
        "paper": studies.table6(params),
        "fe_plant": studies.table6(params, {name: _compose(fe, case) for name, case
                                            in studies.PERTURBATION_CASES.items()}),
        "fe_retuned": studies.table6(retuned),
    }
    gains = {"paper": studies.table4(params), "fe_plant": studies.table4(params),
             "fe_retuned": studies.table4(retuned)}
    return FEStudy(table5=pd.concat(t5, names=["variant"]),
                   table6=pd.concat(t6, names=["variant"]),
                   gains=pd.concat(gains, names=["variant"]), Ld=Ld, Lq=Lq)


def fe_findings(study: FEStudy) -> dict[str, bool]:
    """The ordering claims of :func:`fe_inductance_study`'s docstring, as
    computed booleans per variant: every run settled, matched beats manual
    and optimised beats matched on drop and recovery (Table 5), and matched
    beats manual in every Table 6 case."""
    out: dict[str, bool] = {}
    for v in FE_VARIANTS:
        t5, t6 = study.table5.loc[v], study.table6.loc[v]
        out[f"{v}: all settled"] = bool(status.is_valid(t5["status"]).all()
                                        and status.is_valid(t6["manual_status"]).all()
                                        and status.is_valid(t6["matched_status"]).all())
        for m in ("load_drop_rpm", "recovery_time_s"):
            out[f"{v}: matched < manual, {m}"] = bool(t5.loc["matched", m] < t5.loc["manual", m])
            out[f"{v}: optimized < matched, {m}"] = bool(t5.loc["optimized", m]
                                                         < t5.loc["matched", m])
        out[f"{v}: Table 6 matched < manual drop, every case"] = bool(
            (t6["matched_drop_rpm"] < t6["manual_drop_rpm"]).all())
        out[f"{v}: Table 6 matched < manual recovery, every case"] = bool(
            (t6["matched_recovery_s"] < t6["manual_recovery_s"]).all())
    return out
