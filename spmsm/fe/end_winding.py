"""End-winding leakage inductance: the part of L_d and L_q that a 2-D model
cannot see, estimated analytically for the assumed winding.

The 2-D finite-element model (:mod:`spmsm.fe.study`) holds the flux of the
core length L_stk only: the air gap, the slots and the tooth tips.  The coil
ends outside the core add a leakage inductance that links each phase alone,
is the same on both axes (it does not depend on the rotor position) and, in
air, is linear and proportional to the square of the series turns N.

**Assumed end-winding geometry** (the same as the resistance estimate,
:func:`spmsm.fe.winding.resistance_estimate`): each coil end is a semicircle
over the coil span W, measured as the arc of ``coil_pitch`` slot pitches at
the mid-slot radius r_mid = Dsi/2 + slot_depth/2,

    W = coil_pitch * 2 pi r_mid / Q,     l_f = (pi/2) W + 2 l_ext,

l_f the length of one end connection of one turn (a turn is
2 L_stk + 2 l_f long) and l_ext an optional straight extension out of each
slot (0 by default, as in the resistance estimate).

**Main estimate**, the classical end-connection permeance of a double-layer
winding (Liwschitz-Garik and Whipple, *Alternating-Current Machines*, 1961;
in this form Boldea and Nasar, *The Induction Machine Design Handbook*,
2nd ed., CRC 2010, ch. 6, the end-connection specific permeance):

    L_ew = 2 mu0 N^2 / (p q) * l_i lambda_f,
    l_i lambda_f = 0.34 q (l_f - 0.64 W)             (double layer),

so L_ew = 0.68 mu0 N^2 (l_f - 0.64 W) / p, with q = Q/(2 p m) slots per
pole and phase.  The leading 2 counts the two ends of a turn, as it counts
the two coil sides in the slot terms of the same formula (l_i the core
length; it cancels here).  The coefficients 0.34 and 0.64 are the
formula's own (empirical, for the usual shapes of end connection).  (Read as the leakage of one end only, the formula would
give twice this value; the cross-check below sides with the reading of
both ends.)

**Cross-check**, first principles (Hanselman, *Brushless Permanent Magnet
Motor Design*, McGraw-Hill 1994, 2nd ed. 2006, its end-turn inductance):
the field
around the end bundle of one coil group is that around a long round
conductor of n turns and cross-section A, out to half the span,

    L_group = mu0 n^2 Z / (2 pi) * ln(R / r),  Z = (pi/2) W,  R = W/2,
    r = sqrt(A / pi),

i.e. mu0 n^2 W / 8 * ln(pi W^2 / (4 A)).  A phase of a double-layer
winding has 2p groups of q coils (n = q N_c turns, N_c the turns per coil,
A = q times the coil side's half-slot area) and two ends per group; the
mutual inductance between the groups is neglected.  Both estimates are
design-office approximations (a few tens of per cent); their spread is
shown beside the result.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from spmsm.fe.geometry import Radii, slot_area
from spmsm.fe.parameters import MU0, FEParams
from spmsm.model.parameters import ParameterError

PHASES = 3
LIWSCHITZ_COEFFICIENT = 0.34
"""The 0.34 of the double-layer end-connection permeance (see the module text)."""
IMAGE_FACTOR = 0.64
"""The 0.64 (= 2/pi, rounded as in the source) of the same formula."""


@dataclass(frozen=True)
class EndWindingGeometry:
    """The assumed coil ends (SI units).

    ``span_m`` W, coil span at mid-slot radius; ``end_length_m`` l_f, one
    end connection of one turn; ``q`` slots per pole and phase;
    ``turns_per_coil`` N_c; ``groups_per_phase`` coil groups of a phase (2p
    for a double layer); ``bundle_area_m2`` A, the cross-section of one
    group's end bundle."""

    span_m: float
    end_length_m: float
    q: float
    turns_per_coil: float
    groups_per_phase: int
    bundle_area_m2: float


