"""The closed loop's largest load against the envelope, for the chapter "The
operating envelope": at each speed and field-weakening method, the largest
load step the drive holds (a bisection on T_load, one kernel run per step)
against the envelope's torque at the voltage the methods aim at.
"""

from __future__ import annotations

import time
from typing import Sequence

import numpy as np
import pandas as pd

from spmsm.base.frames import rpm_to_rad_s
from spmsm.model.envelope import envelope
from spmsm.model.parameters import PAPER, Parameters
from spmsm.studies.field_weakening import CHECK_METHODS, base_speed_rpm

CHECK_SPEEDS_OVER_BASE = (0.5, 1.0, 1.25, 1.5, 2.0, 2.5)
"""The speeds of :func:`envelope_check`, as multiples of the I_max base
speed: two in the constant-torque region, four in field weakening (2.5 x
base is 8647 r/min for the paper's motor, below its maximum speed 9332)."""
HOLD_BAND = 1e-3
"""A load is held when the speed returns to within this fraction of n_ref
after the load step and stays there until the load is removed (the run's
``recovery_time_s`` with the band ``band`` set to it)."""
HOLD_RTOL = 1e-4
"""The bisection on T_load stops when its bracket is this fraction of the
envelope's torque at the speed (about 1 mN m)."""
HOLD_BRACKET = 1.1
"""The bisection's upper end: this times the envelope's load at the full
u_max (which the drive cannot hold at the target fw_margin u_max)."""


def envelope_load(params: Parameters, n_rpm: float, u_fraction: float = 1.0) -> float:
    """The largest steady load (N m) the envelope allows at ``n_rpm``
    (r/min) with the voltage limit at ``u_fraction`` times u_max =
    Vdc/sqrt(3): its largest electromagnetic torque there less the friction
    B omega_m (Eq. 8 in steady state); dq constants (the closed form for
    Ld = Lq)."""
    p = params if u_fraction == 1.0 else params.updated(
        {"Vdc": params.motor.Vdc * u_fraction})
    T_max = envelope(p, speeds_rpm=[n_rpm]).points[0].T_max_Nm
    return T_max - params.motor.B * rpm_to_rad_s(n_rpm)


def holds_load(params: Parameters, n_rpm: float, T_load_Nm: float, method: str,
               gains=None, band: float = HOLD_BAND) -> bool:
    """Whether the closed loop (``field_weakening`` = ``method``, the
    matched scheme unless ``gains``) at n_ref = ``n_rpm`` (r/min) holds the
    load step ``T_load_Nm`` (N m) of the paper's scenario: after the step
    the speed returns to within ``band`` x n_ref and stays there until the
    load is removed (a finite ``recovery_time_s`` under that band), and the
    run is not unstable.  One kernel run (:func:`spmsm.sim.batch.simulate_batch`
    of one row: n_ref, T_load and the method are the batch's shared
    configuration, so a batch cannot hold several loads)."""
    m = hold_run(params, n_rpm, T_load_Nm, method, gains, band)
    return bool(np.isfinite(m["recovery_time_s"]) and m["status"] != "unstable")


def hold_run(params: Parameters, n_rpm: float, T_load_Nm: float, method: str,
             gains=None, band: float = HOLD_BAND) -> pd.Series:
    """The metrics (:func:`spmsm.sim.batch.simulate_batch`, one row) of the
    run :func:`holds_load` judges."""
    from spmsm.control.tuning import matched
    from spmsm.sim.batch import simulate_batch
    p = params.updated({"field_weakening": method, "n_ref": float(n_rpm),
                        "T_load": float(T_load_Nm), "band": band})
    return simulate_batch(p, [matched(p) if gains is None else gains]).iloc[0]


