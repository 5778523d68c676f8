"""The numbers behind the key findings of the book's first page.

Everything here is computed through the cached studies
(:mod:`spmsm.studies.cache`) with the same arguments as the chapters that
show them (Tables 4-6, the sweeps of chapter 06, the readings of the audit,
the finite-element inductances and the Monte Carlo of chapter 07, at the
same :mod:`study budget <spmsm.studies.budget>`), so a book build computes
each of them once.  :mod:`spmsm.report.findings` puts them into words.

* :func:`paper_tables` -- our Tables 4, 5 and 6 (to set beside the printed ones);
* :func:`conclusions` -- the paper's comparative conclusions, as percentages;
* :func:`sweep_findings` -- the best point of the paper's grid and of the
  wider grid of chapter 06;
* :func:`start_time_fit`, :func:`iq_error_fit` -- how the readings of the two
  columns that do not reproduce compare with the printed values;
* :func:`fe_findings`, :func:`montecarlo_findings` -- beyond the paper.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from spmsm.control.loops import LoopMargins, current_margins
from spmsm.control.tuning import Gains
from spmsm.model.parameters import READINGS, Parameters
from spmsm.paper.compare import deviation_pct
from spmsm.studies import cache
from spmsm.studies import fe_inductance
from spmsm.studies.budget import FULL, StudyBudget
from spmsm.studies.schemes import ALL_SCHEMES
from spmsm.studies.sweep import WIDE_CURRENT_SCALES, WIDE_SPEED_SCALES, sweep_best


def paper_tables(params: Parameters) -> dict[str, pd.DataFrame]:
    """Our ``"Table 4"`` (gains), ``"Table 5"`` (nominal test) and
    ``"Table 6"`` (perturbed plants) for ``params``."""
    return {"Table 4": cache.table4(params), "Table 5": cache.table5(params),
            "Table 6": cache.table6(params)}


@dataclass(frozen=True)
class Conclusions:
    """Table 5's comparison of the schemes.  ``matched_vs_manual_pct`` and
    ``optimized_vs_matched_pct``: how much smaller (%) the second scheme's
    ``load_drop_rpm`` and ``recovery_time_s`` are than the first's;
    ``holds``: matched beats manual and optimised beats matched on both."""

    matched_vs_manual_pct: dict[str, float]
    optimized_vs_matched_pct: dict[str, float]
    holds: bool


def conclusions(params: Parameters) -> Conclusions:
    """The paper's conclusions from our Table 5 (:class:`Conclusions`)."""
    t5 = cache.table5(params)
    m, c, o = (t5.loc[s] for s in ("manual", "matched", "optimized"))
    quantities = ("load_drop_rpm", "recovery_time_s")
    return Conclusions(
        matched_vs_manual_pct={q: float((1 - c[q] / m[q]) * 100) for q in quantities},
        optimized_vs_matched_pct={q: float((1 - o[q] / c[q]) * 100) for q in quantities},
        holds=bool(all(c[q] < m[q] and o[q] < c[q] for q in quantities)))


@dataclass(frozen=True)
class SweepFindings:
    """The best points (rows of :func:`spmsm.studies.sweep.sweep`) of the
    paper's grid (``grid_best``, on ``grid_shape`` = speed x current scales)
    and of chapter 06's wider grid (``wide_best``); ``at_corner``: the
    grid's best is its corner of the largest scales of both loops;
    ``wide_below_grid_pct``: how much lower F is at the wider grid's best;
    ``wide_current_margins``: the wider grid's best gains' current-loop
    :class:`~spmsm.control.loops.LoopMargins` under each reading
    (reading -> margins), since F (Eq. 14) holds no stability margin and
    its least value may sit near the current loop's stability limit;
    ``wide_kpi_tsi_per_L``: that point's Kpi Tsi / Lq, against about 2 at
    the discrete loop's limit (modulus optimum: 1/3)."""

    grid_best: pd.Series
    grid_shape: tuple[int, int]
    at_corner: bool
    wide_best: pd.Series
    wide_below_grid_pct: float
    wide_current_margins: dict[str, LoopMargins]
    wide_kpi_tsi_per_L: float


