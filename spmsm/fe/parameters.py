"""Geometry, material, winding and mesh parameters of the open finite-element
check (Sections 2.1-2.3 of the paper), as flat names.

The paper gives only the stator diameters (130/82 mm), the air gap (0.5 mm),
the core length (90 mm), 24 slots and 4 poles (Table 1, Section 2.1).
Everything else here is a stated assumption.  Where a value is not the
paper's, it is taken from RMxprt's stock 24-slot, 4-pole surface-magnet
example (an RMxprt-generated Maxwell script: bore 75 mm, slot type 2 with
Hs0 = 0.5 mm, Hs1 = 1 mm, Hs2 = 8.2 mm, Bs0 = 2.5 mm, Bs1 = 5.6 mm,
embrace 0.7, magnet 3.53 mm, double layer, coil pitch 5, shaft 26 mm,
magnet XG196/96 radially magnetised, steel M19_24G) and scaled to the 82 mm
bore where needed.  Each field's docstring gives its reason.

The names are flat like the motor's (:mod:`spmsm.model.parameters`) and do
not collide with them; a file or mapping may hold both
(:func:`read_inputs`, :func:`inputs_from_values`).  A broken rule raises
:class:`~spmsm.model.parameters.ParameterError` with one line naming the
parameter and the rule, before anything is meshed.
"""

from __future__ import annotations

import math
import os
from dataclasses import MISSING, dataclass, fields, replace
from typing import Any, Mapping

from spmsm.model.parameters import NAMES as MOTOR_NAMES
from spmsm.model.parameter_files import load_yaml
from spmsm.model.parameters import ParameterError, Parameters, from_flat
from spmsm.base.values import ValueRules, coerce
from spmsm.fe.parameter_rules import check_fields, check_map_grid

MU0 = 4e-7 * math.pi
"""Vacuum permeability, H/m."""

XG196_HC = 689995.0
"""Coercivity of RMxprt's magnet XG196/96, A/m (as written by RMxprt into its
exported Maxwell script)."""

MAGNETISATIONS = ("radial", "parallel")
STEELS = ("m19_24g",)


