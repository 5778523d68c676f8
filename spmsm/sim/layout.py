"""What the compiled kernel reads and writes, by name.

The kernel (:mod:`spmsm.sim.kernel`) takes plain float and integer arrays,
since numba compiles those best.  Their layout is given here once, as tuples
of names, and everything else is derived from the names:

* :data:`ROW` -- one float row per scenario (plant, controller, gains, limits);
* :data:`CFG` -- the configuration shared by a batch (steps, scenario);
* :data:`OPT` -- the integer options (codes of :mod:`spmsm.base.options`,
  and the delays in samples);
* :data:`METRICS` -- one float row out per scenario; :data:`TRACE` -- the
  columns of a recorded run.

For each tuple an index (a namedtuple of the positions, :data:`R`,
:data:`C`, :data:`O`, :data:`M`, :data:`T`) lets the kernel write
``row[R.Kpi]`` and ``metrics[M.load_drop_rpm]``: numba reads a global
namedtuple as a constant, so this costs nothing at run time.  The arrays are
built by name with :func:`pack`, which refuses a missing or an unknown name,
so the order on both sides cannot drift apart.
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any, Mapping

import numpy as np

# -- inputs -----------------------------------------------------------------
ROW = ("Rs", "Ld", "Lq", "psi_f", "J", "B", "p",      # plant (true) values
       "Rs_c", "Ld_c", "Lq_c", "psi_c",                 # controller's nominal values
       "Kpi", "Kii", "Kpw", "Kiw",                      # PI gains
       "Vdc", "iq_max",                                 # limits
       "fe_forced_pp_rpm", "fe_forced_iq_pp_A")         # plant=fe: the forced ripple
"""The scenario row: the plant's (possibly perturbed) motor values in SI
(``p`` pole pairs), the controller's nominal ones (``_c``; the controller's
R_s is used by the field-weakening feedforward only), the gains (V/A, V/(A s), A s/rad, A/rad), the DC
link (V), the current limit (A), and with ``plant=fe`` the bound of the speed
ripple the map forces, locked to the rotor position, at the end of the run
with this row's gains and plant values (r/min peak to peak;
:func:`spmsm.control.forced_ripple.forced_speed_ripple`, filled in by
:func:`spmsm.sim.run.run_rows`; 0 with ``plant=dq``), which the oscillation
test's speed floor covers, and of the i_q ripple its back-EMF harmonics drive
with the current loop open (A peak to peak, ``iq_open_pp_A`` there), which
its current floor covers while the voltage limit holds the current PIs."""

CFG = ("h", "n_steps", "steps_per_i", "i_per_w", "n_ref_rpm", "t_ramp",
       "T_load", "k_on", "k_off", "band", "encoder_counts",
       "speed_delay_i", "obs_a", "obs_b", "obs_kt", "obs_m1", "obs_m2",
       "fe_psi_d0", "fe_dpsi_d", "fe_psi_q0", "fe_dpsi_q", "fe_theta0", "fe_dtheta",
       "fe_psi_d_init", "fe_psi_q_init",
       "fw_margin", "fw_Kp", "fw_KiT", "fw_beyond_unloaded", "fw_beyond_loaded",
       "fw_table", "fw_w_top")
"""The shared configuration: plant step h (s), plant steps in the run, plant
steps per current sample, current samples per speed sample, the speed
reference (r/min), the end of its ramp (s), the load step (N m), the plant
steps at which the load is applied and removed, the band (fraction of
n_ref), the encoder's counts per revolution, and the current samples from
a speed sample to the first current sample that uses its i_q*
(``speed_delay_s`` / Tsi); the load-torque observer's model and gains
(:class:`spmsm.control.observer.ObserverDesign`: a, b, K_t, m1, m2); with
``plant=fe`` the inverse flux map's grid (first node and step of psi_d and
psi_q in Wb, of theta_e in electrical rad) and the initial flux linkages
(Wb) (:class:`spmsm.model.flux_map_inverse.InverseMap`; zeros, and steps of 1, with
``plant=dq``); field weakening (:mod:`spmsm.control.field_weakening`): the
fraction ``fw_margin`` of u_max it aims at, the voltage loop's gains (A/V,
and Ki Tsi in A/V), and whether the envelope puts n_ref beyond the drive
unloaded and under T_load (1.0/0.0; :func:`spmsm.model.envelope.load_limit`),
which a field-weakening run's ``not_reached`` needs; whether the feedforward
reads the flux map's table (1.0 with ``plant=fe``,
:func:`spmsm.control.field_weakening.feedforward_table`) and that table's top
electrical speed (rad/s)."""

OPT = ("current_integrator", "current_delay", "anti_windup",
       "speed_measurement", "speed_integrator", "voltage_limit", "inverter",
       "speed_observer", "plant", "field_weakening")
"""The options: codes of :mod:`spmsm.base.options` for the named ones, and
the current loop's computation delay in samples."""

