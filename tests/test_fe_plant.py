"""The flux-map plant (``plant=fe``, spmsm.model.flux_map, spmsm.model.fe_plant),
checked against physics: the dq plant comes back through the whole path, the
power balance of a map with saturation, cross-saturation, flux harmonics and
cogging closes, and every bad map is refused from the command line with one
line.  Each test states its cost; all together about 10 s with the kernel
compiled."""

from __future__ import annotations

import math

import numpy as np
import pytest

from spmsm.model import flux_map as fm
from spmsm.model import flux_map_files as fm_files
from spmsm.model.flux_map_inverse import inverse_of
from spmsm.model.parameters import PAPER, ParameterError
from spmsm.sim import status
from spmsm.sim.batch import simulate_batch
from spmsm.sim.run import TABLE5_METRICS, simulate
from spmsm.studies import schemes
from spmsm.studies import tables

FE = {"plant": "fe"}


# -- a consistent synthetic map: everything from one co-energy ----------------
HARMONIC = 6
"""The flux harmonic (in theta_e) of the synthetic map: the 5th and 7th EMF
harmonics of the abc frame are the 6th in dq."""
COGGING = 12
"""The cogging harmonic in theta_e: 24 periods per mechanical turn, p = 2."""


def coenergy_parts(i_d, i_q, th, m, a=0.004, sat=0.15, cross=0.05, T_cog=0.4):
    """Co-energy W'(i_d, i_q, theta_e) (J) of a synthetic machine and what
    follows from it exactly: psi = (2/3) dW'/di (Wb, amplitude-invariant),
    T = 3/2 p (psi_d i_q - psi_q i_d) + p dW'/dtheta_e (N m).

        W' = 3/2 [Ld i_d^2/2 + Lq (i_q^2/2 - sat i_q^4 / (4 I^2)) + psi_f i_d
                  + cross Lq i_d i_q^2 / I + a (i_d cos 6th - i_q sin 6th)]
             - T_cog / (12 p) cos 12th

    with I = iq_max: q-axis saturation (Lq falls to 1 - 3 sat 1.44 of itself
    at 1.2 iq_max), cross-saturation, a 6th flux harmonic and cogging
    T_cog sin(12 theta_e) (N m).  Returns ``(W', psi_d, psi_q, T)``."""
    I, p = m.iq_max, m.p
    c, s = np.cos(HARMONIC * th), np.sin(HARMONIC * th)
    W = 1.5 * (0.5 * m.Ld * i_d ** 2 + m.Lq * (0.5 * i_q ** 2 - sat * i_q ** 4 / (4 * I * I))
               + m.psi_f * i_d + cross * m.Lq * i_d * i_q ** 2 / I + a * (i_d * c - i_q * s)) \
        - T_cog / (COGGING * p) * np.cos(COGGING * th)
    psi_d = m.Ld * i_d + m.psi_f + cross * m.Lq * i_q ** 2 / I + a * c
    psi_q = m.Lq * (i_q - sat * i_q ** 3 / (I * I)) + 2 * cross * m.Lq * i_d * i_q / I - a * s
    dW_dth = 1.5 * a * HARMONIC * (-i_d * s - i_q * c) + T_cog / p * np.sin(COGGING * th)
    T = 1.5 * p * (psi_d * i_q - psi_q * i_d) + p * dW_dth
    return W, psi_d, psi_q, T


def synthetic_map(params, n_id=13, n_iq=25, n_theta=24) -> fm.FluxMap:
    """:func:`coenergy_parts` sampled on the stated current grid and
    ``n_theta`` positions over 60 deg electrical."""
    m = params.motor
    i_d, i_q = fm.default_current_grid(m.iq_max, n_id, n_iq)
    theta = np.arange(n_theta) * 60.0 / n_theta
    I_d, I_q, TH = np.meshgrid(i_d, i_q, theta, indexing="ij")
    _, psi_d, psi_q, T = coenergy_parts(I_d, I_q, np.radians(TH), m)
    table = np.column_stack([I_d.ravel(), I_q.ravel(), TH.ravel(), psi_d.ravel(),
                             psi_q.ravel(), T.ravel()])
    return fm.flux_map_from_table(table)