@dataclass(frozen=True)
class FEParams:
    """All inputs of the finite-element model (SI units: m, T, A).

    Attributes
    ----------
    Dso, Dsi
        Stator outer / inner diameter, m (paper, Table 1: 130 / 82 mm).
    gap
        Mechanical air gap, m (paper: 0.5 mm).
    L_stk
        Core length, m (paper: 90 mm); 2-D model, end effects neglected.
    slots
        Stator slots (paper: 24).
    slot_opening
        Slot opening width Bs0, m: 2.5 mm, RMxprt example's value.
    slot_opening_depth
        Depth of the opening Hs0, m: 0.5 mm, RMxprt example.
    tooth_tip_depth
        Height of the tooth-tip wedge Hs1, m: 1.0 mm, RMxprt example.
    slot_depth
        Total slot depth from the bore, m: 11 mm.  The RMxprt example's
        9.7 mm in a 22.5 mm deep stator leaves a 12.8 mm yoke; here the
        stator is 24 mm deep, 11 mm slots leave a 13 mm yoke (yoke flux
        density ~1.4 T, typical for this size).
    tooth_width
        Parallel tooth width, m: 6.0 mm, so that the tooth carries about
        1.5-1.6 T at no load (slot pitch 11.1 mm at the slot top); the
        RMxprt example's 4.6 mm tooth scaled to this bore would saturate.
    D_shaft
        Shaft diameter, m: 26 mm, RMxprt example.  The shaft is treated as
        non-magnetic with A = 0 on its surface (no flux crosses it).
    magnet_thickness
        Radial magnet thickness, m: 3.5 mm (RMxprt example: 3.53 mm).
    pole_arc
        Magnet arc as a fraction of the pole pitch (RMxprt "embrace"): 0.7.
    magnetisation
        ``radial`` (RMxprt's exported magnets are magnetised in a
        cylindrical coordinate system, direction r) or ``parallel``.
    Br
        Magnet remanence, T: 0.96 T, RMxprt's XG196/96 (grade name
        .../96; Hc = 690 kA/m in the exported script).
    mu_rec
        Magnet recoil permeability: Br / (mu0 Hc) = 1.107 for XG196/96.
    steel
        B-H curve of all iron: ``m19_24g``, RMxprt's stock steel used in
        its 24-slot example (tabulated in ``spmsm/fe/data/m19_24g.csv``).
        DW310_35's curve was not available; both are 0.35-0.64 mm
        non-oriented silicon steels with similar knees (about 1.5 T at
        2.5-3 kA/m).
    mu_iron
        ``None``: nonlinear iron from the B-H table (default); a number:
        linear iron of this relative permeability (checks and tests).
    layers
        Winding layers: 2 (RMxprt example), side by side in the slot; 1 is
        a single-layer full-pitch winding.
    coil_pitch
        Coil pitch in slots: 5 of 6 (RMxprt example), which removes most
        of the 5th and 7th harmonics.
    turns_per_phase
        Series turns per phase; ``None`` (default): calibrated so that the
        fundamental of the no-load flux linkage equals the motor's
        ``psi_f`` (0.32 Wb).  This is the one calibration.
    fill_factor
        Copper fill factor of the slot, for the resistance estimate: 0.40,
        typical of random-wound round wire.
    T_winding
        Winding temperature for the resistance estimate, deg C: 75.
    slotless
        ``True``: smooth stator bore, no slots (closed-form check only).
    sector_poles
        Poles in the model: 1 (90 deg, anti-periodic, the smallest
        symmetry allows) or 2 (180 deg, periodic; for checks).
    band_steps
        Segments of the sliding band per pole pitch, whole multiple of
        2 slots per pole: 360 (0.25 deg mech, 60 steps per slot pitch).
        The rotor turns in whole steps.
    mesh_gap
        Element size at the air-gap side of the magnets and teeth, in band
        steps (1.0: the band's arc length).
    mesh_iron
        Element size deep in the iron, m: 2.5 mm.
    mesh_scale
        Multiplies every element size (0.7: a refined mesh).
    sweep_deg
        Mechanical span of the no-load sweep, deg: 30 (60 electrical
        degrees at p = 2, the least allowed: with the three phases and
        half-wave symmetry, one full electrical period of phase a).
    load_positions
        Rotor positions of the rated-load torque sweep over ``sweep_deg``: 30.
    inductance_points
        Currents per axis of the Ld/Lq map, 0 to 2 x rated: 5.
    newton_tol
        Relative residual at which Newton's method stops: 1e-8.
    newton_maxit
        Most Newton iterations per solve: 40.
    skew_deg
        Rotor skew, deg mechanical: 0 (the paper states none).  Modelled
        multi-slice 2-D: the rotor is cut axially into ``skew_slices``
        slices of equal length, slice k (0 .. n-1) turned by
        ((k + 0.5)/n - 0.5) x skew_deg from the rotor's mean position, each
        slice solved in 2-D with the same phase currents, every output
        (flux linkage, torque, EMF, cogging) the mean over the slices
        (:mod:`spmsm.fe.skew`).  Each offset must be a whole rotor step.
        With ``skew_deg = 0`` one slice is solved whatever ``skew_slices``.
    skew_slices
        Slices of the multi-slice skew model: 5.
    map_n_id, map_n_iq, map_n_theta
        Grid of the flux maps (``python -m spmsm fe-maps``,
        :func:`spmsm.fe.maps.flux_maps`): 7 values of i_d, 9 of i_q, 24
        rotor positions over 60 electrical degrees (2.5 deg elec steps, 12
        per slot-ripple period of 30 deg elec).  The positions must be whole
        rotor steps: ``band_steps / 3`` (the steps in 60 deg elec) must be a
        multiple of ``map_n_theta``.
    map_id_min, map_id_max
        The grid's i_d range, in multiples of the drive's current limit
        ``iq_max``: -1.0 to 0.5.  ``map_id_min`` must be at most -1 so that
        the map covers field weakening to the current limit.
    map_iq_max
        The grid's i_q range is -map_iq_max .. +map_iq_max times ``iq_max``:
        1.2; at least 1 so that the map covers the current limit.
    """

    Dso: float = 0.130
    Dsi: float = 0.082
    gap: float = 0.5e-3
    L_stk: float = 0.090
    slots: int = 24
    slot_opening: float = 2.5e-3
    slot_opening_depth: float = 0.5e-3
    tooth_tip_depth: float = 1.0e-3
    slot_depth: float = 11e-3
    tooth_width: float = 6.0e-3
    D_shaft: float = 0.026
    magnet_thickness: float = 3.5e-3
    pole_arc: float = 0.7
    magnetisation: str = "radial"
    Br: float = 0.96
    mu_rec: float = 0.96 / (MU0 * XG196_HC)
    steel: str = "m19_24g"
    mu_iron: float | None = None
    layers: int = 2
    coil_pitch: int = 5
    turns_per_phase: float | None = None
    fill_factor: float = 0.40
    T_winding: float = 75.0
    slotless: bool = False
    sector_poles: int = 1
    band_steps: int = 360
    mesh_gap: float = 1.0
    mesh_iron: float = 2.5e-3
    mesh_scale: float = 1.0
    sweep_deg: float = 30.0
    load_positions: int = 30
    inductance_points: int = 5
    newton_tol: float = 1e-8
    newton_maxit: int = 40
    skew_deg: float = 0.0
    skew_slices: int = 5
    map_n_id: int = 7
    map_n_iq: int = 9
    map_n_theta: int = 24
    map_id_min: float = -1.0
    map_id_max: float = 0.5
    map_iq_max: float = 1.2

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, coerce(f.name, getattr(self, f.name), _RULES))

    def check(self, p: int) -> None:
        """The rules between fields, for a motor of ``p`` pole pairs; raise a
        one-line :class:`ParameterError` naming the broken rule."""
        check_fields(self, p)

    def check_maps(self, p: int) -> None:
        """The rules of the flux-map grid (``map_*``), checked by
        :func:`spmsm.fe.maps.flux_maps` and ``fe-maps`` only, so that the
        other studies may use any ``band_steps``; :meth:`check` first."""
        check_map_grid(self, p)

    def updated(self, **values: Any) -> "FEParams":
        return replace(self, **values)


