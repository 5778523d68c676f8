"""How far the paper's average-value inverter is from a switching one.

The paper (and the reproduction) let the commanded dq voltage reach the motor
unchanged.  This study runs the same scenarios through the switching model of
:mod:`spmsm.sim.inverter` (``inverter=switching``) and measures

* Table 5 under four inverter models (:data:`INVERTER_VARIANTS`), beside the
  average model's values and the paper's (:func:`table5_by_inverter`);
* the ripple at the rated point, phase current, torque and speed
  (:func:`rated_ripple`), from a run on a fine plant step so that the trace
  resolves each carrier period;
* the dead-time distortion: the mean phase-voltage error per carrier period
  against the phase current, with and without compensation
  (:func:`dead_time_distortion`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd

from spmsm.model.parameters import Parameters
from spmsm.paper import printed
from spmsm.paper.compare import deviation_pct
from spmsm.sim.run import TABLE5_METRICS, Run, simulate
from spmsm.studies import schemes
from spmsm.studies.tables import table5

INVERTER_VARIANTS: dict[str, dict] = {
    "average": {"inverter": "average"},
    "switching, no dead time": {"inverter": "switching", "t_dead": 0.0},
    "switching, dead time": {"inverter": "switching", "dead_time_comp": "none"},
    "switching, compensated": {"inverter": "switching", "dead_time_comp": "sign"},
}
"""The inverter models compared: the paper's average model; the switching
model without dead time (the PWM alone), with the parameters' dead time, and
with it and sign compensation.  The carrier frequency and dead time are the
parameters' (10 kHz, 2 us by default)."""

FINE_STEPS_PER_CARRIER = 100
"""Plant steps per carrier period of the ripple runs (1 us at 10 kHz): the
switching instants are exact at any step; the finer step is for the trace."""


def variant(params: Parameters, name: str) -> Parameters:
    """``params`` under the inverter model ``name`` of :data:`INVERTER_VARIANTS`."""
    return params.updated(INVERTER_VARIANTS[name])


def table5_by_inverter(params: Parameters,
                       names: Sequence[str] = schemes.SCHEMES) -> pd.DataFrame:
    """Table 5 under each inverter model, for the schemes ``names`` (the
    paper's three by default; a scheme the paper does not print has no
    ``_vs_paper_pct`` value).

    Index (``inverter``, ``scheme``); columns ``status``, the Table 5 metrics
    (s, %, r/min, s, A), then for each metric ``<metric>_vs_average_pct``
    (deviation from the average model, %) and ``<metric>_vs_paper_pct``
    (from the paper's printed Table 5, %).
    """
    frames = {name: table5(variant(params, name), names) for name in INVERTER_VARIANTS}
    avg = frames["average"]
    paper = printed.TABLE5
    out = []
    for name, df in frames.items():
        df = df.copy()
        for m in TABLE5_METRICS:
            df[f"{m}_vs_average_pct"] = deviation_pct(df[m], avg[m])
            df[f"{m}_vs_paper_pct"] = deviation_pct(df[m], paper[m].reindex(df.index))
        df.insert(0, "inverter", name)
        out.append(df.reset_index())
    return pd.concat(out).set_index(["inverter", "scheme"])


def worst_deviation_from_average(table: pd.DataFrame) -> pd.Series:
    """Largest |deviation| from the average model (%) of each Table 5 metric
    over the schemes, for each switching variant (from
    :func:`table5_by_inverter`).  Index ``inverter``, one column per metric."""
    cols = {m: f"{m}_vs_average_pct" for m in TABLE5_METRICS}
    dev = table[list(cols.values())].abs().groupby(level="inverter", sort=False).max()
    dev.columns = list(cols)
    return dev.drop(index="average")


def fine(params: Parameters) -> Parameters:
    """``params`` with the plant step set to 1/:data:`FINE_STEPS_PER_CARRIER`
    of the carrier period, so that the trace resolves the ripple."""
    return params.updated({"h": 1.0 / (params.inverter.f_pwm * FINE_STEPS_PER_CARRIER)})


@dataclass
class Ripple:
    """Ripple at the rated point (steady state under the load step).

    ``window``: (t0, t1) s, a whole number of electrical periods;
    ``i_fund_A``: amplitude of the phase-a current's fundamental, A;
    ``i_ripple_pp_A``: peak-to-peak of phase a minus its fundamental, A;
    ``i_thd_pct``: THD of phase a, every component but the fundamental
    against it, %; ``torque_mean_Nm``, ``torque_pp_Nm``, ``torque_ripple_pct``
    (pp / mean); ``speed_pp_rpm``; ``run``: the fine-step run.
    """

    window: tuple[float, float]
    i_fund_A: float
    i_ripple_pp_A: float
    i_thd_pct: float
    torque_mean_Nm: float
    torque_pp_Nm: float
    torque_ripple_pct: float
    speed_pp_rpm: float
    run: Run


def electrical_periods_window(params: Parameters, periods: int = 3) -> tuple[float, float]:
    """The last ``periods`` whole electrical periods (s) before the load is
    removed, at the reference speed."""
    f_e = params.motor.p * params.scenario.n_ref / 60.0
    t1 = params.scenario.t_load_off
    return t1 - periods / f_e, t1


