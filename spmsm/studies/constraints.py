"""What an optimum of the gains must meet (:mod:`spmsm.studies.optimize`):
stability margins of both loops under one or more named readings, a valid
run under each, and the peak current.

* :class:`Constraints` -- the floors and the readings; :data:`ROBUST` (the
  optimiser's default: 45 deg, 6 dB, M_s <= 2 under the paper and the
  practice readings) and :data:`IDEAL` (30 deg under the parameters' own
  reading, the delay-free contrast);
* :func:`violation` -- how far an evaluated point is from meeting them, as
  one number (the penalty method of the optimiser);
* :func:`slacks` and :func:`slack_names` -- the same constraints one by
  one, as normalised slacks ``>= 0`` when met (the feasibility-rule method:
  ``scipy.optimize.NonlinearConstraint`` and SLSQP take them as they are);
* :func:`binding_constraints` -- which of them a point sits on.

An evaluated point is a row with the columns of :data:`CHECKED_COLUMNS`, each
with the suffix of its reading (``pm_speed_deg@practice``), or without one
for :data:`IDEAL`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from spmsm.model.parameters import Parameters
from spmsm.sim import status
from spmsm.studies.stability_map import MARGIN_COLUMNS

MIN_PM_DEG = 30.0
"""Phase-margin floor of :data:`IDEAL`, deg."""


@dataclass(frozen=True)
class Constraints:
    """What an optimum must meet, in both loops.

    ``min_pm_deg`` phase margin, deg; ``min_gm_dB`` gain margin, dB
    (``-inf``: none); ``max_ms`` sensitivity peak (``inf``: none);
    ``readings``: the named readings under which each holds (and the run
    settles), or ``()`` for the parameters' own reading only.
    """

    min_pm_deg: float = 45.0
    min_gm_dB: float = 6.0
    max_ms: float = 2.0
    readings: tuple[str, ...] = ("paper", "practice")

    def suffixes(self) -> tuple[str, ...]:
        """Column suffixes of the evaluated readings: ``@paper`` ... or ``""``."""
        return tuple(f"@{r}" for r in self.readings) or ("",)

    def as_dict(self) -> dict:
        return {"min_phase_margin_deg": self.min_pm_deg, "min_gain_margin_dB": self.min_gm_dB,
                "max_sensitivity_peak": self.max_ms,
                "readings": list(self.readings) or ["as given"]}


ROBUST = Constraints()
"""45 deg, 6 dB, M_s <= 2 under the paper and the practice readings."""
IDEAL = Constraints(min_pm_deg=MIN_PM_DEG, min_gm_dB=-math.inf, max_ms=math.inf, readings=())
"""Phase margins >= 30 deg of the parameters' own (delay-free) reading."""

CHECKED_COLUMNS = ("status", "iq_peak_A", *MARGIN_COLUMNS)
"""The columns each reading of a :class:`Constraints` contributes."""


def reading_params(params: Parameters, constraints: Constraints) -> dict[str, Parameters]:
    """``{suffix: parameters}`` of each reading the constraints check."""
    if not constraints.readings:
        return {"": params}
    return {f"@{r}": params.updated({"reading": r}) for r in constraints.readings}


def _loop_violation(row, loop: str, suffix: str, c: Constraints) -> float:
    pm = row[f"pm_{loop}_deg{suffix}"]
    pm = pm if np.isfinite(pm) else -180.0
    v = max(0.0, c.min_pm_deg - pm) / 30.0
    if math.isfinite(c.min_gm_dB):
        gm = row[f"gm_{loop}_dB{suffix}"]
        gm = gm if not np.isnan(gm) else -60.0
        v += max(0.0, c.min_gm_dB - gm) / 6.0
    if math.isfinite(c.max_ms):
        ms = row[f"ms_{loop}{suffix}"]
        ms = ms if np.isfinite(ms) else 10.0 * c.max_ms
        v += max(0.0, ms - c.max_ms) / c.max_ms
    return v


def violation(row: pd.Series | dict, iq_max: float, constraints: Constraints = IDEAL) -> float:
    """Sum of the relative constraint violations of one evaluated point (0 when
    feasible), over each reading of ``constraints``: phase margins below the
    floor (per 30 deg; an undefined margin counts as -180 deg), gain margins
    below theirs (per 6 dB), sensitivity peaks above theirs (per the limit),
    ``iq_peak_A`` above ``iq_max`` (per iq_max) and 1 if a loop is linearly
    unstable.  Infinite if a run did not settle.  The row holds the columns
    of :data:`CHECKED_COLUMNS` with each reading's suffix (none for ``()``)."""
    v = 0.0
    for sfx in constraints.suffixes():
        if not status.is_valid(row[f"status{sfx}"]):
            return math.inf
        for loop in ("current", "speed"):
            v += _loop_violation(row, loop, sfx, constraints)
        v += max(0.0, row[f"iq_peak_A{sfx}"] - iq_max) / iq_max
        if not row[f"linear_stable{sfx}"]:
            v += 1.0
    return float(v)


SLACK_UNITS = {"pm": 30.0, "gm": 6.0}
"""What one unit of normalised slack is: 30 deg of phase margin, 6 dB of
gain margin; the sensitivity peak counts per its limit M_s,max and the peak
current per ``iq_max`` (the units of :func:`violation`)."""
SLACK_CAP = 10.0
"""Slacks are clipped to [-SLACK_CAP, SLACK_CAP]: an infinite gain margin (no
phase crossover) or an undefined one stays a finite number, so that finite
differences of the slacks stay finite (a clipped slack has zero slope)."""
INVALID_SLACK = -SLACK_CAP
"""Slack of the run-validity constraint when the run does not settle (+1
when it does): a flag, so a large violation rather than a continuous one."""