FE_NAMES: tuple[str, ...] = tuple(f.name for f in fields(FEParams))
FE_DEFAULTS: dict[str, Any] = {f.name: f.default for f in fields(FEParams)
                               if f.default is not MISSING}
FE_DESCRIPTIONS: dict[str, tuple[str, str]] = {
    "Dso": ("m", "stator outer diameter (paper)"),
    "Dsi": ("m", "stator inner diameter (paper)"),
    "gap": ("m", "air gap (paper)"),
    "L_stk": ("m", "core length (paper)"),
    "slots": ("", "stator slots (paper)"),
    "slot_opening": ("m", "slot opening width Bs0"),
    "slot_opening_depth": ("m", "slot opening depth Hs0"),
    "tooth_tip_depth": ("m", "tooth-tip wedge height Hs1"),
    "slot_depth": ("m", "total slot depth from the bore"),
    "tooth_width": ("m", "parallel tooth width"),
    "D_shaft": ("m", "shaft diameter (non-magnetic, A = 0)"),
    "magnet_thickness": ("m", "radial magnet thickness"),
    "pole_arc": ("", "magnet arc / pole pitch (embrace)"),
    "magnetisation": ("", "radial or parallel"),
    "Br": ("T", "magnet remanence (XG196/96)"),
    "mu_rec": ("", "magnet recoil permeability"),
    "steel": ("", "iron B-H table"),
    "mu_iron": ("", "None: nonlinear iron; a number: linear relative permeability"),
    "layers": ("", "winding layers (1 or 2)"),
    "coil_pitch": ("slots", "coil pitch"),
    "turns_per_phase": ("", "series turns per phase (None: calibrated to psi_f)"),
    "fill_factor": ("", "copper fill factor (resistance estimate)"),
    "T_winding": ("deg C", "winding temperature (resistance estimate)"),
    "slotless": ("", "smooth bore, for the closed-form check"),
    "sector_poles": ("", "poles in the model (1: 90 deg anti-periodic, 2: 180 deg)"),
    "band_steps": ("", "sliding-band segments per pole pitch"),
    "mesh_gap": ("band steps", "element size at magnet and tooth surfaces"),
    "mesh_iron": ("m", "element size deep in the iron"),
    "mesh_scale": ("", "multiplies every element size"),
    "sweep_deg": ("deg", "mechanical span of the no-load sweep"),
    "load_positions": ("", "rotor positions of the rated-load sweep"),
    "inductance_points": ("", "currents per axis of the Ld/Lq map"),
    "newton_tol": ("", "relative Newton residual"),
    "newton_maxit": ("", "most Newton iterations per solve"),
    "skew_deg": ("deg", "rotor skew, mechanical (multi-slice 2-D)"),
    "skew_slices": ("", "axial slices of the skew model"),
    "map_n_id": ("", "flux-map grid: values of i_d"),
    "map_n_iq": ("", "flux-map grid: values of i_q"),
    "map_n_theta": ("", "flux-map grid: rotor positions over 60 deg elec"),
    "map_id_min": ("x iq_max", "flux-map grid: lowest i_d (at most -1)"),
    "map_id_max": ("x iq_max", "flux-map grid: highest i_d"),
    "map_iq_max": ("x iq_max", "flux-map grid: i_q from -this to +this (at least 1)"),
}

MAP_AND_SKEW_NAMES: tuple[str, ...] = ("skew_deg", "skew_slices", "map_n_id", "map_n_iq",
                                       "map_n_theta", "map_id_min", "map_id_max",
                                       "map_iq_max")
"""The names of the flux maps and the skew."""

NOTEBOOK_NAMES: tuple[str, ...] = tuple(n for n in FE_NAMES if n not in MAP_AND_SKEW_NAMES)
"""The FE names listed in the FE chapter's ``parameters`` cell
(:func:`spmsm.report.parameters_cell.parameters_cell_source`).  The names of
:data:`MAP_AND_SKEW_NAMES` are read from a notebook's namespace all the
same (:func:`fe_from_namespace`); they join the cell with the chapter that
shows them (then ``python -m spmsm book --sync-parameters``)."""

