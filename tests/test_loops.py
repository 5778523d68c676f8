"""Loop analysis (spmsm.loops) against independent calculations."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from scipy.optimize import brentq

from spmsm.control import loops
from spmsm.control import margins
from spmsm.studies import loop_tables
from spmsm.studies import dq_checks
from spmsm.control.pi import pi_step
from spmsm.base.options import Integrator
from spmsm.model.parameters import PAPER
from spmsm.model.rated import torque_constant
from spmsm.control.tuning import manual, matched
from spmsm.studies.schemes import scheme

M = PAPER.motor
TSI, TSW = PAPER.timing.Tsi, PAPER.timing.Tsw
G = matched(PAPER)


def _current_loop_numpy(theta, Kp, Ki, delay=0):
    """L(e^{j theta}) of the forward-Euler PI on the ZOH plant, by hand."""
    z = np.exp(1j * theta)
    a = math.exp(-M.Rs * TSI / M.Lq)
    plant = (1.0 - a) / (M.Rs * (z - a))
    pi = Kp + Ki * TSI / (z - 1.0)
    return pi * plant * z ** (-delay)


def test_matched_current_crossover_matches_hand_calculation():
    wc_hand = brentq(lambda th: abs(_current_loop_numpy(th, G.Kpi, G.Kii)) - 1.0,
                     0.1, 1.0) / TSI
    m = loops.current_margins(PAPER, G)
    assert m.crossover_rad_s == pytest.approx(wc_hand, rel=1e-6)
    # the Eq. 13 design aims at 0.5/Tsi = 5000 rad/s; sampling moves it by < 3 %
    assert m.design_crossover_rad_s == pytest.approx(5000.0)
    assert abs(m.crossover_rad_s - 5000.0) / 5000.0 < 0.03
    # with perfect cancellation L = 0.5/(z-1): |.| = 1 at theta = 2 asin(1/4)
    assert m.crossover_rad_s == pytest.approx(2 * math.asin(0.25) / TSI, rel=0.03)


def test_matched_current_margins_without_and_with_delay():
    m0 = loops.current_margins(PAPER, G)
    # L ~ 0.5/(z-1): PM = 90 - theta_c/2 (deg) = 75.5, GM = 20 log10(4) at Nyquist
    assert 70.0 < m0.phase_margin_deg < 80.0
    assert m0.gain_margin_dB == pytest.approx(20 * math.log10(4), abs=0.5)
    assert m0.phase_crossover_rad_s == pytest.approx(math.pi / TSI)
    m1 = loops.current_margins(PAPER.updated({"current_delay": 1}), G)
    # L ~ 0.5/(z (z-1)): phase -180 at theta = pi/3 where |L| = 1/2
    assert 44.0 < m1.phase_margin_deg < 50.0
    assert m1.gain_margin_dB == pytest.approx(20 * math.log10(2), abs=0.3)
    assert m1.phase_crossover_rad_s == pytest.approx(math.pi / 3 / TSI, rel=0.01)
    assert m1.phase_margin_deg < m0.phase_margin_deg - 20.0


def test_current_bandwidth_is_minus_3_dB_point():
    m = loops.current_margins(PAPER, G)
    th = m.bandwidth_rad_s * TSI
    L = _current_loop_numpy(th, G.Kpi, G.Kii)
    assert abs(L / (1 + L)) == pytest.approx(10 ** (-3 / 20), rel=1e-6)
    # closed loop ~ 0.5/(z - 0.5): -3 dB where cos(theta) = 3/4
    assert m.bandwidth_rad_s == pytest.approx(math.acos(0.75) / TSI, rel=0.05)


@pytest.mark.parametrize("form", ["forward", "backward", "trapezoidal"])
def test_pi_transfer_function_matches_controller_code(form):
    rng = np.random.default_rng(1)
    e = rng.normal(size=50)
    Kp, Ki, T = 3.0, 200.0, 1e-3
    u_code, integ, e_prev = [], 0.0, 0.0
    for ek in e:
        u, integ = pi_step(ek, e_prev, integ, Kp, Ki * T, Integrator[form])
        u_code.append(u)
        e_prev = ek
    resp = ct.forced_response(loops.pi_controller(Kp, Ki, T, form),
                              T=np.arange(len(e)) * T, U=e)
    assert np.allclose(np.ravel(resp.outputs), u_code, atol=1e-12)


def _hybrid_speed_step(params, gains, n_speed_samples=8, sub=200, iq_ref=None, delay=0):
    """i_q* = 1 A held from t = 0 (or ``iq_ref[m]`` set at speed sample m and
    used from ``delay`` current samples later): current PI (controller
    code) at Tsi on a finely integrated continuous q axis and mechanics;
    omega at each Tsw."""
    m = params.motor
    Kt = torque_constant(m)
    h = params.timing.Tsi / sub
    i = w = integ = e_prev = 0.0
    out = []
    n_i = params.current_samples_per_speed_sample
    for k in range(n_speed_samples * n_i):
        if k % n_i == 0:
            out.append(w)
        if iq_ref is None:
            ref = 1.0
        else:
            m_used = (k - delay) // n_i               # the speed sample whose i_q* is in use
            ref = iq_ref[m_used] if m_used >= 0 else 0.0
        e = ref - i
        v, integ = pi_step(e, e_prev, integ, gains.Kpi, gains.Kii * params.timing.Tsi, 0)
        e_prev = e
        for _ in range(sub):                       # RK4 of the linear plant
            f = lambda x, y: ((v - m.Rs * x) / m.Lq, (Kt * x - m.B * y) / m.J)
            a1 = f(i, w)
            a2 = f(i + h / 2 * a1[0], w + h / 2 * a1[1])
            a3 = f(i + h / 2 * a2[0], w + h / 2 * a2[1])
            a4 = f(i + h * a3[0], w + h * a3[1])
            i += h / 6 * (a1[0] + 2 * a2[0] + 2 * a3[0] + a4[0])
            w += h / 6 * (a1[1] + 2 * a2[1] + 2 * a3[1] + a4[1])
    return np.array(out)


def test_lifted_speed_plant_matches_time_domain_simulation():
    P = loops.speed_plant(PAPER, G)
    n = 8
    lifted = np.ravel(ct.forced_response(P, T=np.arange(n) * TSW, U=np.ones(n)).outputs)
    sim = _hybrid_speed_step(PAPER, G, n)
    assert np.allclose(lifted, sim, rtol=1e-6, atol=1e-9)
    # the speed after the first Tsw is about K_t/J * (Tsw - lag of the current loop)
    assert 0.6 < sim[1] / (torque_constant(M) / M.J * TSW) < 1.0
    # DC gain of i_q* -> omega is K_t/B (the current loop has unit DC gain)
    assert complex(P(1.0)).real == pytest.approx(torque_constant(M) / M.B, rel=1e-6)


@pytest.mark.parametrize("delay", [0, 1, 4, 10])
def test_lifted_speed_plant_with_a_delay_in_current_samples_matches_time_domain(delay):
    """A speed-loop delay of d current samples (speed_delay_s = d Tsi, from
    0 to one Tsw) is represented exactly by the lifted model: its response to
    an irregular i_q* sequence matches the hybrid simulation in which each
    i_q* takes effect d current samples after its speed sample (achieved
    7e-15 of the largest speed, bound 1e-12)."""
    p = PAPER.updated({"speed_delay_s": delay * PAPER.timing.Tsi})
    u = np.array([1.0, 0.3, -0.5, 0.8, 0.0, 1.2, 0.4, -0.2])
    lifted = np.ravel(ct.forced_response(loops.speed_plant(p, G), T=np.arange(len(u)) * TSW,
                                         U=u).outputs)
    sim = _hybrid_speed_step(p, G, len(u), iq_ref=u, delay=delay)
    assert np.max(np.abs(lifted - sim)) < 1e-12 * np.abs(sim).max()


def test_the_speed_margin_falls_with_the_delay_in_current_samples():
    """The phase margin falls monotonically as the delay grows from 0 to one
    Tsw, by omega_c times the delay to first order."""
    pms = [loops.speed_margins(PAPER.updated({"speed_delay_s": d * PAPER.timing.Tsi}),
                               G).phase_margin_deg for d in range(0, 11)]
    assert all(a > b for a, b in zip(pms, pms[1:]))
    w_c = loops.speed_margins(PAPER, G).crossover_rad_s
    assert pms[0] - pms[1] == pytest.approx(math.degrees(w_c * PAPER.timing.Tsi), rel=0.2)


def test_speed_loop_matched_design_and_margins():
    m = loops.speed_margins(PAPER, G)
    assert m.design_crossover_rad_s == pytest.approx(600.0)
    assert 600.0 < m.crossover_rad_s < 750.0          # integral part and sampling add gain
    assert 45.0 < m.phase_margin_deg < 56.0
    assert m.stable
    assert m.bandwidth_rad_s < m.nyquist_rad_s


def test_speed_delay_erodes_phase_margin():
    m0 = loops.speed_margins(PAPER, G)
    m1 = loops.speed_margins(PAPER.updated({"speed_delay_s": TSW}), G)
    # one Tsw of delay costs omega_c Tsw rad, about 39 deg at 675 rad/s
    lost = m0.phase_margin_deg - m1.phase_margin_deg
    assert lost == pytest.approx(math.degrees(m0.crossover_rad_s * TSW), abs=3.0)
    assert m1.phase_margin_deg < 20.0


def test_margins_agree_with_python_control_where_it_is_reliable():
    L = loops.speed_open_loop(PAPER, manual(PAPER))     # a phase crossover below Nyquist
    gm, pm, wpc, wgc = ct.margin(L)
    w_gc, pm2, w_pc, gm_dB = margins.stability_margins(L)
    assert w_gc == pytest.approx(wgc, rel=1e-4)
    assert pm2 == pytest.approx(pm, abs=0.01)
    assert w_pc == pytest.approx(wpc, rel=1e-4)
    assert gm_dB == pytest.approx(20 * math.log10(gm), abs=0.01)


def test_unstable_gains_are_reported_unstable():
    huge = scheme("matched", PAPER).scaled(current_scale=5.0)   # Kpi = 205 V/A
    m = loops.current_margins(PAPER, huge)
    assert not m.stable
    assert m.gain_margin_dB < 0.0


def test_margins_table_shape():
    t = loop_tables.margins_table(PAPER)
    assert list(t.index.get_level_values(0).unique()) == ["manual", "matched", "optimized"]
    assert set(t.index.get_level_values(1)) == {"current", "speed"}
    cur = t.xs("current", level="loop")["crossover_rad_s"]
    assert cur["manual"] < cur["matched"] < cur["optimized"]


def test_locked_rotor_step_matches_analytic():
    df = dq_checks.open_loop_run(M, 0.0, 10.0, t_end=0.02, locked_rotor=True)
    exact = dq_checks.locked_rotor_step_analytic(M, 10.0, df["t_s"].to_numpy())
    assert np.max(np.abs(df["iq_A"].to_numpy() - exact)) < 1e-8
    assert df["iq_A"].iloc[-1] == pytest.approx(10.0 / M.Rs * (1 - math.exp(-0.02 * M.Rs / M.Lq)))


def test_open_loop_steady_state_is_held():
    from spmsm.model.plant import steady_state
    w = 100.0
    ss = steady_state(M, w, 0.0, 5.0)
    df = dq_checks.open_loop_run(M, ss.u_d, ss.u_q, ss.T_L, t_end=0.01, h=1e-5,
                             state0=(0.0, 5.0, w))
    assert np.max(np.abs(df["iq_A"] - 5.0)) < 1e-9
    assert np.max(np.abs(df["omega_m"] - w)) < 1e-9


def test_time_constants_and_back_emf():
    tc = dq_checks.time_constants(M)
    assert tc.loc["electrical, q axis", "tau_s"] == pytest.approx(8.2e-3 / 2.85)
    assert tc.loc["mechanical", "tau_s"] == pytest.approx(1.5)
    emf = dq_checks.back_emf(M, np.array([1500.0]))
    assert emf["E_phase_peak_V"].iloc[0] == pytest.approx(2 * 50 * math.pi * 0.32 * 2 / 2)
    assert emf["E_line_rms_V"].iloc[0] == pytest.approx(123.12, abs=0.01)
    assert dq_checks.emf_limit_speed_rpm(M) == pytest.approx(4652.0, abs=1.0)


# -- loop analysis (sensitivity, dynamic stiffness, current step) ----------------
def test_load_to_speed_without_speed_control_is_the_sampled_mechanics():
    """With the speed PI's gains at zero, load torque -> speed is Eq. 8
    alone, -1/(J s + B) sampled with a hold at Tsw: to 1e-11."""
    import control as ct
    import numpy as np
    from spmsm.control import loop_analysis
    from spmsm.control.margins import response
    from spmsm.control.tuning import Gains, matched
    from spmsm.model.parameters import PAPER
    g = matched(PAPER)
    free = Gains(g.Kpi, g.Kii, 0.0, 0.0)
    w = np.geomspace(1.0, 3000.0, 60)
    m = PAPER.motor
    ref = response(ct.c2d(ct.tf([-1.0], [m.J, m.B]), PAPER.timing.Tsw, "zoh"), w)
    h = loop_analysis.load_to_speed(PAPER, free, w)
    assert np.max(np.abs(h - ref) / np.abs(ref)) < 1e-11


def test_integral_action_makes_the_stiffness_grow_at_low_frequency():
    """With the speed PI's integrator the stiffness |T_L/omega| grows as
    1/omega towards DC: slope -1 over the lowest part of the grid (achieved
    within 8e-6, bound 3e-5)."""
    import numpy as np
    from spmsm.control import loop_analysis
    from spmsm.control.tuning import matched
    from spmsm.model.parameters import PAPER
    d = loop_analysis.dynamic_stiffness(PAPER, matched(PAPER))
    low = d.iloc[:100]
    slope = np.polyfit(np.log(low.omega_rad_s), np.log(low.stiffness_Nm_s_rad), 1)[0]
    assert abs(slope + 1.0) < 3e-5


@pytest.mark.parametrize("loop", ["current", "speed"])
def test_sensitivity_peak_bounds_the_margins(loop):
    """A sensitivity peak M_s guarantees PM >= 2 asin(1/(2 M_s)) and
    GM >= M_s/(M_s - 1): checked for every scheme, M_s from the sensitivity
    curve, the margins from loops (the two computations share nothing but
    the loop model)."""
    from spmsm.control import loop_analysis, loops
    from spmsm.model.parameters import PAPER
    from spmsm.studies import schemes
    for name, g in schemes.schemes(PAPER).items():
        ms = loop_analysis.sensitivity(PAPER, g, loop).attrs["Ms"]
        m = loops.current_margins(PAPER, g) if loop == "current" else loops.speed_margins(PAPER, g)
        assert m.phase_margin_deg >= math.degrees(2 * math.asin(1 / (2 * ms))) - 1e-6
        assert m.gain_margin_dB >= 20 * math.log10(ms / (ms - 1)) - 1e-6


def test_the_stacked_state_space_response_is_python_controls_to_the_last_bit():
    """margins.response evaluates a state space in one stacked solve; each
    point must be the value python-control's point-by-point loop gives, bit
    for bit (the book's margins and bandwidths are printed from it), for the
    speed loop (open and closed) under the three readings; and a first-order
    lag gives its analytic response."""
    from spmsm.model.parameters import PAPER
    from spmsm.studies import schemes
    checked = 0
    for reading in ("paper", "firmware", "practice"):
        params = PAPER.updated({"reading": reading})
        gains = schemes.scheme("matched", params)
        open_loop = loops.speed_open_loop(params, gains)
        for sys in (open_loop, ct.feedback(open_loop, 1)):
            assert isinstance(sys, ct.StateSpace) and sys.nstates > 1
            w = np.geomspace(1e-2, math.pi / sys.dt, 500)
            library = np.asarray(sys(np.exp(1j * w * sys.dt)), dtype=complex)
            assert np.array_equal(margins.response(sys, w).view(float), library.view(float))
            checked += 1
    assert checked == 6
    a, T = 0.9, 1e-3                                   # x+ = a x + u, y = x: 1 / (z - a)
    lag = ct.ss([[a, 0.0], [0.0, 0.5]], [[1.0], [0.0]], [[1.0, 0.0]], [[0.0]], T)
    w = np.geomspace(1.0, math.pi / T, 50)
    z = np.exp(1j * w * T)
    np.testing.assert_allclose(margins.response(lag, w), 1.0 / (z - a), rtol=1e-14)