def held_load(params: Parameters, n_rpm: float, method: str, band: float = HOLD_BAND,
              rtol: float = HOLD_RTOL) -> tuple[float, int]:
    """The largest load step (N m) the closed loop holds at ``n_rpm``
    (:func:`holds_load`), by bisection on T_load between 0 (which must be
    held) and :data:`HOLD_BRACKET` times the envelope's load at the full
    u_max (which must not), to a bracket of ``rtol`` times that load.
    Returns ``(the held end of the bracket N m, kernel runs)``."""
    top = envelope_load(params, n_rpm)
    lo, hi = 0.0, HOLD_BRACKET * top
    if not holds_load(params, n_rpm, lo, method, band=band):
        raise ValueError(f"{method} at {n_rpm:.6g} r/min does not even hold the unloaded "
                         f"speed within the band {band:g}")
    if holds_load(params, n_rpm, hi, method, band=band):
        raise ValueError(f"{method} at {n_rpm:.6g} r/min holds {hi:.6g} N m, beyond the "
                         f"envelope's {top:.6g} N m")
    runs = 2
    while hi - lo > rtol * top:
        mid = 0.5 * (lo + hi)
        if holds_load(params, n_rpm, mid, method, band=band):
            lo = mid
        else:
            hi = mid
        runs += 1
    return lo, runs


def envelope_check(params: Parameters = PAPER,
                   speeds_over_base: Sequence[float] = CHECK_SPEEDS_OVER_BASE,
                   methods: Sequence[str] = CHECK_METHODS,
                   band: float = HOLD_BAND) -> pd.DataFrame:
    """The largest load the closed loop holds (:func:`held_load`) at each
    speed and method, against the envelope (dq constants, matched scheme).

    The fair comparison is the envelope at the voltage the methods aim at,
    fw_margin u_max (both hold |u| there in steady state), and at the
    lowest speed the hold criterion accepts, n_ref (1 - ``band``): a load
    the drive holds only slightly below n_ref still counts.  Columns:
    ``speed_over_base``, ``n_ref_rpm``, ``method``, ``T_held_Nm``, the
    envelope's loads ``T_env_target_Nm`` (fw_margin u_max, at n_ref (1 -
    band)) and ``T_env_full_Nm`` (u_max, at n_ref), the error
    ``err_Nm`` = T_held - T_env_target and as % of T_env_target
    (``err_pct``) and of the largest torque of the envelope (``err_of_max_pct``,
    as :func:`spmsm.model.envelope.torque_error`), the margin's cost
    ``margin_cost_pct`` (the envelope's load at fw_margin u_max over that
    at u_max, both at n_ref, less 1, %), the load drop ``drop_held_rpm``
    and the recovery time ``recovery_held_s`` (into the band) of the run at
    the held load, the kernel ``runs`` (the bisection's and that one) and
    their wall time ``wall_s``.  ``attrs``: ``band``,
    ``fw_margin``, ``T_max_Nm`` (the envelope's largest torque), ``runs``,
    ``wall_s``."""
    n_b = base_speed_rpm(params)
    k = params.reading.fw_margin
    T_top = envelope(params, speeds_rpm=[0.0]).points[0].T_max_Nm
    rows = []
    for f in speeds_over_base:
        n = f * n_b
        T_target = envelope_load(params, n * (1.0 - band), k)
        T_full = envelope_load(params, n)
        margin_cost = (envelope_load(params, n, k) / T_full - 1.0) * 100.0
        for method in methods:
            start = time.perf_counter()
            T_held, runs = held_load(params, n, method, band=band)
            at_held = hold_run(params, n, T_held, method, band=band)
            rows.append({"speed_over_base": f, "n_ref_rpm": n, "method": method,
                         "T_held_Nm": T_held, "T_env_target_Nm": T_target,
                         "T_env_full_Nm": T_full, "err_Nm": T_held - T_target,
                         "err_pct": (T_held / T_target - 1.0) * 100.0,
                         "err_of_max_pct": (T_held - T_target) / T_top * 100.0,
                         "margin_cost_pct": margin_cost,
                         "drop_held_rpm": float(at_held["load_drop_rpm"]),
                         "recovery_held_s": float(at_held["recovery_time_s"]),
                         "runs": runs + 1, "wall_s": time.perf_counter() - start})
    out = pd.DataFrame(rows)
    out.attrs.update({"band": band, "fw_margin": k, "T_max_Nm": T_top,
                      "runs": int(out["runs"].sum()), "wall_s": float(out["wall_s"].sum())})
    return out


__all__ = ["CHECK_SPEEDS_OVER_BASE", "HOLD_BAND", "envelope_load", "holds_load", "hold_run",
           "held_load", "envelope_check"]
