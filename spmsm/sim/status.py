"""The one vocabulary of a run's outcome, and its rules.

Every layer uses these names; the compiled kernel writes the float code of
the same name (:data:`CODE`), and :func:`name_of` turns a code back into its
name.  The kernel (:mod:`spmsm.sim.evidence`) decides by these rules; the
first match wins.  Every metric is defined for ``ok`` and ``limited`` runs
(:data:`VALID`), those that are defined are kept for ``not_settled`` and
``not_reached``, none for ``unstable``.

``unstable``
    the state diverged (``|i_d|`` or ``|i_q|`` > 3 iq_max, ``|omega_m|`` > 3
    omega_ref, or NaN; the run stops there), or it oscillates in a sustained
    way at the end of the run (the oscillation test below).  A speed beyond
    3 omega_ref with bounded currents while the speed PI demands its full
    iq_max towards the reference is not a divergence: the load is beyond the
    drive's torque (T_L > K_t iq_max) and drives the motor backwards; the run
    goes on and is ``not_reached``.
``not_reached``
    at the end of a phase -- the start-up window [0, t_load_on), the load
    window [t_load_on, t_load_off), the unloaded end [t_load_off, t_end] --
    the speed is below the band while a limit (the voltage limit ``|u|`` >
    Vdc/sqrt(3), or the iq_max clip of the speed PI) acted in the last
    quarter of that phase: the drive runs out of voltage or current, not of
    gain.  ``shortfall_rpm`` = n_ref - n at the end of the worst such phase
    (0 for every other bounded status).  With field weakening a limit acts
    at every speed above base speed by design, so a phase counts only where
    the envelope (:func:`spmsm.model.envelope.load_limit`: unloaded for
    start-up and the end, T_load for the load window) also puts n_ref beyond
    the drive; a run that falls short of a point within the envelope is the
    controller's failure, not the drive's, and is ``not_settled``.  The
    ``limit`` of such a ``not_reached`` run names the envelope's binding
    constraint.
``not_settled``
    no limit to blame, but the start or the recovery time is undefined (the
    speed does not stay in the band until the end of its window), or the
    speed leaves the band in the last quarter of the unloaded end.
``limited``
    settles like ``ok``, but a limit acted at some time of the run
    (``v_limit_time_s`` or ``i_limit_time_s`` > 0).
``ok``
    otherwise.

**The oscillation test.**  A swing tracker (:mod:`spmsm.sim.oscillation`,
whose text gives its windows, floors and thresholds) follows the speed
error and i_q over the second half of the unloaded end.  With ``plant=fe``
its speed floor also covers the ripple the map forces, locked to the rotor
position (bounded before the run from the linear loops,
:mod:`spmsm.control.forced_ripple`), which is not an instability.

The evidence (:data:`spmsm.sim.layout.EVIDENCE`) is written for every run,
up to its stop for an unstable one; the indicators
(:data:`~spmsm.sim.layout.INDICATORS`) for every status but ``unstable``,
NaN where the indicator itself is undefined (a start or recovery time that
never came).
"""

from __future__ import annotations

import numpy as np

OK = "ok"
LIMITED = "limited"
NOT_SETTLED = "not_settled"
NOT_REACHED = "not_reached"
UNSTABLE = "unstable"

STATUSES: tuple[str, ...] = (OK, LIMITED, NOT_SETTLED, NOT_REACHED, UNSTABLE)
"""All statuses, in the order of their kernel codes."""

CODE: dict[str, float] = {name: float(i) for i, name in enumerate(STATUSES)}
"""Kernel code of each status (a float, since the kernel's metrics row is)."""

CODE_OK, CODE_LIMITED, CODE_NOT_SETTLED, CODE_NOT_REACHED, CODE_UNSTABLE = (
    CODE[s] for s in STATUSES)

VALID: tuple[str, ...] = (OK, LIMITED)
"""Statuses whose runs have every metric defined: valid results for the
sweep, the map, the optimiser, the worst case and Monte Carlo."""


def name_of(code: float) -> str:
    """The status name of a kernel code."""
    return STATUSES[int(code)]


def is_valid(status):
    """Whether ``status`` (a name, or an array/Series of names) is in
    :data:`VALID`.  Returns a bool or a boolean array."""
    if isinstance(status, str):
        return status in VALID
    return np.isin(np.asarray(status, dtype=object), VALID)
