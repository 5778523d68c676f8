"""The bound of the speed ripple a flux map forces (spmsm.control.forced_ripple)
against physics and against the kernel, and the oscillation test that uses
it with plant=fe (spmsm.sim.oscillation): synthetic maps with a pure
cogging, a pure 6th flux harmonic (the back-EMF's 5th and 7th), and the
co-energy map of tests/test_fe_plant.py with both; no FE solve.  About 10 s."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spmsm.control import loops
from spmsm.control.forced_ripple import forced_speed_ripple
from spmsm.model import flux_map as fm
from spmsm.model.parameters import PAPER
from spmsm.sim import status
from spmsm.sim.batch import simulate_batch
from spmsm.sim.oscillation import OSC_FORCED_MARGIN
from spmsm.sim.configuration import forced_floors
from spmsm.sim.run import scenario_rows, simulate
from spmsm.studies.schemes import scheme

from test_fe_plant import cogging_map

FE = PAPER.updated({"plant": "fe"})
M = FE.motor
A_COG = 1.25
"""Cogging amplitude (N m) of :func:`pure_cogging`: 2.5 N m p-p, the FE motor's."""
A_FLUX = 0.004
"""6th flux harmonic (Wb) of :func:`pure_flux6`, that of tests/test_fe_plant.py."""


def _map(psi_d, psi_q, T) -> fm.FluxMap:
    i_d, i_q = fm.default_current_grid(M.iq_max, 13, 25)
    theta = np.arange(24) * 60.0 / 24
    I_d, I_q, TH = np.meshgrid(i_d, i_q, theta, indexing="ij")
    th = np.radians(TH)
    return fm.flux_map_from_table(np.column_stack([
        I_d.ravel(), I_q.ravel(), TH.ravel(), psi_d(I_d, I_q, th).ravel(),
        psi_q(I_d, I_q, th).ravel(), T(I_d, I_q, th).ravel()]))


def pure_cogging(A=A_COG) -> fm.FluxMap:
    """The dq model's map plus A sin(12 theta_e) = A sin(24 theta_m) of torque."""
    return _map(lambda d, q, t: M.Ld * d + M.psi_f + 0 * t, lambda d, q, t: M.Lq * q + 0 * t,
                lambda d, q, t: 1.5 * M.p * M.psi_f * q + A * np.sin(12 * t))


def pure_flux6(a=A_FLUX) -> fm.FluxMap:
    """The dq model's map plus a 6th flux harmonic psi_d += a cos 6 theta_e,
    psi_q -= a sin 6 theta_e, with the torque of its co-energy
    (tests/test_fe_plant.py), no cogging."""
    c, s = (lambda t: np.cos(6 * t)), (lambda t: np.sin(6 * t))
    pd_ = lambda d, q, t: M.Ld * d + M.psi_f + a * c(t)
    pq_ = lambda d, q, t: M.Lq * q - a * s(t)
    return _map(pd_, pq_, lambda d, q, t: 1.5 * M.p * (pd_(d, q, t) * q - pq_(d, q, t) * d)
                + 1.5 * M.p * a * 6 * (-d * s(t) - q * c(t)))


def _end(run):
    return run.trace[run.trace.t_s > 0.5]         # the oscillation test's window


def test_a_pure_cogging_where_the_speed_loop_does_not_act_gives_the_inertias_work():
    """With the speed gains x 0.01 the loop does not act at 600 Hz; the bound
    is then the inertia's, W_pp / (J omega) = 2 A / (24 J omega)
    (spmsm.model.flux_map.ripple_work), to 1 % (achieved 0.3 %: the
    interpolant's harmonics), and the current ripple is only the slow speed
    loop's answer (no EMF harmonic drives any): 2 mA p-p, against 1.3 A of
    current whose torque would make the cogging's."""
    fmap = pure_cogging()
    b = forced_speed_ripple(FE, scheme("matched", PAPER).scaled(speed_scale=0.01), fmap)
    w = FE.scenario.n_ref * math.pi / 30
    assert b.pp_rad_s == pytest.approx(fm.ripple_work(fmap, M.p) / (M.J * w), rel=0.01)
    assert b.speed_factor[1] == pytest.approx(1.0, abs=0.01)
    assert b.iq_pp_A < 0.005


def test_a_pure_6th_flux_harmonic_drives_the_current_the_loops_disturbance_transfer_gives():
    """psi_d~ = a cos 6 theta_e, psi_q~ = -a sin 6 theta_e: the q-axis EMF
    harmonic is -omega_e (psi_d~ + d psi_q~/d theta_e) = 5 a omega_e cos 6
    theta_e, and the current loop answers it by G(j Omega)/(1 + L_i) with
    G = 1/(L j Omega + R_s) (speed loop inactive: gains x 0.01).  Exact to
    the interpolant's attenuation of the 6th (24 points per 60 deg: 1 - 0.6 %)."""
    g = scheme("matched", PAPER).scaled(speed_scale=0.01)
    b = forced_speed_ripple(FE, g, pure_flux6())
    w_e = M.p * FE.scenario.n_ref * math.pi / 30
    Om = 6 * w_e
    Y = abs(1 / (1j * Om * M.Lq + M.Rs)
            / (1 + loops.current_open_loop(FE, g)(np.exp(1j * Om * FE.timing.Tsi))))
    assert b.omega_rad_s[0] == pytest.approx(Om)
    assert b.iq_A[0] == pytest.approx(5 * A_FLUX * w_e * Y, rel=0.01)


