"""The inductance gap: the FE's per-phase L_d, L_q (6.5 / 6.3 mH) against
the paper's control value (8.2 mH) and its Maxwell check values (13.0 /
14.1 mH, Table 3).  Three readings, each computed here:

1. **End-winding leakage** (:mod:`spmsm.fe.end_winding`) added to both axes.
2. **Convention**: Maxwell's figure is a line-to-line inductance.  With
   phases a and b in series (i_a = -i_b, c open), psi_a - psi_b =
   2 (L_aa - M_ab) i, and for a machine without saliency L_aa - M_ab is
   the synchronous inductance, so L_line = 2 L_s; with saliency the
   line-to-line inductance swings between 2 L_d and 2 L_q with the rotor
   position.  :func:`line_to_line` gives 2 x (L + L_ew) for each axis.
3. **Inverse calibration**: which magnet (thickness or remanence) and turns
   give psi_f = 0.32 Wb *and* L_d = 13.0 mH (or 8.2 mH) together, and the
   resistance that follows (:func:`inverse_calibration`).

What is identifiable.  The turns are calibrated to psi_f, N = psi_f / phi_1
(phi_1 the fundamental flux linkage per turn), and every inductance is
N^2 times a permeance per turn^2, P, so L = psi_f^2 P / phi_1^2.  The
remanence B_r enters phi_1 only (exactly phi_1 ~ B_r with linear iron, so
L ~ 1/B_r^2), the magnet thickness h_m both phi_1 and P (through the
effective gap g + h_m/mu_rec).  Two targets (psi_f, L_d) fix two unknowns:
the turns and *one* magnet quantity.  B_r and h_m are not separately
identifiable from them, so each is solved for with the other held at its
assumed value: (h_m, N) at B_r = 0.96 T, and (B_r, N) at h_m = 3.5 mm.  The
resistance estimate (:func:`spmsm.fe.winding.resistance_estimate`, same
slot, fill factor and 75 degC) scales as N^2 and follows.

Inductances here are those of the chapter's sensitivity study
(:func:`spmsm.fe.study.sensitivity`): frozen permeability at the rated
point, rotor step 0, on a coarse band (72 steps per pole, which moves L_d
by under 0.1 % against the default 360).
"""

from __future__ import annotations

import math
import time
from typing import Mapping

from scipy.optimize import brentq

from spmsm.fe.end_winding import end_winding_leakage
from spmsm.fe.parameters import FEParams
from spmsm.fe.solver import build_problem, solve
from spmsm.fe.study import (calibrate, frozen_inductances, no_load_sweep, phase_currents,
                             sensitivity, theta_e)
from spmsm.fe.winding import resistance_estimate
from spmsm.model.parameters import ParameterError, Parameters
from spmsm.model.rated import rated_iq

COARSE = {"band_steps": 72, "load_positions": 6}
"""The sensitivity study's coarse band (see the module text)."""

UNKNOWNS: dict[str, tuple[float, float]] = {"magnet_thickness": (0.6e-3, 3.5e-3),
                                            "Br": (0.45, 0.96)}
"""The magnet quantities :func:`inverse_calibration` solves for, with their
search brackets (m; T).  The upper ends are the assumed values: a larger
inductance than the model's needs less flux per turn."""


def line_to_line(L_phase_H: float, L_ew_H: float = 0.0) -> float:
    """Line-to-line inductance, H, of a non-salient phase inductance
    ``L_phase_H`` plus the end-winding leakage ``L_ew_H``: 2 (L + L_ew)
    (see the module text)."""
    return 2.0 * (L_phase_H + L_ew_H)


def inductances_at(params: Parameters, fe: FEParams) -> dict:
    """One point of the calibrated model: turns (calibrated to the motor's
    psi_f unless ``fe.turns_per_phase`` is set), L_d, L_q (frozen
    permeability at rated i_q), the end-winding leakage for those turns and
    the resistance estimate.  SI units; ``seconds`` the cost."""
    t0 = time.perf_counter()
    p = params.motor.p
    fe.check(p)
    pb = build_problem(fe, p)
    nl = no_load_sweep(pb)
    cal = calibrate(pb, nl, params.motor.psi_f, fe.turns_per_phase)
    s = solve(pb, 0, phase_currents(0.0, rated_iq(params.motor), theta_e(pb, cal, 0)), cal.turns)
    Ld, Lq = frozen_inductances(pb, cal, s, 0)
    ew = end_winding_leakage(fe, p, cal.turns)
    return {"turns_per_phase": cal.turns, "psi1_per_turn_Wb": cal.psi1_per_turn,
            "Ld_H": Ld, "Lq_H": Lq, "L_ew_H": ew.L_ew_H,
            "Rs_estimate_ohm": resistance_estimate(fe, p, cal.turns),
            "seconds": time.perf_counter() - t0}