def rated_ripple(params: Parameters, scheme: str = "matched", periods: int = 3) -> Ripple:
    """Ripple of the switching model (``params`` must select it) at the rated
    point: the fine-step run of ``scheme`` over the last ``periods``
    electrical periods of the load window."""
    if not params.inverter.switching:
        raise ValueError("rated_ripple needs inverter=switching")
    p = fine(params)
    run = simulate(p, schemes.scheme(scheme, p))
    t0, t1 = electrical_periods_window(p, periods)
    tr = run.trace
    w = tr[(tr.t_s >= t0 - 1e-12) & (tr.t_s < t1 - 1e-12)]
    i_a = w.ia_A.to_numpy()
    spec = np.fft.rfft(i_a) / len(i_a)
    fund = 2.0 * abs(spec[periods])                 # the bin of the electrical frequency
    harm = 2.0 * np.abs(np.delete(spec[1:], periods - 1))
    n = np.arange(len(i_a))
    fundamental = 2.0 * (spec[periods] * np.exp(2j * np.pi * periods * n / len(i_a))).real
    te = w.Te_Nm.to_numpy()
    return Ripple(window=(t0, t1), i_fund_A=fund,
                  i_ripple_pp_A=float(np.ptp(i_a - fundamental - spec[0].real)),
                  i_thd_pct=100.0 * float(np.sqrt(np.sum(harm ** 2))) / fund,
                  torque_mean_Nm=float(te.mean()), torque_pp_Nm=float(np.ptp(te)),
                  torque_ripple_pct=100.0 * float(np.ptp(te)) / float(te.mean()),
                  speed_pp_rpm=float(np.ptp(w.n_rpm.to_numpy())), run=run)


def carrier_period_means(params: Parameters, run: Run, column: str,
                         t0: float, t1: float) -> np.ndarray:
    """Means of a trace column over each carrier period in [t0, t1) (s):
    shape (number of periods,)."""
    h = params.timing.h
    k0, k1 = int(round(t0 / h)), int(round(t1 / h))
    steps = params.steps_per_carrier
    k1 = k0 + (k1 - k0) // steps * steps
    return run.trace[column].to_numpy()[k0:k1].reshape(-1, steps).mean(axis=1)


def dead_time_distortion(params: Parameters, scheme: str = "matched") -> pd.DataFrame:
    """The mean phase-a voltage error of each carrier period (V; the
    realised voltage minus the voltage asked of the modulator) against the
    period's mean phase-a current (A), over the steady load window, for
    ``dead_time_comp`` = none and sign.

    Columns ``dead_time_comp``, ``i_a_A``, ``error_V``; also returns the
    reference value t_dead f_pwm Vdc (V) as ``attrs["unit_V"]``.
    """
    t0, t1 = electrical_periods_window(params, 3)
    out = []
    for comp in ("none", "sign"):
        p = params.updated({"inverter": "switching", "dead_time_comp": comp})
        run = simulate(p, schemes.scheme(scheme, p))
        err = (carrier_period_means(p, run, "ua_V", t0, t1)
               - carrier_period_means(p, run, "ua_ref_V", t0, t1))
        out.append(pd.DataFrame({"dead_time_comp": comp,
                                 "i_a_A": carrier_period_means(p, run, "ia_A", t0, t1),
                                 "error_V": err}))
    df = pd.concat(out, ignore_index=True)
    df.attrs["unit_V"] = params.inverter.t_dead * params.inverter.f_pwm * params.motor.Vdc
    return df


def distortion_summary(df: pd.DataFrame, low_current_A: float = 1.0) -> pd.DataFrame:
    """Mean |error| (V) of :func:`dead_time_distortion` for periods with
    |i_a| below and above ``low_current_A``, per compensation."""
    low = df.i_a_A.abs() < low_current_A
    return pd.DataFrame({
        f"|i_a| < {low_current_A:g} A": df[low].groupby("dead_time_comp").error_V
        .apply(lambda e: e.abs().mean()),
        f"|i_a| >= {low_current_A:g} A": df[~low].groupby("dead_time_comp").error_V
        .apply(lambda e: e.abs().mean()),
    })


def steady_voltage_commands(params: Parameters, scheme: str = "matched",
                            span: float = 0.02) -> pd.DataFrame:
    """The controller's mean q-axis voltage command (V) in the last ``span``
    seconds before the load step (no load) and before its removal (loaded),
    under each inverter model of :data:`INVERTER_VARIANTS`, and the change
    between the two: what the current controller has to add across the
    load step.  Index ``inverter``; columns ``uq_no_load_V``,
    ``uq_loaded_V``, ``uq_change_V``."""
    rows = {}
    s = params.scenario
    for name in INVERTER_VARIANTS:
        p = variant(params, name)
        tr = simulate(p, schemes.scheme(scheme, p)).trace
        before = tr[(tr.t_s >= s.t_load_on - span) & (tr.t_s < s.t_load_on)].uq_V.mean()
        loaded = tr[(tr.t_s >= s.t_load_off - span) & (tr.t_s < s.t_load_off)].uq_V.mean()
        rows[name] = {"uq_no_load_V": before, "uq_loaded_V": loaded,
                      "uq_change_V": loaded - before}
    out = pd.DataFrame(rows).T
    out.index.name = "inverter"
    return out
