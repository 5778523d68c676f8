"""Open-loop checks of the dq model (Eq. 5-8, 11): steady states, the torque
constant, time constants, the back-EMF, the plant alone under constant
voltages (with the kernel's own RK4 step) and the analytic locked-rotor step."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from spmsm.base.frames import rad_s_to_rpm, rpm_to_rad_s, u_max
from spmsm.model.parameters import Motor
from spmsm.model.plant import dq_motor, rk4_run, steady_state
from spmsm.model.torque import torque
from spmsm.model.rated import torque_constant


def steady_state_table(motor: Motor, points: dict[str, tuple[float, float, float]]) -> pd.DataFrame:
    """Steady states of Eq. 5-8 (``spmsm.model.plant.steady_state``).

    ``points`` maps a label to ``(n_rpm, i_d A, i_q A)``.  Columns: the point,
    u_d, u_q, |u_dq| (V), its share of the SVPWM limit Vdc/sqrt(3) (%), the
    torque T_e (Eq. 7) and the load T_L = T_e - B omega_m that holds the
    speed (N m).
    """
    rows = []
    u_limit = u_max(motor.Vdc)
    for label, (n, i_d, i_q) in points.items():
        ss = steady_state(motor, rpm_to_rad_s(n), i_d, i_q)
        u = math.hypot(ss.u_d, ss.u_q)
        rows.append({"operating point": label, "n_rpm": n, "i_d_A": i_d, "i_q_A": i_q,
                     "u_d_V": ss.u_d, "u_q_V": ss.u_q, "u_abs_V": u,
                     "u_of_limit_pct": 100.0 * u / u_limit, "T_e_Nm": ss.T_e, "T_L_Nm": ss.T_L})
    return pd.DataFrame(rows).set_index("operating point")


def torque_constant_table(motor: Motor, i_q: float = 1.0, i_d: float = -5.0) -> pd.DataFrame:
    """Eq. 11 against Eq. 7: K_t, and the torque per ampere of i_q that the
    full Eq. 7 gives with i_d = 0 and with ``i_d`` (A) (only a salient
    machine, Ld != Lq, sees a difference)."""
    Kt = torque_constant(motor)
    T0 = steady_state(motor, 0.0, 0.0, i_q).T_e / i_q
    T1 = steady_state(motor, 0.0, i_d, i_q).T_e / i_q
    return pd.DataFrame(
        [("K_t = 1.5 p psi_f (Eq. 11)", Kt), ("T_e/i_q from Eq. 7, i_d = 0", T0),
         (f"T_e/i_q from Eq. 7, i_d = {i_d:g} A", T1)],
        columns=["quantity", "N m/A"]).set_index("quantity")



def time_constants(motor: Motor) -> pd.DataFrame:
    """Electrical, electromechanical and mechanical time constants, s.

    * L_d/R_s, L_q/R_s: the poles of Eq. 12;
    * J R_s / (K_t k_e), k_e = p psi_f (V s/rad, q-axis back-EMF per
      mechanical rad/s, Eq. 6): the speed time constant of a voltage-fed
      motor (neglecting L and B);
    * J/B: the mechanical pole of K_t/(J s + B) (Eq. 8).
    """
    Kt = torque_constant(motor)
    k_e = motor.p * motor.psi_f
    rows = [("electrical, d axis", "L_d/R_s", motor.Ld / motor.Rs),
            ("electrical, q axis", "L_q/R_s", motor.Lq / motor.Rs),
            ("electromechanical", "J R_s/(K_t p psi_f)", motor.J * motor.Rs / (Kt * k_e)),
            ("mechanical", "J/B", motor.J / motor.B)]
    df = pd.DataFrame(rows, columns=["time constant", "formula", "tau_s"])
    df["corner_rad_s"] = 1.0 / df["tau_s"]
    return df.set_index("time constant")


def back_emf(motor: Motor, n_rpm: np.ndarray) -> pd.DataFrame:
    """No-load back-EMF against speed (Eq. 6 with i = 0, Eq. 3).

    Amplitude-invariant Park transform: the phase EMF peak is
    omega_e psi_f; its RMS is that over sqrt(2); line-to-line RMS is
    sqrt(3) times the phase RMS.
    """
    n = np.asarray(n_rpm, dtype=float)
    w_e = motor.p * rpm_to_rad_s(n)
    e_pk = w_e * motor.psi_f                                   # Eq. 6, Eq. 3
    return pd.DataFrame({"n_rpm": n, "omega_e_rad_s": w_e, "E_phase_peak_V": e_pk,
                         "E_phase_rms_V": e_pk / math.sqrt(2.0),
                         "E_line_rms_V": e_pk * math.sqrt(1.5)})


def emf_limit_speed_rpm(motor: Motor) -> float:
    """Speed at which the no-load EMF peak reaches the linear SVPWM limit
    Vdc/sqrt(3), r/min."""
    return rad_s_to_rpm(u_max(motor.Vdc) / (motor.p * motor.psi_f))


def locked_rotor_step_analytic(motor: Motor, u_q: float, t: np.ndarray) -> np.ndarray:
    """i_q(t) of a locked rotor (omega = 0) after a step u_q from rest, A:
    (u_q/R_s)(1 - exp(-t R_s/L_q)) (Eq. 6 with omega_e = 0)."""
    return u_q / motor.Rs * (1.0 - np.exp(-np.asarray(t) * motor.Rs / motor.Lq))


def open_loop_run(motor: Motor, u_d: float, u_q: float, T_L: float = 0.0,
                  t_end: float = 0.05, h: float = 2e-6,
                  state0: tuple[float, float, float] = (0.0, 0.0, 0.0),
                  locked_rotor: bool = False) -> pd.DataFrame:
    """Plant alone under constant dq voltages: Eq. 5-8 advanced by the same
    fixed-step RK4 as the closed loop (:func:`spmsm.model.plant.rk4_step`).

    ``u_d, u_q`` in V, ``T_L`` in N m, ``t_end`` and step ``h`` in s,
    ``state0`` = (i_d A, i_q A, omega_m rad/s).  With ``locked_rotor`` the
    speed is held at its initial value: the steps are taken with an infinite
    inertia, so that d omega/dt = (T_e - T_L - B omega)/J is exactly 0 in
    every RK4 stage.  Columns t_s, id_A, iq_A, omega_m, n_rpm, Te_Nm; one row
    per step, round(t_end/h) + 1 rows.
    """
    m = motor
    n = int(round(t_end / h))
    J = math.inf if locked_rotor else m.J
    x = rk4_run(dq_motor(m, J), float(state0[0]), float(state0[1]), float(state0[2]),
                float(u_d), float(u_q), float(T_L), float(h), n)
    df = pd.DataFrame({"t_s": np.arange(n + 1) * h, "id_A": x[:, 0], "iq_A": x[:, 1],
                       "omega_m": x[:, 2]})
    df["n_rpm"] = rad_s_to_rpm(df["omega_m"].to_numpy())
    df["Te_Nm"] = torque(x[:, 0], x[:, 1], m.psi_f, m.Ld, m.Lq, m.p)          # Eq. 7
    return df