# -- outputs ------------------------------------------------------------------
INDICATORS = ("start_time_s", "overshoot_pct", "load_drop_rpm",
              "recovery_time_s", "iq_error_A", "iq_error_load_A",
              "iq_error_steady_A", "rise_time_s", "t_first_band_s",
              "iq_peak_A", "u_peak_V", "itae_load", "shortfall_rpm")
"""Indicators of the run (NaN when the run is unstable)."""
EVIDENCE = ("v_limit_time_s", "i_limit_time_s", "osc_speed_pp_rpm", "osc_iq_pp_A",
            "diverged", "oscillating")
"""What the status was decided on (written for every run; flags are 1.0/0.0)."""
ENERGIES = ("energy_dc_J", "energy_copper_J", "energy_load_J", "energy_friction_J")
"""Energy over the run of the switching model, J (NaN for the average model):
from the DC link (Vdc times the sum of s_x i_x over the switch states), the
copper loss, the work on the load and the friction loss; each the integral by
the RK4 weights of every piece between switching instants."""
METRICS = ("status", *INDICATORS, *EVIDENCE, *ENERGIES)
"""One metrics row: the status code (:mod:`spmsm.sim.status`), then the above."""

TRACE = ("t_s", "n_rpm", "n_ref_rpm", "id_A", "iq_A", "iq_ref_A", "Te_Nm",
         "ud_V", "uq_V", "omega_m", "T_L_Nm", "theta_m_rad", "ia_A", "ua_V", "ua_ref_V",
         "iq_int_A", "TL_hat_Nm", "psi_d_Wb", "psi_q_Wb", "id_ref_A")
"""Trace columns.  ``ud_V``, ``uq_V``: the controller's dq voltage command
applied from that instant.  ``theta_m_rad``: mechanical rotor angle.
``ia_A``: phase-a current.  ``ua_V``: phase-a voltage against the neutral,
the command at that instant for the average model, the mean over the plant
step that starts there for the switching model (its last row: the
instantaneous value).  ``ua_ref_V``: the phase-a voltage the modulator is
asked for (the command rotated to the stationary frame at the carrier
period's centre; for the average model, at the instant).  ``iq_int_A``:
the speed PI's integrator state after the last speed sample (A), what
anti-windup keeps bounded.  ``TL_hat_Nm``: the load-torque observer's
estimate in use (N m; 0 without the observer).  ``psi_d_Wb``, ``psi_q_Wb``:
the flux linkages (the states with ``plant=fe``; L i + psi_f with ``dq``).
``Te_Nm``: Eq. 7, or the flux map's torque with ``plant=fe``.  ``id_ref_A``:
the d-axis current reference in use (A; 0 with ``field_weakening=none``)."""

STATIONARY_TRACE = ("ia_A", "ua_V", "ua_ref_V")
"""The stationary-frame columns of :data:`TRACE`.  Under the average
inverter they follow from the dq columns and the angle, and are derived
after the run (:func:`spmsm.sim.run.add_stationary_columns`); under the
switching inverter the kernel writes them, since only it knows the pole
states."""


def _index(type_name: str, names: tuple[str, ...]) -> Any:
    """A namedtuple whose field ``x`` is the position of ``x`` in ``names``."""
    return namedtuple(type_name, names)(*range(len(names)))


R = _index("RowIndex", ROW)
"""Positions in a scenario row: ``R.Kpi``."""
C = _index("ConfigIndex", CFG)
"""Positions in the configuration: ``C.h``."""
O = _index("OptionIndex", OPT)  # noqa: E741 (the option index, beside R, C, M, T)
"""Positions in the options: ``O.anti_windup``."""
M = _index("MetricIndex", METRICS)
"""Positions in a metrics row: ``M.load_drop_rpm``."""
T = _index("TraceIndex", TRACE)
"""Columns of a trace: ``T.n_rpm``."""


def pack(names: tuple[str, ...], values: Mapping[str, Any], dtype=np.float64) -> np.ndarray:
    """The array of ``values`` in the order of ``names``: every name exactly
    once, no other (a ``KeyError`` naming what is missing or unknown)."""
    if len(values) != len(names) or not all(n in values for n in names):
        missing = [n for n in names if n not in values]
        unknown = [n for n in values if n not in names]
        raise KeyError(f"kernel input: missing {missing}, unknown {unknown}")
    return np.array([values[n] for n in names], dtype=dtype)
