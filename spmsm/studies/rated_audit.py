"""Consistency audit of the rated point (Tables 1-3, Eq. 1, 2, 5-7, 11).

The paper's Table 2 comes from RMxprt; its Table 1 holds the dq parameters
that feed the controller.  This module computes the rated point *from the dq
parameters* and puts it beside Table 2, so that a reader sees which printed
numbers agree with each other and which do not.

Conventions.  The 1.5 factor of Eq. 7 means an amplitude-invariant Park
transform: a dq vector's length is the *peak* of the phase quantity.  So a
phase current of RMS value I carries |i_dq| = sqrt(2) I, and the copper loss
is 3 R_s I^2 = 1.5 R_s |i_dq|^2.  The rated point is taken at rated speed
with i_d = 0 and the i_q of rated torque (Eq. 11), so T_e = T_N; the shaft
delivers T_N - B omega_m.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Mapping

import pandas as pd

from spmsm.base.frames import SQRT3, u_max
from spmsm.model.parameters import Parameters
from spmsm.model.plant import steady_state
from spmsm.model.rated import (pole_pairs, rated_iq, rated_speed_rad_s, rated_torque,
                    rated_torque_exact, synchronous_speed, torque_constant)
from spmsm.paper.inputs import MAXWELL_RATIO
from spmsm.paper.compare import deviation_pct
from spmsm.paper.printed import RATED_POINT

SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class RatedPoint:
    """The rated point computed from the dq parameters (SI units)."""

    T_N_Nm: float              # Eq. 1
    T_N_exact_Nm: float        # P_N / omega_N
    n_s_rpm: float             # Eq. 2
    p_from_Eq2: float          # Eq. 2 solved for p
    K_t_Nm_per_A: float        # Eq. 11
    i_q_A: float               # Eq. 11, i_q for T_N
    I_rms_A: float             # phase current RMS, i_q / sqrt(2)
    P_cu_W: float              # 3 R_s I_rms^2
    omega_e_rad_s: float
    u_d_V: float               # Eq. 5, steady state
    u_q_V: float               # Eq. 6, steady state
    U_phase_peak_V: float      # |u_dq|
    U_line_rms_V: float        # sqrt(3/2) |u_dq|
    E_line_rms_V: float        # back-EMF, line-to-line RMS
    U_svpwm_max_V: float       # Vdc / sqrt(3), phase peak
    modulation_pct: float      # |u_dq| / (Vdc/sqrt(3))
    P_em_W: float              # T_e omega_m
    P_friction_W: float        # B omega_m^2
    P_out_W: float             # (T_e - B omega_m) omega_m
    P_in_W: float              # 1.5 (u_d i_d + u_q i_q)
    efficiency_pct: float      # P_out / P_in
    power_factor: float        # P_in / (3 U_ph,rms I_rms)

    def as_dict(self) -> dict:
        return asdict(self)


def copper_loss_W(Rs: float, I_rms):
    """Copper loss of a three-phase winding, W: 3 R_s I_rms^2 (R_s in ohm per
    phase, I_rms in A; scalar or array)."""
    return 3.0 * Rs * I_rms ** 2


def rated_point(params: Parameters) -> RatedPoint:
    """The rated point of the dq model of ``params`` (module text)."""
    m = params.motor
    T_N = rated_torque(m)                                    # Eq. 1
    K_t = torque_constant(m)                                 # Eq. 11
    i_q = rated_iq(m)                                        # Eq. 11: T_N / K_t
    I_rms = i_q / SQRT2                                      # amplitude-invariant Park
    w_m = rated_speed_rad_s(m)
    ss = steady_state(m, w_m, 0.0, i_q)                      # Eq. 5-7, d/dt = 0
    U_pk = math.hypot(ss.u_d, ss.u_q)
    U_max = u_max(m.Vdc)                             # linear SVPWM
    P_in = 1.5 * ss.u_q * i_q                                # i_d = 0
    P_out = ss.T_L * w_m
    return RatedPoint(
        T_N_Nm=T_N, T_N_exact_Nm=rated_torque_exact(m),
        n_s_rpm=synchronous_speed(m.f_N, m.p),               # Eq. 2
        p_from_Eq2=pole_pairs(m.f_N, m.n_N),
        K_t_Nm_per_A=K_t, i_q_A=i_q, I_rms_A=I_rms,
        P_cu_W=copper_loss_W(m.Rs, I_rms),
        omega_e_rad_s=m.p * w_m,
        u_d_V=ss.u_d, u_q_V=ss.u_q, U_phase_peak_V=U_pk,
        U_line_rms_V=U_pk * math.sqrt(1.5),
        E_line_rms_V=m.p * w_m * m.psi_f * math.sqrt(1.5),
        U_svpwm_max_V=U_max, modulation_pct=100.0 * U_pk / U_max,
        P_em_W=ss.T_e * w_m, P_friction_W=m.B * w_m ** 2, P_out_W=P_out,
        P_in_W=P_in, efficiency_pct=100.0 * P_out / P_in,
        power_factor=P_in / (3.0 * (U_pk / SQRT2) * I_rms),
    )


@dataclass(frozen=True)
class Implied:
    """What Table 2's numbers imply for the dq parameters."""

    Rs_from_copper_loss_ohm: float      # P_cu / (3 I^2)
    I_rms_from_copper_loss_A: float     # sqrt(P_cu / (3 R_s))
    P_cu_at_table2_current_W: float     # 3 R_s I^2
    P_cu_if_Rs_line_to_line_W: float    # 3 (R_s/2) I^2: R_s read as a line-to-line value
    psi_f_from_torque_Wb: float         # T / (1.5 p sqrt(2) I)
    K_t_from_torque_Nm_per_A: float     # T / (sqrt(2) I), per dq ampere
    P_in_from_efficiency_W: float       # P_out / eta
    losses_from_efficiency_W: float     # P_in - P_out
    losses_listed_W: float              # copper + iron
    efficiency_from_listed_losses_pct: float
    power_factor_at_380V: float         # P_in / (sqrt(3) U_N I)
    psi_f_for_rated_voltage_Wb: float   # flux linkage whose EMF is the rated voltage

    def as_dict(self) -> dict:
        return asdict(self)


