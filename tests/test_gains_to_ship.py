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
