"""The one vocabulary of a run's outcome.

Every layer uses these names; the compiled kernel writes the float code of
the same name (:data:`CODE`), and :func:`name_of` turns a code back into its
name.

=============== ===============================================================
``ok``          bounded, settles in the speed band, no limit acts
``limited``     bounded, settles in the band, a limit acts (voltage or current;
                which one is in the metrics); every metric is computed
``not_settled`` bounded, not at a limit, but the speed does not stay in the band
                (a start or recovery time is undefined)
``not_reached`` bounded, but the reference cannot be reached within the limits;
                the metrics that are defined are kept, with the shortfall
``unstable``    divergence or a sustained oscillation; no metric is defined
=============== ===============================================================

With field weakening (parameter ``field_weakening`` not ``none``) a limit
acts at every speed above base speed by design, so ``not_reached`` means
that the operating envelope (:func:`spmsm.model.envelope.load_limit`)
puts the reference beyond the drive, and the run's ``limit`` then names the
envelope's binding constraint; a run that falls short of a point within the
envelope is ``not_settled`` (the rules: :mod:`spmsm.sim.kernel`).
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
