"""The steady-state operating envelope the SPMSM closed
form against the numerical maximisation, the limits binding where the
region says, continuity at the base speed, P = T omega, the flux-map
envelope against the dq one, and the ``envelope`` command.

About 4 s in all when the reduced FE maps are cached (``fe_maps_reduced``,
tests/conftest.py: 5 s more the first time).  Each tolerance is just above
what is achieved; the achieved value is in the comment.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from spmsm.model import envelope as E
from spmsm.model.flux_map import flux_map_from_constants, flux_map_from_table
from spmsm.model.parameters import PAPER, ParameterError
from spmsm.model.rated import torque_constant

MTPV_MOTOR = {"Ld": 0.02, "Lq": 0.02}
"""Inductances of 20 mH put psi_f/L = 16 A below iq_max = 19.9 A: the
envelope then has an MTPV region and no maximum speed."""
SPEEDS = ("n_base_rpm", "n_base_rated_rpm", "n_rated_max_rpm", "n_max_rpm")
TORQUE_TOL = 1e-12
"""Numerical against closed form, of the peak torque (achieved 5e-14 for the
paper's motor, 3e-13 with MTPV); the target is 0.5 %."""
SPEED_TOL = 1e-12
"""Base, rated and maximum speeds, relative (achieved 1.3e-13)."""
LIMIT_TOL = 1e-12
"""A binding limit is met with equality to this fraction (achieved 5e-13)."""


@pytest.fixture(scope="module")
def paper_pair():
    """Closed form and numerical envelope of the paper's motor on the same
    speeds (0.4 s)."""
    cf = E.closed_form_envelope(PAPER)
    return cf, E.numerical_envelope(PAPER, speeds_rpm=cf.column("n_rpm"))


def _speeds_rel_error(a: E.Envelope, b: E.Envelope) -> float:
    out = 0.0
    for k in SPEEDS:
        x, y = getattr(a, k), getattr(b, k)
        out = max(out, 0.0 if x == y else abs(x - y) / abs(x))
    return out


@pytest.mark.parametrize("values", [{}, MTPV_MOTOR], ids=["paper", "mtpv"])
def test_numerical_envelope_matches_the_closed_form(values):
    """The constrained maximisation finds the closed form's torque, currents,
    regions and speeds (0.4 s per motor)."""
    params = PAPER.updated(values)
    cf = E.closed_form_envelope(params)
    nm = E.numerical_envelope(params, speeds_rpm=cf.column("n_rpm"))
    assert E.torque_error(cf, nm) < TORQUE_TOL
    assert _speeds_rel_error(cf, nm) < SPEED_TOL
    assert list(nm.column("region")) == list(cf.column("region"))
    seq = list(cf.column("region"))
    regions = [r for i, r in enumerate(seq) if i == 0 or r != seq[i - 1]]
    assert regions == (["constant_torque", "field_weakening", "mtpv"] if values else
                       ["constant_torque", "field_weakening"])
    assert math.isfinite(cf.n_max_rpm) == (not values)


@pytest.mark.parametrize("method", ["closed_form", "numerical"])
def test_each_point_meets_the_limits_with_equality_on_the_binding_one(paper_pair, method):
    """|i| <= iq_max and |u| <= Vdc/sqrt(3), |u| recomputed here from Eq. 5-6
    in steady state; the region's binding limits with equality, the other
    with room (free; the base-speed point has both)."""
    env = paper_pair[0] if method == "closed_form" else paper_pair[1]
    m = PAPER.motor
    u_max, I_max = m.Vdc / math.sqrt(3), m.iq_max
    for pt in env.points:
        w_e = m.p * pt.n_rpm * math.pi / 30
        u = math.hypot(m.Rs * pt.id_A - w_e * m.Lq * pt.iq_A,
                       m.Rs * pt.iq_A + w_e * (m.Ld * pt.id_A + m.psi_f))         # Eq. 5-6
        I = math.hypot(pt.id_A, pt.iq_A)
        assert abs(u - pt.u_V) <= LIMIT_TOL * u_max
        assert I <= I_max * (1 + LIMIT_TOL) and u <= u_max * (1 + LIMIT_TOL)
        if "current" in pt.binding:
            assert abs(I / I_max - 1) < LIMIT_TOL
        if "voltage" in pt.binding:
            assert abs(u / u_max - 1) < LIMIT_TOL
        elif pt.n_rpm < env.n_base_rpm:
            assert u < u_max * (1 - 1e-3)
        assert pt.T_max_Nm == pytest.approx(1.5 * m.p * m.psi_f * pt.iq_A, rel=1e-12)  # Eq. 7


def test_base_speed_is_the_voltage_limit_at_id_0():
    """The base speed at iq_max and at rated torque solve |u| = u_max at
    i_d = 0 with Rs; the textbook form (L i_q)^2 + psi_f^2 = (u_max/omega)^2
    and its maximum speed u_max/(psi_f - L I_max) with Rs = 0 (free)."""
    m = PAPER.motor
    u_max = m.Vdc / math.sqrt(3)
    cf = E.closed_form_envelope(PAPER)
    tb = E.closed_form_envelope(PAPER, neglect_Rs=True)
    for n, iq in ((cf.n_base_rpm, m.iq_max), (cf.n_base_rated_rpm, 9.55 / torque_constant(m))):
        w_e = m.p * n * math.pi / 30
        u = math.hypot(w_e * m.Lq * iq, m.Rs * iq + w_e * m.psi_f)                # Eq. 5-6
        assert u == pytest.approx(u_max, rel=1e-14)
    for n, iq in ((tb.n_base_rpm, m.iq_max), (tb.n_base_rated_rpm, 9.55 / torque_constant(m))):
        w_e = m.p * n * math.pi / 30
        assert (m.Ld * iq) ** 2 + m.psi_f ** 2 == pytest.approx((u_max / w_e) ** 2, rel=1e-14)
    w_max = m.p * tb.n_max_rpm * math.pi / 30
    assert w_max == pytest.approx(u_max / (m.psi_f - m.Ld * m.iq_max), rel=1e-14)
    assert tb.n_base_rpm > 1.15 * cf.n_base_rpm        # Rs I_max = 18 % of u_max: it matters


@pytest.mark.parametrize("method", ["closed_form", "numerical"])
def test_torque_is_continuous_at_the_base_speed(method):
    """Across the base speed by +-1e-6 of it the torque moves by 4e-12 of
    itself (the current circle leaves i_d = 0 at second order); the region
    changes there (0.1 s)."""
    n_b = E.closed_form_envelope(PAPER).n_base_rpm
    env = E.envelope(PAPER, speeds_rpm=[n_b * (1 - 1e-6), n_b, n_b * (1 + 1e-6)], method=method)
    T = env.column("T_max_Nm")
    assert abs(T[2] - T[0]) / T[1] < 1e-11
    assert list(env.column("region")) == ["constant_torque", "constant_torque",
                                          "field_weakening"]


def test_power_is_torque_times_speed_and_peaks_above_base(paper_pair):
    """P = T omega_m at every point; the power peaks in field weakening and
    the torque never rises with speed (free)."""
    for env in paper_pair:
        n, T, P = env.column("n_rpm"), env.column("T_max_Nm"), env.column("P_max_W")
        np.testing.assert_allclose(P, T * n * math.pi / 30, rtol=1e-14, atol=0)
        assert n[np.argmax(P)] > env.n_base_rpm
        assert np.all(np.diff(T) <= 1e-12 * T[0])
        assert abs(T[-1]) < 1e-12 * T[0]                                # achieved 3e-15
        # the numerical envelope on the closed form's speeds: its own maximum
        # speed is the closed form's to its root finder's last digits (5e-13)
        assert abs(n[-1] / env.n_max_rpm - 1) < 1e-12


def test_numerical_envelope_of_a_salient_motor_beats_a_dense_grid():
    """Ld != Lq (6 / 12 mH): at each speed the maximisation is at least the
    best feasible point of an 801 x 801 current grid and 200 001 points on
    the current circle, and within their resolution of it (3e-5, achieved
    2.2e-5); the reluctance torque lifts the standstill torque above
    K_t iq_max (0.6 s)."""
    params = PAPER.updated({"Ld": 0.006, "Lq": 0.012})
    env = E.numerical_envelope(params)
    m = E.steady_motor(params)
    g = np.linspace(-m.I_max_A, m.I_max_A, 801)
    D, Q = np.meshgrid(g, g)
    T = 1.5 * m.p * (m.psi_f_Wb * Q + (m.Ld_H - m.Lq_H) * D * Q)                   # Eq. 7
    inside = np.hypot(D, Q) <= m.I_max_A
    a = np.linspace(0.0, math.pi, 200_001)                      # and the current circle, finely
    Dc, Qc = m.I_max_A * np.cos(a), m.I_max_A * np.sin(a)
    D, Q, T = (np.concatenate([x[inside], y]) for x, y in
               ((D, Dc), (Q, Qc), (T, 1.5 * m.p * (m.psi_f_Wb * Qc + (m.Ld_H - m.Lq_H) * Dc * Qc))))
    assert env.points[0].T_max_Nm > 1.5 * m.p * m.psi_f_Wb * m.I_max_A
    for pt in env.points[:-3:4]:
        w_e = m.p * pt.n_rpm * math.pi / 30
        u = np.hypot(m.Rs_ohm * D - w_e * m.Lq_H * Q,
                     m.Rs_ohm * Q + w_e * (m.Ld_H * D + m.psi_f_Wb))                 # Eq. 5-6
        best = T[u <= m.u_max_V].max()
        assert best <= pt.T_max_Nm * (1 + 1e-12)
        assert best >= pt.T_max_Nm * (1 - 3e-5)


def test_flux_map_of_the_constants_gives_the_dq_envelope(paper_pair):
    """``flux_map_from_constants`` is Eq. 5-7 exactly on its grid (bilinear
    reproduces it), so its envelope is the dq one (achieved 8e-14 of the
    peak torque, speeds 2e-16; 0.2 s)."""
    cf, nm = paper_pair
    fe = E.numerical_envelope(PAPER, flux_map_from_constants(PAPER),
                              speeds_rpm=cf.column("n_rpm"))
    assert fe.plant == "fe"
    assert E.torque_error(nm, fe) < TORQUE_TOL
    assert _speeds_rel_error(nm, fe) < SPEED_TOL
    assert list(fe.column("region")) == list(nm.column("region"))


def test_reduced_fe_map_envelope_is_sane(fe_maps_reduced):
    """The FE motor on the reduced maps (0.5 s once the maps are cached):
    standstill torque within 5 % of K_t iq_max, constant torque then field
    weakening (psi_f/L above iq_max: no MTPV), a finite maximum speed, the
    limits met, P = T omega, and base and maximum speeds within 30 % of the
    dq constants' (the FE inductances are lower than Table 1's 8.2 mH)."""
    fmap = flux_map_from_table(fe_maps_reduced.table())
    env = E.envelope(PAPER, fmap)
    dq = E.closed_form_envelope(PAPER)
    m = PAPER.motor
    assert env.method == "numerical" and env.plant == "fe"
    assert env.points[0].T_max_Nm == pytest.approx(torque_constant(m) * m.iq_max, rel=0.05)
    regions = list(env.column("region"))
    k = regions.index("field_weakening")
    assert set(regions[:k]) == {"constant_torque"} and set(regions[k:]) == {"field_weakening"}
    assert math.isfinite(env.n_max_rpm) and env.n_base_rpm < env.n_rated_max_rpm < env.n_max_rpm
    for name in ("n_base_rpm", "n_max_rpm"):
        assert getattr(env, name) == pytest.approx(getattr(dq, name), rel=0.3)
    I = np.hypot(env.column("id_A"), env.column("iq_A"))
    assert np.all(I <= m.iq_max * (1 + 1e-9))
    assert np.all(env.column("u_V") <= env.u_max_V * (1 + 1e-9))
    np.testing.assert_allclose(env.column("P_max_W"),
                               env.column("T_max_Nm") * env.column("n_rpm") * math.pi / 30,
                               rtol=1e-14)


def test_bad_input_is_one_line():
    """The closed form refuses Ld != Lq; a speed beyond the maximum, a
    voltage that cannot drive I_max through Rs, an unknown method: one-line
    ParameterErrors (free)."""
    cases = [(lambda: E.closed_form_envelope(PAPER.updated({"Lq": 0.01})), "needs Ld = Lq"),
             (lambda: E.envelope(PAPER, speeds_rpm=[1e5]), "beyond the maximum speed"),
             (lambda: E.envelope(PAPER.updated({"Vdc": 90.0})), "at standstill"),
             (lambda: E.envelope(PAPER, method="magic"), "method must be one of")]
    for call, text in cases:
        with pytest.raises(ParameterError, match=text) as info:
            call()
        assert "\n" not in str(info.value)


def test_command_writes_the_csv_and_json(tmp_path, cli):
    """``envelope --out DIR`` writes envelope.csv with exactly the stated
    columns and envelope.json with the speeds and limits (0.5 s)."""
    r = cli("envelope", "--out", tmp_path / "env", "--set", "Vdc=600")
    assert r.returncode == 0, r.stderr
    lines = (tmp_path / "env" / "envelope.csv").read_text().splitlines()
    assert lines[0] == ",".join(E.COLUMNS)
    doc = json.loads((tmp_path / "env" / "envelope.json").read_text())
    expected = E.envelope(PAPER.updated({"Vdc": 600.0}))
    assert doc["plant"] == "dq" and doc["method"] == "closed_form"
    assert doc["n_base_rpm"] == pytest.approx(expected.n_base_rpm, rel=1e-12)
    assert doc["u_max_V"] == pytest.approx(600 / math.sqrt(3), rel=1e-15)
    assert len(lines) - 1 == len(expected.points)


@pytest.mark.parametrize("args, message", [
    (("--plant", "xx"), "invalid choice: 'xx'"),
    (("--set", "Vdc=90"), "at standstill"),
    (("--set", "plant=dq", "--plant", "fe"), "contradicts"),
])
def test_command_bad_input_exit_2_one_line_nothing_written(tmp_path, cli, args, message):
    """A bad option value, a motor the limits cannot drive, contradictory
    plants: exit 2, one line on stderr, no folder (free)."""
    out = tmp_path / "env"
    r = cli("envelope", "--out", out, *args)
    assert r.returncode == 2
    assert message in r.stderr and r.stderr.count("\n") == 1
    assert not out.exists()


def test_id_at_the_voltage_limit_is_the_envelope_s_and_zero_below_base(paper_pair):
    """For the envelope's i_q at each speed, the feedforward i_d of
    ``id_at_voltage_limit`` is the envelope's i_d (achieved 2.3e-14 A), and
    exactly 0 below the base speed (free)."""
    m = E.steady_motor(PAPER)
    for pt in paper_pair[0].points:
        w_e = m.p * pt.n_rpm * math.pi / 30
        i_d, reached = E.id_at_voltage_limit(m.Rs_ohm, m.Ld_H, m.Lq_H, m.psi_f_Wb, w_e,
                                             pt.iq_A, m.u_max_V)
        assert reached
        if pt.n_rpm < paper_pair[0].n_base_rpm:
            assert i_d == 0.0
        else:
            assert abs(i_d - pt.id_A) < 1e-13


@pytest.mark.parametrize("T_load", [0.0, 2.0, 9.55, 19.0, 19.2])
def test_load_limit_is_where_the_envelope_meets_the_load_line(T_load):
    """The highest speed that holds T_load + B omega (Eq. 8): the envelope's
    torque equals it there (achieved 1.3e-13 N m), the limiting constraint is
    the region's, and field weakening goes at least as far as the i_d = 0
    limit of ``studies.operating_limits`` where the current allows it; a
    load above K_t iq_max holds at no speed (closed form, free)."""
    from spmsm.studies.operating_limits import max_speed_rpm
    lim = E.load_limit(PAPER, T_load)
    w_m = lim.n_rpm * math.pi / 30
    Kt_Imax = torque_constant(PAPER.motor) * PAPER.motor.iq_max
    if T_load > Kt_Imax:
        assert lim.n_rpm == 0.0 and lim.binding == ("current",)
        return
    assert abs(lim.T_Nm - T_load - PAPER.motor.B * w_m) < 1e-12
    assert lim.binding == E.envelope(PAPER, speeds_rpm=[lim.n_rpm]).points[0].binding
    if lim.region == "field_weakening":
        assert lim.n_rpm > max_speed_rpm(PAPER, T_load)


def test_command_plant_fe_reads_the_fe_maps_folder(tmp_path, cli):
    """``--plant fe`` with ``fe_maps`` a folder of the constants' map gives
    the dq envelope's speeds as a flux-map envelope (0.5 s)."""
    from spmsm.model.flux_map_files import write_flux_map
    write_flux_map(flux_map_from_constants(PAPER), tmp_path / "maps")
    r = cli("envelope", "--out", tmp_path / "env", "--plant", "fe",
            "--set", f"fe_maps={tmp_path / 'maps'}")
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "env" / "envelope.json").read_text())
    dq = E.closed_form_envelope(PAPER)
    assert doc["plant"] == "fe" and doc["method"] == "numerical"
    for name in SPEEDS:
        assert doc[name] == pytest.approx(getattr(dq, name), rel=SPEED_TOL)


