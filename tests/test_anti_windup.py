"""Anti-windup at the current limit (spmsm.studies.anti_windup): the runs
that drive the speed PI into its iq_max clip.  (About 1 s.)"""

from __future__ import annotations

import pytest

from spmsm.model.parameters import PAPER
from spmsm.studies import schemes
from spmsm.studies.anti_windup import saturating_runs


@pytest.fixture(scope="module")
def runs():
    return saturating_runs(PAPER, schemes.scheme("matched", PAPER))


def test_every_test_drives_the_pi_into_the_current_limit(runs):
    assert (runs["i_limit_time_s"] > 0.005).all()


def test_back_calculation_has_less_overshoot_than_no_anti_windup(runs):
    """After the saturating speed step: achieved 0 % with back-calculation,
    2.9 % with clamping, 68 % without anti-windup."""
    step = runs.xs("speed step")
    assert step.loc["backcalc", "overshoot_pct"] < step.loc["none", "overshoot_pct"]
    assert step.loc["clamp", "overshoot_pct"] < step.loc["none", "overshoot_pct"]
    assert step.loc["none", "overshoot_pct"] > 10 * step.loc["clamp", "overshoot_pct"]


def test_the_integrator_stays_bounded_with_anti_windup_and_winds_up_without(runs):
    """Back-calculation keeps Kp e + I at the limited output, so |I| <=
    iq_max + Kpw max|e| (achieved 98 A against 138 A at the step, 24 A
    against 64 A under the 2x load); clamping stops integrating into the
    limit (|I| at most 10 A, below iq_max); without anti-windup the
    integrator grows as long as the limit acts (940 A under the 2x load,
    3.7 times the bound) and, when the load goes, throws the speed 3022
    r/min above the reference (clamping: 47 r/min)."""
    for test in ("speed step", "2x load"):
        r = runs.xs(test)
        assert r.loc["backcalc", "integrator_peak_A"] <= r.loc["backcalc", "integrator_bound_A"] * (1 + 1e-9)
        assert r.loc["clamp", "integrator_peak_A"] < PAPER.motor.iq_max
    load = runs.xs("2x load")
    assert load.loc["none", "integrator_peak_A"] > 3 * load.loc["none", "integrator_bound_A"]
    # the wound-up integrator throws the speed far above the reference when the load goes
    assert load.loc["none", "unload_overshoot_rpm"] > 10 * load.loc["clamp", "unload_overshoot_rpm"]
    assert (load["status"] == "not_reached").all()