# -- the map's own rules ---------------------------------------------------------
def test_a_map_round_trips_through_its_csv_and_its_inverse_inverts(tmp_path):
    """write -> read gives the same numbers; the inverse table, read back
    through the forward interpolant (at the map's own positions, and at the
    band-limited slices between them through :func:`band_limited`), gives
    its flux nodes to 1e-11 Wb (measured 3e-13).  A period written with both ends is read as one
    period.  (About 0.5 s.)"""
    a = synthetic_map(PAPER)
    fm_files.write_flux_map(a, tmp_path)
    b = fm_files.read_flux_map(tmp_path, iq_max=PAPER.motor.iq_max)
    for name in ("id_A", "iq_A", "theta_e_deg", "psi_d_Wb", "psi_q_Wb", "T_Nm"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert b.period_deg == pytest.approx(60.0)
    inv = inverse_of(b)
    every = inv.table.shape[0] // b.theta_e_deg.size        # the band-limited slices between
    assert every * b.theta_e_deg.size == inv.table.shape[0] >= fm.THETA_FINE_MIN
    own = inv.table[::every]
    k = np.arange(own.shape[0])[:, None, None]
    nd, nq = inv.table.shape[1:3]
    psi_d = inv.psi_d0_Wb + inv.dpsi_d_Wb * np.arange(nd)[None, :, None]
    psi_q = inv.psi_q0_Wb + inv.dpsi_q_Wb * np.arange(nq)[None, None, :]
    back = fm.forward(b, own[..., 0], own[..., 1], b.theta_e_deg[k])
    assert np.abs(back[0] - psi_d).max() < 1e-11
    assert np.abs(back[1] - psi_q).max() < 1e-11
    # between them, the band-limited inverse inverts the band-limited map
    fine = fm.band_limited(b, inv.table.shape[0])
    kf = np.arange(inv.table.shape[0])[:, None, None]
    back = fm.forward(fine, inv.table[..., 0], inv.table[..., 1], fine.theta_e_deg[kf])
    assert np.abs(back[0] - psi_d).max() < 1e-11
    assert np.abs(back[1] - psi_q).max() < 1e-11
    # both ends written: the last slice repeats the first, and is dropped
    table = fm.flux_map_table(a)
    first = table[table[:, 2] == 0.0].copy()
    first[:, 2] = 60.0
    both = np.vstack([table, first])
    both = both[np.lexsort((both[:, 2], both[:, 1], both[:, 0]))]
    c = fm.flux_map_from_table(both)
    assert c.theta_e_deg.size == a.theta_e_deg.size and c.period_deg == pytest.approx(60.0)


# -- recovering the dq plant ---------------------------------------------------------
def _reference_rk4(state, u, T_L, Rs, J, B, p, h, tab, g, stationary=False):
    """The textbook RK4 step of the flux-map plant with a full
    :func:`spmsm.model.fe_plant.lookup` at every stage: the reference of
    the cell-cached steps.  ``u`` the dq voltage, or with ``stationary`` the
    alpha-beta one, turned into dq at each stage's angle."""
    from spmsm.model import fe_plant as fp
    from spmsm.base.frames import park_cs
    pd, pq, w, th = state

    def f(pd, pq, w, th):
        i_d, i_q, T = fp.lookup(pd, pq, th, p, tab, g)
        ud, uq = park_cs(*u, math.cos(p * th), math.sin(p * th)) if stationary else u
        return ud - Rs * i_d + p * w * pq, uq - Rs * i_q - p * w * pd, (T - T_L - B * w) / J

    k1 = f(pd, pq, w, th)
    w2 = w + 0.5 * h * k1[2]
    k2 = f(pd + 0.5 * h * k1[0], pq + 0.5 * h * k1[1], w2, th + 0.5 * h * w)
    w3 = w + 0.5 * h * k2[2]
    k3 = f(pd + 0.5 * h * k2[0], pq + 0.5 * h * k2[1], w3, th + 0.5 * h * w2)
    w4 = w + h * k3[2]
    k4 = f(pd + h * k3[0], pq + h * k3[1], w4, th + h * w3)
    nxt = [x + h / 6.0 * (a + 2.0 * b + 2.0 * c + d)
           for x, a, b, c, d in zip((pd, pq, w), k1, k2, k3, k4)]
    th = th + h / 6.0 * (w + 2.0 * w2 + 2.0 * w3 + w4)
    return (*nxt, th), fp.lookup(nxt[0], nxt[1], th, p, tab, g)


def test_the_cell_cached_rk4_steps_are_the_textbook_step_with_lookup():
    """fe_rk4_step and fe_rk4_step_stationary read the map through a cell
    cache (the cell's polynomials, refilled when a stage point leaves the
    cell): the same interpolant as lookup, so the same step as the textbook
    one with lookup to rounding, 1e-11 of each quantity's scale (measured
    4e-16), at 1500 random states inside the flux grid and up to half a
    cell beyond it (extrapolation), over several periods of theta backwards
    and forwards, under voltages that carry a step across cells; one cache
    for all, as a run keeps one.  (About 2 s.)"""
    from spmsm.model import fe_plant as fp
    inv = inverse_of(synthetic_map(PAPER))
    tab = inv.table
    g = fp.grid_args(inv.psi_d0_Wb, inv.dpsi_d_Wb, inv.psi_q0_Wb, inv.dpsi_q_Wb,
                     inv.theta0_rad, inv.dtheta_rad)
    from spmsm.model.plant import dq_motor
    m, p, h = PAPER.motor, float(PAPER.motor.p), PAPER.timing.h
    motor = dq_motor(m)
    nd, nq = tab.shape[1:3]
    rng = np.random.default_rng(7)
    cell = fp.new_cell()
    scale = np.array([inv.dpsi_d_Wb * nd, inv.dpsi_q_Wb * nq, 300.0, 50.0,
                      *np.abs(tab).max(axis=(0, 1, 2))])
    worst = [0.0, 0.0]
    for _ in range(1500):
        pd = inv.psi_d0_Wb + inv.dpsi_d_Wb * rng.uniform(-0.5, nd - 0.5)
        pq = inv.psi_q0_Wb + inv.dpsi_q_Wb * rng.uniform(-0.5, nq - 0.5)
        w, th = rng.uniform(-300.0, 300.0), rng.uniform(-50.0, 50.0)
        u = tuple(rng.uniform(-300.0, 300.0, 2))
        i0 = fp.lookup(pd, pq, th, p, tab, g)
        for k, stationary in enumerate((False, True)):
            want_state, want_values = _reference_rk4((pd, pq, w, th), u, 1.0, m.Rs, m.J, m.B, p,
                                                     h, tab, g, stationary)
            if stationary:
                state, _, values = fp.fe_rk4_step_stationary(motor, (pd, pq, w, th), i0, *u, 1.0,
                                                             h, tab, cell, g)
            else:
                state, values = fp.fe_rk4_step(motor, (pd, pq, w, th), i0, *u, 1.0, h, tab,
                                               cell, g)
            got = np.array([*state, *values])
            want = np.array([*want_state, *want_values])
            worst[k] = max(worst[k], float(np.max(np.abs(got - want) / scale)))
    assert max(worst) < 1e-11


def test_a_map_from_the_constants_gives_the_dq_plants_table5_back(tmp_path):
    """Table 5 (three schemes) through the whole ``plant=fe`` path -- the
    CSV written and read, inverted, the flux states integrated -- against
    the dq plant: within 1e-10 relative (measured 5e-15: both steps are
    exact for a linear map and RK4 is invariant under the linear change of
    states i -> psi).  Under the switching inverter (one run, matched
    gains) the speed metrics within 1e-6 (measured 8e-8) and the i_q error
    within 1e-3 (measured 3.2e-4): at standstill the phase-a current is
    i_d ~ 0, and which diode a dead interval takes is decided by its sign, a
    tie that rounding-level differences of i_d (1e-16 A) break either way
    at the first steps.  (About 1 s.)"""
    fm_files.write_flux_map(fm.flux_map_from_constants(PAPER), tmp_path)
    fe = PAPER.updated({**FE, "fe_maps": str(tmp_path)})
    a, b = tables.table5(PAPER), tables.table5(fe)
    assert list(a["status"]) == list(b["status"])
    for col in TABLE5_METRICS:
        rel = ((b[col] - a[col]) / a[col]).abs().max()
        assert rel < 1e-10, (col, rel)
    sw = {"inverter": "switching"}
    ra, rb = simulate(PAPER.updated(sw)), simulate(fe.updated(sw))
    for col in TABLE5_METRICS:
        rtol = 1e-3 if col == "iq_error_A" else 1e-6
        assert rb.metrics[col] == pytest.approx(ra.metrics[col], rel=rtol, abs=0), col


def test_a_map_with_another_psi_f_moves_the_results():
    """The anti-test: the map is what the plant runs on, so a map of a
    motor with psi_f 5 % larger (the controller unchanged) moves the load
    drop by more than 1 %.  (About 0.2 s.)"""
    bigger = fm.flux_map_from_constants(PAPER.updated({"psi_f": 1.05 * PAPER.motor.psi_f}))
    base = simulate(PAPER).metrics["load_drop_rpm"]
    moved = simulate(PAPER.updated(FE), flux_map=bigger).metrics["load_drop_rpm"]
    assert abs(moved / base - 1) > 0.01


# -- energy ----------------------------------------------------------------------------
def _energy_residual(run, m) -> tuple[float, float]:
    """``(energy in J, max over t of |in - copper - mechanical - dW| / in)``
    of a traced ``plant=fe`` run on :func:`synthetic_map`, the balance
    taken from the start to every plant step: electrical energy in, sum of
    3/2 u . int i (u held over each step, trapezoid for i), copper loss
    3/2 Rs int |i|^2, mechanical work int T omega_m (trapezoid), and the
    change of magnetic energy W = 3/2 psi . i - W' from the co-energy."""
    tr = run.trace
    h = np.diff(tr.t_s.to_numpy())
    i_d, i_q = tr.id_A.to_numpy(), tr.iq_A.to_numpy()
    psi_d, psi_q = tr.psi_d_Wb.to_numpy(), tr.psi_q_Wb.to_numpy()
    u_d, u_q = tr.ud_V.to_numpy()[:-1], tr.uq_V.to_numpy()[:-1]
    P_m = tr.Te_Nm.to_numpy() * tr.omega_m.to_numpy()

    def trap(x):
        return 0.5 * h * (x[:-1] + x[1:])

    e_in = np.cumsum(1.5 * (u_d * trap(i_d) + u_q * trap(i_q)))
    e_cu = np.cumsum(1.5 * m.Rs * trap(i_d ** 2 + i_q ** 2))
    e_mech = np.cumsum(trap(P_m))
    th = m.p * tr.theta_m_rad.to_numpy()
    W = 1.5 * (psi_d * i_d + psi_q * i_q) - coenergy_parts(i_d, i_q, th, m)[0]
    residual = e_in - e_cu - e_mech - (W[1:] - W[0])
    return e_in[-1], float(np.abs(residual).max() / e_in[-1])


def test_the_power_balance_of_a_cogging_saturated_map_closes():
    """Closed loop, matched gains, on :func:`synthetic_map` (saturation,
    cross-saturation, a 6th flux harmonic, cogging 0.4 N m) on a 25 x 49
    current grid: electrical energy in = copper loss + mechanical work +
    change of magnetic energy, from the start to every instant of the run,
    within 5e-6 of the energy in (measured 3.2e-6).  What is left is the
    map's own interpolation in current, not the integrator: it falls as
    delta_i^2 (1.1e-5 on the 13 x 25 grid), and neither a 2x finer flux grid
    of the inverse nor 2x more theta slices move it (the trapezoid's own
    error is 1e-7).  The anti-test: the same map with its torque missing
    the cogging term (so T is no longer 3/2 p psi x i + p dW'/dtheta) misses
    the balance by more than 3e-5 (measured 8e-5).  (About 1.5 s.)"""
    params = PAPER.updated(FE)
    gains = schemes.scheme("matched", PAPER)
    good = synthetic_map(params, n_id=25, n_iq=49)
    run = simulate(params, gains, flux_map=good)
    assert run.metrics["diverged"] == 0.0
    assert np.ptp(run.trace.Te_Nm[run.trace.t_s > 0.5]) > 0.5       # cogging reaches the speed
    e_in, residual = _energy_residual(run, params.motor)
    assert e_in > 100.0
    assert residual < 5e-6
    th = np.radians(good.theta_e_deg)[None, None, :]
    wrong = fm.FluxMap(good.id_A, good.iq_A, good.theta_e_deg, good.psi_d_Wb, good.psi_q_Wb,
                       good.T_Nm - 0.4 * np.sin(COGGING * th), good.period_deg)
    assert _energy_residual(simulate(params, gains, flux_map=wrong), params.motor)[1] > 3e-5


def cogging_map(params, T_cog=1.25) -> fm.FluxMap:
    """:func:`synthetic_map` with the FE motor's cogging: 2 T_cog = 2.5 N m
    p-p (26 % of rated torque) at 24x the rotation frequency."""
    m = params.motor
    i_d, i_q = fm.default_current_grid(m.iq_max, 13, 25)
    theta = np.arange(24) * 60.0 / 24
    I_d, I_q, TH = np.meshgrid(i_d, i_q, theta, indexing="ij")
    _, psi_d, psi_q, T = coenergy_parts(I_d, I_q, np.radians(TH), m, T_cog=T_cog)
    return fm.flux_map_from_table(np.column_stack([I_d.ravel(), I_q.ravel(), TH.ravel(),
                                                   psi_d.ravel(), psi_q.ravel(), T.ravel()]))


def test_the_cogging_ripple_is_not_instability_but_a_limit_cycle_still_is():
    """The status rule of spmsm.sim.oscillation with plant=fe, on a map with
    2.5 N m p-p cogging at 24x the rotation frequency: the paper's three
    schemes in the paper's scenario settle, ``ok`` or ``limited``, with
    every Table 5 metric finite, although their speed ripple at the end
    (5.3-6.0 r/min p-p, measured) is far above the dq floor of 0.003 r/min;
    its work per period is 2 A/N within 3 % (the map's linear theta
    interpolation, measured -2.3 %).  The same map with the speed gains x10
    (a speed-loop limit cycle, 145 r/min swing measured) and with the current
    gains x20 (a current-loop limit cycle held by the voltage limit) is still
    ``unstable``.  (About 1 s: one batch of five runs.)"""
    params = PAPER.updated(FE)
    fmap = cogging_map(params)
    assert fm.ripple_work(fmap, params.motor.p) == pytest.approx(2 * 1.25 / 24, rel=0.03)
    base = [schemes.scheme(s, PAPER) for s in ("manual", "matched", "optimized")]
    wild = [base[1].scaled(speed_scale=10.0), base[1].scaled(current_scale=20.0)]
    batch = simulate_batch(params, base + wild, flux_map=fmap)
    assert list(batch["status"][:3].map(status.is_valid)) == [True] * 3, list(batch["status"])
    assert np.isfinite(batch.loc[:2, list(TABLE5_METRICS)].to_numpy()).all()
    run = simulate(params, base[1], flux_map=fmap)
    end = run.trace[run.trace.t_s > 0.5]
    assert np.ptp(end.n_rpm) > 4.0                      # the cogging does reach the speed
    assert list(batch["status"][3:]) == ["unstable", "unstable"]
    assert batch.loc[3, "osc_speed_pp_rpm"] > 50.0
    assert batch.loc[4, "osc_iq_pp_A"] > 0.0


def test_a_map_runs_the_same_in_a_batch_and_under_the_switching_inverter():
    """The θ-dependent map in simulate_batch gives the single run's metrics
    to the last bit, and runs without diverging under the switching inverter
    with dead time, its load drop within 10 % of the average inverter's.
    (About 1.3 s.)"""
    params = PAPER.updated(FE)
    fmap = synthetic_map(params)
    gains = [schemes.scheme(s, PAPER) for s in ("manual", "matched")]
    batch = simulate_batch(params, gains, flux_map=fmap)
    run = simulate(params, gains[1], flux_map=fmap)
    for col in ("status", *TABLE5_METRICS, "osc_speed_pp_rpm"):
        a, b = batch.loc[1, col], run.metrics[col]
        assert a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)), col
    sw = simulate(params.updated({"inverter": "switching"}), gains[1], flux_map=fmap)
    assert sw.metrics["diverged"] == 0.0

    def load_drop(r):                     # from the trace: unstable runs carry no indicators
        tr = r.trace
        return 1500.0 - tr.n_rpm[(tr.t_s >= 0.2) & (tr.t_s < 0.4)].min()
    assert load_drop(sw) == pytest.approx(load_drop(run), rel=0.1)