def sweep_findings(params: Parameters) -> SweepFindings:
    """:class:`SweepFindings` from the two sweeps of chapter 06."""
    grid = cache.sweep(params)
    best = sweep_best(grid)
    wide_best = sweep_best(cache.sweep(params, speed_scales=WIDE_SPEED_SCALES,
                                       current_scales=WIDE_CURRENT_SCALES))
    corner = bool(np.isclose(best["speed_scale"], grid["speed_scale"].max())
                  and np.isclose(best["current_scale"], grid["current_scale"].max()))
    gains = Gains(*(float(wide_best[k]) for k in ("Kpi", "Kii", "Kpw", "Kiw")))
    margins = {r: current_margins(params.updated({"reading": r}), gains) for r in READINGS}
    return SweepFindings(
        grid_best=best,
        grid_shape=(int(grid["speed_scale"].nunique()), int(grid["current_scale"].nunique())),
        at_corner=corner, wide_best=wide_best,
        wide_below_grid_pct=float((1 - wide_best["F"] / best["F"]) * 100),
        wide_current_margins=margins,
        wide_kpi_tsi_per_L=gains.Kpi * params.timing.Tsi / params.motor.Lq)


@dataclass(frozen=True)
class ReadingFit:
    """How readings of one Table 5 column compare with the printed values.
    ``readings``: their names; ``best``: the reading whose largest
    |deviation| from the printed values is least, and that deviation
    (``best_max_abs_pct``, %)."""

    readings: tuple[str, ...]
    best: str
    best_max_abs_pct: float


def _fit(frame: pd.DataFrame) -> ReadingFit:
    cols = [c for c in frame.columns if c != "paper"]
    worst = deviation_pct(frame[cols], frame[["paper"]].to_numpy()).abs().max()
    best = str(worst.idxmin())
    return ReadingFit(tuple(cols), best, float(worst[best]))


def start_time_fit(params: Parameters) -> ReadingFit:
    """The readings of the start time (:func:`spmsm.studies.tables.start_time_readings`)
    against the paper's."""
    return _fit(cache.start_time_readings(params))


@dataclass(frozen=True)
class IqErrorFit(ReadingFit):
    """:class:`ReadingFit` of the i_q error windows, with ``between``: the
    paper's value lies between the steady state before the load and the
    whole run for every scheme; ``max_F_shift``: the most the reading can
    move F (Eq. 14 weighs the error by 2)."""

    between: bool = False
    max_F_shift: float = float("nan")


def iq_error_fit(params: Parameters) -> IqErrorFit:
    """The windows of the i_q error (:func:`spmsm.studies.tables.iq_error_readings`)
    against the paper's."""
    iq = cache.iq_error_readings(params)
    fit = _fit(iq)
    between = bool(((iq["steady_before_load"] < iq["paper"])
                    & (iq["paper"] < iq["whole_run"])).all())
    return IqErrorFit(fit.readings, fit.best, fit.best_max_abs_pct, between,
                      float(2 * iq[list(fit.readings)].max().max()))


@dataclass(frozen=True)
class FEFindings:
    """Tables 5 and 6 with the Maxwell inductances (chapter 07).  ``Ld``,
    ``Lq``: the inductances used, H; ``claims``: the ordering claims and
    whether each holds (:func:`spmsm.studies.fe_inductance.fe_findings`);
    ``load_drop_change_pct``: the load drop of every scheme in both Maxwell
    variants against the nominal variant, %."""

    Ld: float
    Lq: float
    claims: dict[str, bool]
    load_drop_change_pct: tuple[float, ...]


def fe_findings(params: Parameters) -> FEFindings:
    """:class:`FEFindings` of :func:`spmsm.studies.fe_inductance.fe_inductance_study`."""
    fe = cache.fe_inductance_study(params)
    t5 = fe.table5
    change = tuple(float((t5.loc[(v, s), "load_drop_rpm"] / t5.loc[("paper", s), "load_drop_rpm"]
                          - 1) * 100)
                   for v in ("fe_plant", "fe_retuned") for s in ("manual", "matched", "optimized"))
    return FEFindings(fe.Ld, fe.Lq, fe_inductance.fe_findings(fe), change)


@dataclass(frozen=True)
class MonteCarloFindings:
    """The Monte Carlo of chapter 07 (``samples`` plants, ``seed``):
    ``matched_better_pct``: share of the plants (%) on which the matched PI
    has the smaller ``load_drop_rpm`` and the shorter ``recovery_time_s``
    than the manual PI; ``matched_p95_drop_rpm``, ``manual_p5_drop_rpm``:
    percentiles of the load drop, r/min."""

    samples: int
    seed: int
    matched_better_pct: dict[str, float]
    matched_p95_drop_rpm: float
    manual_p5_drop_rpm: float


