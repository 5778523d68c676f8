"""The hot motor: what the winding's and the magnets' temperatures do to the
plant.

The paper gives no temperature for Table 1's values and names "temperature
drift" among what its model omits (Section 6).  Here Table 1's ``Rs`` and
``psi_f`` are taken at :data:`T_REF_C` = 20 deg C, the reference temperature
of both laws below, and the plant (never the controller, which keeps the
data-sheet values it was tuned with) is moved to the temperatures
``T_winding_C`` and ``T_magnet_C`` (:class:`spmsm.model.parameter_groups.Plant`).

* **Copper**: R(T) = R_20 (1 + alpha_Cu (T - 20 deg C)), alpha_Cu =
  :data:`ALPHA_CU` = 0.00393 /K, the temperature coefficient of annealed
  copper at 20 deg C (IEC 60028, the international standard of resistance
  for copper: 0.017241 ohm mm^2/m at 20 deg C, alpha = 0.00393 /K).
* **Magnets**: Br(T) = Br_20 (1 + alpha_Br (T - 20 deg C)), the reversible
  (recoverable) loss of remanence, with the coercivity scaled by the same
  factor so that the recoil permeability stays (the linear demagnetisation
  curve above the knee, as the Modelica Standard Library's
  ``Magnetic.FluxTubes.Material.HardMagnetic`` records model it).  The
  finite-element model's magnet is RMxprt's XG196/96; the prefix "XG" names
  a sintered SmCo5 grade in the Chinese grade system (XGS: Sm2Co17), and the
  default alpha_Br = :data:`ALPHA_BR_SMCO5` = -0.0004 /K is sintered SmCo5's
  (Modelica ``HardMagnetic.SmCo5``: -0.0004 /K at 20 deg C; magnet makers
  give -0.04 to -0.045 %/K for SmCo5).  For sintered NdFeB set ``alpha_Br``
  to about -0.001 /K (Modelica ``HardMagnetic.NdFeB``; makers: -0.09 to
  -0.13 %/K).

On the dq plant (Eq. 5-8) the magnet law scales psi_f: the flux linkage of a
magnet behind linear iron is proportional to its remanence.  On the flux-map
plant the maps are solved again with the hot remanence and the turns of the
cold motor (:func:`spmsm.fe.maps.flux_maps`), since scaling a saturating map
is not exact.
"""

from __future__ import annotations

T_REF_C = 20.0
"""Reference temperature of Table 1's Rs and psi_f and of both laws, deg C."""

ALPHA_CU = 0.00393
"""Temperature coefficient of copper's resistance at 20 deg C, 1/K (IEC 60028)."""

ALPHA_BR_SMCO5 = -0.0004
"""Reversible temperature coefficient of the remanence of sintered SmCo5, 1/K
(Modelica Standard Library, ``HardMagnetic.SmCo5``), the default ``alpha_Br``."""

T_RANGE_C = (-50.0, 250.0)
"""Temperatures the laws are used over, deg C: the linear copper law holds to
a fraction of a per cent there, and 250 deg C is SmCo5's usual maximum
service temperature (insulation of class H stops at 180 deg C)."""

ALPHA_BR_RANGE = (-0.005, 0.001)
"""Remanence coefficients accepted, 1/K: from below hard ferrite's
(-0.002 /K) to the near-zero or slightly positive coefficients of
temperature-compensated SmCo."""


def resistance_factor(T_winding_C: float) -> float:
    """R(T)/R(20 deg C) of a copper winding at ``T_winding_C`` (deg C)."""
    return 1.0 + ALPHA_CU * (T_winding_C - T_REF_C)


def remanence_factor(T_magnet_C: float, alpha_Br: float = ALPHA_BR_SMCO5) -> float:
    """Br(T)/Br(20 deg C) of a magnet at ``T_magnet_C`` (deg C) with the
    reversible coefficient ``alpha_Br`` (1/K); on the dq plant also
    psi_f(T)/psi_f(20 deg C)."""
    return 1.0 + alpha_Br * (T_magnet_C - T_REF_C)


def winding_temperature_for(resistance_ratio: float) -> float:
    """The winding temperature (deg C) at which Rs is ``resistance_ratio``
    times its 20 deg C value: Table 6's Rs +20 % is 1.2."""
    return T_REF_C + (resistance_ratio - 1.0) / ALPHA_CU


def magnet_temperature_for(flux_ratio: float, alpha_Br: float = ALPHA_BR_SMCO5) -> float:
    """The magnet temperature (deg C) at which psi_f is ``flux_ratio``
    times its 20 deg C value (dq plant): Table 6's psi_f -10 % is 0.9."""
    return T_REF_C + (flux_ratio - 1.0) / alpha_Br


__all__ = ["T_REF_C", "ALPHA_CU", "ALPHA_BR_SMCO5", "T_RANGE_C", "ALPHA_BR_RANGE",
           "resistance_factor", "remanence_factor", "winding_temperature_for",
           "magnet_temperature_for"]