def test_a_perturbation_the_map_replaces_is_refused_by_a_single_run():
    """With plant=fe, Ld, Lq and psi_f come from the map.  (No run.)"""
    with pytest.raises(ParameterError, match="flux map replaces"):
        simulate(PAPER.updated(FE), flux_map=fm.flux_map_from_constants(PAPER),
                 perturb={"Ldq": 0.8})


# -- bad input, from the command line ----------------------------------------------
def _bad_maps(tmp_path):
    """Folders each breaking one rule, with the words its message must hold."""
    iq_max = PAPER.motor.iq_max
    good = fm.flux_map_table(fm.flux_map_from_constants(PAPER))
    header = ",".join(fm.COLUMNS)

    def folder(name, text):
        d = tmp_path / name
        d.mkdir()
        (d / fm_files.FLUX_MAP_FILE).write_text(text, encoding="utf-8")
        return d

    def rows(table):
        return "\n".join(",".join(f"{v:.17g}" for v in r) for r in table) + "\n"

    nan = good.copy()
    nan[5, 3] = np.nan
    narrow = good[np.abs(good[:, 1]) <= 0.5 * iq_max]
    flipped = good.copy()
    flipped[:, 4] = -flipped[:, 4]                   # d psi_q / d i_q < 0
    ragged = np.delete(good, 7, axis=0)
    return {
        "missing folder": (tmp_path / "nowhere", "no folder"),
        "no file": ((tmp_path / "empty").resolve(), "no flux_map.csv"),
        "wrong columns": (folder("cols", header.replace("T_Nm", "Te_Nm") + "\n"
                                 + rows(good)), "columns must be exactly"),
        "NaN": (folder("nan", header + "\n" + rows(nan).replace("nan", "NaN")),
                "not finite"),
        "text": (folder("text", header + "\n" + rows(good).replace(",", ",x", 1)),
                 "not a table of numbers"),
        "not covering iq_max": (folder("narrow", header + "\n" + rows(narrow)),
                                "does not cover the current limit"),
        "not invertible": (folder("flip", header + "\n" + rows(flipped)), "not invertible"),
        "not a grid": (folder("ragged", header + "\n" + rows(ragged)), "full regular grid"),
    }


