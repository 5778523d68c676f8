"""The paper's studies: Table 4, Table 5, Table 6, the local gain sweep, and
the sensitivity of every result to the unstated implementation details.

Every function takes :class:`~spmsm.model.parameters.Parameters` (the paper's by
default) and returns a :class:`pandas.DataFrame` whose columns carry their
units.  Runs that diverge or do not settle keep their row: ``status`` says
which, and the undefined metrics are NaN.
"""

from __future__ import annotations

import itertools
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from spmsm.paper import printed as reference  # noqa: F401 (re-exported for the notebooks)
from spmsm.paper.compare import deviation_pct
from spmsm.paper.inputs import COMBINED, PERTURBATION_CASES  # noqa: F401 (re-exported)
from spmsm.control import tuning
from spmsm.model.parameters import PAPER, READINGS, Parameters, delay_seconds
from spmsm.studies.schemes import ALL_SCHEMES, SCHEMES, scheme, schemes
from spmsm.studies.sweep import SWEEP_COLUMNS, sweep, sweep_best  # noqa: F401 (re-exported)
from spmsm.sim.batch import product, simulate_batch
from spmsm.sim.run import FE_SKIP_REASON, TABLE5_METRICS, Perturbation, replaced_by_map  # noqa: F401

# -- Table 6 ----------------------------------------------------------------
TABLE6_COLUMNS = ("manual_drop_rpm", "matched_drop_rpm",
                  "manual_recovery_s", "matched_recovery_s")


def table4(params: Parameters = PAPER) -> pd.DataFrame:
    """Table 4: the three schemes' gains (Kpi V/A, Kii V/(A s), Kpw A s/rad,
    Kiw A/rad)."""
    rows = [{"scheme": name, **g.as_dict()} for name, g in schemes(params).items()]
    return pd.DataFrame(rows).set_index("scheme")


def schemes_metrics(params: Parameters = PAPER,
                    perturb: Perturbation | None = None,
                    names: Sequence[str] = SCHEMES) -> pd.DataFrame:
    """All metrics of the schemes ``names`` (default the paper's three), one
    row each (index ``scheme``)."""
    gains = [scheme(name, params) for name in names]
    df = simulate_batch(params, gains, [perturb] * len(gains))
    df.index = pd.Index(list(names), name="scheme")
    return df


def table5(params: Parameters = PAPER, names: Sequence[str] = SCHEMES) -> pd.DataFrame:
    """Table 5: the nominal comparison (start time s, overshoot %, load drop
    r/min, recovery time s, i_q error A), plus ``status``; the paper's three
    schemes, or those of ``names`` (e.g. :data:`ALL_SCHEMES`)."""
    df = schemes_metrics(params, names=names)
    return df[["status", *TABLE5_METRICS]]


def by_reading(params: Parameters = PAPER, names: Sequence[str] = ALL_SCHEMES,
               cases: Mapping[str, Perturbation] | None = None) -> pd.DataFrame:
    """Table 5's indicators and ``status`` of each scheme of ``names`` under
    each named reading (:data:`~spmsm.model.parameters.READINGS`), on the
    nominal plant or on each plant of ``cases`` (label -> perturbation, as
    Table 6's).  Each scheme is its rule applied under that reading: the
    paper's three do not depend on the reading, ``designed`` is designed on
    that reading's delays.  Rows (reading, scheme), or (reading, case,
    scheme) with ``cases``."""
    plants = {"nominal": None} if cases is None else dict(cases)
    parts = {}
    for reading in READINGS:
        p = params.updated({"reading": reading})
        gains = [scheme(n, p) for n in names]
        g, perturbs = product(gains, list(plants.values()))
        df = simulate_batch(p, g, perturbs)[["status", *TABLE5_METRICS]]
        df.index = pd.MultiIndex.from_product([list(names), list(plants)],
                                              names=["scheme", "case"])
        parts[reading] = (df.droplevel("case") if cases is None
                          else df.reorder_levels(["case", "scheme"]))
    out = pd.concat(parts, names=["reading"])
    if cases is not None:
        out = out.reindex(pd.MultiIndex.from_product(
            [list(READINGS), list(plants), list(names)], names=["reading", "case", "scheme"]))
    return out


def table6_skipped(params: Parameters = PAPER,
                   cases: Mapping[str, Perturbation] | None = None) -> list[str]:
    """The Table 6 cases that :func:`table6` leaves out for the plant of
    ``params``: none with ``plant=dq``; with ``plant=fe`` those that perturb
    Ld, Lq or psi_f."""
    cases = PERTURBATION_CASES if cases is None else cases
    if not params.plant.fe:
        return []
    return [k for k, v in cases.items() if replaced_by_map(v)]


