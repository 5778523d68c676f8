"""Field weakening in closed loop against the envelope (issue 17): what each
``field_weakening`` method does above base speed, for the chapter "The
operating envelope" to call.

* :func:`closed_loop` -- one run per method and speed (default 1.5 x and
  2 x the I_max base speed of the envelope, 5188 and 6917 r/min for the
  paper's motor) with the paper's scenario (ramp to 0.12 s, load step
  0.2-0.4 s, end 0.6 s) and a load the envelope allows there
  (:func:`allowed_load`): status, settling, the steady i_d, i_q and |u|
  at the end of the load window and of the run against the steady state
  the envelope's equations predict (:func:`predicted_steady_state`), and
  |u| against the limit.
* :func:`table5_above_base` -- Table 5's load-step metrics (three schemes)
  at 1.5 x base speed under the rated load (which the envelope allows
  there), with ``none`` (which cannot get there: ``not_reached``) and each
  method.

Both return DataFrames; the runs are single runs or one batch each (about
1 s with the kernel compiled).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import pandas as pd

from spmsm.model.envelope import envelope, id_at_voltage_limit, load_limit, steady_motor
from spmsm.model.frames import rpm_to_rad_s
from spmsm.model.options import FieldWeakening, words
from spmsm.model.parameters import PAPER, Parameters
from spmsm.model.rated import rated_torque
from spmsm.sim.run import simulate
from spmsm.studies import tables

METHODS: tuple[str, ...] = words(FieldWeakening)
"""``none``, ``feedforward``, ``voltage_loop``."""
SPEEDS_OVER_BASE = (1.5, 2.0)
"""The speeds of the chapter, as multiples of the envelope's I_max base speed."""
LOAD_FRACTION = 0.5
"""Where the envelope does not allow rated torque at a speed, the load of
:func:`allowed_load` is this fraction of the envelope's largest torque there:
the rest is what the ramp's acceleration and the margin fw_margin take."""
STEADY_WINDOW_S = 0.01
"""The steady state is read over the last this many seconds of the load
window and of the run."""


def base_speed_rpm(params: Parameters = PAPER) -> float:
    """The envelope's I_max base speed, r/min (3459 for the paper's motor)."""
    return envelope(params, speeds_rpm=[0.0]).n_base_rpm


def allowed_load(params: Parameters, n_rpm: float) -> float:
    """A load the envelope allows at ``n_rpm`` (N m): rated torque where the
    envelope holds it there (:func:`~spmsm.model.envelope.load_limit`),
    else :data:`LOAD_FRACTION` of the envelope's largest torque at that
    speed."""
    T_N = rated_torque(params.motor)
    if load_limit(params, T_N).n_rpm > n_rpm:
        return T_N
    return LOAD_FRACTION * envelope(params, speeds_rpm=[n_rpm]).points[0].T_max_Nm


def predicted_steady_state(params: Parameters, n_rpm: float, T_load_Nm: float
                           ) -> tuple[float, float, float]:
    """The steady state at ``n_rpm`` under ``T_load_Nm`` that field weakening
    aims at, from the envelope's equations with the plant's constants:
    i_q from T_e = 1.5 p psi_f i_q = T_L + B omega_m (Eq. 7-8, Ld = Lq),
    i_d from the voltage ellipse at fw_margin u_max
    (:func:`~spmsm.model.envelope.id_at_voltage_limit`; 0 where i_d = 0 fits),
    and |u| of Eq. 5-6 there.  Returns ``(i_d A, i_q A, |u| V)``."""
    mot = steady_motor(params)
    w_m = rpm_to_rad_s(n_rpm)
    w_e = mot.p * w_m
    i_q = (T_load_Nm + params.motor.B * w_m) / (1.5 * mot.p * mot.psi_f_Wb)
    i_d, _ = id_at_voltage_limit(mot.Rs_ohm, mot.Ld_H, mot.Lq_H, mot.psi_f_Wb, w_e, i_q,
                                 params.reading.fw_margin * mot.u_max_V)
    u = math.hypot(mot.Rs_ohm * i_d - w_e * mot.Lq_H * i_q,
                   mot.Rs_ohm * i_q + w_e * (mot.Ld_H * i_d + mot.psi_f_Wb))
    return i_d, i_q, u


def _steady(trace: pd.DataFrame, t0: float, t1: float) -> dict[str, float]:
    w = trace[(trace.t_s >= t0) & (trace.t_s < t1)]
    u = np.hypot(w.ud_V, w.uq_V)
    return {"n_rpm": float(w.n_rpm.mean()), "id_A": float(w.id_A.mean()),
            "iq_A": float(w.iq_A.mean()), "u_V": float(u.max())}