def montecarlo_findings(params: Parameters, budget: StudyBudget = FULL) -> MonteCarloFindings:
    """:class:`MonteCarloFindings` at ``budget``'s sample count and seed."""
    # the same call as chapter 07c's, so that the book computes it once
    mc = cache.montecarlo(params, samples=budget.mc_samples, seed=budget.mc_seed,
                          schemes=ALL_SCHEMES)
    f = mc.frame
    share = {}
    for m in ("load_drop_rpm", "recovery_time_s"):
        w = f.pivot(index="sample", columns="scheme", values=m)
        share[m] = float((w["matched"] < w["manual"]).mean()) * 100
    schemes = mc.summary["schemes"]
    return MonteCarloFindings(budget.mc_samples, budget.mc_seed, share,
                              schemes["matched"]["load_drop_rpm"]["p95"],
                              schemes["manual"]["load_drop_rpm"]["p5"])



@dataclass(frozen=True)
class ShipFindings:
    """The numbers of chapter 09 ("Which gains to ship"), through the same
    cached calls: ``boundary`` (the longest speed-loop delay, ms, each of the
    paper's schemes stays stable at; :func:`spmsm.studies.gains_to_ship.stability_boundary`),
    ``status`` (the paper's schemes' run status under each reading),
    ``ship`` (:func:`~spmsm.studies.gains_to_ship.ship_table`), ``safe``
    (the readings whose ship gains keep the margins under all three) and
    ``options`` (:func:`~spmsm.studies.gains_to_ship.free_fall_options` under
    ``firmware``), ``windup`` (the start-up overshoot, %, after a speed step
    without ramp under each anti-windup strategy, the matched gains;
    :func:`spmsm.studies.anti_windup.saturating_runs`)."""

    boundary: pd.DataFrame
    status: pd.DataFrame
    ship: pd.DataFrame
    safe: list[str]
    options: pd.DataFrame
    windup: pd.Series


def ship_findings(params: Parameters) -> ShipFindings:
    """:class:`ShipFindings`, with chapter 09's arguments."""
    from spmsm.studies import anti_windup, gains_to_ship
    from spmsm.studies.schemes import SCHEMES, scheme

    cand = gains_to_ship.candidates(params)
    shown = {name: cand[name] for name in (*SCHEMES, "designed for practice")}
    boundary = gains_to_ship.stability_boundary(cache.delay_sweep(params, shown))
    runs = cache.preset_runs(params, cand)
    status = runs["status"].unstack("reading").loc[list(SCHEMES)]
    ship = cache.ship_table(params)
    options = cache.free_fall_options(params.updated({"reading": "firmware"}))
    windup = anti_windup.saturating_runs(params, scheme("matched", params))
    return ShipFindings(boundary.loc[list(SCHEMES)], status, ship,
                        gains_to_ship.safe_choices(ship), options,
                        windup.xs("speed step")["overshoot_pct"])


@dataclass(frozen=True)
class OpenFEFindings:
    """The open finite-element check's headline numbers (chapter fe_check,
    the paper's motor): ``Ld``, ``Lq`` (H, rated point), ``cogging_pct``
    (peak to peak, % of rated torque, Eq. 4), ``Rs_estimate`` (ohm, from the
    slot area and fill factor) and ``emf_thd_pct``."""

    Ld: float
    Lq: float
    cogging_pct: float
    Rs_estimate: float
    emf_thd_pct: float


def open_fe_findings(params: Parameters) -> OpenFEFindings:
    """:class:`OpenFEFindings` of the default FE model (``cache.run_fe``
    with the chapters' arguments)."""
    from spmsm.fe.parameters import FEParams

    s = cache.run_fe(params, FEParams()).scalars
    return OpenFEFindings(s["Ld_H"], s["Lq_H"], s["cogging_pct_rated"], s["Rs_estimate_ohm"],
                          s["emf_thd_pct"])


def dead_time_findings(params: Parameters) -> pd.DataFrame:
    """Chapter 08's worst deviation (%) of each Table 5 metric from the
    average inverter over the schemes, for the switching inverter without
    and with dead time (rows ``switching, no dead time`` and ``switching,
    dead time``; :func:`spmsm.studies.inverter_check.worst_deviation_from_average`)."""
    from spmsm.studies import inverter_check

    worst = inverter_check.worst_deviation_from_average(   # chapter 08's call
        cache.table5_by_inverter(params, ALL_SCHEMES))
    return worst.loc[["switching, no dead time", "switching, dead time"]]