def implied(params: Parameters, ref: Mapping[str, float] = RATED_POINT,
            U_N_line_rms: float = 380.0) -> Implied:
    """Back-calculate the dq parameters Table 2 implies.

    ``ref``: Table 2 (:data:`spmsm.paper.printed.RATED_POINT`); ``U_N_line_rms``:
    the rated line-to-line RMS voltage, V (380 V, Section 2.1).
    """
    m = params.motor
    I = ref["phase_current_rms_A"]
    P_cu = ref["copper_loss_W"]
    P_out = ref["output_power_kW"] * 1000.0
    P_in = P_out / (ref["efficiency_pct"] / 100.0)
    listed = ref["copper_loss_W"] + ref["iron_loss_W"]
    w_e = 2.0 * math.pi * m.f_N
    return Implied(
        Rs_from_copper_loss_ohm=P_cu / (3.0 * I ** 2),
        I_rms_from_copper_loss_A=math.sqrt(P_cu / (3.0 * m.Rs)),
        P_cu_at_table2_current_W=copper_loss_W(m.Rs, I),
        P_cu_if_Rs_line_to_line_W=copper_loss_W(0.5 * m.Rs, I),
        psi_f_from_torque_Wb=ref["torque_Nm"] / (1.5 * m.p * SQRT2 * I),   # Eq. 11
        K_t_from_torque_Nm_per_A=ref["torque_Nm"] / (SQRT2 * I),
        P_in_from_efficiency_W=P_in,
        losses_from_efficiency_W=P_in - P_out,
        losses_listed_W=listed,
        efficiency_from_listed_losses_pct=100.0 * P_out / (P_out + listed),
        power_factor_at_380V=P_in / (SQRT3 * U_N_line_rms * I),
        psi_f_for_rated_voltage_Wb=U_N_line_rms * SQRT2 / SQRT3 / w_e,      # Eq. 3
    )


def _pct(value: float, ref: float) -> float:
    return deviation_pct(value, ref)


