"""The inductance gap and the omitted geometry the
end-winding estimate against a hand calculation, L ~ N^2 and L ~ 1/B_r^2
where they are exact, the inverse calibration against its closed form, the
cogging period's symmetry, the load sampling's consistency, bad input and
the figures' style.

Every FE check runs on the roughest model the rules allow (``ROUGH``: 72
band steps, elements twice the default's, about 900 unknowns); the whole
module takes about 12 s.  Tolerances are just above what is
achieved (in the comments).
"""

from __future__ import annotations

import math

import matplotlib
import numpy as np
import pandas as pd
import pytest

from helpers import assert_all_book_style

from spmsm.fe.calibration import inductances_at, inverse_calibration, line_to_line
from spmsm.fe.cogging_sweep import cogging_period, cogging_sweep
from spmsm.fe.end_winding import end_winding_leakage
from spmsm.fe.load_sampling import load_sampling
from spmsm.fe.parameters import MU0, FEParams
from spmsm.fe.solver import build_problem
from spmsm.fe.study import cogging, no_load_sweep
from spmsm.model.parameters import PAPER, ParameterError

ROUGH = {"band_steps": 72, "mesh_scale": 2.0, "load_positions": 6}
"""Rotor steps of 1.25 deg, elements twice the default's: identities only."""
LINEAR = {**ROUGH, "mu_iron": 1000.0}
"""The same with linear iron, where L ~ N^2 and L ~ 1/B_r^2 are exact."""


# -- end winding: hand calculation ------------------------------------------------------
def test_end_winding_matches_hand_calculation():
    """Both estimates for the default winding and 100 turns, written out by
    hand (no FE; microseconds)."""
    fe, N, p = FEParams(), 100.0, 2
    r_mid = 0.082 / 2 + 0.011 / 2                       # bore radius + half the slot
    W = 5 * 2 * math.pi * r_mid / 24                    # coil pitch 5 of 24 slots
    l_f = math.pi / 2 * W                               # semicircular end
    q = 24 / (2 * p * 3)
    hand = 2 * MU0 * N ** 2 / (p * q) * 0.34 * q * (l_f - 0.64 * W)
    ew = end_winding_leakage(fe, p, N)
    assert math.isclose(ew.L_ew_H, hand, rel_tol=1e-12)               # achieved 0
    assert math.isclose(ew.L_ew_H, 0.68 * MU0 * N ** 2 * (math.pi / 2 - 0.64) * W / p,
                        rel_tol=1e-12)
    # Hanselman's round conductor: 2 ends x 4 groups of q coils, n = q N_c turns each
    n, A = q * 3 * N / 24, q * ew.geometry.bundle_area_m2 / q
    cyl = 2 * 4 * MU0 * n ** 2 * W / 8 * math.log(math.pi * W ** 2 / (4 * A))
    assert math.isclose(ew.L_ew_cylinder_H, cyl, rel_tol=1e-12)
    # the two approximations agree within a factor 1.5 (achieved 1.33)
    assert 1 < ew.L_ew_H / ew.L_ew_cylinder_H < 1.5
    # exactly ~ N^2
    assert math.isclose(end_winding_leakage(fe, p, 2 * N).L_ew_H, 4 * ew.L_ew_H, rel_tol=1e-12)
    assert line_to_line(6e-3, 0.3e-3) == pytest.approx(12.6e-3, rel=1e-12)


@pytest.mark.parametrize("fe, turns, words", [
    (FEParams(layers=1, coil_pitch=6), 100.0, "layers"),
    (FEParams(), -1.0, "turns_per_phase"),
    (FEParams(), math.nan, "turns_per_phase"),
])
def test_end_winding_bad_input_one_line(fe, turns, words):
    with pytest.raises(ParameterError, match=words) as err:
        end_winding_leakage(fe, 2, turns)
    assert len(str(err.value).splitlines()) == 1


# -- L ~ N^2, L ~ 1/B_r^2 (linear iron), the inverse calibration's closed form -------------
def test_inductance_scales_as_turns_squared_and_inverse_remanence_squared():
    """Linear iron, fixed turns 50 and 100: L_d, L_q, L_ew and R_s x 4
    exactly; calibrated turns at B_r and B_r / 2: turns x 2, L x 4
    (about 2 s)."""
    a = inductances_at(PAPER, FEParams(turns_per_phase=50.0, **LINEAR))
    b = inductances_at(PAPER, FEParams(turns_per_phase=100.0, **LINEAR))
    for k in ("Ld_H", "Lq_H", "L_ew_H", "Rs_estimate_ohm"):
        assert b[k] / a[k] == pytest.approx(4.0, rel=1e-12), k         # achieved exact
    c = inductances_at(PAPER, FEParams(**LINEAR))
    d = inductances_at(PAPER, FEParams(Br=0.48, **LINEAR))
    assert d["turns_per_phase"] / c["turns_per_phase"] == pytest.approx(2.0, rel=1e-12)
    assert d["Ld_H"] / c["Ld_H"] == pytest.approx(4.0, rel=1e-12)       # achieved exact


def test_inverse_calibration_finds_the_closed_form_remanence():
    """Linear iron, no end winding: L ~ 1/B_r^2, so doubling L_d needs
    B_r / sqrt 2 (about 3 s: Brent's method, 9 evaluations)."""
    fe = FEParams(**LINEAR)
    L0 = inductances_at(PAPER, fe)["Ld_H"]
    (row,) = inverse_calibration(PAPER, fe, {"twice": 2 * L0}, unknowns=("Br",),
                                 end_winding=False, coarse={}, rtol=1e-6)
    assert row["value"] == pytest.approx(0.96 / math.sqrt(2), rel=1e-7)  # achieved 3e-8
    assert row["L_total_H"] == pytest.approx(2 * L0, rel=1e-7)            # achieved 7e-8
    # the resistance follows the turns: x 2 turns, x 4 ohm
    assert row["Rs_estimate_ohm"] / inductances_at(PAPER, fe)["Rs_estimate_ohm"] == \
        pytest.approx(2.0, rel=1e-6)                                     # achieved 1.3e-7