def closed_loop(params: Parameters = PAPER,
                speeds_over_base: Sequence[float] = SPEEDS_OVER_BASE,
                methods: Sequence[str] = METHODS) -> pd.DataFrame:
    """One run per method and speed (module text), the matched scheme.

    Columns: ``method``, ``n_ref_rpm``, ``speed_over_base``, ``T_load_Nm``
    (:func:`allowed_load`), ``status``, ``limit``, ``shortfall_rpm``,
    ``start_time_s``, ``load_drop_rpm``, ``recovery_time_s``, then for the
    loaded steady state (end of the load window, ``_load``) and the
    unloaded one (end of the run, ``_end``): the mean speed error
    ``n_err_rpm``, the mean ``id_A``, ``iq_A``, the largest |u| over
    u_max ``u_over_umax``, and the errors ``id_err_A``, ``iq_err_A`` against
    :func:`predicted_steady_state` (``id_pred_A``, ``iq_pred_A``); and
    ``u_peak_over_umax`` over the run."""
    n_b = base_speed_rpm(params)
    u_lim = steady_motor(params).u_max_V
    rows = []
    for f in speeds_over_base:
        n = f * n_b
        T = allowed_load(params, n)
        for method in methods:
            p = params.updated({"field_weakening": method, "n_ref": n, "T_load": T})
            run = simulate(p)
            m, s = run.metrics, p.scenario
            row = {"method": method, "n_ref_rpm": n, "speed_over_base": f, "T_load_Nm": T,
                   "status": m["status"], "limit": m["limit"],
                   "shortfall_rpm": m["shortfall_rpm"], "start_time_s": m["start_time_s"],
                   "load_drop_rpm": m["load_drop_rpm"], "recovery_time_s": m["recovery_time_s"],
                   "u_peak_over_umax": m["u_peak_V"] / u_lim}
            for tag, (t0, t1), load in (("load", (s.t_load_off - STEADY_WINDOW_S, s.t_load_off), T),
                                        ("end", (s.t_end - STEADY_WINDOW_S, math.inf), 0.0)):
                st = _steady(run.trace, t0, t1)
                i_d, i_q, _ = predicted_steady_state(p, n, load)
                row.update({f"n_err_rpm_{tag}": st["n_rpm"] - n, f"id_A_{tag}": st["id_A"],
                            f"iq_A_{tag}": st["iq_A"], f"u_over_umax_{tag}": st["u_V"] / u_lim,
                            f"id_pred_A_{tag}": i_d, f"iq_pred_A_{tag}": i_q,
                            f"id_err_A_{tag}": st["id_A"] - i_d,
                            f"iq_err_A_{tag}": st["iq_A"] - i_q})
            rows.append(row)
    return pd.DataFrame(rows)


def table5_above_base(params: Parameters = PAPER, speed_over_base: float = 1.5,
                      methods: Sequence[str] = METHODS) -> pd.DataFrame:
    """Table 5 (start time s, overshoot %, load drop r/min, recovery time s,
    i_q error A; the three schemes) at ``speed_over_base`` times the base
    speed under :func:`allowed_load` (rated torque at 1.5 x base for the
    paper's motor), for each method; index (``method``, ``scheme``), with
    ``status``, ``limit`` and ``shortfall_rpm``; and Table 5 at the paper's
    own speed for comparison (``method`` ``paper_speed``, ``none``)."""
    n = speed_over_base * base_speed_rpm(params)
    T = allowed_load(params, n)
    frames = {"paper_speed": tables.schemes_metrics(params)}
    for method in methods:
        p = params.updated({"field_weakening": method, "n_ref": n, "T_load": T})
        frames[method] = tables.schemes_metrics(p)
    cols = ["status", *tables.TABLE5_METRICS, "limit", "shortfall_rpm"]
    out = pd.concat({k: v[cols] for k, v in frames.items()}, names=["method", "scheme"])
    out.insert(0, "T_load_Nm", [params.scenario.T_load] * len(frames["paper_speed"])
               + [T] * (len(out) - len(frames["paper_speed"])))
    out.insert(0, "n_ref_rpm", [params.scenario.n_ref] * len(frames["paper_speed"])
               + [n] * (len(out) - len(frames["paper_speed"])))
    return out


__all__ = ["METHODS", "SPEEDS_OVER_BASE", "base_speed_rpm", "allowed_load",
           "predicted_steady_state", "closed_loop", "table5_above_base"]