@pytest.mark.parametrize("make", [pure_cogging, pure_flux6], ids=["cogging", "flux6"])
@pytest.mark.parametrize("n_ref", [1500.0, 300.0])
def test_the_bound_is_what_the_kernel_swings_on_a_single_harmonic(make, n_ref):
    """The matched gains in the paper's scenario at n_ref: the speed's p-p
    over the oscillation test's window (0.5-0.6 s) against the bound.  Only
    one harmonic of the map acts (its images through the held i_q* add in
    phase or not), so the bound is nearly reached: 0.94-0.96 measured (the
    rest: the images' phases, the decoupling's error).  At the speed
    samples the images add up to the lifted loop model's S to 5.5 % (5.0 %
    achieved at 1500 r/min: the current loop taken between samples as at
    them).  And the run is not ``unstable``."""
    p = FE.updated({"n_ref": n_ref}) if n_ref != 1500.0 else FE
    g = scheme("matched", PAPER)
    fmap = make()
    b = forced_speed_ripple(p, g, fmap)
    run = simulate(p, g, flux_map=fmap)
    ratio = np.ptp(_end(run).n_rpm) / b.pp_rpm
    assert 0.9 < ratio <= 1.0, ratio
    assert np.max(b.sample_residual) < 0.055
    assert run.status != status.UNSTABLE        # (300 r/min, cogging: 34 r/min p-p,
    #                                              beyond the band: not_settled)


def test_the_current_line_is_what_the_kernel_drives():
    """pure_flux6 at 1500 r/min, matched gains: the i_q line at 6 omega_e
    (300 Hz) in the last 100 ms, which the EMF harmonic and the speed
    loop's i_q* (the speed ripple it answers) make together, against the
    bound's; 2 % (achieved 1.2 %)."""
    g = scheme("matched", PAPER)
    fmap = pure_flux6()
    b = forced_speed_ripple(FE, g, fmap)
    end = _end(simulate(FE, g, flux_map=fmap))
    t, iq = end.t_s.to_numpy(), end.iq_A.to_numpy()
    line = 2 * abs(np.mean((iq - iq.mean()) * np.exp(-1j * b.omega_rad_s[0] * t)))
    assert line == pytest.approx(b.iq_A[0], rel=0.02)


def test_a_linearly_unstable_loop_gets_the_open_loops_bound():
    """Speed gains x 20: the linear speed loop is unstable, so no forced
    steady state exists; the bound is the open loop's (factor 1)."""
    b = forced_speed_ripple(FE, scheme("matched", PAPER).scaled(speed_scale=20.0), pure_cogging())
    assert not b.speed_stable
    assert np.allclose(b.speed_factor, 1.0)


def test_forced_ripples_are_ok_and_limit_cycles_still_unstable_on_the_maps():
    """The status with plant=fe on the pure 6th flux harmonic (which the
    former floor, 2 W_pp/(J omega) = 0 there, called unstable for all three
    schemes: 1.0-2.3 r/min of forced ripple) and on the co-energy map with
    2.5 N m p-p cogging and the 6th flux harmonic: the paper's three schemes
    are ``ok`` or ``limited``; speed gains x 10 (a speed-loop limit cycle,
    > 50 r/min) and current gains x 20 (a current-loop limit cycle at the
    voltage limit) stay ``unstable``.  And the swing measured is below the
    floor, OSC_FORCED_MARGIN x the bound, by the margin's headroom."""
    base = [scheme(s, PAPER) for s in ("manual", "matched", "optimized")]
    wild = [base[1].scaled(speed_scale=10.0), base[1].scaled(current_scale=20.0)]
    for fmap in (pure_flux6(), cogging_map(PAPER)):
        batch = simulate_batch(FE, base + wild, flux_map=fmap)
        assert list(batch["status"][:3].map(status.is_valid)) == [True] * 3, list(batch["status"])
        assert list(batch["status"][3:]) == ["unstable", "unstable"]
        assert batch.loc[3, "osc_speed_pp_rpm"] > 50.0
        assert batch.loc[4, "osc_iq_pp_A"] > 0.0
        # the paper's schemes ripple by 0.89-0.98 of the forced bound over the
        # last 50 ms, below the floor (the margin times the bound); the
        # speed-loop limit cycle swings by far more than the floor
        bound = forced_floors(FE, scenario_rows(FE, base + wild), fmap)[:, 0]
        for g, b in zip(base, bound):
            tr = simulate(FE, g, flux_map=fmap).trace
            ripple = float(np.ptp(tr.loc[tr["t_s"] > tr["t_s"].iloc[-1] - 0.05, "n_rpm"]))
            assert 0.85 * b < ripple <= b < OSC_FORCED_MARGIN * b, (ripple, b)
        assert batch.loc[3, "osc_speed_pp_rpm"] > 10.0 * OSC_FORCED_MARGIN * bound[3]
