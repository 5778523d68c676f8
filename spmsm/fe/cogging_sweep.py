"""Cogging torque against the two pieces of geometry the paper omits and
cogging depends on most: the magnet's pole arc (RMxprt's embrace) and the
stator's slot opening.

Each point is the no-load torque over exactly one cogging period,
2 pi / lcm(Q, 2p) mechanical (15 deg for 24 slots, 4 poles), at every rotor
step (warm-started Newton solves, Arkkio torque), the rest of the model at
the given FE inputs, on the unskewed rotor (``skew_deg`` is not applied).
Over one period the cogging torque of this symmetric mesh (stator mirrored
about every tooth and slot centre, rotor about every pole centre) is odd
about the aligned position, T(-theta) = -T(theta), with T(0) = 0 and a mean
of zero.  The sweep uses that to solve only the first half period and
mirror it (``half_period=True``); :func:`cogging_period` with
``half_period=False`` solves the whole period, so that a test checks the
symmetry and that both give the same peak-to-peak.
"""

from __future__ import annotations

import math
import time
from typing import Sequence

import numpy as np

from spmsm.fe import post
from spmsm.fe.parameters import FEParams
from spmsm.fe.solver import build_problem, solve
from spmsm.model.parameters import ParameterError, Parameters
from spmsm.model.rated import rated_torque

SWEEP_BAND_STEPS = 180
"""Band steps per pole of the sweep: 0.5 deg mech, 30 positions per cogging
period (the default model's 360 halves the step; the peak-to-peak moves by
0.1 % at the default geometry, by up to 5 % at the sweep's corners)."""


def cogging_period(fe: FEParams, p: int, half_period: bool = False) -> dict:
    """No-load torque over one cogging period at every rotor step:
    ``angle_mech_deg`` (n,), ``torque_Nm`` (n,), ``pp_Nm``, ``mean_Nm``,
    ``solves``, ``seconds``.  ``half_period``: solve steps 0 .. n/2 only and
    take T(n - k) = -T(k) for the rest (see the module text)."""
    fe.check(p)
    t0 = time.perf_counter()
    pb = build_problem(fe, p)
    period = 2 * math.pi / math.lcm(fe.slots, 2 * p)
    n = period / pb.step
    if abs(n - round(n)) > 1e-6:
        raise ParameterError(f"parameter 'band_steps' must put a whole number of rotor steps "
                             f"in the cogging period ({math.degrees(period):g} deg) "
                             f"(got {fe.band_steps})")
    n = int(round(n))
    solved = n // 2 + 1 if half_period else n
    T, sol = [], None
    for k in range(solved):
        sol = solve(pb, k, A0=None if sol is None else sol.A)
        T.append(post.arkkio_torque(pb, sol))
    T = np.array(T)
    if half_period:                          # T(n - k) = -T(k), k = 1 .. n - solved
        T = np.concatenate([T, -T[1:n - solved + 1][::-1]])
    return {"angle_mech_deg": np.degrees(np.arange(n) * pb.step), "torque_Nm": T,
            "pp_Nm": float(T.max() - T.min()), "mean_Nm": float(T.mean()),
            "solves": solved, "seconds": time.perf_counter() - t0}


def cogging_sweep(params: Parameters, fe: FEParams, pole_arcs: Sequence[float],
                  slot_openings_m: Sequence[float],
                  band_steps: int = SWEEP_BAND_STEPS) -> list[dict]:
    """Cogging peak-to-peak on the grid ``pole_arcs`` x ``slot_openings_m``
    (fraction of the pole pitch; m), on a band of ``band_steps`` steps per
    pole, half a period solved and mirrored.  Rows: ``pole_arc``,
    ``slot_opening_m``, ``pp_Nm``, ``pct_rated`` (Eq. 4), ``solves``,
    ``seconds``.  A geometry the rules refuse is a one-line
    :class:`ParameterError` before anything is solved."""
    p = params.motor.p
    T_N = rated_torque(params.motor)
    grid = [(float(a), float(b)) for a in pole_arcs for b in slot_openings_m]
    sweep_steps = int(round(fe.sweep_deg * band_steps * p / 180))   # the rated-load rule's
    variants = [fe.updated(band_steps=band_steps, pole_arc=a, slot_opening=b,
                           load_positions=max(1, min(fe.load_positions, sweep_steps)))
                for a, b in grid]
    for f in variants:                       # every rule first: fail before minutes of solves
        f.check(p)
    rows = []
    for (a, b), f in zip(grid, variants):
        c = cogging_period(f, p, half_period=True)
        rows.append({"pole_arc": a, "slot_opening_m": b, "pp_Nm": c["pp_Nm"],
                     "pct_rated": 100 * c["pp_Nm"] / T_N, "solves": c["solves"],
                     "seconds": c["seconds"]})
    return rows


__all__ = ["cogging_period", "cogging_sweep", "SWEEP_BAND_STEPS"]
