import math

import pytest

from spmsm.model import rated
from spmsm.paper import printed as reference
from spmsm.control import tuning
from spmsm.studies import schemes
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
    for name in schemes.SCHEMES:
        g = schemes.scheme(name, PAPER)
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


def test_optimized_is_the_papers_grid_point_for_the_papers_motor():
    m, o = tuning.matched(PAPER), schemes.optimized(PAPER)
    assert o.Kpi == pytest.approx(1.2 * m.Kpi) and o.Kii == pytest.approx(1.2 * m.Kii)
    assert o.Kpw == pytest.approx(1.4 * m.Kpw) and o.Kiw == pytest.approx(1.4 * m.Kiw)


def test_optimized_is_the_least_F_of_the_motors_own_sweep():
    from spmsm.paper import inputs
    from spmsm.studies import tables
    other = from_flat({"Lq": 4.1e-3, "Ld": 4.1e-3, "J": 0.0024, "psi_f": 0.25})
    sw = tables.sweep(other, inputs.SWEEP_SPEED_SCALES, inputs.SWEEP_CURRENT_SCALES)
    valid = sw[sw["status"].isin(["ok", "limited"])]
    a, b, F = schemes.optimized_point(other)
    assert F == pytest.approx(valid["F"].min(), rel=1e-12)
    assert (valid["F"] >= F).all()
    o, m = schemes.optimized(other), tuning.matched(other)
    assert o.Kpw == pytest.approx(a * m.Kpw) and o.Kpi == pytest.approx(b * m.Kpi)


def test_matched_follows_a_different_motor():
    other = from_flat({"Lq": 4.1e-3, "Ld": 4.1e-3, "J": 0.0024})
    g = tuning.matched(other)
    assert g.Kpi == pytest.approx(20.5) and g.Kpw == pytest.approx(1.5)
    with pytest.raises(ValueError):
        schemes.scheme("best", PAPER)


def test_manual_is_the_papers_ratio_to_matched_unless_set():
    paper_manual = tuning.manual(PAPER)
    for name, value in reference.TABLE4.loc["manual"].items():
        assert getattr(paper_manual, name) == pytest.approx(value, rel=1e-12)
    other = from_flat({"Lq": 4.1e-3, "Ld": 4.1e-3, "J": 0.0024})
    g, m = tuning.manual(other), tuning.matched(other)
    assert g.Kpi == pytest.approx(20.0 / 41.0 * m.Kpi, rel=1e-12)      # 10 V/A, not 20
    assert g.Kii == pytest.approx(6000.0 / 14250.0 * m.Kii, rel=1e-12)
    assert g.Kpw == pytest.approx(0.35 / 0.75 * m.Kpw, rel=1e-12)
    assert g.Kiw == pytest.approx(60.0 / 150.0 * m.Kiw, rel=1e-12)
    given = tuning.manual(other.updated({"manual_Kpi": 12.5, "manual_Kiw": 40}))
    assert (given.Kpi, given.Kiw) == (12.5, 40.0)
    assert given.Kii == pytest.approx(g.Kii) and given.Kpw == pytest.approx(g.Kpw)
    assert "manual_Kpi" in schemes.origins(other.updated({"manual_Kpi": 12.5}))["manual"]


def test_a_motor_whose_sweep_never_settles_has_no_optimum():
    """A load step beyond iq_max: no sweep point is valid, so the optimized
    scheme is the matched one and its origin says why."""
    p = PAPER.updated({"T_load": 30.0})                  # needs 31 A, iq_max is 19.9 A
    point = schemes.optimized_point(p)
    assert (point.speed_scale, point.current_scale) == (1.0, 1.0) and math.isnan(point.F)
    assert schemes.optimized(p) == tuning.matched(p)
    assert "no optimum" in schemes.origins(p)["optimized"]
