"""The dq plant against analytic results."""

import math

import numpy as np
import pytest

from spmsm.model import plant
from spmsm.control import tuning
from spmsm.control.loops import open_loop_run
from spmsm.model.parameters import PAPER, from_flat
from spmsm.sim.run import simulate


def _run(state, u_q, motor, h, n, locked=False):
    tr = open_loop_run(motor, 0.0, u_q, 0.0, t_end=n * h, h=h, state0=state, locked_rotor=locked)
    return tr[["id_A", "iq_A", "omega_m"]].to_numpy()[-1]


@pytest.mark.parametrize("motor", [PAPER.motor, from_flat({"Ld": 13.0e-3, "Lq": 14.1e-3}).motor])
def test_steady_state_is_an_equilibrium(motor):
    w = 150.0
    ss = plant.steady_state(motor, w, -2.0, 8.0)
    d = plant.derivatives(-2.0, 8.0, w, ss.u_d, ss.u_q, ss.T_L, motor.Rs, motor.Ld,
                          motor.Lq, motor.psi_f, motor.J, motor.B, motor.p)
    assert np.allclose(d, 0.0, atol=1e-9)
    # u_q = Rs i_q + w_e (Ld i_d + psi_f), u_d = Rs i_d - w_e Lq i_q
    assert ss.u_q == pytest.approx(motor.Rs * 8 + motor.p * w * (motor.Ld * -2 + motor.psi_f))
    assert ss.u_d == pytest.approx(motor.Rs * -2 - motor.p * w * motor.Lq * 8)


def test_reluctance_torque_of_a_salient_machine():
    m = from_flat({"Ld": 13.0e-3, "Lq": 14.1e-3}).motor
    T = plant.torque(-3.0, 8.0, m.psi_f, m.Ld, m.Lq, m.p)
    assert T == pytest.approx(1.5 * 2 * (0.32 * 8 + (13.0e-3 - 14.1e-3) * -3 * 8))
    assert T > plant.torque(0.0, 8.0, m.psi_f, m.Ld, m.Lq, m.p)


def test_locked_rotor_current_rises_with_L_over_R():
    m = PAPER.motor
    tau = m.Lq / m.Rs
    n = int(round(tau / 20e-6))
    x = _run((0, 0, 0), 10.0, m, 20e-6, n, locked=True)
    assert x[1] == pytest.approx(10.0 / m.Rs * (1 - math.exp(-n * 20e-6 / tau)), rel=1e-6)
    assert x[0] == pytest.approx(0.0, abs=1e-9)


def test_unloaded_speed_coasts_down_with_J_over_B():
    m = PAPER.motor
    x = _run((0, 0, 100.0), 0.0, from_flat({"psi_f": 1e-9}).motor, 1e-3, 1500)
    assert x[2] == pytest.approx(100.0 * math.exp(-1.5 * m.B / m.J), rel=1e-6)


def test_closed_loop_steady_states_match_the_voltage_equations():
    run = simulate(PAPER, tuning.matched(PAPER))
    tr, m = run.trace, PAPER.motor
    for a, b, T_L in ((0.35, 0.4, 9.55), (0.55, 0.6, 0.0)):
        s = tr[(tr.t_s >= a) & (tr.t_s < b)]
        w = s.omega_m.mean()
        assert s.n_rpm.mean() == pytest.approx(1500.0, rel=1e-4)
        iq = s.iq_A.mean()
        assert iq == pytest.approx((T_L + m.B * w) / 0.96, rel=1e-4)       # Eq. 8, 11
        assert s.id_A.abs().max() < 1e-3                                   # i_d = 0 control
        assert s.uq_V.mean() == pytest.approx(m.Rs * iq + m.p * w * m.psi_f, rel=1e-4)
        assert s.ud_V.mean() == pytest.approx(-m.p * w * m.Lq * iq, rel=1e-3, abs=1e-3)
        assert s.Te_Nm.mean() == pytest.approx(T_L + m.B * w, rel=1e-4)


def test_time_constants():
    assert plant.electrical_time_constant(PAPER.motor) == pytest.approx((8.2e-3 / 2.85,) * 2)
    assert plant.mechanical_time_constant(PAPER.motor) == pytest.approx(1.5)
