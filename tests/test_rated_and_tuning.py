import math

import pytest

from spmsm.model import rated
from spmsm.paper import printed as reference
from spmsm.control import tuning
from spmsm.model.parameters import PAPER, Timing, from_flat


def test_rated_torque_eq1():
    assert rated.rated_torque(PAPER.motor) == pytest.approx(9.55, abs=1e-12)
    assert rated.rated_torque_exact(PAPER.motor) == pytest.approx(1500 / (50 * math.pi), rel=1e-12)


def test_synchronous_speed_and_pole_pairs_eq2():
    assert rated.synchronous_speed(50.0, 2) == pytest.approx(1500.0)
    assert rated.pole_pairs(50.0, 1500.0) == pytest.approx(2.0)
    assert rated.synchronous_speed(60.0, 3) == pytest.approx(1200.0)


def test_torque_constant_and_rated_current_eq11():
    assert rated.torque_constant(PAPER.motor) == pytest.approx(0.96, rel=1e-12)
    assert rated.rated_iq(PAPER.motor) == pytest.approx(9.55 / 0.96, rel=1e-12)
    assert round(rated.rated_iq(PAPER.motor), 2) == 9.95


def test_table4_from_the_formulas():
    for name in tuning.SCHEMES:
        g = tuning.scheme(name, PAPER)
        for col, value in reference.TABLE4.loc[name].items():
            assert getattr(g, col) == pytest.approx(value, rel=1e-12), (name, col)


def test_eq13_is_computed_from_the_motor():
    p = from_flat({"Lq": 10e-3, "Ld": 10e-3, "Rs": 2.0, "Tsi": 50e-6, "h": 10e-6})
    Kpi, Kii = tuning.current_loop_gains(p)
    assert Kpi == pytest.approx(0.5 * 10e-3 / 50e-6)
    assert Kii == pytest.approx(Kpi * 2.0 / 10e-3)


def test_speed_rule_places_crossover_and_corner():
    p = PAPER
    Kpw, Kiw = tuning.speed_loop_gains(p)
    Kt, J = rated.torque_constant(p.motor), p.motor.J
    w_c = Kt * Kpw / J
    assert w_c == pytest.approx(0.6 / p.timing.Tsw, rel=1e-12)
    assert Kiw / Kpw == pytest.approx(w_c / 3.0, rel=1e-12)
    # the plant K_t/(J s + B) times Kpw has unit gain at w_c (B is negligible)
    assert abs(Kt * Kpw / complex(B := p.motor.B, J * w_c)) == pytest.approx(1.0, rel=1e-5)
    # ideal loop damping sqrt(3)/2
    zeta = (Kt * Kpw / J) / (2 * math.sqrt(Kt * Kiw / J))
    assert zeta == pytest.approx(math.sqrt(3) / 2, rel=1e-12)


def test_speed_rule_scales_with_inertia_and_sampling():
    base = tuning.speed_loop_gains(PAPER)
    heavier = tuning.speed_loop_gains(from_flat({"J": 0.0024}))
    slower = tuning.speed_loop_gains(from_flat({"Tsw": 2e-3}))
    assert heavier[0] == pytest.approx(2 * base[0]) and heavier[1] == pytest.approx(2 * base[1])
    assert slower[0] == pytest.approx(base[0] / 2) and slower[1] == pytest.approx(base[1] / 4)


def test_optimized_is_matched_times_sweep_scales():
    m, o = tuning.matched(PAPER), tuning.optimized(PAPER)
    assert o.Kpi == pytest.approx(1.2 * m.Kpi) and o.Kii == pytest.approx(1.2 * m.Kii)
    assert o.Kpw == pytest.approx(1.4 * m.Kpw) and o.Kiw == pytest.approx(1.4 * m.Kiw)


def test_matched_follows_a_different_motor():
    other = from_flat({"Lq": 4.1e-3, "Ld": 4.1e-3, "J": 0.0024})
    g = tuning.matched(other)
    assert g.Kpi == pytest.approx(20.5) and g.Kpw == pytest.approx(1.5)
    assert tuning.MANUAL == tuning.scheme("manual", other)
    with pytest.raises(ValueError):
        tuning.scheme("best", PAPER)