def test_the_map_flux_is_exact_on_a_bilinear_map_and_numpys_interpolant_to_the_last_bit():
    """On the flux map of a salient motor's constants, psi_d, psi_q and T of
    Eq. 7 are bilinear in (i_d, i_q), so the map's interpolant must give them
    to rounding inside the grid and beyond it (the edge cells extend
    linearly); and the compiled interpolant must be numpy's bilinear formula
    evaluated in the same order, bit for bit, whatever the input's shape."""
    params = PAPER.updated({"Lq": 0.012})
    fmap = flux_map_from_constants(params)
    flux, exact = E.map_flux(fmap), E.dq_flux(E.steady_motor(params))
    rng = np.random.default_rng(7)
    i_max = 1.5 * params.motor.iq_max
    i_d, i_q = rng.uniform(-i_max, i_max, (2, 40, 5))
    for got, want in zip(flux(i_d, i_q), exact(i_d, i_q)):
        assert got.shape == (40, 5)
        np.testing.assert_allclose(got, want, rtol=2e-13, atol=2e-13 * np.abs(want).max())

    mean = E.position_mean(fmap)
    gd, gq = mean.id_A, mean.iq_A
    hd, hq = gd[1] - gd[0], gq[1] - gq[0]
    cube = np.stack([mean.psi_d_Wb[..., 0], mean.psi_q_Wb[..., 0], mean.T_Nm[..., 0]])
    jd = np.clip(np.floor((i_d - gd[0]) / hd).astype(int), 0, gd.size - 2)
    jq = np.clip(np.floor((i_q - gq[0]) / hq).astype(int), 0, gq.size - 2)
    x, y = (i_d - gd[jd]) / hd, (i_q - gq[jq]) / hq
    numpy_formula = (cube[:, jd, jq] * ((1 - x) * (1 - y)) + cube[:, jd + 1, jq] * (x * (1 - y))
                     + cube[:, jd, jq + 1] * ((1 - x) * y) + cube[:, jd + 1, jq + 1] * (x * y))
    assert np.array_equal(np.stack(flux(i_d, i_q)), numpy_formula)
