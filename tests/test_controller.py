"""The discrete PI, its integrator forms and anti-windup, alone and in the loop."""

import numpy as np
import pytest

from spmsm.control import tuning
from spmsm.studies import schemes
from spmsm.control.pi import anti_windup, limit_voltage, pi_step
from spmsm.model.parameters import PAPER
from spmsm.sim.run import simulate

Kp, Ki, T = 2.0, 100.0, 1e-3


def _step_response(form, n=4):
    out, integ, e_prev = [], 0.0, 0.0
    for _ in range(n):
        u, integ = pi_step(1.0, e_prev, integ, Kp, Ki * T, form)
        e_prev = 1.0
        out.append(u)
    return out


def test_forward_euler_integrates_after_the_output():
    assert _step_response(0) == pytest.approx([2.0, 2.1, 2.2, 2.3])


def test_backward_euler_integrates_before_the_output():
    assert _step_response(1) == pytest.approx([2.1, 2.2, 2.3, 2.4])


def test_trapezoidal_averages_two_errors():
    assert _step_response(2) == pytest.approx([2.05, 2.15, 2.25, 2.35])


def test_clamping_stops_integration_only_when_pushing_into_the_limit():
    # output limited from above; a positive error would wind up: keep I
    assert anti_windup(1.0, 5.0, 5.1, 12.0, 10.0, True, 0) == 5.0
    # a negative error pulls out of the limit: integrate
    assert anti_windup(-1.0, 5.0, 4.9, 12.0, 10.0, True, 0) == 4.9
    # not limited: integrate
    assert anti_windup(1.0, 5.0, 5.1, 8.0, 8.0, False, 0) == 5.1


def test_back_calculation_makes_the_output_the_realised_one():
    e, integ_next = 1.0, 9.0
    u_unl = Kp * e + integ_next
    new = anti_windup(e, 8.0, integ_next, u_unl, 10.0, True, 1)
    assert Kp * e + new == pytest.approx(10.0)
    assert anti_windup(e, 8.0, integ_next, u_unl, 10.0, True, 2) == integ_next


def test_voltage_limiter_shrinks_the_vector_or_keeps_u_d_first():
    # inside the limit: untouched, not limited
    assert limit_voltage(30.0, 40.0, 60.0, 0) == (30.0, 40.0, False)
    # vector: |u| = 100 -> 60 along the same direction
    ud, uq, lim = limit_voltage(60.0, 80.0, 60.0, 0)
    assert lim and (ud, uq) == pytest.approx((36.0, 48.0))
    # d priority: u_d kept (it fits), u_q gets what is left
    ud, uq, lim = limit_voltage(36.0, -80.0, 60.0, 1)
    assert lim and (ud, uq) == pytest.approx((36.0, -48.0))
    # d priority with u_d alone too large: u_d clipped, nothing left for u_q
    assert limit_voltage(-90.0, 10.0, 60.0, 1) == (-60.0, 0.0, True)


def _limited_run(aw):
    # 10.5 A is just above the 10.1 A the load and friction need: the speed
    # loop sits in its current limit for tens of milliseconds after the step
    p = PAPER.updated({"iq_max": 10.5, "anti_windup": aw})
    return simulate(p, tuning.matched(p))


def test_current_limit_holds_and_anti_windup_prevents_the_windup_overshoot():
    runs = {aw: _limited_run(aw) for aw in ("clamp", "backcalc", "none")}
    peaks = {}
    for aw, run in runs.items():
        tr = run.trace
        assert tr.iq_ref_A.abs().max() == pytest.approx(10.5)     # the limit acts ...
        assert tr.iq_ref_A.abs().max() <= 10.5                   # ... and holds
        load = tr[(tr.t_s >= 0.2) & (tr.t_s < 0.4)]
        peaks[aw] = load.n_rpm.max() - 1500.0
    # without anti-windup the charged integrator drives the speed 78 r/min past
    # its reference once the current leaves the limit; with it, not at all
    assert peaks["none"] > 50.0
    assert peaks["clamp"] < 1.0 and peaks["backcalc"] < 1.0
    assert runs["none"].metrics["recovery_time_s"] > 1.5 * runs["clamp"].metrics["recovery_time_s"]


def test_voltage_limit_holds():
    p = PAPER
    run = simulate(p, schemes.optimized(p))
    u = np.hypot(run.trace.ud_V, run.trace.uq_V)
    assert u.max() == pytest.approx(p.motor.Vdc / np.sqrt(3), rel=1e-9)   # reached, not exceeded
    p2 = PAPER.updated({"voltage_limit": "d_priority"})
    u2 = np.hypot(*[simulate(p2, schemes.optimized(p2)).trace[c] for c in ("ud_V", "uq_V")])
    assert u2.max() <= p.motor.Vdc / np.sqrt(3) * (1 + 1e-12)


def test_delays_and_sampling_shape_the_current_reference():
    run = simulate(PAPER, tuning.matched(PAPER))
    ref = run.trace.iq_ref_A.to_numpy()
    changes = np.flatnonzero(np.diff(ref) != 0) + 1
    assert np.all(changes % 50 == 0)          # the speed loop updates only every Tsw = 50 h
    p = PAPER.updated({"speed_delay": 1})        # the former name: one speed sample
    delayed = simulate(p, tuning.matched(p)).trace.iq_ref_A.to_numpy()
    assert delayed[50:100] == pytest.approx(np.full(50, ref[0]))   # one Tsw later
    assert delayed[100] == pytest.approx(ref[50])


@pytest.mark.parametrize("d", [0, 1, 3, 10])
def test_a_speed_delay_of_d_current_samples_holds_each_iq_ref_that_long(d):
    """With speed_delay_s = d Tsi the i_q* computed at a speed sample is used
    from the current sample d later (5 plant steps each), and until then the
    one before; d = 10 is one Tsw, as the former ``speed_delay = 1``."""
    p = PAPER.updated({"speed_delay_s": d * PAPER.timing.Tsi})
    ref = simulate(p, tuning.matched(p)).trace.iq_ref_A.to_numpy()
    changes = np.flatnonzero(np.diff(ref) != 0) + 1
    assert len(changes) > 100 and np.all((changes - 5 * d) % 50 == 0)
    if d == 10:
        legacy = PAPER.updated({"speed_delay": 1})
        assert np.array_equal(ref, simulate(legacy, tuning.matched(legacy)).trace.iq_ref_A)
