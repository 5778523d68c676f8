"""The operating envelope as a result: the maximum-torque point at each speed
(:class:`EnvelopePoint`), the envelope with its characteristic speeds
(:class:`Envelope`), its regions and columns, and the speed grid it is
computed on (:mod:`spmsm.model.envelope` computes it)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from spmsm.base.frames import rpm_to_rad_s
from spmsm.base.values import ParameterError

REGIONS = ("constant_torque", "field_weakening", "mtpv")
"""The regions of the envelope, by the limits that bind there."""
BINDING: dict[str, tuple[str, ...]] = {"constant_torque": ("current",),
                                       "field_weakening": ("current", "voltage"),
                                       "mtpv": ("voltage",)}
"""The limiting constraints of each region."""
COLUMNS = ("n_rpm", "T_max_Nm", "P_max_W", "id_A", "iq_A", "u_V", "region")
"""The columns of ``envelope.csv``, exactly and in this order."""
METHODS = ("closed_form", "textbook", "numerical")
"""``closed_form``: the SPMSM closed form with Rs; ``textbook``: the same
with Rs neglected; ``numerical``: constrained maximisation."""

N_SPEEDS = 41
"""Speeds of the default grid, 0 to the maximum speed (the base speed added)."""
MTPV_SPEED_SPAN = 3.0
"""Without a finite maximum speed (MTPV), the default grid ends at this
multiple of the base speed."""


@dataclass(frozen=True)
class EnvelopePoint:
    """The maximum-torque point at one speed: ``n_rpm`` (r/min),
    ``T_max_Nm`` (electromagnetic torque, Eq. 7), ``P_max_W`` = T omega_m
    (W), the currents ``id_A``, ``iq_A``, the voltage ``u_V`` = |u_dq| (V)
    and the ``region`` (:data:`REGIONS`)."""

    n_rpm: float
    T_max_Nm: float
    P_max_W: float
    id_A: float
    iq_A: float
    u_V: float
    region: str

    @property
    def binding(self) -> tuple[str, ...]:
        """The limits that bind: ``current``, ``voltage`` or both."""
        return BINDING[self.region]


@dataclass(frozen=True)
class Envelope:
    """An operating envelope.

    ``points``: one :class:`EnvelopePoint` per speed, increasing;
    ``n_base_rpm``: the base (corner) speed at I_max, where constant torque
    ends; ``n_base_rated_rpm``: the speed at which the minimum-current
    (i_d = 0 for an SPMSM) rated-torque point reaches the voltage limit;
    ``n_rated_max_rpm``: the highest speed at which the envelope still
    gives rated torque (with field weakening); ``n_max_rpm``: the maximum
    speed (inf when MTPV carries the torque to every speed);
    ``T_rated_Nm``: rated torque (Eq. 1); ``u_max_V``, ``I_max_A``: the
    limits; ``plant``: ``dq`` or ``fe`` (a flux map); ``method``:
    :data:`METHODS`."""

    points: tuple[EnvelopePoint, ...]
    n_base_rpm: float
    n_base_rated_rpm: float
    n_rated_max_rpm: float
    n_max_rpm: float
    T_rated_Nm: float
    u_max_V: float
    I_max_A: float
    plant: str
    method: str

    def column(self, name: str) -> np.ndarray:
        """One of :data:`COLUMNS` over the speeds (``region`` as strings)."""
        if name not in COLUMNS:
            raise ParameterError(f"envelope: no column '{name}' (one of {', '.join(COLUMNS)})")
        return np.array([getattr(pt, name) for pt in self.points],
                        dtype=object if name == "region" else float)

    def columns(self) -> dict[str, np.ndarray]:
        """All :data:`COLUMNS`, in order (a ``pandas.DataFrame`` takes it)."""
        return {name: self.column(name) for name in COLUMNS}

    def summary(self) -> dict:
        """The speeds and limits as plain numbers (``envelope.json``)."""
        return {"plant": self.plant, "method": self.method, "u_max_V": self.u_max_V,
                "I_max_A": self.I_max_A, "T_rated_Nm": self.T_rated_Nm,
                "n_base_rpm": self.n_base_rpm, "n_base_rated_rpm": self.n_base_rated_rpm,
                "n_rated_max_rpm": self.n_rated_max_rpm, "n_max_rpm": self.n_max_rpm,
                "T_max_standstill_Nm": self.points[0].T_max_Nm,
                "binding": {r: list(b) for r, b in BINDING.items()}}


def envelope_point(n_rpm: float, T: float, i_d: float, i_q: float, u: float, region: str
           ) -> EnvelopePoint:
    return EnvelopePoint(float(n_rpm), float(T), float(T * rpm_to_rad_s(n_rpm)), float(i_d),
                         float(i_q), float(u), region)


def region_of(current_binds: bool, voltage_binds: bool) -> str:
    if voltage_binds:
        return "field_weakening" if current_binds else "mtpv"
    return "constant_torque"


def speed_grid(n_rpm: Sequence[float] | None, n_base: float, n_max: float) -> np.ndarray:
    """The given speeds checked (finite, >= 0, <= n_max), sorted; or the
    default grid: :data:`N_SPEEDS` from 0 to n_max (or
    :data:`MTPV_SPEED_SPAN` n_base), with n_base added."""
    if n_rpm is None:
        top = n_max if math.isfinite(n_max) else MTPV_SPEED_SPAN * n_base
        return np.unique(np.append(np.linspace(0.0, top, N_SPEEDS), n_base))
    n = np.unique(np.asarray(n_rpm, dtype=float).ravel())
    if n.size == 0 or not np.all(np.isfinite(n)) or n[0] < 0:
        raise ParameterError("envelope: speeds must be finite numbers >= 0 r/min")
    if n[-1] > n_max * (1 + 1e-12):
        raise ParameterError(f"envelope: speed {n[-1]:g} r/min is beyond the maximum speed "
                             f"{n_max:.6g} r/min")
    return np.minimum(n, n_max)



__all__ = ["REGIONS", "BINDING", "COLUMNS", "METHODS", "N_SPEEDS", "MTPV_SPEED_SPAN",
           "EnvelopePoint", "Envelope", "envelope_point", "region_of", "speed_grid"]
