"""The rated-load torque sampled at the cogging's own resolution.

:func:`spmsm.fe.study.run_fe` samples the rated-load torque (i_d = 0,
rated i_q, currents turning with the rotor) at ``load_positions`` = 30
positions over the 30 deg mech sweep, 1 deg apart, against a cogging
feature about 3 deg wide.  :func:`load_sampling` repeats that sweep, with
the same mesh, no-load calibration and warm starts, at each of several
position counts, up to one per rotor step (0.25 deg on the default band),
so that the ripple's dependence on the sampling shows.

A coarser count whose positions are a subset of the finest count's (n
dividing the finest, both dividing the sweep's steps: rotor steps
k = 0, K/n, 2K/n, ...) is taken from the finest sweep's solves instead of
being solved again; any other count is solved on its own.
"""

from __future__ import annotations

import copy
import time
from typing import Sequence

from spmsm.fe import skew as skewmod
from spmsm.fe.parameters import FEParams
from spmsm.fe.solver import build_problem
from spmsm.fe.study import (calibrate, no_load_sweep, phase_currents, rated_load, sweep_steps,
                            theta_e)
from spmsm.model.parameters import ParameterError, Parameters
from spmsm.model.rated import rated_iq


def load_sampling(params: Parameters, fe: FEParams,
                  positions: Sequence[int] = (30, 120)) -> dict:
    """Rated-load torque at each count of ``positions`` (rotor positions
    over ``fe.sweep_deg``, at most one per rotor step).  Returns
    ``{"by_positions": {n: {angle_mech_deg, torque_Nm, mean_Nm, ripple_pct,
    solves, seconds}}, "turns_per_phase", "step_deg", "no_load_seconds"}``
    (``solves`` 0 for a count taken from the finest sweep)."""
    p = params.motor.p
    fe.check(p)
    pb = build_problem(fe, p)
    K = sweep_steps(pb)
    for n in positions:
        if not (isinstance(n, int) and 1 <= n <= K):
            raise ParameterError(f"parameter 'load_positions' must be a whole number from 1 to "
                                 f"the sweep's {K} rotor steps (got {n!r})")
    t0 = time.perf_counter()
    nl = no_load_sweep(pb)
    cal = calibrate(pb, nl, params.motor.psi_f, fe.turns_per_phase)
    t_nl = time.perf_counter() - t0
    iq = rated_iq(params.motor)
    start = [s.A for s in skewmod.solve_slices(
        pb, 0, phase_currents(0.0, iq, theta_e(pb, cal, 0)), cal.turns)]
    out: dict[int, dict] = {}
    finest = max(positions)
    for n in sorted(set(positions), reverse=True):
        t1 = time.perf_counter()
        if n != finest and K % finest == 0 and finest % n == 0:
            f = out[finest]
            every = finest // n
            T = f["torque_Nm"][::every]
            mean = float(T.mean())
            out[n] = {"angle_mech_deg": f["angle_mech_deg"][::every], "torque_Nm": T,
                      "mean_Nm": mean, "ripple_pct": 100 * float(T.max() - T.min()) / mean,
                      "solves": 0, "seconds": time.perf_counter() - t1}
            continue
        pb_n = copy.copy(pb)                 # the same mesh and matrices, another count
        pb_n.fe = pb.fe.updated(load_positions=n)
        r = rated_load(pb_n, cal, iq, start)
        out[n] = {**r, "solves": len(r["torque_Nm"]), "seconds": time.perf_counter() - t1}
    out = {n: out[n] for n in sorted(out)}
    return {"by_positions": out, "turns_per_phase": cal.turns, "step_deg":
            float(180.0 / p / fe.band_steps), "no_load_seconds": t_nl}


__all__ = ["load_sampling"]
