"""What Table 5's metrics measure: the load drop split into the part no
controller can touch and the part the gains shape, the recovery time's jumps
and a continuous alternative, and what the start time measures.

* **Load drop.**  The load steps at ``t_load_on``; the speed loop sees it
  only at its next sample, and its new i_q* acts one current-loop response
  later.  Until the first speed sample after the step the motor decelerates
  freely at T_L/J (the torque still balances friction only), so the speed
  falls by T_L (t_w - t_load_on)/J, (t_w the first speed sample after the
  step, or Tsw after it when the step falls on a sample as in the paper's
  scenario): :func:`free_fall_drop_rpm`.  :func:`drop_decomposition` gives
  it beside each scheme's drop, and :func:`drop_against_load_instant` how the
  drop changes as the load instant moves within one speed-sampling period.
* **Recovery time.**  The sustained ±band entry after the load: a speed that
  comes back into the band, overshoots past its edge by a fraction of an
  r/min and re-enters later moves the recovery time by the whole excursion.
  :func:`recovery_anatomy` gives the first entry, the sustained one, the
  largest excursion past the band after the first entry, and a continuous
  alternative: the time after which |n_ref - n| stays below a fraction of
  the peak drop (:data:`SETTLE_FRACTION`).
* **Start time.**  The sustained band entry during start-up.  When the speed
  follows the ramp closely it enters the band when the *reference* does, at
  t_ramp (1 - band): :func:`start_anatomy` compares each scheme's start time
  with that instant.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from spmsm.base.frames import rad_s_to_rpm
from spmsm.model.parameters import Parameters
from spmsm.paper import inputs
from spmsm.sim.batch import simulate_batch
from spmsm.sim.run import Run, simulate
from spmsm.studies import schemes


SETTLE_FRACTION = 0.05
"""The continuous recovery time: |n_ref - n| stays below this fraction of
the peak load drop."""


def free_fall_window_s(params: Parameters) -> float:
    """Time (s) from the load step to the first speed sample that sees it:
    the speed loop samples at multiples of Tsw, and a sample at the step
    instant itself still sees the undisturbed speed."""
    Tsw = params.timing.Tsw
    t_on = params.scenario.t_load_on
    k = math.floor(t_on / Tsw + 1e-9) + 1
    return k * Tsw - t_on


def free_fall_drop_rpm(params: Parameters) -> float:
    """Speed lost (r/min) before the speed loop can react:
    T_L (t_w - t_load_on) / J (Eq. 8 with the torque still at its no-load
    value, which balances friction)."""
    s, m = params.scenario, params.motor
    return rad_s_to_rpm(s.T_load * free_fall_window_s(params) / m.J)


def drop_decomposition(params: Parameters) -> pd.DataFrame:
    """Per scheme: the load drop (r/min), its free-fall part, the part the
    controller shapes (the rest) and the free-fall share (%).  Index
    ``scheme``."""
    free = free_fall_drop_rpm(params)
    rows = {}
    for name in schemes.SCHEMES:
        drop = simulate(params, schemes.scheme(name, params)).metrics["load_drop_rpm"]
        rows[name] = {"load_drop_rpm": drop, "free_fall_rpm": free,
                      "controller_part_rpm": drop - free,
                      "free_fall_share_pct": 100.0 * free / drop}
    out = pd.DataFrame(rows).T
    out.index.name = "scheme"
    return out


def drop_against_load_instant(params: Parameters, n_points: int = 21) -> pd.DataFrame:
    """The load drop (r/min) of each scheme as the load instant moves by
    0 to Tsw (``n_points`` offsets, whole plant steps) after the scenario's
    ``t_load_on``; the load window keeps its length.  Columns ``offset_s``,
    ``scheme``, ``load_drop_rpm``, ``free_fall_rpm``."""
    h, Tsw = params.timing.h, params.timing.Tsw
    steps = np.unique(np.round(np.linspace(0.0, Tsw / h, n_points)).astype(int))
    rows = []
    for k in steps:
        offset = k * h
        s = params.scenario
        p = params.updated({"t_load_on": s.t_load_on + offset,
                            "t_load_off": s.t_load_off + offset})
        gains = [schemes.scheme(name, p) for name in schemes.SCHEMES]
        df = simulate_batch(p, gains)
        for name, drop in zip(schemes.SCHEMES, df["load_drop_rpm"]):
            rows.append({"offset_s": offset, "scheme": name, "load_drop_rpm": drop,
                         "free_fall_rpm": free_fall_drop_rpm(p)})
    return pd.DataFrame(rows)


def _band_excursions(t: np.ndarray, n: np.ndarray, lo: float, hi: float) -> tuple[float, float]:
    """After the speed first leaves [lo, hi]: the instant it first comes
    back (s; 0 if it never left, NaN if it never returns) and the largest
    distance outside the band (r/min) from then on."""
    inside = (n >= lo) & (n <= hi)
    if inside.all():
        return 0.0, 0.0
    left = int(np.argmin(inside))
    back = np.nonzero(inside[left:])[0]
    if not back.size:
        return math.nan, math.nan
    k = left + int(back[0])
    after = n[k:]
    beyond = np.maximum(after - hi, lo - after)
    return float(t[k]), float(max(beyond.max(), 0.0))


def recovery_anatomy(run: Run, fraction: float = SETTLE_FRACTION) -> dict:
    """The load window of one run: ``first_entry_s`` (first return into the
    band, after the step), ``recovery_time_s`` (the sustained entry, Table 5),
    ``excursion_rpm`` (largest distance outside the band after the first
    entry: 0 when the first entry is the sustained one), ``peak_drop_rpm``,
    ``settle_time_s`` (after which |n_ref - n| < ``fraction`` x peak drop up
    to the load's removal) and ``itae_load`` (r/min s^2).  Times from the
    load step."""
    p = run.params
    s = p.scenario
    tr = run.trace
    w = tr[(tr.t_s >= s.t_load_on) & (tr.t_s < s.t_load_off)]
    t, n = w.t_s.to_numpy() - s.t_load_on, w.n_rpm.to_numpy()
    lo, hi = s.n_ref * (1 - s.band), s.n_ref * (1 + s.band)
    first, excursion = _band_excursions(t, n, lo, hi)
    err = np.abs(s.n_ref - n)
    peak = float(err.max())
    outside = np.nonzero(err >= fraction * peak)[0]
    settle = float(t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < t.size else math.nan
    return {"first_entry_s": first, "recovery_time_s": run.metrics["recovery_time_s"],
            "excursion_rpm": excursion, "peak_drop_rpm": peak, "settle_time_s": settle,
            "itae_load": run.metrics["itae_load"]}


def recovery_table(params: Parameters, perturbations: dict | None = None) -> pd.DataFrame:
    """:func:`recovery_anatomy` of each scheme, nominal and under the
    paper's combined perturbation (:data:`spmsm.paper.inputs.COMBINED`), or
    under ``perturbations`` ({case: {name: factor}}).  Index (``case``,
    ``scheme``)."""
    cases = {"nominal": None, "combined": inputs.COMBINED} if perturbations is None \
        else perturbations
    rows = []
    for case, perturb in cases.items():
        for name in schemes.SCHEMES:
            run = simulate(params, schemes.scheme(name, params), perturb)
            rows.append({"case": case, "scheme": name, **recovery_anatomy(run)})
    return pd.DataFrame(rows).set_index(["case", "scheme"])


def start_anatomy(params: Parameters) -> pd.DataFrame:
    """Each scheme's start time (s) beside the instant the reference ramp
    itself enters the band, t_ramp (1 - band), and their difference (s).
    Index ``scheme``."""
    s = params.scenario
    ramp_entry = s.t_ramp * (1.0 - s.band)
    rows = {}
    for name in schemes.SCHEMES:
        start = simulate(params, schemes.scheme(name, params)).metrics["start_time_s"]
        rows[name] = {"start_time_s": start, "reference_in_band_s": ramp_entry,
                      "difference_s": start - ramp_entry}
    out = pd.DataFrame(rows).T
    out.index.name = "scheme"
    return out