@dataclass(frozen=True)
class EndWindingLeakage:
    """``L_ew_H`` the main (Liwschitz / Boldea-Nasar) estimate, H per phase,
    both ends; ``L_ew_cylinder_H`` the cross-check (Hanselman's round
    conductor); ``geometry`` the assumed coil ends; ``turns`` N."""

    L_ew_H: float
    L_ew_cylinder_H: float
    turns: float
    geometry: EndWindingGeometry

    def as_dict(self) -> dict:
        return asdict(self)


def end_winding_geometry(fe: FEParams, p: int, turns: float,
                         extension_m: float = 0.0) -> EndWindingGeometry:
    """The assumed coil ends of ``fe``'s winding with ``turns`` series turns
    per phase (see the module text); ``extension_m`` l_ext, a straight piece
    out of each slot before the semicircle, m."""
    if fe.layers != 2:
        raise ParameterError(f"parameter 'layers' must be 2 for the end-winding estimate "
                             f"(double-layer formula) (got {fe.layers})")
    if fe.slotless:
        raise ParameterError("parameter 'slotless' must be false for the end-winding estimate")
    if not (math.isfinite(turns) and turns > 0):
        raise ParameterError(f"parameter 'turns_per_phase' must be a positive number for the "
                             f"end-winding estimate (got {turns!r})")
    if not (math.isfinite(extension_m) and extension_m >= 0):
        raise ParameterError(f"parameter 'extension_m' must be at least 0 m (got {extension_m!r})")
    R = Radii.of(fe)
    r_mid = R.r_si + fe.slot_depth / 2
    W = fe.coil_pitch * 2 * math.pi * r_mid / fe.slots
    q = fe.slots / (2 * p * PHASES)
    N_c = PHASES * turns / fe.slots                       # double layer: Q coils, Q/3 per phase
    return EndWindingGeometry(span_m=W, end_length_m=math.pi / 2 * W + 2 * extension_m, q=q,
                              turns_per_coil=N_c, groups_per_phase=2 * p,
                              bundle_area_m2=q * slot_area(fe) / 2)


def liwschitz_end_leakage(turns: float, p: int, g: EndWindingGeometry) -> float:
    """L_ew = 2 mu0 N^2/(p q) * 0.34 q (l_f - 0.64 W), H per phase (both ends)."""
    return (2 * MU0 * turns ** 2 / (p * g.q)
            * LIWSCHITZ_COEFFICIENT * g.q * (g.end_length_m - IMAGE_FACTOR * g.span_m))


def cylinder_end_leakage(g: EndWindingGeometry) -> float:
    """Hanselman's estimate, H per phase: 2 ends x 2p groups x
    mu0 n^2 W/8 ln(pi W^2 / (4 A)), n = q N_c."""
    n = g.q * g.turns_per_coil
    per_group_end = (MU0 * n ** 2 * (math.pi / 2 * g.span_m) / (2 * math.pi)
                     * math.log((g.span_m / 2) / math.sqrt(g.bundle_area_m2 / math.pi)))
    return 2 * g.groups_per_phase * per_group_end


def end_winding_leakage(fe: FEParams, p: int, turns: float,
                        extension_m: float = 0.0) -> EndWindingLeakage:
    """Both estimates for ``fe``'s winding with ``turns`` series turns per
    phase (the FE's calibrated turns, ``FEResult.scalars['turns_per_phase']``)."""
    g = end_winding_geometry(fe, p, turns, extension_m)
    return EndWindingLeakage(L_ew_H=liwschitz_end_leakage(turns, p, g),
                             L_ew_cylinder_H=cylinder_end_leakage(g), turns=turns, geometry=g)


__all__ = ["EndWindingGeometry", "EndWindingLeakage", "end_winding_geometry",
           "end_winding_leakage", "liwschitz_end_leakage", "cylinder_end_leakage"]
