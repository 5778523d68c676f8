"""The rules between the fields of the FE model's parameters
(:class:`spmsm.fe.parameters.FEParams`): a geometry that closes, a winding
that fits the slots, a rotor sweep on whole steps, a skew and a flux-map grid
the solver can step through.  Each broken rule is one
:class:`~spmsm.model.parameters.ParameterError` naming the parameter."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from spmsm.model.parameters import ParameterError

if TYPE_CHECKING:
    from spmsm.fe.parameters import FEParams


def check_fields(fe: FEParams, p: int) -> None:
    """The rules between fields of ``fe`` for a motor of ``p`` pole pairs
    (:meth:`FEParams.check`); a broken one is a one-line ParameterError."""
    if not fe.Dsi < fe.Dso:
        raise ParameterError(f"parameter 'Dsi' must be below Dso (Dsi={fe.Dsi:g} m >= "
                             f"Dso={fe.Dso:g} m)")
    r_si = fe.Dsi / 2
    if not fe.D_shaft / 2 + fe.magnet_thickness + fe.gap < r_si:
        raise ParameterError(
            f"parameters 'magnet_thickness' and 'gap' leave no room for the rotor core: "
            f"shaft radius + magnet + gap = {fe.D_shaft / 2 + fe.magnet_thickness + fe.gap:g} m "
            f">= bore radius {r_si:g} m")
    if not fe.pole_arc <= 1:
        raise ParameterError(f"parameter 'pole_arc' must be at most 1 (got {fe.pole_arc:g})")
    if not fe.fill_factor < 1:
        raise ParameterError(f"parameter 'fill_factor' must be below 1 (got {fe.fill_factor:g})")
    if not fe.mu_rec >= 1:
        raise ParameterError(f"parameter 'mu_rec' must be at least 1 (got {fe.mu_rec:g})")
    if fe.mu_iron is not None and not fe.mu_iron >= 1:
        raise ParameterError(f"parameter 'mu_iron' must be at least 1 (got {fe.mu_iron:g})")
    m = 3
    if fe.slots % (2 * p * m):
        raise ParameterError(f"parameter 'slots' must be a multiple of 2 p m = {2 * p * m} for "
                             f"the integral-slot winding (got {fe.slots} slots, p={p})")
    per_pole = fe.slots // (2 * p)
    if not 1 <= fe.coil_pitch <= per_pole:
        raise ParameterError(f"parameter 'coil_pitch' must be between 1 and "
                             f"{per_pole} slots (got {fe.coil_pitch})")
    if fe.layers == 1 and fe.coil_pitch != per_pole:
        raise ParameterError(f"parameter 'coil_pitch' must be the full pitch {per_pole} "
                             f"for a single-layer winding (got {fe.coil_pitch})")
    if fe.band_steps % (2 * per_pole):
        raise ParameterError(f"parameter 'band_steps' must be a multiple of 2 x slots per "
                             f"pole = {2 * per_pole} (got {fe.band_steps})")
    step_deg = 180.0 / p / fe.band_steps
    K = fe.sweep_deg / step_deg
    if abs(K - round(K)) > 1e-6 or fe.sweep_deg * p < 60 - 1e-9:
        raise ParameterError(f"parameter 'sweep_deg' must be a whole number of rotor steps "
                             f"({step_deg:g} deg) and at least 60 electrical degrees "
                             f"({60 / p:g} deg mech) (got {fe.sweep_deg:g})")
    if fe.load_positions > round(K):
        raise ParameterError(f"parameter 'load_positions' must not exceed the sweep's "
                             f"{round(K)} rotor steps (got {fe.load_positions})")
    check_skew(fe, p, step_deg)
    if fe.slotless:
        return
    if not fe.slot_depth > fe.slot_opening_depth + fe.tooth_tip_depth:
        raise ParameterError("parameter 'slot_depth' must exceed slot_opening_depth + "
                             f"tooth_tip_depth ({fe.slot_depth:g} m <= "
                             f"{fe.slot_opening_depth + fe.tooth_tip_depth:g} m)")
    if not r_si + fe.slot_depth < fe.Dso / 2:
        raise ParameterError(f"parameter 'slot_depth' leaves no stator yoke (bore radius + "
                             f"slot depth = {r_si + fe.slot_depth:g} m >= outer radius "
                             f"{fe.Dso / 2:g} m)")
    half_pitch = math.pi / fe.slots
    r_top = r_si + fe.slot_opening_depth + fe.tooth_tip_depth
    # room left for the slot at the slot top: chord of a slot pitch minus the tooth
    slot_top = 2 * r_top * math.sin(half_pitch) - fe.tooth_width
    if not slot_top > fe.slot_opening:
        raise ParameterError(f"parameter 'tooth_width' leaves a slot narrower than its "
                             f"opening ({slot_top:g} m <= {fe.slot_opening:g} m): the "
                             f"slot width (slot pitch minus tooth width) must stay positive")
    if not fe.slot_opening < 2 * r_si * math.sin(half_pitch):
        raise ParameterError(f"parameter 'slot_opening' must be below the slot pitch at the "
                             f"bore ({2 * r_si * math.sin(half_pitch):g} m)")


def skew_offsets_deg(skew_deg: float, slices: int) -> tuple[float, ...]:
    """The slices' rotor offsets, deg mechanical: ((k + 0.5)/n - 0.5) x
    ``skew_deg`` for k = 0 .. n-1 (evenly spaced, centred on the rotor's mean
    position); ``(0.0,)`` without skew."""
    if skew_deg == 0:
        return (0.0,)
    return tuple(((k + 0.5) / slices - 0.5) * skew_deg for k in range(slices))


def check_skew(fe: FEParams, p: int, step_deg: float) -> None:
    """Rules of the skew (``step_deg``: one rotor step, deg mechanical)."""
    for k, off in enumerate(skew_offsets_deg(fe.skew_deg, fe.skew_slices)):
        n = off / step_deg
        if abs(n - round(n)) > 1e-6:
            raise ParameterError(
                f"parameter 'skew_deg' must put each of the {fe.skew_slices} slice offsets "
                f"((k + 0.5)/skew_slices - 0.5) x skew_deg on a whole rotor step "
                f"({step_deg:g} deg): slice {k} is at {off:g} deg (got {fe.skew_deg:g})")
    if not fe.skew_deg <= 180.0 / p:
        raise ParameterError(f"parameter 'skew_deg' must be at most one pole pitch "
                             f"({180.0 / p:g} deg mech) (got {fe.skew_deg:g})")


def check_map_grid(fe: FEParams, p: int) -> None:
    """The rules of the flux-map grid (:meth:`FEParams.check_maps`)."""
    for name in ("map_n_id", "map_n_iq"):
        if getattr(fe, name) < 2:
            raise ParameterError(f"parameter '{name}' must be at least 2 (a grid to "
                                 f"interpolate in) (got {getattr(fe, name)})")
    steps_60 = fe.band_steps // 3                 # rotor steps in 60 deg electrical
    if steps_60 % fe.map_n_theta:
        raise ParameterError(f"parameter 'map_n_theta' must divide the {steps_60} rotor steps "
                             f"of 60 electrical degrees (band_steps / 3) (got "
                             f"{fe.map_n_theta})")
    if not fe.map_id_min <= -1:
        raise ParameterError(f"parameter 'map_id_min' must be at most -1 (x iq_max): the map "
                             f"must cover i_d down to -iq_max, the current limit (got "
                             f"{fe.map_id_min:g})")
    if not fe.map_iq_max >= 1:
        raise ParameterError(f"parameter 'map_iq_max' must be at least 1 (x iq_max): the map "
                             f"must cover i_q to +-iq_max, the current limit (got "
                             f"{fe.map_iq_max:g})")
