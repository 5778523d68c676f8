"""What anti-windup does when the current limit acts.

In the paper's scenario the speed PI never reaches its iq_max clip (the peak
i_q is 13.8 A against 19.9 A), so the three anti-windup strategies of the
kernel (:mod:`spmsm.control.pi`: ``clamp``, ``backcalc``, ``none``) give the
same run.  Two harder tests drive it into the clip:

* ``speed step``: the reference reaches n_ref within one speed sample
  (``t_ramp`` = Tsw) instead of the 0.12 s ramp;
* ``2x load``: a load step of twice the rated torque, which the current
  limit cannot carry (K_t iq_max equals it, and friction needs more), so the
  drive falls back until the load is removed.

For each strategy and test: the status, the start-up overshoot (%), the
start time (s), the largest |integrator| of the speed PI (A), how long the
current limit acted (s), the load drop (r/min) and the speed overshoot
after the load is removed (r/min above n_ref), from the recorded runs.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from spmsm.control.tuning import Gains
from spmsm.base.frames import rpm_to_rad_s
from spmsm.model.parameters import Parameters
from spmsm.sim.run import simulate

STRATEGIES = ("clamp", "backcalc", "none")
"""The anti-windup strategies compared (:class:`spmsm.base.options.AntiWindup`)."""


def saturating_tests(params: Parameters) -> dict[str, dict]:
    """The two tests of the module text as parameter changes."""
    return {"speed step": {"t_ramp": params.timing.Tsw},
            "2x load": {"T_load": 2.0 * params.scenario.T_load}}


def saturating_runs(params: Parameters, gains: Gains) -> pd.DataFrame:
    """One row per (test, anti_windup): ``status``, ``overshoot_pct``,
    ``start_time_s``, ``integrator_peak_A``, ``i_limit_time_s``,
    ``load_drop_rpm``, ``unload_overshoot_rpm`` and ``integrator_bound_A``
    = iq_max + Kpw max|e_w| (the largest |integrator| back-calculation can
    reach, since it keeps Kp e + I equal to the limited output)."""
    rows = []
    for test, change in saturating_tests(params).items():
        for strategy in STRATEGIES:
            p = params.updated({**change, "anti_windup": strategy})
            run = simulate(p, gains)
            tr, m, s = run.trace, run.metrics, p.scenario
            unloaded = tr[tr.t_s >= s.t_load_off]
            e_max = rpm_to_rad_s(float(np.abs(tr.n_ref_rpm - tr.n_rpm).max()))   # rad/s
            rows.append({
                "test": test, "anti_windup": strategy, "status": m["status"],
                "overshoot_pct": m["overshoot_pct"], "start_time_s": m["start_time_s"],
                "integrator_peak_A": float(tr.iq_int_A.abs().max()),
                "integrator_bound_A": p.motor.iq_max + gains.Kpw * e_max,
                "i_limit_time_s": m["i_limit_time_s"], "load_drop_rpm": m["load_drop_rpm"],
                "unload_overshoot_rpm": float(max(unloaded.n_rpm.max() - s.n_ref, 0.0)),
            })
    return pd.DataFrame(rows).set_index(["test", "anti_windup"])