def slack_names(constraints: Constraints) -> tuple[str, ...]:
    """Names of the components of :func:`slacks`, in order, e.g.
    ``"pm_speed_deg@practice >= 45"``, ``"iq_peak_A@paper <= iq_max"``,
    ``"valid@practice"``."""
    c = constraints
    out = []
    for sfx in c.suffixes():
        for loop in ("current", "speed"):
            out.append(f"pm_{loop}_deg{sfx} >= {c.min_pm_deg:g}")
            if math.isfinite(c.min_gm_dB):
                out.append(f"gm_{loop}_dB{sfx} >= {c.min_gm_dB:g}")
            if math.isfinite(c.max_ms):
                out.append(f"ms_{loop}{sfx} <= {c.max_ms:g}")
        out += [f"iq_peak_A{sfx} <= iq_max", f"linear_stable{sfx}", f"valid{sfx}"]
    return tuple(out)


def slacks(row: pd.Series | dict, iq_max: float, constraints: Constraints) -> np.ndarray:
    """The constraints of one evaluated point one by one, as normalised
    slacks (>= 0 when met, in the order of :func:`slack_names`), for the
    feasibility rules of :func:`spmsm.studies.optimize.optimize`:

    * ``(PM - PM_min) / 30 deg`` and ``(GM - GM_min) / 6 dB`` of each loop
      (an undefined phase margin counts as -180 deg, an undefined gain margin
      as -60 dB, as in :func:`violation`);
    * ``(M_s,max - M_s) / M_s,max`` (an undefined M_s counts as 10 M_s,max);
    * ``(iq_max - iq_peak_A) / iq_max`` (an undefined peak counts as -1);
    * ``linear_stable``: +1 if both loops' closed-loop poles are inside the
      unit circle, -1 if not;
    * ``valid``: +1 if the run settles (``ok`` or ``limited``),
      :data:`INVALID_SLACK` if not;

    under each reading of ``constraints``, each clipped to
    [-:data:`SLACK_CAP`, :data:`SLACK_CAP`].  The margins are continuous in
    the gains wherever the crossovers are, which is what a local method
    needs; the two flags are steps, far from the optimum.  All slacks are
    >= 0 exactly when :func:`violation` is 0 (for a row whose margins are
    those of its gains, whatever its run's status).
    """
    c = constraints
    out = []
    for sfx in c.suffixes():
        for loop in ("current", "speed"):
            pm = row[f"pm_{loop}_deg{sfx}"]
            out.append(((pm if np.isfinite(pm) else -180.0) - c.min_pm_deg) / SLACK_UNITS["pm"])
            if math.isfinite(c.min_gm_dB):
                gm = row[f"gm_{loop}_dB{sfx}"]
                out.append(((gm if not np.isnan(gm) else -60.0) - c.min_gm_dB)
                           / SLACK_UNITS["gm"])
            if math.isfinite(c.max_ms):
                ms = row[f"ms_{loop}{sfx}"]
                out.append((c.max_ms - (ms if np.isfinite(ms) else 10.0 * c.max_ms)) / c.max_ms)
        iq = row[f"iq_peak_A{sfx}"]
        out.append((iq_max - iq) / iq_max if np.isfinite(iq) else -1.0)
        out.append(1.0 if row[f"linear_stable{sfx}"] else -1.0)
        out.append(1.0 if status.is_valid(row[f"status{sfx}"]) else INVALID_SLACK)
    return np.clip(np.array(out, dtype=float), -SLACK_CAP, SLACK_CAP)


BINDING_TOLERANCE = {"pm": 1.0, "gm": 0.2, "ms": 0.02, "iq_peak_A": 0.01}
"""How close to its limit a constraint counts as binding: 1 deg, 0.2 dB,
0.02 of M_s, 1 % of iq_max."""


def binding_constraints(row: pd.Series | dict, iq_max: float,
                        constraints: Constraints) -> list[str]:
    """The constraints an evaluated point sits on (within
    :data:`BINDING_TOLERANCE` of the limit), e.g. ``"pm_current_deg@practice
    >= 45"``."""
    out = []
    c = constraints
    for sfx in c.suffixes():
        for loop in ("current", "speed"):
            pm, gm, ms = (row.get(f"{q}{sfx}", math.nan) for q in
                          (f"pm_{loop}_deg", f"gm_{loop}_dB", f"ms_{loop}"))
            if abs(pm - c.min_pm_deg) <= BINDING_TOLERANCE["pm"]:
                out.append(f"pm_{loop}_deg{sfx} >= {c.min_pm_deg:g}")
            if math.isfinite(c.min_gm_dB) and abs(gm - c.min_gm_dB) <= BINDING_TOLERANCE["gm"]:
                out.append(f"gm_{loop}_dB{sfx} >= {c.min_gm_dB:g}")
            if math.isfinite(c.max_ms) and abs(ms - c.max_ms) <= BINDING_TOLERANCE["ms"]:
                out.append(f"ms_{loop}{sfx} <= {c.max_ms:g}")
        if abs(row.get(f"iq_peak_A{sfx}", math.nan) - iq_max) <= BINDING_TOLERANCE["iq_peak_A"] * iq_max:
            out.append(f"iq_peak_A{sfx} <= {iq_max:g}")
    return out
