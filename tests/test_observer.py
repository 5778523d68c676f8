"""The load-torque observer (speed_observer = load, spmsm.control.observer):
its design, its estimate against the true load, its linear model against
the simulation, and what it does to the load drop.  (About 3 s.)"""

from __future__ import annotations

import math

import numpy as np
import pytest

from spmsm.control import loops
from spmsm.control.observer import observer_design
from spmsm.model.parameters import PAPER, ParameterError, from_flat
from spmsm.sim.run import simulate
from spmsm.studies import schemes

OBSERVED = {"speed_observer": "load", "observer_bandwidth": 1000.0}


def test_the_error_poles_are_where_the_design_puts_them():
    """Both eigenvalues of A - A M C are exp(-bandwidth Tsw) (a double pole:
    achieved 1e-8, the square root of the rounding of a double root)."""
    for bw in (300.0, 1000.0, 2500.0):
        p = PAPER.updated({**OBSERVED, "observer_bandwidth": bw})
        d = observer_design(p)
        C = np.array([[1.0, 0.0]])
        M = np.array([[d.m1], [d.m2]])
        eig = np.linalg.eigvals(d.A - d.A @ M @ C)
        assert np.allclose(eig, d.pole, atol=1e-7)
        assert d.pole == pytest.approx(math.exp(-bw * p.timing.Tsw), rel=1e-15)


def test_the_model_is_the_exact_hold_discretisation_of_the_mechanics():
    """omega[k+1] = a omega + b (K_t i_q - T_L) is the exact solution of
    J domega/dt = K_t i_q - T_L - B omega over Tsw with i_q, T_L held."""
    d = observer_design(PAPER)
    m, T = PAPER.motor, PAPER.timing.Tsw
    w0, iq, tl = 50.0, 3.0, 1.5
    tau = m.J / m.B
    w_inf = (d.Kt * iq - tl) / m.B
    exact = w_inf + (w0 - w_inf) * math.exp(-T / tau)
    assert d.a * w0 + d.b * (d.Kt * iq - tl) == pytest.approx(exact, rel=1e-13)


def test_the_estimate_settles_on_the_true_load():
    """Under a constant load the estimate in use equals the load torque at
    the end of the load window (achieved 2e-11 N m over its last 1 ms: the
    model is the nominal plant's, friction included), and it is near 0 just
    before the load (achieved 4.5e-6 N m over the last 1 ms: the start-up,
    whose i_q moves within a speed period, is still decaying)."""
    p = PAPER.updated(OBSERVED)
    tr = simulate(p, schemes.scheme("manual", p)).trace
    s = p.scenario
    before = tr[(tr.t_s > s.t_load_on - 0.001) & (tr.t_s < s.t_load_on)]
    loaded = tr[(tr.t_s > s.t_load_off - 0.001) & (tr.t_s < s.t_load_off)]
    assert np.abs(before.TL_hat_Nm).max() < 1e-5
    assert np.abs(loaded.TL_hat_Nm - s.T_load).max() < 1e-10


@pytest.mark.parametrize("bandwidth", [300.0, 1000.0, 2000.0, 3000.0])
@pytest.mark.parametrize("name", ["manual", "matched"])
def test_the_linear_verdict_with_the_observer_is_the_simulations(name, bandwidth):
    """The closed speed loop with the observer is stable in the linear model
    exactly when the simulation is not ``unstable`` (the linear model has
    the observer's algorithm, not an idealisation of it)."""
    p = PAPER.updated({**OBSERVED, "observer_bandwidth": bandwidth})
    g = schemes.scheme(name, PAPER)
    linear = loops.speed_margins(p, g).stable
    assert linear == (simulate(p, g).status != "unstable")


@pytest.mark.parametrize("offset", [0.0, 0.25, 0.5, 0.75])
def test_the_observer_cuts_the_load_drop_with_the_margins_kept(offset):
    """Manual gains, 1000 rad/s: PM >= 45 deg and GM >= 6 dB with the
    observer, and a smaller load drop than without it for a load step at any
    instant within a speed period (achieved: 191 -> 122 r/min at the
    paper's instant)."""
    s = PAPER.scenario
    t_on = s.t_load_on + offset * PAPER.timing.Tsw
    base = PAPER.updated({"t_load_on": t_on})
    observed = base.updated(OBSERVED)
    g = schemes.scheme("manual", PAPER)
    m = loops.speed_margins(observed, g)
    assert m.stable and m.phase_margin_deg >= 45.0 and m.gain_margin_dB >= 6.0
    without = simulate(base, g).metrics["load_drop_rpm"]
    with_observer = simulate(observed, g).metrics["load_drop_rpm"]
    assert with_observer < 0.7 * without


def test_without_the_observer_nothing_changes():
    """``speed_observer = none`` is the paper's loop: the same run, bit for
    bit, whatever the (unused) bandwidth."""
    g = schemes.scheme("matched", PAPER)
    a = simulate(PAPER, g).trace
    b = simulate(PAPER.updated({"observer_bandwidth": 123.0}), g).trace
    assert np.array_equal(a.to_numpy(), b.to_numpy(), equal_nan=True)
    assert (a.TL_hat_Nm == 0.0).all()


@pytest.mark.parametrize("values, message", [
    ({"speed_observer": "kalman"}, "'speed_observer' must be one of none, load"),
    ({"observer_bandwidth": 0.0}, "'observer_bandwidth' must be positive"),
])
def test_bad_observer_settings(values, message):
    with pytest.raises(ParameterError, match=message):
        from_flat(values)
