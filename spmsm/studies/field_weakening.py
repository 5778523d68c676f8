"""Field weakening in closed loop against the envelope: what each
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

from spmsm.model.envelope import envelope, load_limit
from spmsm.model.steady_state import id_at_voltage_limit, steady_motor
from spmsm.model.flux_map import FluxMap
from spmsm.base.frames import rpm_to_rad_s
from spmsm.base.options import FieldWeakening, words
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
    (:func:`~spmsm.model.steady_state.id_at_voltage_limit`; 0 where i_d = 0 fits),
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


CHECK_METHODS: tuple[str, ...] = ("feedforward", "voltage_loop")
"""The methods with field weakening to check (:func:`model_dependence`,
:func:`spmsm.studies.envelope_check.envelope_check`)."""


def closed_loop_runs(params: Parameters = PAPER, speed_over_base: float = 1.5,
                     methods: Sequence[str] = METHODS) -> dict:
    """The runs behind :func:`closed_loop` at one speed, with their traces:
    method -> :class:`spmsm.sim.run.Run` (matched scheme, n_ref =
    ``speed_over_base`` x the base speed, the :func:`allowed_load`)."""
    n = speed_over_base * base_speed_rpm(params)
    T = allowed_load(params, n)
    return {m: simulate(params.updated({"field_weakening": m, "n_ref": n, "T_load": T}))
            for m in methods}


def id0_limit_torque(params: Parameters, speeds_rpm: Sequence[float]) -> np.ndarray:
    """The largest electromagnetic torque (N m) of i_d = 0 control (the
    paper's) at each speed (r/min), dq constants: K_t min(I_max, i_q,u)
    with i_q,u the i_q at which the steady state of Eq. 5-6 at i_d = 0
    reaches |u| = u_max, the positive root of (Rs^2 + (omega_e Lq)^2) i_q^2
    + 2 Rs omega_e psi_f i_q + (omega_e psi_f)^2 - u_max^2 = 0; NaN beyond
    the speed where even i_q = 0 needs more than u_max (omega_e psi_f =
    u_max)."""
    mot = steady_motor(params)
    w_e = mot.p * rpm_to_rad_s(np.asarray(speeds_rpm, dtype=float))
    a = mot.Rs_ohm ** 2 + (w_e * mot.Lq_H) ** 2
    b = mot.Rs_ohm * w_e * mot.psi_f_Wb
    c = (w_e * mot.psi_f_Wb) ** 2 - mot.u_max_V ** 2
    with np.errstate(invalid="ignore"):
        iq_u = (-b + np.sqrt(b * b - a * c)) / a
    iq = np.where(c <= 0, np.minimum(iq_u, mot.I_max_A), np.nan)
    return 1.5 * mot.p * mot.psi_f_Wb * iq


__all__ += ["CHECK_METHODS", "closed_loop_runs", "id0_limit_torque"]


MISMATCHES: tuple[dict[str, float], ...] = ({"psi_f": 1.05}, {"psi_f": 0.95},
                                            {"Ld": 0.9, "Lq": 0.9})
"""Plant perturbations of :func:`model_dependence`: the magnets 5 % stronger
and weaker than the controller's psi_f, the inductance 10 % lower."""


def model_dependence(params: Parameters = PAPER, speed_over_base: float = 1.5,
                     perturbs: Sequence[dict[str, float]] = MISMATCHES,
                     methods: Sequence[str] = CHECK_METHODS) -> pd.DataFrame:
    """Each method at ``speed_over_base`` x base speed under the
    :func:`allowed_load` with the plant perturbed (the controller keeps the
    nominal constants: the feedforward's i_d* is computed from them, the
    voltage loop measures |u*|), matched scheme.  Columns: ``perturb``
    (``psi_f x1.05`` ...; ``nominal`` first), ``method``, ``status``,
    ``load_drop_rpm``, ``recovery_time_s``, ``v_limit_time_s`` (s the
    voltage limit acted), and over the last :data:`STEADY_WINDOW_S` of the
    load window the mean ``id_A`` and the largest |u| over u_max
    ``u_over_umax_load``."""
    n = speed_over_base * base_speed_rpm(params)
    T = allowed_load(params, n)
    u_lim = steady_motor(params).u_max_V
    t1 = params.scenario.t_load_off
    rows = []
    for pert in ({}, *perturbs):
        name = ", ".join(f"{k} x{v:g}" for k, v in pert.items()) or "nominal"
        if set(pert) == {"Ld", "Lq"} and pert["Ld"] == pert["Lq"]:
            name = f"Ld, Lq x{pert['Ld']:g}"
        for method in methods:
            p = params.updated({"field_weakening": method, "n_ref": n, "T_load": T})
            run = simulate(p, perturb=pert or None)
            m = run.metrics
            row = {"perturb": name, "method": method, "status": m["status"],
                   "load_drop_rpm": m["load_drop_rpm"], "recovery_time_s": m["recovery_time_s"],
                   "v_limit_time_s": m["v_limit_time_s"]}
            if len(run.trace) and run.trace["t_s"].iloc[-1] >= t1:
                st = _steady(run.trace, t1 - STEADY_WINDOW_S, t1)
                row.update(id_A=st["id_A"], u_over_umax_load=st["u_V"] / u_lim)
            else:                       # an unstable run stops where it diverged
                row.update(id_A=math.nan, u_over_umax_load=math.nan)
            rows.append(row)
    return pd.DataFrame(rows)


__all__ += ["MISMATCHES", "model_dependence"]


def map_steady_state(params: Parameters, fmap: FluxMap, n_rpm: float, T_load_Nm: float
                     ) -> tuple[float, float, float]:
    """The steady state field weakening aims at on the flux-map plant
    ``fmap`` at ``n_rpm`` (r/min) under ``T_load_Nm`` (N m): the map's
    position-mean flux linkages (:func:`spmsm.model.steady_state.map_flux`), i_d
    on the voltage ellipse at fw_margin u_max for each i_q
    (:func:`spmsm.control.field_weakening.voltage_limit_id`, the plant's Rs),
    and i_q where the map's mean torque meets T_load + B omega_m (Eq. 8;
    bisection in [0, iq_max]).  Returns ``(i_d A, i_q A, |u| V)``."""
    from spmsm.control.field_weakening import FW_BISECTIONS, voltage_limit_id
    from spmsm.model.steady_state import map_flux
    mot = steady_motor(params)
    flux = map_flux(fmap)
    w_m = rpm_to_rad_s(n_rpm)
    w_e = mot.p * w_m
    u_t = params.reading.fw_margin * mot.u_max_V
    T_need = T_load_Nm + params.motor.B * w_m

    def state(i_q: float) -> tuple[float, float]:
        i_d = float(voltage_limit_id(flux, mot.Rs_ohm, u_t, mot.I_max_A, np.array([w_e]),
                                     np.array([i_q]))[0])
        return i_d, float(flux(np.array([i_d]), np.array([i_q]))[2][0])

    lo, hi = 0.0, mot.I_max_A
    for _ in range(FW_BISECTIONS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if state(mid)[1] < T_need else (lo, mid)
    i_q = 0.5 * (lo + hi)
    i_d = state(i_q)[0]
    psi_d, psi_q, _ = flux(np.array([i_d]), np.array([i_q]))
    u = math.hypot(mot.Rs_ohm * i_d - w_e * float(psi_q[0]),
                   mot.Rs_ohm * i_q + w_e * float(psi_d[0]))
    return i_d, i_q, u


def fe_closed_loop(params: Parameters, fmap: FluxMap, speed_over_base: float = 1.5,
                   methods: Sequence[str] = METHODS) -> pd.DataFrame:
    """Each method on the flux-map plant ``fmap`` at ``speed_over_base``
    times the dq constants' base speed under rated torque (where the map's
    envelope allows it; else :data:`LOAD_FRACTION` of its torque there),
    matched scheme: the feedforward reads the table of the map's steady
    state (:func:`spmsm.control.field_weakening.feedforward_table`), the
    voltage loop measures |u*|.  Columns ``method``, ``n_ref_rpm``,
    ``T_load_Nm``, ``status``, ``limit``, ``shortfall_rpm``,
    ``load_drop_rpm``, ``recovery_time_s``, and over the last
    :data:`STEADY_WINDOW_S` of the load window the mean ``id_A``, ``iq_A``,
    the mean |u| over u_max ``u_over_umax``, with the map's steady state
    (:func:`map_steady_state`) ``id_pred_A``, ``iq_pred_A`` and the errors
    ``id_err_A``, ``iq_err_A``; what the oscillation test met at the end
    (``osc_speed_pp_rpm``, ``osc_iq_pp_A``) and the bounds of the forced
    ripple it allowed for (``fe_forced_pp_rpm``, ``fe_forced_iq_pp_A``:
    :func:`spmsm.sim.configuration.forced_floors`)."""
    from spmsm.control.tuning import matched
    from spmsm.model.envelope import envelope as model_envelope
    from spmsm.sim.configuration import forced_floors
    from spmsm.sim.run import scenario_row
    from spmsm.model.envelope import load_limit as model_load_limit
    p_fe = params.updated({"plant": "fe"})
    n = speed_over_base * base_speed_rpm(params)
    T_N = rated_torque(params.motor)
    T = T_N if model_load_limit(p_fe, T_N, fmap).n_rpm > n else \
        LOAD_FRACTION * model_envelope(p_fe, fmap, [n]).points[0].T_max_Nm
    u_lim = steady_motor(params).u_max_V
    i_d_p, i_q_p, _ = map_steady_state(params, fmap, n, T)
    t1 = params.scenario.t_load_off
    rows = []
    for method in methods:
        p = p_fe.updated({"field_weakening": method, "n_ref": n, "T_load": T})
        run = simulate(p, flux_map=fmap)
        m = run.metrics
        w = run.trace[(run.trace.t_s >= t1 - STEADY_WINDOW_S) & (run.trace.t_s < t1)]
        i_d, i_q = float(w.id_A.mean()), float(w.iq_A.mean())
        rows.append({"method": method, "n_ref_rpm": n, "T_load_Nm": T, "status": m["status"],
                     "limit": m["limit"], "shortfall_rpm": m["shortfall_rpm"],
                     "load_drop_rpm": m["load_drop_rpm"],
                     "recovery_time_s": m["recovery_time_s"], "id_A": i_d, "iq_A": i_q,
                     "u_over_umax": float(np.hypot(w.ud_V, w.uq_V).mean()) / u_lim,
                     "id_pred_A": i_d_p, "iq_pred_A": i_q_p,
                     "id_err_A": i_d - i_d_p, "iq_err_A": i_q - i_q_p,
                     "osc_speed_pp_rpm": m["osc_speed_pp_rpm"], "osc_iq_pp_A": m["osc_iq_pp_A"],
                     **dict(zip(("fe_forced_pp_rpm", "fe_forced_iq_pp_A"), map(float, forced_floors(
                         p, np.array([scenario_row(p, matched(p))]), fmap)[0])))})
    return pd.DataFrame(rows)


__all__ += ["map_steady_state", "fe_closed_loop"]
