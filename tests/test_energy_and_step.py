"""Whole-run physics: energy balance, and independence of the plant step."""

import numpy as np
import pytest

from spmsm.studies import tables as studies
from spmsm.control import tuning
from spmsm.model.parameters import PAPER, from_flat
from spmsm.sim.run import TABLE5_METRICS, simulate


@pytest.mark.parametrize("params", [PAPER, from_flat({"Ld": 13.0e-3, "Lq": 14.1e-3})],
                         ids=["spmsm", "salient"])
@pytest.mark.parametrize("scheme", ["manual", "optimized"])
def test_energy_balance_closes(params, scheme):
    run = simulate(params, tuning.scheme(scheme, params))
    tr, m = run.trace, params.motor
    h = np.diff(tr.t_s.to_numpy())
    i_d, i_q, w = tr.id_A.to_numpy(), tr.iq_A.to_numpy(), tr.omega_m.to_numpy()
    u_d, u_q, T_L = tr.ud_V.to_numpy()[:-1], tr.uq_V.to_numpy()[:-1], tr.T_L_Nm.to_numpy()[:-1]

    def mean2(x):        # trapezoid over each step
        return 0.5 * (x[:-1] + x[1:])
    e_in = np.sum(1.5 * (u_d * mean2(i_d) + u_q * mean2(i_q)) * h)
    e_cu = np.sum(1.5 * m.Rs * mean2(i_d ** 2 + i_q ** 2) * h)
    e_mech = np.sum(T_L * mean2(w) * h)
    e_fric = np.sum(m.B * mean2(w ** 2) * h)

    def stored(k):
        return 0.5 * m.J * w[k] ** 2 + 0.75 * (m.Ld * i_d[k] ** 2 + m.Lq * i_q[k] ** 2)
    residual = e_in - (e_cu + e_mech + e_fric + stored(-1) - stored(0))
    assert e_in > 100.0             # a real run moved real energy (J)
    assert abs(residual) / e_in < 1e-3


def test_halving_the_step_changes_table5_by_less_than_half_a_percent():
    a = studies.table5(PAPER)
    b = studies.table5(PAPER.updated({"h": 10e-6}))
    for col in TABLE5_METRICS:
        rel = ((b[col] - a[col]) / a[col]).abs()
        assert (rel < 5e-3).all(), (col, rel.to_dict())
