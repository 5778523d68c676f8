"""Rated-point audit (spmsm.rated_audit)."""

from __future__ import annotations

import math

import pytest

from spmsm.studies import rated_audit as ra
from spmsm.model.parameters import PAPER
from spmsm.paper.printed import RATED_POINT


def test_torque_constant_and_rated_current():
    r = ra.rated_point(PAPER)
    assert r.K_t_Nm_per_A == pytest.approx(0.96)
    assert r.i_q_A == pytest.approx(9.95, abs=0.005)
    assert r.I_rms_A == pytest.approx(9.9479 / math.sqrt(2), abs=1e-3)   # 7.03 A
    assert r.n_s_rpm == 1500.0 and r.p_from_Eq2 == 2.0


def test_copper_loss_inconsistency():
    imp = ra.implied(PAPER)
    assert imp.P_cu_at_table2_current_W == pytest.approx(388.4, abs=0.05)
    assert imp.Rs_from_copper_loss_ohm == pytest.approx(1.567, abs=1e-3)
    assert imp.I_rms_from_copper_loss_A == pytest.approx(5.00, abs=0.01)
    assert ra.rated_point(PAPER).P_cu_W == pytest.approx(423.06, abs=0.01)


def test_table2_efficiency_is_consistent_with_its_own_losses():
    imp = ra.implied(PAPER)
    assert imp.efficiency_from_listed_losses_pct == pytest.approx(RATED_POINT["efficiency_pct"],
                                                                  abs=0.01)
    assert imp.losses_from_efficiency_W == pytest.approx(imp.losses_listed_W, abs=0.2)


def test_power_balance_of_dq_rated_point():
    r = ra.rated_point(PAPER)
    assert r.P_in_W == pytest.approx(r.P_out_W + r.P_cu_W + r.P_friction_W, rel=1e-12)


def test_terminal_voltage_far_below_rating():
    r = ra.rated_point(PAPER)
    assert r.u_d_V == pytest.approx(-25.63, abs=0.01)
    assert r.u_q_V == pytest.approx(128.88, abs=0.01)
    assert r.U_line_rms_V == pytest.approx(160.94, abs=0.01)
    assert r.modulation_pct == pytest.approx(42.15, abs=0.01)


def test_audit_table_deviation_and_parameter_dependence():
    t = ra.audit_table(PAPER)
    row = t.loc["phase current, RMS"]
    assert row["deviation_pct"] == pytest.approx(100 * (7.0342 / 6.74 - 1), abs=0.01)
    assert t["reproduced"].notna().all()
    doubled = ra.audit_table(PAPER.updated({"Rs": 5.7}))
    assert doubled.loc["copper loss, dq model", "reproduced"] == pytest.approx(
        2 * t.loc["copper loss, dq model", "reproduced"])


def test_maxwell_inductances_and_controller_implications():
    mx = ra.maxwell_inductance_table(PAPER)
    assert mx.loc["d", "deviation_pct"] == pytest.approx(58.54, abs=0.01)
    assert mx.loc["q", "deviation_pct"] == pytest.approx(71.95, abs=0.01)
    ci = ra.controller_implications(PAPER)
    # Eq. 13: Kii = Kpi R_s / L_s = 0.5 R_s / Tsi, independent of L
    assert list(ci["Kii_V_per_As"]) == pytest.approx(list(0.5 * ci["Rs_ohm"] / 1e-4))
    assert ci.loc["L_d, L_q at Maxwell check values", "Kpi_V_per_A"] == pytest.approx(70.5)
    # the Table 1 gains on the 14.1 mH motor cross over near Kpi/L = 41/0.0141
    wc = ci.loc["L_d, L_q at Maxwell check values", "crossover_with_Table1_gains_rad_s"]
    assert wc == pytest.approx(41 / 14.1e-3, rel=0.03)
