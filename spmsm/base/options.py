"""The named options of the controller's implementation and of the inverter,
each as one code table.

A parameter file says ``anti_windup: backcalc``; the compiled kernel compares
small integers.  Each option below is an :class:`enum.IntEnum` whose member
names are the words a user writes and whose values are the codes the kernel
reads: the parameters take their allowed words from it
(:mod:`spmsm.model.parameters`), :mod:`spmsm.sim.run` turns a word into its
code (``AntiWindup["backcalc"]``), and the compiled code compares with the
member (``aw == AntiWindup.backcalc``; numba folds it to the integer).  One
table per option, used by both sides, so the two cannot disagree.

(The computation delays ``current_delay`` and ``speed_delay`` are counts of
samples, not codes, and are not here.)
"""

from __future__ import annotations

import enum


class Integrator(enum.IntEnum):
    """How a discrete PI integrates (:mod:`spmsm.control.pi`)."""

    forward = 0
    """forward Euler, the default of Simulink's discrete PID block"""
    backward = 1
    """backward Euler"""
    trapezoidal = 2
    """trapezoidal (Tustin)"""


class AntiWindup(enum.IntEnum):
    """How a PI stops winding up while its output is limited."""

    clamp = 0
    """conditional integration"""
    backcalc = 1
    """the integrator tracks the realised, limited output"""
    none = 2
    """no anti-windup"""


class SpeedMeasurement(enum.IntEnum):
    """What the speed loop sees at each of its samples."""

    sample = 0
    """the instantaneous speed"""
    average = 1
    """the mean speed over the last Tsw (an ideal encoder's position difference)"""
    encoder = 2
    """the same from an encoder of ``encoder_counts`` per revolution"""


class VoltageLimit(enum.IntEnum):
    """How |u| <= Vdc/sqrt(3) is enforced on the dq voltage command."""

    vector = 0
    """shrink the vector along its own direction"""
    d_priority = 1
    """keep u_d (clipped), give u_q what is left"""


class InverterModel(enum.IntEnum):
    """The inverter between the current controller and the motor."""

    average = 0
    """the paper's average-value inverter"""
    switching = 1
    """two-level, centre-aligned SVPWM with dead time (:mod:`spmsm.sim.inverter`)"""


class DeadTimeCompensation(enum.IntEnum):
    """Correction of the duty cycles for the dead time."""

    none = 0
    """no compensation"""
    sign = 1
    """sign(i) t_dead f_pwm added to each duty"""


class SpeedObserver(enum.IntEnum):
    """What the speed loop adds to its PI output."""

    none = 0
    """the PI alone (the paper's)"""
    load = 1
    """a load-torque observer's estimate T_L / K_t fed forward into i_q*"""


class PlantModel(enum.IntEnum):
    """The motor model the kernel integrates."""

    dq = 0
    """the paper's constant-parameter dq model, Eq. 5-8 (states i_d, i_q)"""
    fe = 1
    """a finite-element flux map psi_d, psi_q, T(i_d, i_q, theta_e) (states psi_d,
    psi_q; :mod:`spmsm.model.flux_map`, :mod:`spmsm.model.fe_plant`)"""


class FieldWeakening(enum.IntEnum):
    """Where the controller's d-axis current reference comes from
    (:mod:`spmsm.control.field_weakening`)."""

    none = 0
    """i_d* = 0, the paper's control: the drive stops at the voltage limit"""
    feedforward = 1
    """i_d* from the steady-state voltage ellipse (Eq. 5-6, the controller's
    nominal constants) at the measured speed, on the current circle"""
    voltage_loop = 2
    """a PI on fw_margin u_max - |u*| that drives i_d* negative, never positive"""


OPTIONS: dict[str, type[enum.IntEnum]] = {
    "current_integrator": Integrator,
    "speed_integrator": Integrator,
    "anti_windup": AntiWindup,
    "speed_measurement": SpeedMeasurement,
    "voltage_limit": VoltageLimit,
    "inverter": InverterModel,
    "dead_time_comp": DeadTimeCompensation,
    "speed_observer": SpeedObserver,
    "plant": PlantModel,
    "field_weakening": FieldWeakening,
}
"""Each option parameter and its code table."""


def words(table: type[enum.IntEnum]) -> tuple[str, ...]:
    """The words of an option, in code order: what a parameter may be."""
    return tuple(member.name for member in table)


def code(name: str, word: str) -> int:
    """The kernel code of option ``name`` set to ``word``
    (``code("anti_windup", "backcalc") == 1``)."""
    return int(OPTIONS[name][word])


def word(name: str, value: int) -> str:
    """The word of option ``name`` for the kernel code ``value``."""
    return OPTIONS[name](value).name
