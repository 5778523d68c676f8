"""The three PI schemes of Table 4, for any motor, and the fourth, ``designed``.

* ``matched`` — computed from the motor: Eq. 13 for the current loop and the
  speed-loop rule of :mod:`spmsm.control.tuning` (predicted, nothing fitted
  but the speed rule's two constants).
* ``optimized`` — the best point, by F of Eq. 14, of *this motor's own* local
  sweep over the paper's grid of scales (speed loop 0.6-1.4, current loop
  0.8-1.2, Section 3.2), which is what the paper's method does.  For the
  paper's motor it lands on (1.4, 1.2), the paper's choice.
* ``manual`` — the paper's empirical baseline carried over as its
  manual-to-matched ratios, or the ``manual_*`` parameters where given
  (:func:`spmsm.control.tuning.manual`).

Not the paper's, and kept out of :data:`SCHEMES` (which every table of the
book loops over):

* ``designed`` — closed-form and delay-aware: the modulus optimum for the
  current loop and the symmetric optimum for the speed loop, on the delays of
  ``params.reading`` (:mod:`spmsm.control.design`).  :data:`ALL_SCHEMES`
  holds the four names.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

from spmsm.control import design, tuning
from spmsm.control.tuning import Gains
from spmsm.model.parameters import Parameters
from spmsm.paper import inputs
from spmsm.sim import status
from spmsm.studies.sweep import sweep, sweep_best

SCHEMES: tuple[str, ...] = inputs.SCHEMES
"""The schemes of Table 4, in its order."""

ALL_SCHEMES: tuple[str, ...] = inputs.ALL_SCHEMES
"""Table 4's schemes and ``designed``: every name :func:`scheme` knows."""


class OptimizedPoint(NamedTuple):
    """The sweep point the ``optimized`` scheme is taken from."""

    speed_scale: float
    current_scale: float
    F: float
    """F of Eq. 14 there; NaN when no point of the sweep is valid, and the
    scales are then 1 (the matched gains, unchanged)."""


@lru_cache(maxsize=64)
def optimized_point(params: Parameters) -> OptimizedPoint:
    """``(speed_scale, current_scale, F)`` of the best valid point (status
    ``ok`` or ``limited``) of the motor's own sweep over the paper's grid
    (:func:`spmsm.studies.sweep.sweep`).  A motor none of whose sweep points
    is valid (a load beyond ``iq_max``, a speed beyond the voltage limit) has
    no optimum: the point is (1, 1, NaN) and the ``optimized`` scheme is the
    matched one, which :func:`origins` says."""
    sw = sweep(params, inputs.SWEEP_SPEED_SCALES, inputs.SWEEP_CURRENT_SCALES)
    if not status.is_valid(sw["status"]).any():
        return OptimizedPoint(1.0, 1.0, math.nan)
    best = sweep_best(sw)
    return OptimizedPoint(float(best["speed_scale"]), float(best["current_scale"]),
                          float(best["F"]))


def optimized(params: Parameters) -> Gains:
    """Matched gains times the scales of the best point of the motor's sweep."""
    a, b, _ = optimized_point(params)
    return tuning.matched(params).scaled(a, b)


def scheme(name: str, params: Parameters) -> Gains:
    """The gains of one scheme by name (``manual``, ``matched``,
    ``optimized``, ``designed``)."""
    if name == "manual":
        return tuning.manual(params)
    if name == "matched":
        return tuning.matched(params)
    if name == "optimized":
        return optimized(params)
    if name == "designed":
        return design.designed(params)
    raise ValueError(f"unknown scheme '{name}' (known: {', '.join(ALL_SCHEMES)})")


def schemes(params: Parameters) -> dict[str, Gains]:
    """The three schemes' gains for ``params``, in Table 4's order
    (``designed`` is not among them: :func:`scheme` gives it)."""
    return {name: scheme(name, params) for name in SCHEMES}


def origins(params: Parameters) -> dict[str, str]:
    """How each scheme's gains were obtained for ``params``, one sentence
    each, for every name of :data:`ALL_SCHEMES`."""
    a, b, F = optimized_point(params)
    derived = tuning.manual_is_derived(params)
    if all(derived.values()):
        manual = ("the paper's manual-to-matched ratios (Kpi 20/41, Kii 6000/14250, "
                  "Kpw 0.35/0.75, Kiw 60/150) times this motor's matched gains")
    elif not any(derived.values()):
        manual = "set by the manual_Kpi, manual_Kii, manual_Kpw, manual_Kiw parameters"
    else:
        given = ", ".join(f"manual_{k}" for k, d in derived.items() if not d)
        manual = f"set by {given}; the rest by the paper's manual-to-matched ratios"
    if math.isfinite(F):
        optimized = (f"the best point by F (Eq. 14) of this motor's own sweep over the paper's "
                     f"grid: speed x{a:g}, current x{b:g} (F = {F:.4g})")
    else:
        optimized = ("no point of this motor's sweep over the paper's grid settles, so there is "
                     "no optimum: the matched gains, unchanged")
    return {
        "manual": manual,
        "matched": "computed from the motor: Eq. 13 (current loop) and the speed-loop rule "
                   "Kpw = J wc/Kt, Kiw = Kpw wc/3, wc = 0.6/Tsw",
        "optimized": optimized,
        "designed": designed_origin(params),
    }


def designed_origin(params: Parameters) -> str:
    """One sentence: how the ``designed`` gains arise for ``params``."""
    d = design.design(params)
    c, w = d.current, d.speed
    return ("closed-form on the delays of this reading: modulus optimum "
            f"Kpi = L/(2 Tsigma_i), Kii = Kpi R/L with Tsigma_i = {c.T_sigma_s * 1e3:.4g} ms "
            f"(computation {c.computation_delay_s * 1e3:.4g} + hold {c.hold_s * 1e3:.4g}), "
            f"symmetric optimum Kpw = J/(a Kt Tsigma_w), Kiw = Kpw/(a^2 Tsigma_w), a = {w.a:g}, "
            f"with Tsigma_w = {w.T_sigma_s * 1e3:.4g} ms (current loop "
            f"{w.current_loop_s * 1e3:.4g} + i_q* delay {w.iq_delay_s * 1e3:.4g} + "
            f"measurement {w.measurement_s * 1e3:.4g} + hold {w.hold_s * 1e3:.4g})")
