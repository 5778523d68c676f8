"""Which gains to put in the drive: every candidate under every reading.

The paper judges its gains under one reading of the discrete controller, the
one without delays.  A drive has delays, and how long the speed loop's i_q*
waits depends on the firmware: about one current sample when the speed PI
runs inside the current interrupt (``firmware``), a whole speed sample with
a Simulink rate transition or a slow speed task (``practice``).  This module
gives, for any set of candidate gains:

* :func:`delay_sweep` -- the speed loop's margins as its delay runs from 0
  to one Tsw in whole current samples (the other details as ``practice``:
  one sample of current-loop delay, the encoder), and
  :func:`stability_boundary` -- the longest delay each candidate stands;
* :func:`preset_margins` -- the margins of both loops under each named
  reading (Ms only for a stable loop);
* :func:`preset_runs` -- the simulated test under each named reading:
  status, load drop, recovery, overshoot, and the i_q* noise the encoder's
  quantisation causes (A rms before the load, :func:`iq_ref_noise_rms`).

The candidates are :func:`candidates`: the paper's three schemes (for the
parameters' motor) and the closed-form ``designed`` gains
(:mod:`spmsm.control.design`) for each reading's delays.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.optimize import brentq

from spmsm.control import loops
from spmsm.control.design import designed
from spmsm.control.margins import (N_GRID, closed_loop_stable, frequency_response,
                                   margins_from_response)
from spmsm.control.tuning import Gains
from spmsm.model.parameters import READINGS, Parameters
from spmsm.sim.run import Run, simulate
from spmsm.studies import schemes

SHIP_PM_DEG = 45.0
"""Phase margin a gain set to ship should keep, deg (both loops)."""
SHIP_GM_DB = 6.0
"""Gain margin a gain set to ship should keep, dB (both loops)."""
SHIP_MS = 2.0
"""Largest sensitivity peak a gain set to ship may have (both loops)."""
NOISE_WINDOW_S = 0.05
"""The steady window before the load step over which the i_q* noise is taken, s."""


def loop_figures(params: Parameters, gains: Gains) -> dict[str, float | bool]:
    """Phase margin (deg), gain margin (dB), sensitivity peak M_s (NaN for an
    unstable loop) and stability of both loops: ``pm_current_deg``,
    ``gm_current_dB``, ``ms_current``, ``stable_current`` and the same for
    ``speed``.  From one frequency response per loop
    (:func:`spmsm.control.margins.margins_from_response`, crossings solved
    on the exact response): the margins of :func:`spmsm.control.loops.loop_margins`
    without its bandwidth and resonance, a few ms instead of 0.15 s."""
    out: dict[str, float | bool] = {}
    for loop, open_loop in (("current", loops.current_open_loop), ("speed", loops.speed_open_loop)):
        fr = frequency_response(open_loop(params, gains), N_GRID)
        m = margins_from_response(fr, (1.0,), refine=True)
        stable = bool(closed_loop_stable(fr, (1.0,))[0])
        out[f"pm_{loop}_deg"] = float(m["pm_deg"][0])
        out[f"gm_{loop}_dB"] = float(m["gm_dB"][0])
        out[f"ms_{loop}"] = float(m["ms"][0]) if stable else float("nan")
        out[f"stable_{loop}"] = stable
    return out


def candidates(params: Parameters) -> dict[str, Gains]:
    """The paper's three schemes for ``params``' motor, and ``designed for
    R`` for each named reading R (the closed-form design for that reading's
    delays)."""
    out = dict(schemes.schemes(params))
    for reading in READINGS:
        out[f"designed for {reading}"] = designed(params.updated({"reading": reading}))
    return out


def ship_design(params: Parameters, pm_deg: float = SHIP_PM_DEG) -> tuple[float, Gains]:
    """The designed gains for ``params``' reading with the symmetric
    optimum's factor a chosen so that the exact discrete speed loop keeps
    ``pm_deg``: the smallest a >= 2 (the classic tuning) that does, found by
    root finding on the phase margin (it grows with a).  Returns ``(a,
    gains)``; a = 2 when the classic tuning already keeps the margin."""
    pm = lambda a: loop_figures(params, designed(params, a))["pm_speed_deg"]
    if pm(2.0) >= pm_deg:
        return 2.0, designed(params, 2.0)
    a = brentq(lambda x: pm(x) - pm_deg, 2.0, 8.0, xtol=1e-6)
    a = a + 1e-6                                  # on the safe side of the root
    return a, designed(params, a)


def delay_sweep(params: Parameters, gains: dict[str, Gains]) -> pd.DataFrame:
    """The speed loop's margins against its delay: rows (candidate, delay in
    current samples 0..Tsw/Tsi) with ``delay_ms``, ``pm_speed_deg``,
    ``gm_speed_dB``, ``stable`` (the linear loop) and ``status`` (the
    simulated test, with the encoder's quantisation); the other details of
    the controller as the ``practice`` reading (one sample of current-loop
    delay, the encoder's averaged speed)."""
    base = params.updated({"reading": "practice"})
    N = base.current_samples_per_speed_sample
    rows = []
    for name, g in gains.items():
        for d in range(N + 1):
            p = base.updated({"speed_delay_s": d * base.timing.Tsi})
            m = loop_figures(p, g)
            rows.append({"candidate": name, "delay_samples": d,
                         "delay_ms": d * base.timing.Tsi * 1e3,
                         "pm_speed_deg": m["pm_speed_deg"], "gm_speed_dB": m["gm_speed_dB"],
                         "stable": m["stable_speed"], "status": simulate(p, g).status})
    return pd.DataFrame(rows).set_index(["candidate", "delay_samples"])


def stability_boundary(sweep: pd.DataFrame) -> pd.DataFrame:
    """Per candidate: the longest delay (ms) up to which its speed loop is
    linearly stable (``stable_up_to_ms``), the simulated test is not
    ``unstable`` (``simulated_up_to_ms``: with the encoder's quantisation a
    lightly damped loop holds a limit cycle before its linear margin is
    gone), and it keeps :data:`SHIP_PM_DEG` and :data:`SHIP_GM_DB`
    (``margins_up_to_ms``).  NaN: not even at 0.  "Up to" counts from 0: the
    longest delay of an unbroken run of good points."""
    def up_to(g: pd.DataFrame, good: pd.Series) -> float:
        bad = g.loc[~good, "delay_ms"]
        run = g.loc[good & (g["delay_ms"] < (bad.min() if len(bad) else np.inf)), "delay_ms"]
        return float(run.max()) if len(run) else np.nan
    out = {}
    for name, g in sweep.groupby(level="candidate", sort=False):
        out[name] = {
            "stable_up_to_ms": up_to(g, g["stable"]),
            "simulated_up_to_ms": up_to(g, g["status"] != "unstable"),
            "margins_up_to_ms": up_to(g, g["stable"] & (g["pm_speed_deg"] >= SHIP_PM_DEG)
                                      & (g["gm_speed_dB"] >= SHIP_GM_DB))}
    return pd.DataFrame.from_dict(out, orient="index").rename_axis("candidate")


def preset_margins(params: Parameters, gains: dict[str, Gains]) -> pd.DataFrame:
    """Rows (candidate, reading): phase and gain margins and sensitivity
    peaks of both loops (``ms_*`` NaN when that loop is unstable), and
    ``meets``: both loops within :data:`SHIP_PM_DEG`, :data:`SHIP_GM_DB`,
    :data:`SHIP_MS`."""
    rows = []
    for name, g in gains.items():
        for reading in READINGS:
            p = params.updated({"reading": reading})
            row = {"candidate": name, "reading": reading, **loop_figures(p, g)}
            row["meets"] = bool(all(
                row[f"stable_{x}"] and row[f"pm_{x}_deg"] >= SHIP_PM_DEG
                and row[f"gm_{x}_dB"] >= SHIP_GM_DB and row[f"ms_{x}"] <= SHIP_MS
                for x in ("current", "speed")))
            rows.append(row)
    return pd.DataFrame(rows).set_index(["candidate", "reading"])


def iq_ref_noise_rms(run: Run) -> float:
    """The rms of i_q* about its mean over the :data:`NOISE_WINDOW_S` before
    the load step, A: at constant speed and no load, what the speed
    measurement's quantisation makes of the current reference (0 for the
    exact speed of the ``paper`` reading)."""
    s = run.params.scenario
    tr = run.trace
    w = tr.iq_ref_A[(tr.t_s >= s.t_load_on - NOISE_WINDOW_S) & (tr.t_s < s.t_load_on)]
    return float(np.sqrt(np.mean((w - w.mean()) ** 2))) if len(w) else np.nan


def preset_runs(params: Parameters, gains: dict[str, Gains]) -> pd.DataFrame:
    """Rows (candidate, reading): the simulated test's ``status``,
    ``load_drop_rpm``, ``recovery_time_s``, ``overshoot_pct`` and
    ``iq_ref_noise_A`` (:func:`iq_ref_noise_rms`)."""
    rows = []
    for name, g in gains.items():
        for reading in READINGS:
            run = simulate(params.updated({"reading": reading}), g)
            m = run.metrics
            rows.append({"candidate": name, "reading": reading, "status": m["status"],
                         "load_drop_rpm": m["load_drop_rpm"],
                         "recovery_time_s": m["recovery_time_s"],
                         "overshoot_pct": m["overshoot_pct"],
                         "iq_ref_noise_A": iq_ref_noise_rms(run) if run.bounded else np.nan})
    return pd.DataFrame(rows).set_index(["candidate", "reading"])


FAST_TSW_TARGET_S = 0.25e-3
"""The faster speed loop the issue asks about, s.  The speed period must be a
whole number of current samples, so :func:`fast_speed_period` takes the
longest one not above it (0.2 ms at the paper's Tsi = 100 us)."""
OBSERVER_BANDWIDTH = 500.0
"""The observer bandwidth the free-fall comparison uses, rad/s (it keeps the
ship design's 45 deg under the firmware and practice readings)."""


def fast_speed_period(params: Parameters, target_s: float = FAST_TSW_TARGET_S) -> float:
    """The longest whole number (at least one) of current samples Tsi not
    above ``target_s``, s."""
    Tsi = params.timing.Tsi
    return max(int(np.floor(target_s / Tsi + 1e-9)), 1) * Tsi


def free_fall_options(params: Parameters, bandwidth: float = OBSERVER_BANDWIDTH
                      ) -> pd.DataFrame:
    """What attacks the load drop, under ``params``' reading, each with the
    ship design (:func:`ship_design`) for its own timing: the design alone,
    with the load observer (``bandwidth`` rad/s), with the faster speed loop
    (:func:`fast_speed_period`), and with both.  Columns: ``Tsw_ms``, the
    free fall T_L Tsw / J before the first speed sample can react
    (``free_fall_rpm``), ``a``, the gains, the speed loop's ``pm``/``gm``/
    ``ms``, the run's ``status``, ``load_drop_rpm``, ``recovery_time_s`` and
    ``iq_ref_noise_A``."""
    from spmsm.studies.metric_anatomy import free_fall_drop_rpm

    fast = params.updated({"Tsw": fast_speed_period(params)})
    rows = {}
    for label, base, observe in (("ship design", params, False),
                                 ("+ load observer", params, True),
                                 ("faster speed loop", fast, False),
                                 ("faster speed loop + observer", fast, True)):
        a, g = ship_design(base)
        p = base.updated({"speed_observer": "load", "observer_bandwidth": bandwidth}) \
            if observe else base
        m = loop_figures(p, g)
        run = simulate(p, g)
        rows[label] = {
            "Tsw_ms": p.timing.Tsw * 1e3, "free_fall_rpm": free_fall_drop_rpm(p), "a": a,
            **g.as_dict(), "pm_speed_deg": m["pm_speed_deg"], "gm_speed_dB": m["gm_speed_dB"],
            "ms_speed": m["ms_speed"],
            "status": run.status, "load_drop_rpm": run.metrics["load_drop_rpm"],
            "recovery_time_s": run.metrics["recovery_time_s"],
            "iq_ref_noise_A": iq_ref_noise_rms(run) if run.bounded else np.nan}
    return pd.DataFrame.from_dict(rows, orient="index")


def ship_table(params: Parameters) -> pd.DataFrame:
    """The gains to ship for each named reading (:func:`ship_design`): rows
    ``for R``; columns ``a``, the four gains, ``speed PM under Q (deg)``,
    ``speed GM under Q (dB)`` and ``meets under Q`` for each reading Q, and
    the test under R (``status``,
    ``load_drop_rpm``, ``recovery_time_s``, ``iq_ref_noise_A``)."""
    rows = {}
    for reading in READINGS:
        p = params.updated({"reading": reading})
        a, g = ship_design(p)
        row: dict = {"a": a, **g.as_dict()}
        under = preset_margins(params, {"ship": g}).xs("ship")
        for q in READINGS:
            row[f"speed PM under {q} (deg)"] = under.loc[q, "pm_speed_deg"]
            row[f"speed GM under {q} (dB)"] = under.loc[q, "gm_speed_dB"]
            row[f"meets under {q}"] = bool(under.loc[q, "meets"])
        run = simulate(p, g)
        row.update({"status": run.status, "load_drop_rpm": run.metrics["load_drop_rpm"],
                    "recovery_time_s": run.metrics["recovery_time_s"],
                    "iq_ref_noise_A": iq_ref_noise_rms(run)})
        rows[f"for {reading}"] = row
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("gains to ship")


def safe_choices(table: pd.DataFrame) -> list[str]:
    """The readings whose gains to ship (rows of :func:`ship_table`) keep the
    margins under all three readings."""
    return [name.split()[-1] for name, row in table.iterrows()
            if all(row[f"meets under {q}"] for q in READINGS)]


def box_corners(params: Parameters, gains: dict[str, Gains], box) -> pd.DataFrame:
    """Every candidate on every corner of ``box`` (a
    :class:`spmsm.studies.perturbation_box.Box`) and its centre, under
    ``params``' reading: per candidate the share of valid runs (%), how many
    are ``unstable``, the worst ``load_drop_rpm`` and ``recovery_time_s`` of
    the valid ones and the corner of the worst load drop."""
    from spmsm.sim.batch import simulate_batch

    corners = np.vstack([box.corners(), 0.5 * (box.low + box.high)])
    perturbs = [box.perturbation(x) for x in corners]
    rows = {}
    for name, g in gains.items():
        df = simulate_batch(params, [g] * len(perturbs), perturbs)
        valid = df["status"].isin(("ok", "limited"))
        drops = df.loc[valid, "load_drop_rpm"]
        worst = corners[int(drops.idxmax())] if len(drops) else None
        rows[name] = {"valid_pct": 100.0 * valid.mean(),
                      "unstable": int((df["status"] == "unstable").sum()),
                      "worst_load_drop_rpm": float(drops.max()) if len(drops) else np.nan,
                      "worst_recovery_s": float(df.loc[valid, "recovery_time_s"].max())
                      if len(drops) else np.nan,
                      "worst_corner": ", ".join(f"{n} x{v:.2f}" for n, v in zip(box.names, worst))
                      if worst is not None else "-"}
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("candidate")