def audit_table(params: Parameters, ref: Mapping[str, float] = RATED_POINT,
                U_N_line_rms: float = 380.0) -> pd.DataFrame:
    """Reproduced rated-point quantities beside the paper's, with deviation.

    Columns: group, quantity, unit, reproduced, paper, deviation_pct, how;
    ``group`` is one of: Eq. 1, 2, 11 / current and copper loss / power and
    efficiency / voltage.  The
    paper's value is Table 2 (RMxprt) unless ``how`` says otherwise; rows
    without a printed counterpart have NaN there.
    """
    m = params.motor
    r = rated_point(params)
    imp = implied(params, ref, U_N_line_rms)
    tbl1_T = 9.55     # Table 1's rated torque, the same number as Eq. 1's result
    rows = [
        ("Eq. 1, 2, 11", "rated torque T_N (Eq. 1)", "N m", r.T_N_Nm, ref["torque_Nm"],
         "9550 P_N/n_N vs Table 2 (Table 1 prints 9.55)"),
        ("Eq. 1, 2, 11", "rated torque, exact P_N/omega_N", "N m", r.T_N_exact_Nm, tbl1_T,
         "vs Table 1"),
        ("Eq. 1, 2, 11", "synchronous speed n_s (Eq. 2)", "r/min", r.n_s_rpm, ref["speed_rpm"],
         "60 f_N/p"),
        ("Eq. 1, 2, 11", "pole pairs from Eq. 2", "-", r.p_from_Eq2, float(m.p), "60 f_N/n_N vs p"),
        ("Eq. 1, 2, 11", "torque constant K_t (Eq. 11)", "N m/A", r.K_t_Nm_per_A, 0.96,
         "1.5 p psi_f vs Section 3.1 text"),
        ("Eq. 1, 2, 11", "rated q-axis current i_q (Eq. 11)", "A", r.i_q_A, 9.95,
         "T_N/K_t vs Section 3.1 text"),
        ("current and copper loss", "phase current, RMS", "A", r.I_rms_A, ref["phase_current_rms_A"],
         "i_q/sqrt(2)"),
        ("current and copper loss", "copper loss, dq model", "W", r.P_cu_W, ref["copper_loss_W"],
         "3 R_s (i_q/sqrt(2))^2"),
        ("current and copper loss", "copper loss at Table 2's 6.74 A", "W", imp.P_cu_at_table2_current_W,
         ref["copper_loss_W"], "3 R_s I^2 with Table 2's I"),
        ("current and copper loss", "resistance implied by Table 2", "ohm", imp.Rs_from_copper_loss_ohm, m.Rs,
         "P_cu/(3 I^2) vs Table 1's R_s"),
        ("current and copper loss", "copper loss at 6.74 A if R_s were line-to-line", "W",
         imp.P_cu_if_Rs_line_to_line_W, ref["copper_loss_W"],
         "3 (R_s/2) I^2: a hypothesis, not the paper's statement"),
        ("current and copper loss", "current implied by Table 2's copper loss", "A", imp.I_rms_from_copper_loss_A,
         ref["phase_current_rms_A"], "sqrt(P_cu/(3 R_s))"),
        ("current and copper loss", "flux linkage implied by Table 2", "Wb", imp.psi_f_from_torque_Wb, m.psi_f,
         "T/(1.5 p sqrt(2) I) vs Table 1's psi_f"),
        ("power and efficiency", "output power", "W", r.P_out_W, ref["output_power_kW"] * 1000.0,
         "(T_N - B omega_m) omega_m"),
        ("power and efficiency", "electromagnetic power", "W", r.P_em_W, ref["output_power_kW"] * 1000.0,
         "T_N omega_m"),
        ("power and efficiency", "friction loss", "W", r.P_friction_W, math.nan, "B omega_m^2"),
        ("power and efficiency", "input power, dq model", "W", r.P_in_W, imp.P_in_from_efficiency_W,
         "1.5 u_q i_q vs P_out/eta of Table 2"),
        ("power and efficiency", "efficiency, dq model", "%", r.efficiency_pct, ref["efficiency_pct"],
         "P_out/P_in (copper and friction only)"),
        ("power and efficiency", "efficiency from Table 2's own losses", "%", imp.efficiency_from_listed_losses_pct,
         ref["efficiency_pct"], "P_out/(P_out + P_cu + P_fe)"),
        ("power and efficiency", "efficiency with R_s copper at 6.74 A", "%",
         100.0 * ref["output_power_kW"] * 1e3 / (ref["output_power_kW"] * 1e3
                                                 + imp.P_cu_at_table2_current_W
                                                 + ref["iron_loss_W"]),
         ref["efficiency_pct"], "P_out/(P_out + 3 R_s I^2 + P_fe)"),
        ("voltage", "d-axis voltage u_d (Eq. 5)", "V", r.u_d_V, math.nan, "-omega_e L_q i_q"),
        ("voltage", "q-axis voltage u_q (Eq. 6)", "V", r.u_q_V, math.nan, "R_s i_q + omega_e psi_f"),
        ("voltage", "terminal voltage, line-to-line RMS", "V", r.U_line_rms_V, U_N_line_rms,
         "sqrt(3/2)|u_dq| vs the 380 V rating"),
        ("voltage", "back-EMF at rated speed, line-to-line RMS", "V", r.E_line_rms_V, U_N_line_rms,
         "sqrt(3/2) omega_e psi_f vs 380 V"),
        ("voltage", "phase voltage peak |u_dq|", "V", r.U_phase_peak_V, r.U_svpwm_max_V,
         "vs the SVPWM limit Vdc/sqrt(3)"),
        ("voltage", "power factor, dq model", "-", r.power_factor, imp.power_factor_at_380V,
         "vs P_in/(sqrt(3) 380 V 6.74 A) from Table 2"),
        ("voltage", "flux linkage for a 380 V EMF at 50 Hz", "Wb", imp.psi_f_for_rated_voltage_Wb,
         m.psi_f, "380 sqrt(2/3)/omega_e (Eq. 3) vs Table 1"),
    ]
    df = pd.DataFrame(rows, columns=["group", "quantity", "unit", "reproduced", "paper", "how"])
    df.insert(5, "deviation_pct", [_pct(a, b) for a, b in zip(df["reproduced"], df["paper"])])
    return df.set_index("quantity")