def test_each_bad_map_exits_2_with_one_line_and_writes_nothing(tmp_path, cli):
    """``simulate --set plant=fe --set fe_maps=DIR`` on each broken map,
    without fe_maps, and with an unknown plant: exit 2, one line on
    stderr naming the rule, no run file.  (About 0.5 s: no run.)"""
    (tmp_path / "empty").mkdir()
    cases = _bad_maps(tmp_path)
    out = tmp_path / "run.csv"
    for label, (folder, words) in cases.items():
        r = cli("simulate", "--scheme", "matched", "--set", "plant=fe",
                "--set", f"fe_maps={folder}", "--out", out)
        assert r.returncode == 2, (label, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and words in r.stderr, (label, r.stderr)
        assert not out.exists(), label
    # (plant=fe without fe_maps solves the FE model's maps: tests/test_plant_maps.py,
    # which also checks a motor the FE model cannot build)
    r = cli("simulate", "--scheme", "matched", "--set", "plant=fem", "--out", out)
    assert r.returncode == 2 and "parameter 'plant' must be one of dq, fe" in r.stderr
    assert not out.exists()


# -- plant=fe in the study commands --------------------------------------------------
def test_every_study_command_runs_the_fe_plant_and_names_what_it_skips(tmp_path, cli):
    """``tables``, ``sweep``, ``map``, ``worst-case`` and ``montecarlo`` with
    ``--set plant=fe --set fe_maps=DIR`` on a 7 x 13 constants map: each
    exits 0 and writes its output; Table 6 leaves out its psi_f, Ldq and
    combined cases with one stated line (the map replaces them) and keeps
    Rs and J; the worst case and Monte Carlo box keeps Rs and J and says so.
    On the constants map Table 6's nominal row is the dq plant's (1e-9).
    (About 4 s: ~150 short runs.)"""
    maps = tmp_path / "maps"
    fm_files.write_flux_map(fm.flux_map_from_constants(PAPER), maps)
    fe = ("--set", "plant=fe", "--set", f"fe_maps={maps}")
    r = cli("tables", *fe, "--out", tmp_path / "t")
    assert r.returncode == 0, r.stderr
    assert "table6: skipped Ldq+20%, Ldq-20%, psi_f-10%, combined: plant=fe" in r.stdout
    t6 = (tmp_path / "t" / "table6.csv").read_text().splitlines()
    assert [line.split(",")[0] for line in t6[1:]] == ["nominal", "Rs+20%", "Rs-20%", "J+50%"]
    nominal = float(t6[1].split(",")[2])
    assert nominal == pytest.approx(tables.table6(PAPER).loc["nominal", "matched_drop_rpm"],
                                    rel=1e-9)
    r = cli("sweep", *fe, "--speed-scales", "0.8:1.2:2", "--current-scales", "1:1:1",
            "--out", tmp_path / "s.csv")
    assert r.returncode == 0 and '"valid": 2' in r.stdout, r.stderr
    r = cli("map", *fe, "--speed-scales", "0.5:2:2", "--current-scales", "0.5:2:2",
            "--out", tmp_path / "m.csv")
    assert r.returncode == 0 and (tmp_path / "m.csv").exists(), r.stderr
    r = cli("worst-case", "--scheme", "matched", *fe, "--out", tmp_path / "w.json")
    assert r.returncode == 0, r.stderr
    assert "box: skipped Ldq, psi_f (kept Rs, J): plant=fe" in r.stdout
    r = cli("montecarlo", *fe, "--samples", "2", "--seed", "0", "--out", tmp_path / "mc.csv")
    assert r.returncode == 0 and '"skipped": "box: skipped Ldq, psi_f' in r.stdout, r.stderr
    header = (tmp_path / "mc.csv").read_text().splitlines()[0]
    assert header.startswith("sample,scheme,Rs,J,status,")
