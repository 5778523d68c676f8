"""Tests of the studies behind the chapter "The operating envelope"
(:mod:`spmsm.studies.field_weakening`, :mod:`spmsm.studies.envelope_check`): the closed loop's largest load
against the envelope, the i_d = 0 limit curve, the model dependence of the
feedforward.  Tolerances sit just above what is achieved (stated per test)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spmsm.model.steady_state import steady_motor
from spmsm.base.frames import rad_s_to_rpm
from spmsm.model.parameters import PAPER
from spmsm.studies import envelope_check as ec
from spmsm.studies import field_weakening as fw


@pytest.fixture(scope="module")
def check():
    """The envelope check at 1.5 x base speed (above base) and 0.5 x base
    (below), both methods: 4 bisections, about 70 kernel runs."""
    return ec.envelope_check(PAPER, speeds_over_base=(0.5, 1.5))


def test_above_base_speed_the_closed_loop_holds_the_envelopes_load(check):
    """At 1.5 x base the largest held load is the envelope's at fw_margin
    u_max within 0.1 % (achieved: 0.03 % feedforward, 0.04 % voltage loop),
    and below it (the bisection keeps the held end)."""
    above = check[check["speed_over_base"] == 1.5]
    assert len(above) == 2
    assert (above["err_pct"].abs() < 0.1).all(), above[["method", "err_pct"]]
    assert (above["err_Nm"] <= 1e-9).all()


def test_below_base_speed_the_gap_is_the_recovery_window(check):
    """Below base speed the held load is within 1 % of the current limit
    (achieved 0.82 %), and the gap is what recovering the load drop within
    the 0.2 s load window takes: J dw / (T_max - T_L) within 10 % of the
    window (achieved 0.196 s against 0.2 s)."""
    below = check[check["speed_over_base"] == 0.5]
    window = PAPER.scenario.t_load_off - PAPER.scenario.t_load_on
    for _, r in below.iterrows():
        assert -1.0 < r["err_pct"] < 0
        t_needed = PAPER.motor.J * r["drop_held_rpm"] * math.pi / 30 / abs(r["err_Nm"])
        assert t_needed == pytest.approx(window, rel=0.10)
        assert r["margin_cost_pct"] == pytest.approx(0.0, abs=1e-9)   # no voltage limit there


def test_the_held_load_is_held_and_a_little_more_is_not():
    """The bisection's answer brackets the truth: at 1.5 x base the
    feedforward holds 99.9 % of the held load and not 100.1 %."""
    n = 1.5 * fw.base_speed_rpm(PAPER)
    T, runs = ec.held_load(PAPER, n, "feedforward")
    assert runs > 10
    assert ec.holds_load(PAPER, n, 0.999 * T, "feedforward")
    assert not ec.holds_load(PAPER, n, 1.001 * T, "feedforward")


def test_the_id0_limit_curve_is_the_envelope_below_base_and_ends_at_the_back_emf_limit():
    """The i_d = 0 limit is K_t I_max up to the base speed (for an SPMSM
    i_d = 0 is the maximum torque per ampere), reaches the voltage limit at
    the base speed, and ends where omega_e psi_f = u_max (4652 r/min)."""
    mot = steady_motor(PAPER)
    n_b = fw.base_speed_rpm(PAPER)
    Kt_Imax = 1.5 * mot.p * mot.psi_f_Wb * mot.I_max_A
    T = fw.id0_limit_torque(PAPER, [0.0, 0.5 * n_b, n_b, 1.01 * n_b])
    assert T[:3] == pytest.approx(Kt_Imax, rel=1e-9)
    assert T[3] < Kt_Imax
    n_end = rad_s_to_rpm(mot.u_max_V / mot.psi_f_Wb / mot.p)
    T_end = fw.id0_limit_torque(PAPER, [0.999 * n_end, n_end * 1.001])
    assert 0 < T_end[0] < 0.01 * Kt_Imax and np.isnan(T_end[1])


def test_the_feedforward_depends_on_the_model_and_the_voltage_loop_does_not():
    """At 1.5 x base with the plant's psi_f 5 % above the controller's, the
    feedforward runs on the voltage limit (|u| = u_max under load), while the
    voltage loop holds fw_margin u_max (to 1e-6) for every mismatch and
    settles (``limited``)."""
    md = fw.model_dependence(PAPER, 1.5).set_index(["perturb", "method"])
    k = PAPER.reading.fw_margin
    vl = md.xs("voltage_loop", level="method")
    assert vl["u_over_umax_load"].to_numpy() == pytest.approx(k, abs=1e-6)
    assert (vl["status"] == "limited").all()
    assert md.loc[("psi_f x1.05", "feedforward"), "u_over_umax_load"] > 0.999
    assert md.loc[("nominal", "feedforward"), "u_over_umax_load"] == pytest.approx(k, abs=1e-6)