def maxwell_inductances(params: Parameters) -> dict[str, float]:
    """The Maxwell check inductances for ``params``' motor, H: the paper's
    13.0 / 14.1 mH for its motor; for another, the motor's own inductances
    times the paper's Maxwell-to-control ratios (13.0/8.2, 14.1/8.2)."""
    return {"Ld": params.motor.Ld * MAXWELL_RATIO["Ld"],
            "Lq": params.motor.Lq * MAXWELL_RATIO["Lq"]}


def maxwell_inductance_table(params: Parameters,
                             check: Mapping[str, float] | None = None) -> pd.DataFrame:
    """Table 3: control-model inductances beside the Maxwell check values
    (:func:`maxwell_inductances` unless ``check`` is given).

    Deviation of the Maxwell value from the control value, in %, and the
    electrical time constant L/R_s each gives, ms.
    """
    m = params.motor
    check = maxwell_inductances(params) if check is None else check
    rows = []
    for axis, L_c in (("d", m.Ld), ("q", m.Lq)):
        L_fe = check[f"L{axis}"]
        rows.append({"axis": axis, "control_mH": L_c * 1e3, "maxwell_mH": L_fe * 1e3,
                     "deviation_pct": _pct(L_fe, L_c),
                     "tau_control_ms": L_c / m.Rs * 1e3, "tau_maxwell_ms": L_fe / m.Rs * 1e3})
    return pd.DataFrame(rows).set_index("axis")


