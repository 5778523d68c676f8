"""Rotor skew: the multi-slice 2-D model and the analytic skew factors.

A rotor skewed by ``skew_deg`` (mechanical) is cut axially into
n = ``skew_slices`` slices of equal length L_stk / n.  Slice k is a 2-D
model of the unskewed machine with the rotor turned by

    o_k = ((k + 0.5) / n - 0.5) * skew_deg,    k = 0 .. n-1

from the rotor's mean position (evenly spaced, centred: for 15 deg and 5
slices -6, -3, 0, 3, 6 deg), each a whole number of rotor steps
(:func:`spmsm.fe.parameter_rules.skew_offsets_deg`, checked by
:meth:`~spmsm.fe.parameters.FEParams.check`).  The phase currents are the
same in every slice (the same conductors run the whole length); the phase
flux linkages and the torque of the machine are the sums of the slices',
i.e. n times the mean of the slices' 2-D values computed for the full
length.  Inter-slice (axial) currents and fields are neglected, as in every
multi-slice model.

The analytic factors (for the chapter to set the FE beside them): a
harmonic that makes nu cycles per revolution of the angle in which the
skew is measured, skewed by alpha (rad, in that angle), is multiplied by

    k_sk(nu)   = sin(nu alpha / 2) / (nu alpha / 2)         (continuous skew)
    k_sk,n(nu) = (1/n) sum_k cos(nu o_k)                    (n slices)

the second being the length of the mean of the slices' phasors
exp(j nu o_k) (real: the offsets are symmetric), which tends to the first
as n grows.  Example: the cogging of 24 slots and 4 poles has 24 cycles per
revolution, its period is 15 deg mech; a skew of one period (alpha = 15 deg)
gives k_sk = sin(pi)/pi = 0, and with n >= 2 slices also k_sk,n = 0; the
n-th cogging harmonic (and its multiples) survive with k_sk,n = 1.
"""

from __future__ import annotations

import math

import numpy as np

from spmsm.fe import post
from spmsm.fe.parameter_rules import skew_offsets_deg
from spmsm.fe.solver import Problem, Solution, solve


def skew_factor(order: float | np.ndarray, skew_rad: float) -> float | np.ndarray:
    """Continuous skew factor sin(x)/x, x = order * skew_rad / 2, of a
    harmonic of ``order`` cycles per revolution of the angle in which the skew
    ``skew_rad`` (rad) is measured (signed; 1 without skew)."""
    x = np.asarray(order, float) * skew_rad / 2
    out = np.sinc(x / math.pi)                     # numpy's sinc is sin(pi x)/(pi x)
    return float(out) if np.ndim(out) == 0 else out


def skew_factor_slices(order: float | np.ndarray, skew_rad: float, slices: int
                       ) -> float | np.ndarray:
    """Skew factor of ``slices`` slices at offsets ((k + 0.5)/n - 0.5) *
    ``skew_rad``: the mean of the slices' phasors exp(j order o_k), real
    (signed) because the offsets are symmetric about 0."""
    offs = np.radians(skew_offsets_deg(math.degrees(skew_rad), slices))
    out = np.cos(np.multiply.outer(np.asarray(order, float), offs)).mean(-1)
    return float(out) if np.ndim(out) == 0 else out


def offset_steps(pb: Problem) -> tuple[int, ...]:
    """The slices' rotor offsets in whole rotor steps (``(0,)`` without skew)."""
    step_deg = math.degrees(pb.step)
    return tuple(int(round(o / step_deg))
                 for o in skew_offsets_deg(pb.fe.skew_deg, pb.fe.skew_slices))


def offsets_deg(pb: Problem) -> np.ndarray:
    """The slices' rotor offsets, deg mechanical, as solved (whole steps)."""
    return np.array(offset_steps(pb)) * math.degrees(pb.step)


def solve_slices(pb: Problem, k: int, currents=(0.0, 0.0, 0.0), turns: float = 1.0,
                 starts: list[np.ndarray | None] | None = None, **kw) -> list[Solution]:
    """One 2-D solution per slice with the rotor's mean position at step
    ``k`` and the same phase ``currents`` (3,) A in every slice;
    ``starts`` one start per slice (or ``None``); ``kw`` as
    :func:`~spmsm.fe.solver.solve` (``magnets``, ``frozen_nu``)."""
    offs = offset_steps(pb)
    starts = starts if starts is not None else [None] * len(offs)
    return [solve(pb, k + o, currents, turns, A0=a, **kw) for o, a in zip(offs, starts)]


def torque(pb: Problem, sols: list[Solution]) -> float:
    """Torque of the skewed machine, N m: the mean of the slices' Arkkio
    torques (each computed for the full core length)."""
    return float(np.mean([post.arkkio_torque(pb, s) for s in sols]))


def flux_linkage(pb: Problem, sols: list[Solution], turns: float) -> np.ndarray:
    """Phase flux linkages (3,) Wb of the skewed machine: the mean of the
    slices' (each computed for the full core length)."""
    return np.mean([post.flux_linkage(pb, s, turns) for s in sols], axis=0)


__all__ = ["skew_factor", "skew_factor_slices", "offset_steps", "offsets_deg", "solve_slices",
           "torque", "flux_linkage"]
