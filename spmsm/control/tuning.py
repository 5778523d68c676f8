"""PI gains from the motor parameters (Section 3.2, Table 4).

Units: the current PI maps A of error to V (Kpi in V/A, Kii in V/(A s)); the
speed PI maps mechanical rad/s of error to A of q-axis current reference
(Kpw in A s/rad, Kiw in A/rad).

Current loop, Eq. 13: after decoupling the plant of one axis is
1/(L_s s + R_s) (Eq. 12).  The integral zero cancels its pole
(Kii/Kpi = R_s/L_s) and the proportional gain puts the open-loop crossover at
``k_i / Tsi`` rad/s, with the paper's engineering factor k_i = 0.5:
Kpi = 0.5 L_s / Tsi.  This is the modulus optimum ("Betragsoptimum",
Kpi = L_s/(2 T_sigma)) with the small time constant taken as T_sigma = Tsi;
:mod:`spmsm.control.design` derives T_sigma from the reading's delays instead
(the ``designed`` scheme).

Speed loop: the paper says only "for K_t/(J s + B) and Tsw = 1 ms,
Kpw = 0.75 and Kiw = 150".  We use the same kind of rule one loop out.  The
crossover of the speed loop is placed at ``omega_c = k_w / Tsw`` with
k_w = 0.6, that is about a tenth of the speed sampling rate (95 Hz for
1 kHz), low enough that the 100 us current loop (crossover 5000 rad/s) and
the speed sampling delay cost little phase.  Above the mechanical pole B/J
(0.67 rad/s here) the plant K_t/(J s + B) is an integrator K_t/(J s), so
``Kpw = J omega_c / K_t`` puts the crossover at omega_c.  The integral corner
sits a factor ``a_w = 3`` below the crossover, ``Kiw = Kpw omega_c / a_w``,
which for the ideal loop J s^2 + K_t Kpw s + K_t Kiw gives a damping of
sqrt(a_w)/2 = 0.87 and costs 18 deg of phase at crossover.  With the
friction kept, the exact crossover condition K_t Kpw = sqrt((J omega_c)^2 + B^2)
differs from J omega_c by 6e-7 relative for the paper's motor; the
integrator approximation is used.

With J = 0.0012 kg m^2, K_t = 0.96 N m/A and Tsw = 1 ms this gives
Kpw = 0.75 A s/rad and Kiw = 150 A/rad, the paper's values.
"""

from __future__ import annotations

from dataclasses import dataclass

from spmsm.model.parameters import PAPER, ParameterError, Parameters
from spmsm.model.rated import torque_constant
from spmsm.paper.inputs import MANUAL_GAINS

CURRENT_FACTOR = 0.5      # k_i in Kpi = k_i L_s / Tsi (Eq. 13)
SPEED_FACTOR = 0.6        # k_w in omega_c = k_w / Tsw
SPEED_CORNER_RATIO = 3.0  # a_w = omega_c / (Kiw / Kpw)


@dataclass(frozen=True)
class Gains:
    """One PI gain set: current loop (Kpi V/A, Kii V/(A s)) and speed loop
    (Kpw A s/rad, Kiw A/rad)."""

    Kpi: float
    Kii: float
    Kpw: float
    Kiw: float

    def scaled(self, speed_scale: float = 1.0, current_scale: float = 1.0) -> "Gains":
        """Both gains of a loop multiplied by the same factor (the paper's sweep)."""
        return Gains(self.Kpi * current_scale, self.Kii * current_scale,
                     self.Kpw * speed_scale, self.Kiw * speed_scale)

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.Kpi, self.Kii, self.Kpw, self.Kiw)

    def as_dict(self) -> dict[str, float]:
        return {"Kpi": self.Kpi, "Kii": self.Kii, "Kpw": self.Kpw, "Kiw": self.Kiw}


def check_tuning_resolved(params: Parameters) -> None:
    """A one-line ParameterError for ``tuning_inductance=fe`` not yet
    resolved into Ld, Lq (:func:`spmsm.studies.plant_maps.with_fe_maps`
    does it where the flux map is known): tuning with Table 1's inductance
    instead would be silent."""
    if params.plant.tuning_inductance == "fe":
        raise ParameterError("tuning_inductance=fe is resolved where the flux map is known "
                             "(spmsm.simulate, the command line, the book: "
                             "spmsm.studies.plant_maps.with_fe_maps); here set Ld and Lq")


def current_loop_gains(params: Parameters, factor: float = CURRENT_FACTOR) -> tuple[float, float]:
    """Eq. 13: Kpi = factor L_s / Tsi, Kii = Kpi R_s / L_s.

    L_s is the q-axis inductance (the axis that carries the torque current;
    equal to L_d for the paper's SPMSM).
    """
    check_tuning_resolved(params)
    L_s = params.motor.Lq
    Kpi = factor * L_s / params.timing.Tsi                 # Eq. 13
    Kii = Kpi * params.motor.Rs / L_s                       # Eq. 13
    return Kpi, Kii


def speed_crossover(params: Parameters, factor: float = SPEED_FACTOR) -> float:
    """Target crossover of the speed loop, rad/s: factor / Tsw."""
    return factor / params.timing.Tsw


def speed_loop_gains(params: Parameters, factor: float = SPEED_FACTOR,
                     corner_ratio: float = SPEED_CORNER_RATIO) -> tuple[float, float]:
    """Kpw = J omega_c / K_t and Kiw = Kpw omega_c / corner_ratio (module text)."""
    w_c = speed_crossover(params, factor)
    Kpw = params.motor.J * w_c / torque_constant(params.motor)
    Kiw = Kpw * w_c / corner_ratio
    return Kpw, Kiw


def manual(params: Parameters) -> Gains:
    """The manual scheme of ``params``.

    The paper's manual gains (Table 4: 20 V/A, 6000 V/(A s), 0.35 A s/rad,
    60 A/rad) are empirical values for *its* motor.  For any motor they are
    carried over as the paper's manual-to-matched ratios (Kpi 20/41,
    Kii 6000/14250, Kpw 0.35/0.75, Kiw 60/150) times that motor's own matched
    gains, so the paper's motor gets exactly the paper's numbers and another
    motor a baseline detuned the same way.  A gain set with
    ``manual_Kpi`` ... ``manual_Kiw`` replaces the ratio rule gain by gain.
    """
    own = matched(params)
    ratio = manual_to_matched_ratios()
    given = params.manual
    values = {}
    for name in ("Kpi", "Kii", "Kpw", "Kiw"):
        explicit = getattr(given, f"manual_{name}")
        values[name] = float(explicit) if explicit is not None else ratio[name] * getattr(own, name)
    return Gains(**values)


def manual_to_matched_ratios() -> dict[str, float]:
    """The paper's manual gains over the matched gains of the paper's motor
    (computed with :func:`matched`): Kpi 0.488, Kii 0.421, Kpw 0.467, Kiw 0.4."""
    own = matched(PAPER)
    return {name: MANUAL_GAINS[name] / getattr(own, name) for name in MANUAL_GAINS}


def manual_is_derived(params: Parameters) -> dict[str, bool]:
    """Which manual gains of ``params`` come from the ratio rule (True) rather
    than from ``manual_*`` parameters (False)."""
    return {name: getattr(params.manual, f"manual_{name}") is None
            for name in ("Kpi", "Kii", "Kpw", "Kiw")}


def matched(params: Parameters) -> Gains:
    """Parameter-matched gains: Eq. 13 and the speed-loop rule."""
    return Gains(*current_loop_gains(params), *speed_loop_gains(params))