def controller_implications(params: Parameters,
                            check: Mapping[str, float] | None = None,
                            ref: Mapping[str, float] = RATED_POINT) -> pd.DataFrame:
    """Eq. 13 gains, and what the paper's matched gains do, for three motors.

    Rows: the control model of Table 1; R_s as Table 2's copper loss implies;
    L_d, L_q at the Maxwell check values.  Columns: the motor values, the
    current-loop gains Eq. 13 would give for that motor (Kpi = 0.5 L/Tsi,
    Kii = Kpi R_s/L = 0.5 R_s/Tsi), and the crossover and phase margin of
    the current loop when the gains tuned for Table 1 drive that motor.
    """
    from spmsm.control import loops
    from spmsm.control.tuning import current_loop_gains, matched
    check = maxwell_inductances(params) if check is None else check
    nominal = matched(params)
    variants = [
        ("Table 1 (control model)", {}),
        ("R_s implied by Table 2", {"Rs": implied(params, ref).Rs_from_copper_loss_ohm}),
        ("L_d, L_q at Maxwell check values", {"Ld": check["Ld"], "Lq": check["Lq"]}),
    ]
    rows = []
    for label, change in variants:
        p = params.updated(change)
        Kpi, Kii = current_loop_gains(p)                         # Eq. 13
        lm = loops.current_margins(p, nominal)
        rows.append({"motor": label, "Rs_ohm": p.motor.Rs, "Lq_mH": p.motor.Lq * 1e3,
                     "tau_e_ms": p.motor.Lq / p.motor.Rs * 1e3,
                     "Kpi_V_per_A": Kpi, "Kii_V_per_As": Kii,
                     "crossover_with_Table1_gains_rad_s": lm.crossover_rad_s,
                     "phase_margin_with_Table1_gains_deg": lm.phase_margin_deg,
                     "bandwidth_with_Table1_gains_rad_s": lm.bandwidth_rad_s})
    return pd.DataFrame(rows).set_index("motor")


def for_display(table: pd.DataFrame, group: str | None = None, digits: int = 3) -> pd.DataFrame:
    """Rows of :func:`audit_table` (one ``group`` or all), rounded, with the
    deviation in %; negative zeros shown as zeros."""
    df = table if group is None else table[table["group"] == group]
    df = df.drop(columns="group").copy()
    for c in ("reproduced", "paper"):
        df[c] = df[c].round(digits) + 0.0
    df["deviation_pct"] = df["deviation_pct"].round(2) + 0.0
    return df.rename(columns={"deviation_pct": "deviation (%)"})


def findings(params: Parameters, ref: Mapping[str, float] = RATED_POINT) -> list[str]:
    """The inconsistencies between Table 1 and Table 2, as sentences with the
    numbers computed for ``params`` (Markdown)."""
    m = params.motor
    r, imp = rated_point(params), implied(params, ref)
    I = ref["phase_current_rms_A"]
    P_cu = ref["copper_loss_W"]
    return [
        f"Table 2's copper loss of {P_cu:.1f} W at {I:.2f} A needs "
        f"R_s = {imp.Rs_from_copper_loss_ohm:.3f} ohm; Table 1's R_s = {m.Rs:.3f} ohm "
        f"gives {imp.P_cu_at_table2_current_W:.1f} W at that current "
        f"({100 * (imp.P_cu_at_table2_current_W / P_cu - 1):+.1f} %).  Read as a "
        f"line-to-line resistance (R_s/2 per phase), it would give "
        f"{imp.P_cu_if_Rs_line_to_line_W:.1f} W, within "
        f"{abs(100 * (imp.P_cu_if_Rs_line_to_line_W / P_cu - 1)):.0f} % of Table 2.",
        f"Rated torque needs i_q = {r.i_q_A:.2f} A (Eq. 11), a phase current of "
        f"{r.I_rms_A:.2f} A RMS, not {I:.2f} A "
        f"({100 * (r.I_rms_A / I - 1):+.1f} %); the dq model's copper loss is "
        f"{r.P_cu_W:.1f} W.",
        f"Conversely, {ref['torque_Nm']:.3f} N m at {I:.2f} A RMS needs "
        f"psi_f = {imp.psi_f_from_torque_Wb:.4f} Wb instead of {m.psi_f:.4f} Wb.",
        f"Table 2's efficiency {ref['efficiency_pct']:.2f} % does agree with its own "
        f"losses ({imp.efficiency_from_listed_losses_pct:.2f} % from copper + iron), "
        f"but with the dq model's copper loss the efficiency is "
        f"{r.efficiency_pct:.1f} %.",
        f"At the rated point the dq model needs {r.U_line_rms_V:.1f} V line-to-line RMS "
        f"({r.modulation_pct:.1f} % of the SVPWM limit), far below the 380 V "
        f"rating: a 380 V motor at {m.f_N:g} Hz would have psi_f near "
        f"{imp.psi_f_for_rated_voltage_Wb:.2f} Wb; with 380 V and {I:.2f} A the "
        f"power factor would be {imp.power_factor_at_380V:.2f}.",
    ]