def table6(params: Parameters = PAPER,
           cases: Mapping[str, Perturbation] | None = None) -> pd.DataFrame:
    """Table 6: load drop and recovery of the manual and matched schemes under
    each plant perturbation (index ``case``).  Under ``plant=fe`` the cases
    that move what the flux map replaces (psi_f, Ldq, the combined case) are
    left out (:data:`spmsm.sim.run.FE_SKIP_REASON`;
    :func:`table6_skipped` names them)."""
    cases = PERTURBATION_CASES if cases is None else cases
    cases = {k: v for k, v in cases.items() if k not in table6_skipped(params, cases)}
    gains = [tuning.manual(params), tuning.matched(params)]
    g, p = product(gains, list(cases.values()))
    df = simulate_batch(params, g, p)
    n = len(cases)
    manual, matched = df.iloc[:n].reset_index(drop=True), df.iloc[n:].reset_index(drop=True)
    out = pd.DataFrame({
        "case": list(cases),
        "manual_drop_rpm": manual["load_drop_rpm"],
        "matched_drop_rpm": matched["load_drop_rpm"],
        "manual_recovery_s": manual["recovery_time_s"],
        "matched_recovery_s": matched["recovery_time_s"],
        "manual_status": manual["status"],
        "matched_status": matched["status"],
    }).set_index("case")
    return out


def combined_cases(params: Parameters = PAPER,
                   Rs: Sequence[float] = (0.8, 1.0, 1.2),
                   Ldq: Sequence[float] = (0.8, 1.0, 1.2),
                   psi_f: Sequence[float] = (0.9, 1.0),
                   J: Sequence[float] = (1.0, 1.5)) -> pd.DataFrame:
    """Table 6's last row for every combination of the single perturbations:
    how the "combined" result depends on which combination is meant."""
    combos = list(itertools.product(Rs, Ldq, psi_f, J))
    cases = {f"Rs x{a:g}, Ldq x{b:g}, psi_f x{c:g}, J x{d:g}":
             {"Rs": a, "Ldq": b, "psi_f": c, "J": d} for a, b, c, d in combos}
    df = table6(params, cases)
    for name, values in zip(("Rs", "Ldq", "psi_f", "J"), zip(*combos)):
        df[f"{name}_factor"] = values
    return df


# -- the unstated implementation details ----------------------------------
READING_VARIANTS: dict[str, tuple] = {
    "current_integrator": ("forward", "backward", "trapezoidal"),
    "speed_integrator": ("forward", "backward", "trapezoidal"),
    "current_delay": (0, 1),
    "speed_delay_s": (0, "Tsi", "Tsw"),
    "anti_windup": ("clamp", "backcalc", "none"),
    "speed_measurement": ("sample", "average"),
    "voltage_limit": ("vector", "d_priority"),
}


def readings(params: Parameters = PAPER) -> pd.DataFrame:
    """Table 5's metrics under each implementation reading, changing one
    detail at a time from ``params.reading``.

    Index: (``detail``, ``value``, ``scheme``); the default reading appears
    once as detail ``default``.
    """
    frames = []
    base = schemes_metrics(params)
    frames.append(base.assign(detail="default", value="-"))
    for detail, values in READING_VARIANTS.items():
        for value in values:
            setting = delay_seconds(value, params.timing) if detail == "speed_delay_s" else value
            if setting == getattr(params.reading, detail):
                continue
            variant = params.updated({detail: setting})
            frames.append(schemes_metrics(variant).assign(detail=detail, value=str(value)))
    df = pd.concat(frames).reset_index()
    return df.set_index(["detail", "value", "scheme"])


def start_time_readings(params: Parameters = PAPER) -> pd.DataFrame:
    """Readings of "start time" beside the paper's, per scheme, s.

    * ``sustained_band`` — our definition (stays in n_ref +- band);
    * ``first_band`` — first entry into the band;
    * ``rise_10_90`` — 10 %-90 % rise time;
    * ``sustained_band_minus_20ms`` — the first minus 0.02 s: this one agrees
      with all three of the paper's values to 0.01 %, so we take the paper to
      have measured from t = 0.02 s (its text gives no reason).
    """
    df = schemes_metrics(params)
    out = pd.DataFrame({
        "sustained_band": df["start_time_s"],
        "first_band": df["t_first_band_s"],
        "rise_10_90": df["rise_time_s"],
        "sustained_band_minus_20ms": df["start_time_s"] - 0.02,
        "paper": reference.TABLE5["start_time_s"],
    })
    return out


def iq_error_readings(params: Parameters = PAPER) -> pd.DataFrame:
    """Readings of the i_q tracking error of Eq. 15 beside the paper's, A:
    the RMS over the whole run (our definition), over the load window, and
    over the last quarter before the load step (steady state)."""
    df = schemes_metrics(params)
    return pd.DataFrame({
        "whole_run": df["iq_error_A"],
        "load_window": df["iq_error_load_A"],
        "steady_before_load": df["iq_error_steady_A"],
        "paper": reference.TABLE5["iq_error_A"],
    })


# -- comparison with the paper -------------------------------------------------
def compare(reproduced: pd.DataFrame, paper: pd.DataFrame) -> pd.DataFrame:
    """Long table: every value the paper prints, ours, and the deviation in %.

    Columns: ``row``, ``quantity``, ``paper``, ``reproduced``, ``deviation_pct``.
    """
    records = []
    for row in paper.index:
        for col in paper.columns:
            ours = reproduced.loc[row, col] if row in reproduced.index else np.nan
            theirs = paper.loc[row, col]
            dev = deviation_pct(ours, theirs)
            records.append({"row": row, "quantity": col, "paper": theirs,
                            "reproduced": ours, "deviation_pct": dev})
    return pd.DataFrame(records)