_CHOICES = {"magnetisation": MAGNETISATIONS, "steel": STEELS, "layers": (1, 2),
            "sector_poles": (1, 2)}
_INTEGERS = frozenset({"slots", "layers", "coil_pitch", "sector_poles", "band_steps",
                       "load_positions", "inductance_points", "newton_maxit", "skew_slices",
                       "map_n_id", "map_n_iq", "map_n_theta"})
_OPTIONAL = frozenset({"mu_iron", "turns_per_phase"})
_BOOLS = frozenset({"slotless"})
_ANY_SIGN = frozenset({"T_winding", "skew_deg", "map_id_min"})
_NON_NEGATIVE = frozenset({"skew_deg"})


_RULES = ValueRules(choices=_CHOICES, positive=frozenset(FE_NAMES) - _ANY_SIGN,
                    non_negative=_NON_NEGATIVE,
                    integers=_INTEGERS, optional=_OPTIONAL, bools=_BOOLS,
                    none_words=("none", "null", "~", ""), notes={"Br": "(remanence)"})
"""The rules of every FE name (:func:`spmsm.base.values.coerce` applies
them): every number is positive but those of ``_ANY_SIGN``."""


def split_flat(values: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split a flat mapping into (motor names, FE names); an unknown name is
    a one-line :class:`ParameterError`."""
    motor, fe = {}, {}
    for k, v in values.items():
        if k in FE_NAMES:
            fe[k] = v
        elif k in MOTOR_NAMES:
            motor[k] = v
        else:
            raise ParameterError(f"unknown parameter '{k}' (neither a motor nor an FE name)")
    return motor, fe


def fe_from_flat(values: Mapping[str, Any]) -> FEParams:
    """:class:`FEParams` from flat FE names (the rest keep their defaults)."""
    unknown = [k for k in values if k not in FE_NAMES]
    if unknown:
        raise ParameterError(f"unknown FE parameter '{unknown[0]}' (known: {', '.join(FE_NAMES)})")
    return FEParams(**dict(values))


FE_PLANT_INPUTS = ("T_magnet_C", "alpha_Br")
"""The names of the plant group the FE model reads (the magnets' temperature
and reversible coefficient: the remanence it solves at)."""


def fe_motor_inputs(params: Parameters) -> tuple:
    """What the finite-element model reads of ``params``: its motor group
    (a :class:`~spmsm.model.parameters.Motor`: ``p`` and ``psi_f`` for the
    turns calibration, ``iq_max`` for the maps' grid, the rated point) and
    the plant values of :data:`FE_PLANT_INPUTS`, with the remanence factor
    they give.  The FE studies' cache key holds this instead of the whole
    Parameters (:data:`spmsm.studies.cache.FE_OPAQUE_MODULES`)."""
    return (params.motor, ("T_magnet_C", params.plant.T_magnet_C),
            ("alpha_Br", params.plant.alpha_Br), ("Br_factor", params.plant.Br_factor))


def inputs_from_values(values: Mapping[str, Any]) -> tuple[Parameters, FEParams]:
    """The motor's :class:`~spmsm.model.parameters.Parameters` and the FE
    model's :class:`FEParams` from one flat mapping that may hold names of
    both (the rest keep their defaults), each checked, the FE rules between
    fields included (for the motor's pole pairs), before anything is meshed.
    A bad name or value is a one-line :class:`ParameterError`."""
    motor_values, fe_values = split_flat(values)
    params = from_flat(motor_values)
    fe = fe_from_flat(fe_values)
    fe.check(params.motor.p)
    return params, fe


def read_inputs(path: str | os.PathLike | None, sets: Mapping[str, Any] | None = None
                ) -> tuple[Parameters, FEParams]:
    """(motor Parameters, FEParams) from a parameter file of motor and FE
    names (``path``; ``None``: none), then ``sets`` (NAME -> VALUE, already
    parsed, e.g. the ``--set`` options), which win: the one reader of a
    motor+FE parameter file (:func:`inputs_from_values` checks them).  The
    file is read with the safe loader
    :func:`spmsm.model.parameter_files.load_yaml`."""
    values = load_yaml(path) if path is not None else {}
    values.update(sets or {})
    return inputs_from_values(values)


def fe_from_namespace(namespace: Mapping[str, Any]) -> FEParams:
    """:class:`FEParams` from those variables of ``namespace`` that are FE
    names (a notebook's ``globals()`` after its parameters cell)."""
    return fe_from_flat({k: namespace[k] for k in FE_NAMES if k in namespace})
