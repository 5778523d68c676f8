"""The paper's numbers are the target: what reproduces, within what."""

import pytest

from spmsm.paper import inputs
from spmsm.paper import printed as reference
from spmsm.studies import tables
from spmsm.control import tuning
from spmsm.studies import schemes
from spmsm.model.parameters import PAPER

from helpers import paper_sweep, table5, table6

TOL = 0.02
"""Tables 5 and 6: the worst entry achieved is 1.64 % (Table 5, the optimized
load drop); a regression past 2 % fails."""
FAR = 0.03
"""What a reading must miss by to count as not reproducing the paper."""


@pytest.mark.parametrize("scheme", schemes.SCHEMES)
@pytest.mark.parametrize("col", ["overshoot_pct", "load_drop_rpm", "recovery_time_s"])
def test_table5_within_2_percent(scheme, col):
    ours, theirs = table5().loc[scheme, col], reference.TABLE5.loc[scheme, col]
    assert ours == pytest.approx(theirs, rel=TOL)


SINGLE = [c for c in tables.PERTURBATION_CASES if c != "combined"]


@pytest.mark.parametrize("case", SINGLE)
@pytest.mark.parametrize("col", tables.TABLE6_COLUMNS)
def test_table6_single_parameter_cases_within_2_percent(case, col):
    assert table6().loc[case, col] == pytest.approx(reference.TABLE6.loc[case, col], rel=TOL)


def test_table6_trends_of_the_paper():
    t = table6()
    assert (t.matched_drop_rpm < t.manual_drop_rpm).all()
    assert (t.matched_recovery_s < t.manual_recovery_s).all()
    # +50 % inertia: smaller drop, longer recovery (Section 5.2)
    assert t.loc["J+50%", "matched_drop_rpm"] < t.loc["nominal", "matched_drop_rpm"]
    assert t.loc["J+50%", "matched_recovery_s"] > t.loc["nominal", "matched_recovery_s"]


def test_the_sweep_picks_the_papers_point():
    best = tables.sweep_best(paper_sweep())
    assert len(paper_sweep()) == 45 and paper_sweep().stable.all()
    assert best.speed_scale == pytest.approx(reference.SWEEP_BEST["speed_scale"])
    assert best.current_scale == pytest.approx(reference.SWEEP_BEST["current_scale"])
    assert best.Kpi == pytest.approx(49.2) and best.Kiw == pytest.approx(210.0)


def test_start_time_evidence_the_book_reports():
    """Our sustained-band start time is 0.020 s later than the paper's for all
    three schemes; subtracting 0.020 s matches to 0.05 %.  No other reading
    comes within 3 % for all three schemes (the 10-90 % rise time does for
    matched and optimized, not for manual)."""
    r = tables.start_time_readings(PAPER)
    dev = (r.drop(columns="paper").div(r["paper"], axis=0) - 1).abs()
    assert (dev["sustained_band_minus_20ms"] < 5e-4).all()
    for col in ("sustained_band", "first_band", "rise_10_90"):
        assert dev[col].max() > FAR, col


def test_iq_error_evidence_the_book_reports():
    """No reading of Eq. 15 we tried gives the paper's i_q errors."""
    r = tables.iq_error_readings(PAPER)
    for scheme in schemes.SCHEMES:
        for col in ("whole_run", "load_window", "steady_before_load"):
            assert abs(r.loc[scheme, col] / r.loc[scheme, "paper"] - 1) > FAR
