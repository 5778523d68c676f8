"""Tables 5 and 6 with the inductances of the paper's own Maxwell check
(Table 3: L_d = 13.0 mH, L_q = 14.1 mH for its motor), first with the
controllers tuned for 8.2 mH, then with controllers re-tuned for them."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd

from spmsm.paper import inputs
from spmsm.studies import tables
from spmsm.studies.schemes import ALL_SCHEMES
from spmsm.model.parameters import ParameterError, Parameters
from spmsm.sim import status
from spmsm.sim.run import (TABLE5_METRICS, Perturbation, check_perturbation)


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

    t5 = {   # the four schemes; designed is re-derived from the FE inductances in fe_retuned
        "paper": tables.table5(params, ALL_SCHEMES),
        "fe_plant": tables.schemes_metrics(params, fe, ALL_SCHEMES)[["status", *TABLE5_METRICS]],
        "fe_retuned": tables.table5(retuned, ALL_SCHEMES),
    }
    t6 = {
        "paper": tables.table6(params),
        "fe_plant": tables.table6(params, {name: _compose(fe, case) for name, case
                                            in tables.PERTURBATION_CASES.items()}),
        "fe_retuned": tables.table6(retuned),
    }
    gains = {"paper": tables.table4(params), "fe_plant": tables.table4(params),
             "fe_retuned": tables.table4(retuned)}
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


# -- the open finite-element check beside the paper's values ------------------------
def open_fe_inductances(fe_result, params: Parameters | None = None) -> pd.DataFrame:
    """Ld, Lq (mH) of the paper's control model, of its Maxwell check
    (Table 3) and of the open finite-element check (:mod:`spmsm.fe`).

    ``fe_result``: an :class:`spmsm.fe.study.FEResult`, or a mapping with
    its scalars (``Ld_H``, ``Lq_H`` and optionally ``Ld_noload_H``,
    ``Lq_noload_H``: the ``scalars`` of ``fe_results.json``).  Rows
    ``control`` (the parameters' values, 8.2 mH for the paper), ``maxwell``
    (the paper's ratios times them: 13.0, 14.1 mH), ``open_fe_rated``
    (frozen permeability at rated i_q) and, when given, ``open_fe_noload``.
    """
    s = getattr(fe_result, "scalars", fe_result)
    m = (params or Parameters()).motor
    rows = {"control": (m.Ld, m.Lq),
            "maxwell": (m.Ld * inputs.MAXWELL_RATIO["Ld"], m.Lq * inputs.MAXWELL_RATIO["Lq"]),
            "open_fe_rated": (s["Ld_H"], s["Lq_H"])}
    if "Ld_noload_H" in s and "Lq_noload_H" in s:
        rows["open_fe_noload"] = (s["Ld_noload_H"], s["Lq_noload_H"])
    for name, (ld, lq) in rows.items():
        for label, v in (("Ld", ld), ("Lq", lq)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(f"parameter '{label}' of '{name}' must be a positive "
                                     f"inductance in H (got {v!r})")
    df = pd.DataFrame({name: {"Ld_mH": 1e3 * ld, "Lq_mH": 1e3 * lq}
                       for name, (ld, lq) in rows.items()}).T
    df.index.name = "source"
    df["Lq_over_Ld"] = df["Lq_mH"] / df["Ld_mH"]
    return df