def inverse_calibration(params: Parameters, fe: FEParams,
                        targets_H: Mapping[str, float],
                        unknowns: tuple[str, ...] = tuple(UNKNOWNS),
                        end_winding: bool = True,
                        coarse: Mapping[str, object] | None = None,
                        rtol: float = 1e-4) -> list[dict]:
    """For each unknown of ``unknowns`` (a key of :data:`UNKNOWNS`) and each
    target L_d of ``targets_H`` (name -> H, e.g. ``{"Maxwell": 13.0e-3}``),
    the value of that unknown at which the turns-calibrated model has
    L_d (+ L_ew when ``end_winding``) equal to the target, the other FE
    inputs at ``fe`` (on the ``coarse`` band, :data:`COARSE` by default).
    A root of Brent's method to ``rtol`` relative in the unknown.

    Rows: ``unknown``, ``target``, ``target_H``, ``value`` (m or T), the
    :func:`inductances_at` fields at the root, ``L_total_H`` (L_d + L_ew or
    L_d), ``evaluations`` and ``seconds``.  A target outside what the
    bracket reaches is a one-line :class:`ParameterError`."""
    coarse = dict(COARSE if coarse is None else coarse)
    base = fe.updated(**coarse)
    rows = []
    for name in unknowns:
        if name not in UNKNOWNS:
            raise ParameterError(f"unknown '{name}' of the inverse calibration must be one of "
                                 f"{', '.join(UNKNOWNS)}")
        lo, hi = UNKNOWNS[name]
        memo: dict[float, dict] = {}

        def at(x: float) -> dict:
            if x not in memo:
                memo[x] = inductances_at(params, base.updated(**{name: x}))
            return memo[x]

        def total(r: dict) -> float:
            return r["Ld_H"] + (r["L_ew_H"] if end_winding else 0.0)

        for label, L_target in targets_H.items():
            if not (isinstance(L_target, (int, float)) and math.isfinite(L_target)
                    and L_target > 0):
                raise ParameterError(f"target '{label}' must be a positive inductance in H "
                                     f"(got {L_target!r})")
            t0, n0 = time.perf_counter(), len(memo)
            f_lo, f_hi = total(at(lo)) - L_target, total(at(hi)) - L_target
            if f_lo * f_hi > 0:
                raise ParameterError(
                    f"target '{label}' = {1e3 * L_target:g} mH is outside what {name} in "
                    f"[{lo:g}, {hi:g}] reaches ({1e3 * total(at(hi)):.3g} to "
                    f"{1e3 * total(at(lo)):.3g} mH)")
            x = brentq(lambda v: total(at(v)) - L_target, lo, hi, rtol=rtol, xtol=1e-12)
            r = at(x)
            rows.append({"unknown": name, "target": label, "target_H": L_target, "value": x,
                         **{k: v for k, v in r.items() if k != "seconds"},
                         "L_total_H": total(r), "end_winding": end_winding,
                         "evaluations": len(memo) - n0,
                         "seconds": time.perf_counter() - t0})
    return rows


def sensitivity_with_end_winding(params: Parameters, fe: FEParams,
                                 changes: Mapping[str, tuple[float, ...]],
                                 coarse: Mapping[str, object] | None = None) -> dict:
    """:func:`spmsm.fe.study.sensitivity` (one input at a time set to each
    of its values, turns re-calibrated each time, on the ``coarse`` band),
    each row with the end-winding leakage of its turns (``L_ew_H``, same on
    both axes) added; ``{"rows": [...], "seconds": cost}``."""
    t0 = time.perf_counter()
    coarse = dict(COARSE if coarse is None else coarse)
    rows = sensitivity(params, fe, {k: tuple(v) for k, v in changes.items()}, coarse)
    base = fe.updated(**coarse)
    for r in rows:
        f = base if r["parameter"] == "base" else base.updated(**{r["parameter"]: r["value"]})
        r["L_ew_H"] = end_winding_leakage(f, params.motor.p, r["turns_per_phase"]).L_ew_H
    return {"rows": rows, "seconds": time.perf_counter() - t0}


__all__ = ["line_to_line", "inductances_at", "inverse_calibration",
           "sensitivity_with_end_winding", "UNKNOWNS", "COARSE"]
