"""The machinery of the flux-map grid check (spmsm.studies.fe_map_convergence,
map_grids and ripple_grid_check): the doubled grid's rule, sub-sampling, the
interpolation error's order, and the comparison of closed-loop results
between grids -- on the dq model's own map, on a synthetic smooth map and
on the reduced FE maps (``fe_maps_reduced``), never on the 13 x 17 x 60
FE grid itself (about 15 min).  About 15 s."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from conftest import REDUCED_MAP
from spmsm.fe.parameters import FEParams
from spmsm.model.flux_map import band_limited, flux_map_from_constants, flux_map_from_table
from spmsm.model.parameters import PAPER, ParameterError
from spmsm.sim.run import TABLE5_METRICS
from spmsm.studies import fe_in_loop as fl
from spmsm.studies import fe_map_convergence as fmc
from spmsm.studies import map_grids as grids
from spmsm.studies import ripple_grid_check as rgc

from test_fe_plant import synthetic_map

QUICK = {"speeds_rpm": (300.0,), "inverters": ("average",)}
"""One ripple run per plant instead of twelve: the machinery, not the numbers."""


def test_the_doubled_grid_inserts_the_midpoints_on_whole_rotor_steps():
    """Default 7 x 9 x 24 -> 13 x 17 x 60: every current of the default grid
    is one of the doubled grid's (the midpoints inserted), and 60 positions
    are the first count >= 48 on whole rotor steps of the 120 in 60 deg
    electrical (48 would be 2.5 steps apart); the doubled grid passes the FE
    input rules.  The reduced test grid (40 steps) doubles to 7 x 9 x 20.
    A grid with more positions than half the steps cannot be doubled."""
    fe = FEParams()
    d = grids.doubled_grid(fe)
    assert (d.map_n_id, d.map_n_iq, d.map_n_theta) == (13, 17, 60)
    d.check_maps(PAPER.motor.p)
    for lo, hi, n, m in ((fe.map_id_min, fe.map_id_max, fe.map_n_id, d.map_n_id),
                         (-fe.map_iq_max, fe.map_iq_max, fe.map_n_iq, d.map_n_iq)):
        assert np.allclose(np.linspace(lo, hi, m)[::2], np.linspace(lo, hi, n), atol=1e-15)
    r = grids.doubled_grid(FEParams(**REDUCED_MAP))
    assert (r.map_n_id, r.map_n_iq, r.map_n_theta) == (7, 9, 20)
    with pytest.raises(ParameterError, match="cannot double"):
        grids.doubled_grid(fe.updated(map_n_theta=120))


def test_subsampling_keeps_the_nodes_and_the_interpolation_error_falls_as_h_squared(
        fe_maps_reduced):
    """A sub-sampled map holds the values of the nodes it keeps and the
    same ranges and period; a step that would drop an end of a current
    axis is refused.  On the smooth synthetic map (13 x 25 x 24,
    tests/test_fe_plant.py) the error of the interpolant of every other
    node, against the map's own nodes, falls by 2^1.89 when the step halves
    (every 4th node against every 2nd, psi_d, psi_q and T alike): the
    order 2 of bilinear-and-linear interpolation (asserted 1.8 .. 2.1)."""
    full = flux_map_from_table(fe_maps_reduced.table())           # 4 x 5 x 8
    assert grids.half_steps(full) == (1, 2, 2)
    half = grids.subsampled(full)
    assert half.shape == (4, 3, 4)
    assert np.array_equal(half.psi_d_Wb, full.psi_d_Wb[:, ::2, ::2])
    assert np.array_equal(half.T_Nm, full.T_Nm[:, ::2, ::2])
    assert (half.iq_A[0], half.iq_A[-1], half.period_deg) == (full.iq_A[0], full.iq_A[-1],
                                                              full.period_deg)
    with pytest.raises(ParameterError, match="i_d axis"):
        grids.subsampled(full, (2, 1, 1))
    assert grids.map_difference(full, full)["T_Nm_rel"] < 1e-14       # its own nodes: rounding
    assert grids.map_difference(half, full)["T_Nm_rel"] > 1e-3
    smooth = synthetic_map(PAPER, 13, 25, 24)
    e2 = grids.map_difference(grids.subsampled(smooth, (2, 2, 2)), smooth)
    e4 = grids.map_difference(grids.subsampled(smooth, (4, 4, 4)), smooth)
    for q in ("psi_d_Wb", "psi_q_Wb", "T_Nm"):
        order = math.log2(e4[q] / e2[q])
        assert 1.8 < order < 2.1, (q, order)


def test_on_the_dq_models_map_the_grid_moves_no_closed_loop_result():
    """The dq model as a map (linear in the currents, no position
    dependence) is reproduced exactly by bilinear interpolation on any grid:
    Table 5 and the tuning runs on it and on every other node of it agree to
    1e-9 % (measured 2.4e-12 %), on the plain and the skewed plant, and its
    speed ripple (p-p and rms) is rounding on both (below 1e-9 r/min): what the grid check
    compares is the grid and nothing else."""
    lin = flux_map_from_constants(PAPER, 7, 13, tuple(np.arange(8) * 7.5))
    frame = fmc.compare({"half": fmc.closed_loop_results(PAPER, grids.subsampled(lin), **QUICK),
                         "default": fmc.closed_loop_results(PAPER, lin, **QUICK)})
    loop = frame[frame["result"].isin(("table5", "tuning"))]
    assert len(loop) == (2 * 3 + 3 * 2) * len(TABLE5_METRICS)
    assert loop["status_default"].isin(("ok", "limited")).all()
    assert loop["change_pct_half_to_default"].abs().max() < 1e-9
    rip = frame[frame["result"] == "ripple"]
    assert len(rip) == 2 * len(fmc.RIPPLE_METRICS)
    assert rip[["half", "default"]].abs().to_numpy().max() < 1e-9


def test_grid_convergence_runs_on_the_reduced_maps(fe_maps_reduced):
    """:func:`grid_convergence` end to end on the reduced FE maps, with the
    reduced grid as its own "doubled" one (no new FE solve): the default and
    doubled columns are the same numbers (every finite change exactly 0),
    the nodes they share are all 160 with no difference, while the half grid
    (4 x 3 x 4) moves the map's cogging (it keeps every other position): the
    comparison sees the grid.  :func:`largest_changes` has one row per
    (result, metric, scheme) and judges only the closed-loop ones."""
    fe = FEParams(**REDUCED_MAP)
    g = fmc.grid_convergence(PAPER, fe, fine=fe, **QUICK)
    assert g.attrs["shapes"] == {"half": (4, 3, 4), "default": (4, 5, 8),
                                 "doubled": (4, 5, 8)}
    assert g.attrs["shared_nodes"]["nodes"] == 160
    assert g.attrs["shared_nodes"]["T_Nm_rel"] == 0.0
    assert g.attrs["doubled_solves"] == 160
    fine = g["change_pct_default_to_doubled"].dropna()
    assert len(fine) > 0 and (fine == 0.0).all()
    cog = g[(g["metric"] == "cogging_pp_Nm") & (g["plant"] == "fe")].iloc[0]
    assert abs(cog["change_pct_half_to_default"]) > 10.0
    lc = fmc.largest_changes(g)
    assert len(lc) == len(g.groupby(["result", "metric", "scheme"]))
    assert lc.xs("map", level="result")["below_limit"].isna().all()
    judged = lc.drop(index="map", level="result")
    assert judged["below_limit"].map(lambda v: isinstance(v, (bool, np.bool_))).all()


def test_band_limited_resampling_in_theta_is_exact_for_a_band_limited_map():
    """:func:`theta_resampled` of the synthetic map (13 x 25 x 24) with its
    position dependence replaced by a few low harmonics of the 60 deg
    period (1st, 2nd and 5th, below the 12 that 24 positions resolve): at
    120 positions it is that function, to 1e-13 of the ripple's p-p in T
    (measured 1.6e-14) and 1e-12 in psi_d (3.1e-13: psi_d carries the 0.3 Wb
    of the magnet), and it keeps the 24 original positions' values; linear
    interpolation of the 24 positions misses it by more than 2 % of its p-p
    there (measured 2.9 %)."""
    base = synthetic_map(PAPER, 13, 25, 24)

    def ripple(th_deg):
        x = np.radians(th_deg) * 6                    # one turn per 60 deg electrical
        return 0.3 * np.sin(x) + 0.2 * np.cos(2 * x + 0.4) + 0.1 * np.sin(5 * x - 1.0)

    def with_ripple(fmap, th):
        from spmsm.model.flux_map import FluxMap
        shape = fmap.psi_d_Wb.shape[:2] + (len(th),)
        mean = [np.broadcast_to(a.mean(axis=2, keepdims=True), shape)
                for a in (fmap.psi_d_Wb, fmap.psi_q_Wb, fmap.T_Nm)]
        r = ripple(th)[None, None, :]
        return FluxMap(fmap.id_A, fmap.iq_A, th, np.ascontiguousarray(mean[0] + 1e-3 * r),
                       np.ascontiguousarray(mean[1] + 1e-3 * r),
                       np.ascontiguousarray(mean[2] + r), fmap.period_deg)

    coarse = with_ripple(base, base.theta_e_deg)
    fine_th = base.theta_e_deg[0] + np.arange(120) * 0.5
    exact = with_ripple(base, fine_th)
    up = grids.theta_resampled(coarse, 120)
    assert np.allclose(up.theta_e_deg, fine_th, rtol=0, atol=1e-12)
    span = np.ptp(ripple(fine_th))                                # the ripple's p-p, N m
    assert np.max(np.abs(up.T_Nm - exact.T_Nm)) < 1e-13 * span
    assert np.max(np.abs(up.psi_d_Wb - exact.psi_d_Wb)) < 1e-12 * 1e-3 * span
    assert np.max(np.abs(up.T_Nm[..., ::5] - coarse.T_Nm)) < 1e-13 * span
    assert grids.map_difference(coarse, exact)["T_Nm"] > 0.02 * span


# -- the low-speed ripple's own map and check ---------------------------------------

def test_the_ripple_map_puts_the_skew_slices_on_its_positions_and_resolves_the_remainder():
    """:func:`ripple_positions`: for the paper's motor skewed by one cogging
    period in 5 slices, 60 positions (2 rotor steps apart: the slice offsets
    of 0, 12 and 24 steps fall on them; the 10th and 20th harmonics of the
    60 deg period, which the slices keep, are below the Nyquist order 30);
    without skew the default 24 already does; a map of the user's that
    meets the rules (120) is kept; a band too coarse for the rules gives its
    finest grid (the reduced test band: 40 steps per 60 deg)."""
    fe = FEParams()
    p = PAPER.motor.p
    assert fl.ripple_positions(fe, p) == 60
    assert fl.ripple_positions(fe, p, skew_deg=0.0) == 24
    assert fl.ripple_positions(fe.updated(map_n_theta=120), p) == 120
    assert fl.ripple_positions(fe.updated(map_n_theta=30), p) == 60       # 30 folds 20 onto 10
    assert fl.ripple_positions(FEParams(**REDUCED_MAP), p) == 40


def _cogging_only(base, theta_deg, lines):
    """``base``'s currents and position means with T's position dependence
    replaced by ``lines``: {harmonic of the 60 deg period: amplitude N m}."""
    from spmsm.model.flux_map import FluxMap
    x = np.radians(theta_deg) * 6
    r = sum(a * np.cos(h * x + 0.3 * h) for h, a in lines.items())[None, None, :]
    shape = base.psi_d_Wb.shape[:2] + (len(theta_deg),)
    mean = [np.broadcast_to(a.mean(axis=2, keepdims=True), shape)
            for a in (base.psi_d_Wb, base.psi_q_Wb, base.T_Nm)]
    return FluxMap(base.id_A, base.iq_A, np.asarray(theta_deg, float),
                   np.ascontiguousarray(mean[0]), np.ascontiguousarray(mean[1]),
                   np.ascontiguousarray(mean[2] + r), base.period_deg)


def test_the_skew_keeps_only_its_own_harmonics_on_the_ripple_maps_positions():
    """The physics of the 66 % the default grid showed: a map whose torque at
    zero current is the cogging's 5th, 7th and 10th harmonics (10th, 14th
    and 20th of the 60 deg period, 0.058, 0.021 and 0.0025 N m as the FE
    map's), skewed by one cogging period in 5 slices.  The slices cancel the
    7th exactly and keep the 5th and the 10th: on the ripple map's 60
    positions the skewed torque, read band-limited as the plant reads it
    (120 positions), is those two to 1e-12 N m (measured 7e-16); on 24 positions the 7th folds onto the 5th (24 - 14 = 10) and
    survives the skew (error asserted above 0.9 of the 7th); on 30, where
    the slices do fall on the positions, the 10th folds onto the 5th
    (30 - 20 = 10; error above 0.9 of the 10th): why the rule asks for both."""
    base = synthetic_map(PAPER, 7, 9, 24)
    lines = {10: 0.058, 14: 0.021, 20: 0.0025}
    i0, j0 = int(np.argmin(np.abs(base.id_A))), int(np.argmin(np.abs(base.iq_A)))
    assert base.id_A[i0] == 0.0 and base.iq_A[j0] == 0.0
    err = {}
    for n in (24, 30, fl.ripple_positions(FEParams(), PAPER.motor.p)):
        th = np.arange(n) * 60.0 / n
        sk = band_limited(fl.skewed_map(PAPER, _cogging_only(base, th, lines)), 120)
        x = np.radians(sk.theta_e_deg) * 6            # as the plant reads it: 120 positions
        kept = base.T_Nm[i0, j0].mean() + sum(lines[h] * np.cos(h * x + 0.3 * h) for h in (10, 20))
        err[n] = float(np.max(np.abs(sk.T_Nm[i0, j0] - kept)))
    assert err[60] < 1e-12
    assert err[24] > 0.9 * lines[14]
    assert err[30] > 0.9 * lines[20]


def test_ripple_conditioning_and_its_judgement():
    """:func:`ripple_conditioning` is the largest relative change of each
    size over the moved runs, per (plant, case, metric), NaN for a dq
    ripple that is rounding; :func:`judge_ripple` calls a run regular when
    that spread is below the limit and judges the grid only for those."""
    nominal = pd.DataFrame({"n_rpm": [50.0, 50.0], "skew_deg": [0.0, 15.0],
                            "inverter": ["average", "switching"], "pp_rpm": [10.0, 4.0],
                            "rms_rpm": [3.0, 1.0], "dq_pp_rpm": [1e-12, 3.8],
                            "dq_rms_rpm": [1e-13, 1.3]})
    moved = [nominal.assign(pp_rpm=[10.01, 4.4], rms_rpm=[3.0003, 1.2], dq_rms_rpm=[2e-13, 1.2]),
             nominal.assign(pp_rpm=[9.98, 4.0], rms_rpm=[2.9994, 1.0])]
    c = rgc.ripple_conditioning(nominal, moved)
    assert c.loc[("fe", "50 r/min, average", "pp_rpm"), "conditioning_pct"] == pytest.approx(0.2)
    assert c.loc[("fe", "50 r/min, average", "rms_rpm"), "conditioning_pct"] == pytest.approx(0.02)
    assert c.loc[("fe_skewed", "50 r/min, switching", "rms_rpm"),
                 "conditioning_pct"] == pytest.approx(20.0)
    assert np.isnan(c.loc[("fe", "50 r/min, average", "rms_rpm"), "dq_conditioning_pct"])
    assert c.loc[("fe_skewed", "50 r/min, switching", "rms_rpm"),
                 "dq_conditioning_pct"] == pytest.approx(100 * 0.1 / 1.3)
    frame = c.reset_index().assign(change_pct_default_to_doubled=[0.3, 0.1, 0.6, 3.0])
    assert frame["metric"].tolist() == ["pp_rpm", "pp_rpm", "rms_rpm", "rms_rpm"]
    j = rgc.judge_ripple(frame)
    assert j["regular"].tolist() == [True, False, True, False]
    assert j["below_limit"].iloc[2] == False  # noqa: E712  (regular rms: 0.6 % is judged)
    assert j["below_limit"].iloc[[0, 1, 3]].isna().all()          # p-p and irregular: not
    assert rgc.judge_ripple(frame.assign(change_pct_default_to_doubled=0.4))[
        "below_limit"].iloc[2] == True  # noqa: E712


def test_fe_maps_says_how_many_positions_a_skewed_map_needs(monkeypatch, capsys):
    """``fe-maps`` with a skew its positions alias prints one note naming the
    count :func:`ripple_positions` asks for, before any FE (stopped here at
    the solve); with enough positions, or no skew, it says nothing."""
    import spmsm.fe.maps as maps
    from spmsm.cli import main

    def stop(*args, **kwargs):
        raise RuntimeError("stopped before the FE")

    monkeypatch.setattr(maps, "flux_maps", stop)
    for sets, note in ((["skew_deg=15"], "use map_n_theta=60"),
                       (["skew_deg=15", "map_n_theta=60"], None), ([], None)):
        args = ["fe-maps", "--bench"] + [a for s in sets for a in ("--set", s)]
        with pytest.raises(RuntimeError, match="stopped"):
            main(args)
        err = capsys.readouterr().err
        assert (note in err and err.count("\n") == 1) if note else "note:" not in err
