"""The dq plant against analytic results.

The integrator tests call :func:`spmsm.model.plant.rk4_step` (through
:func:`~spmsm.model.plant.rk4_run` and ``open_loop_run``), the one RK4 the
closed-loop kernel uses too; the last of them checks that the kernel's trace
is advanced by exactly that step.
"""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from spmsm.model import plant
from spmsm.model.torque import torque
from spmsm.control import tuning
from spmsm.studies.dq_checks import open_loop_run
from spmsm.model.parameters import PAPER, from_flat
from spmsm.sim.run import simulate


def _run(state, u_q, motor, h, n, locked=False):
    tr = open_loop_run(motor, 0.0, u_q, 0.0, t_end=n * h, h=h, state0=state, locked_rotor=locked)
    return tr[["id_A", "iq_A", "omega_m"]].to_numpy()[-1]


@pytest.mark.parametrize("motor", [PAPER.motor, from_flat({"Ld": 13.0e-3, "Lq": 14.1e-3}).motor])
def test_steady_state_is_an_equilibrium(motor):
    w = 150.0
    ss = plant.steady_state(motor, w, -2.0, 8.0)
    d = plant.derivatives(plant.dq_motor(motor), -2.0, 8.0, w, ss.u_d, ss.u_q, ss.T_L)
    assert np.allclose(d, 0.0, atol=1e-9)
    # u_q = Rs i_q + w_e (Ld i_d + psi_f), u_d = Rs i_d - w_e Lq i_q
    assert ss.u_q == pytest.approx(motor.Rs * 8 + motor.p * w * (motor.Ld * -2 + motor.psi_f))
    assert ss.u_d == pytest.approx(motor.Rs * -2 - motor.p * w * motor.Lq * 8)


def test_reluctance_torque_of_a_salient_machine():
    m = from_flat({"Ld": 13.0e-3, "Lq": 14.1e-3}).motor
    T = torque(-3.0, 8.0, m.psi_f, m.Ld, m.Lq, m.p)
    assert T == pytest.approx(1.5 * 2 * (0.32 * 8 + (13.0e-3 - 14.1e-3) * -3 * 8))
    assert T > torque(0.0, 8.0, m.psi_f, m.Ld, m.Lq, m.p)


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


def test_rk4_step_leaves_a_steady_state_where_it_is():
    m = from_flat({"Ld": 13.0e-3, "Lq": 14.1e-3}).motor
    w, i_d, i_q = 150.0, -2.0, 8.0
    ss = plant.steady_state(m, w, i_d, i_q)
    x = plant.rk4_step(plant.dq_motor(m), (i_d, i_q, w, 0.3), ss.u_d, ss.u_q, ss.T_L, 20e-6)
    assert x[:3] == pytest.approx((i_d, i_q, w), rel=1e-13, abs=1e-13)
    assert x[3] == pytest.approx(0.3 + w * 20e-6, rel=1e-13)      # theta advances by omega h


def test_rk4_locked_at_a_speed_matches_the_matrix_exponential():
    """Rotor held at 150 rad/s (J = inf): Eq. 5-6 are linear with the cross
    terms w_e L i, x' = A x + b, solved exactly by expm; 5 ms in 250 steps."""
    m = from_flat({"Ld": 13.0e-3, "Lq": 14.1e-3}).motor
    w, u_d, u_q, h, n = 150.0, -40.0, 120.0, 20e-6, 250
    w_e = m.p * w
    A = np.array([[-m.Rs / m.Ld, w_e * m.Lq / m.Ld], [-w_e * m.Ld / m.Lq, -m.Rs / m.Lq]])
    b = np.array([u_d / m.Ld, (u_q - w_e * m.psi_f) / m.Lq])
    x0 = np.array([1.0, -2.0])
    E = expm(A * n * h)
    exact = E @ x0 + np.linalg.solve(A, (E - np.eye(2)) @ b)
    x = plant.rk4_run(plant.dq_motor(m, J=math.inf), x0[0], x0[1], w, u_d, u_q, 0.0, h, n)
    assert x[-1, 2] == w                                                # locked exactly
    assert x[-1, :2] == pytest.approx(exact, rel=1e-9)
    assert np.abs(x[-1, :2] - x0).max() > 1.0                           # it did move


def test_rk4_global_error_falls_as_h_to_the_fourth():
    """A free rotor started from rest under 100 V on the q axis (the coupled,
    nonlinear Eq. 5-8), 4 ms: halving the step divides the error by 2^4."""
    m = PAPER.motor
    t_end = 4e-3
    ref = plant.rk4_run(plant.dq_motor(m), 0.0, 0.0, 0.0, 0.0, 100.0, 0.0, t_end / 6400,
                        6400)[-1]
    err = []
    for n in (50, 100, 200):
        x = plant.rk4_run(plant.dq_motor(m), 0.0, 0.0, 0.0, 0.0, 100.0, 0.0, t_end / n, n)[-1]
        err.append(np.abs((x - ref) / ref).max())
    assert err[0] > 1e-9                                   # large enough to measure
    for coarse, fine in zip(err, err[1:]):
        assert 13.0 < coarse / fine < 19.0                 # 16 for a fourth-order method


def test_the_kernel_advances_its_plant_by_rk4_step():
    run = simulate(PAPER, tuning.matched(PAPER))
    tr, m = run.trace, PAPER.motor
    h = PAPER.timing.h
    for k in (0, 5000, 10007, 10013, 20000, 29998):           # start-up, load, EMF and limit
        r = tr.iloc[k]
        x = plant.rk4_step(plant.dq_motor(m), (r.id_A, r.iq_A, r.omega_m, 0.0), r.ud_V, r.uq_V,
                           r.T_L_Nm, h)
        nxt = tr.iloc[k + 1]
        assert x[:3] == pytest.approx((nxt.id_A, nxt.iq_A, nxt.omega_m), rel=1e-14, abs=1e-14)
