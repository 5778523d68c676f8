"""Whole-run physics: energy balance, and independence of the plant step."""

import numpy as np
import pytest

from spmsm.studies import tables
from spmsm.studies import schemes
from spmsm.model import plant
from spmsm.model.parameters import PAPER, from_flat
from spmsm.sim.run import TABLE5_METRICS, simulate


@pytest.mark.parametrize("params", [PAPER, from_flat({"Ld": 13.0e-3, "Lq": 14.1e-3})],
                         ids=["spmsm", "salient"])
@pytest.mark.parametrize("scheme", ["manual", "optimized"])
def test_energy_balance_closes_to_1e_5(params, scheme):
    """Electrical energy in = copper loss + load work + friction + change of
    stored energy (magnetic 3/4 (L_d i_d^2 + L_q i_q^2), kinetic J w^2/2),
    over the whole run.

    With the trapezoid over each plant step the residual is 1.0e-7 to 8.0e-7
    of the energy in (0.6 s, 20 us steps): that is the trapezoid's own O(h^2)
    quadrature error, so the bound is 1e-5.  With the end-corrected trapezoid
    (h/2 (f0 + f1) + h^2/12 (f0' - f1'), the derivatives from Eq. 5-8 under
    each step's held voltage and load) the residual falls to 1e-12: then it
    measures RK4 and the power balance of Eq. 5-8 themselves, bound 1e-10.
    """
    run = simulate(params, schemes.scheme(scheme, params))
    tr, m = run.trace, params.motor
    h = np.diff(tr.t_s.to_numpy())
    i_d, i_q, w = tr.id_A.to_numpy(), tr.iq_A.to_numpy(), tr.omega_m.to_numpy()
    u_d, u_q, T_L = tr.ud_V.to_numpy()[:-1], tr.uq_V.to_numpy()[:-1], tr.T_L_Nm.to_numpy()[:-1]
    motor = plant.dq_motor(m)
    d0 = plant.derivatives(motor, i_d[:-1], i_q[:-1], w[:-1], u_d, u_q, T_L)   # step start
    d1 = plant.derivatives(motor, i_d[1:], i_q[1:], w[1:], u_d, u_q, T_L)      # step end

    def stored(k):
        return 0.5 * m.J * w[k] ** 2 + 0.75 * (m.Ld * i_d[k] ** 2 + m.Lq * i_q[k] ** 2)

    def balance(corrected):
        def step_integral(x, dx0, dx1):         # integral of x over each step
            out = 0.5 * h * (x[:-1] + x[1:])
            return out + h * h / 12.0 * (dx0 - dx1) if corrected else out
        I_d = step_integral(i_d, d0[0], d1[0])
        I_q = step_integral(i_q, d0[1], d1[1])
        W = step_integral(w, d0[2], d1[2])
        I_d2 = step_integral(i_d ** 2, 2 * i_d[:-1] * d0[0], 2 * i_d[1:] * d1[0])
        I_q2 = step_integral(i_q ** 2, 2 * i_q[:-1] * d0[1], 2 * i_q[1:] * d1[1])
        W2 = step_integral(w ** 2, 2 * w[:-1] * d0[2], 2 * w[1:] * d1[2])
        e_in = np.sum(1.5 * (u_d * I_d + u_q * I_q))
        e_out = (np.sum(1.5 * m.Rs * (I_d2 + I_q2)) + np.sum(T_L * W) + m.B * np.sum(W2)
                 + stored(-1) - stored(0))
        return e_in, abs(e_in - e_out) / e_in

    e_in, trapezoid = balance(corrected=False)
    assert e_in > 100.0             # a real run moved real energy (J)
    assert trapezoid < 1e-5
    assert balance(corrected=True)[1] < 1e-10


def test_halving_the_step_moves_table5_by_less_than_1e_3_except_the_iq_error():
    """h = 20 us against 10 us: every Table 5 indicator but the i_q error
    moves by at most 5e-5 relative (the load drop of the optimized scheme,
    whose voltage limit acts at the load step; the others by 3e-6 or less).
    The i_q error moves by up to 9e-4: it integrates the error against a
    reference that steps every Tsw, a quadrature that converges as h^2 only,
    so it is left out."""
    a = tables.table5(PAPER)
    b = tables.table5(PAPER.updated({"h": 10e-6}))
    for col in TABLE5_METRICS:
        if col == "iq_error_A":
            continue
        rel = ((b[col] - a[col]) / a[col]).abs()
        assert (rel < 1e-3).all(), (col, rel.to_dict())