@pytest.mark.parametrize("kwargs, words", [
    ({"targets_H": {"far": 1.0}}, "outside"),
    ({"targets_H": {"neg": -1e-3}}, "positive"),
    ({"targets_H": {"x": 13e-3}, "unknowns": ("gap",)}, "unknown"),
])
def test_inverse_calibration_bad_input_one_line(kwargs, words):
    with pytest.raises(ParameterError, match=words) as err:
        inverse_calibration(PAPER, FEParams(**ROUGH), coarse={}, **kwargs)
    assert len(str(err.value).splitlines()) == 1


# -- cogging over one period ---------------------------------------------------------------
def test_cogging_period_is_odd_zero_mean_and_matches_the_sweep():
    """One period (12 steps of 1.25 deg): T(0) = 0, T(-theta) = -T(theta),
    mean 0, the p-p of the chapter's own cogging study on the same model,
    and the half period mirrored gives the same torque (about 2 s)."""
    fe = FEParams(**ROUGH)
    c = cogging_period(fe, 2)
    h = cogging_period(fe, 2, half_period=True)
    assert h["solves"] == 7 and c["solves"] == 12
    assert np.max(np.abs(h["torque_Nm"] - c["torque_Nm"])) < 3e-8 * c["pp_Nm"]   # 1.2e-8
    T, pp = c["torque_Nm"], c["pp_Nm"]
    assert len(T) == 12
    assert abs(T[0]) < 1e-12 * pp                                      # achieved 3e-14
    assert np.max(np.abs(T[1:] + T[1:][::-1])) < 3e-8 * pp             # achieved 1.2e-8
    assert abs(c["mean_Nm"]) < 1e-9 * pp                               # achieved 4e-10
    pb = build_problem(fe, 2)
    ref = cogging(pb, no_load_sweep(pb), 9.55)["pp_Nm"]
    assert pp == pytest.approx(ref, rel=1e-12)                         # achieved 3e-13


def test_cogging_sweep_refuses_a_bad_geometry_before_solving():
    with pytest.raises(ParameterError, match="pole_arc") as err:
        cogging_sweep(PAPER, FEParams(**ROUGH), [0.7, 1.2], [2.5e-3])
    assert len(str(err.value).splitlines()) == 1


# -- load sampling -----------------------------------------------------------------------------
def test_load_sampling_subsets_agree_and_counts_are_checked():
    """6 and 24 positions over the 24-step sweep: the 6 taken from the 24's
    solves carry the torque of the 6 solved on their own (about 3 s)."""
    r = load_sampling(PAPER, FEParams(**ROUGH), (6, 24))["by_positions"]
    alone = load_sampling(PAPER, FEParams(**ROUGH), (6,))["by_positions"][6]
    assert r[6]["solves"] == 0 and r[24]["solves"] == 24 and alone["solves"] == 6
    assert np.allclose(r[6]["angle_mech_deg"], alone["angle_mech_deg"])
    # the same positions from other warm starts: Newton stops below newton_tol = 1e-8
    # of relative residual, so they agree to its last digits (2.1e-9 of the mean)
    assert np.max(np.abs(r[6]["torque_Nm"] - alone["torque_Nm"])) < 3e-9 * alone["mean_Nm"]
    # achieved 6e-10 (Newton tolerance 1e-8, other warm starts)
    assert r[24]["ripple_pct"] >= r[6]["ripple_pct"]
    with pytest.raises(ParameterError, match="load_positions"):
        load_sampling(PAPER, FEParams(**ROUGH), (25,))


# -- figures -----------------------------------------------------------------------------------
def test_gap_figures_have_the_book_style():
    """The three new figures on small made-up inputs (no FE; about 1 s)."""
    from spmsm.report import figures
    from spmsm.report import figures_fe

    rows = [{"parameter": "base", "value": math.nan, "Ld_mH": 6.5, "Ld_ew_mH": 6.8}]
    for name, vals in (("magnet_thickness", (2e-3, 3.5e-3, 5e-3)), ("Br", (0.8, 0.96, 1.1))):
        rows += [{"parameter": name, "value": v, "Ld_mH": 5 + k, "Ld_ew_mH": 5.3 + k}
                 for k, v in enumerate(vals)]
    cog = pd.DataFrame([{"pole_arc": a, "slot_opening_m": b, "pp_Nm": a * b * 1e3}
                        for a in (0.6, 0.7, 0.8) for b in (1.5e-3, 2.5e-3, 3.5e-3)])
    ang = np.linspace(0, 30, 120, endpoint=False)
    samp = {"by_positions": {n: {"angle_mech_deg": ang[::120 // n],
                                 "torque_Nm": 9.5 + np.sin(ang[::120 // n]),
                                 "ripple_pct": 20.0} for n in (30, 120)}}
    with matplotlib.rc_context(figures.BOOK_STYLE):
        figs = [figures_fe.sensitivity_trend_figure(
                    pd.DataFrame(rows), {"magnet_thickness": (1e3, "mm"), "Br": (1.0, "T")},
                    {"magnet_thickness": 3.5e-3, "Br": 0.96}),
                figures_fe.cogging_sweep_figure(cog, 0.7, 2.5e-3),
                figures_fe.load_sampling_figure(samp)]
        assert_all_book_style(figs)
