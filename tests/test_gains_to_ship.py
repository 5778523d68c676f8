"""The gains-to-ship study (spmsm.studies.gains_to_ship): its linear
verdicts against the simulation, and the ship design's margin.  (About 4 s.)"""

from __future__ import annotations

import numpy as np
import pytest

from spmsm.model.parameters import PAPER, READINGS
from spmsm.sim.run import simulate
from spmsm.studies import gains_to_ship as ship
from spmsm.studies import schemes


@pytest.fixture(scope="module")
def sweep():
    gains = {s: schemes.scheme(s, PAPER) for s in ("matched", "optimized")}
    return ship.delay_sweep(PAPER, gains)


@pytest.mark.parametrize("name", ["matched", "optimized"])
def test_the_simulation_agrees_with_the_linear_verdict_where_it_is_clear(sweep, name):
    """Where the linear speed loop is unstable the simulated test is too, and
    where it keeps 10 deg or more of phase margin the test is not
    ``unstable``.  In between the simulation, with the encoder's
    quantisation, may hold a limit cycle while the linear loop is still
    (barely) stable: that is why the simulated boundary can come first."""
    g = sweep.xs(name)
    assert (g.loc[~g["stable"], "status"] == "unstable").all()
    assert (g.loc[g["stable"] & (g["pm_speed_deg"] >= 10.0), "status"] != "unstable").all()
    b = ship.stability_boundary(sweep).loc[name]
    assert b["simulated_up_to_ms"] <= b["stable_up_to_ms"]


@pytest.mark.parametrize("reading", READINGS)
def test_the_ship_design_keeps_45_degrees_under_its_reading(reading):
    """The symmetric optimum's factor a is the smallest >= 2 with 45 deg of
    speed-loop phase margin (achieved within 1e-4 deg), and the gain margin
    and M_s are then within the ship limits."""
    p = PAPER.updated({"reading": reading})
    a, g = ship.ship_design(p)
    f = ship.loop_figures(p, g)
    assert a >= 2.0 and f["pm_speed_deg"] == pytest.approx(45.0, abs=1e-4)
    assert f["gm_speed_dB"] >= ship.SHIP_GM_DB and f["ms_speed"] <= ship.SHIP_MS


def test_the_fast_margins_are_those_of_the_loop_models():
    """loop_figures (one response per loop) gives the margins of
    spmsm.control.loops to 1e-9 deg and dB."""
    from spmsm.control import loops
    p = PAPER.updated({"reading": "firmware"})
    g = schemes.scheme("matched", PAPER)
    f = ship.loop_figures(p, g)
    for loop, margins in (("current", loops.current_margins), ("speed", loops.speed_margins)):
        m = margins(p, g)
        assert f[f"pm_{loop}_deg"] == pytest.approx(m.phase_margin_deg, abs=1e-9)
        assert f[f"gm_{loop}_dB"] == pytest.approx(m.gain_margin_dB, abs=1e-9)
        assert f[f"stable_{loop}"] == m.stable


def test_the_iq_ref_noise_is_the_encoders():
    """The i_q* noise at constant speed is 0 with the exact speed and grows
    with the encoder's count size (2 500 counts per revolution against 10 000)."""
    g = schemes.scheme("manual", PAPER)
    exact = ship.iq_ref_noise_rms(simulate(PAPER, g))
    enc = ship.iq_ref_noise_rms(simulate(PAPER.updated({"reading": "firmware"}), g))
    coarse = ship.iq_ref_noise_rms(simulate(PAPER.updated({"reading": "firmware",
                                                           "encoder_counts": 2500}), g))
    assert exact < 0.01 < enc < coarse


def test_the_two_sided_box_takes_L_from_the_fe_models_own_range():
    """L from the open FE's lowest inductance (relative to the paper's control
    value) up to 1; J and psi_f on both sides of the nominal plant."""
    from types import SimpleNamespace

    from spmsm.studies.perturbation_box import two_sided_box
    fe = SimpleNamespace(inductance={"rows": [{"Ld_H": 6.0e-3, "Lq_H": 6.3e-3},
                                              {"Ld_H": 5.9e-3, "Lq_H": 6.2e-3}]})
    box = two_sided_box(PAPER, fe)
    assert box.ranges["Ldq"] == pytest.approx((5.9e-3 / 8.2e-3, 1.0))
    assert box.ranges["J"] == (0.5, 2.0) and box.ranges["psi_f"] == (0.9, 1.1)
    for lo, hi in box.ranges.values():
        assert lo <= 1.0 <= hi


def test_box_corners_counts_every_corner_and_the_centre():
    from spmsm.studies.perturbation_box import PAPER_BOX
    out = ship.box_corners(PAPER, {"manual": schemes.scheme("manual", PAPER)}, PAPER_BOX)
    assert out.loc["manual", "valid_pct"] == 100.0 and out.loc["manual", "unstable"] == 0
    assert out.loc["manual", "worst_load_drop_rpm"] > 191.0       # above the nominal plant's
