"""Physics checks of the open finite-element model (spmsm.fe).

Each tolerance is the stated target, or just above what is achieved; the achieved
values are in the comments.  Coarse meshes where the check allows: the
default model is solved once (``default``), a check that needs only part of
the study runs only that part.
"""

from __future__ import annotations

import math

import numpy as np
import matplotlib
import pytest

from helpers import assert_all_book_style

from spmsm.cli import main
from spmsm.fe import post
from spmsm.fe.geometry import Radii
from spmsm.fe.materials import check_bh
from spmsm.fe.parameters import FEParams, fe_from_flat, inputs_from_values, read_inputs
from spmsm.fe.solver import (build_problem, full_matrix_own, linear_stiffness_skfem, solve)
from spmsm.fe.study import (back_emf, calibrate, cogging, no_load_sweep, phase_currents,
                             run_fe)
from spmsm.model.parameter_files import load_parameters
from spmsm.model.parameters import PAPER, ParameterError
from spmsm.model.rated import rated_torque

COARSE = {"band_steps": 180}
"""Half the default's band steps (0.5 deg), the default element sizes."""
ROUGH = {"band_steps": 72, "mesh_scale": 2.0}
"""The fewest band steps the sweep allows (1.25 deg) and elements twice the
default's: for checks of identities that hold on any mesh, not of accuracy."""


@pytest.fixture(scope="module")
def default():
    """The default model's full check (about 10 s)."""
    return run_fe(PAPER, FEParams())


@pytest.fixture(scope="module")
def coarse_problem():
    return build_problem(FEParams(**COARSE), 2)


def no_load_results(fe: FEParams, turns: float) -> tuple[float, float]:
    """psi_f (Wb, Eq. 3 from the back-EMF) and cogging peak-to-peak (N m)
    of the paper's motor with ``turns`` series turns per phase: the no-load
    part of :func:`run_fe` alone, the same steps in the same order."""
    motor = PAPER.motor
    pb = build_problem(fe, motor.p)
    nl = no_load_sweep(pb)
    cal = calibrate(pb, nl, motor.psi_f, turns)
    return (back_emf(pb, nl, cal, motor.n_N)["psi_f_Wb"],
            cogging(pb, nl, rated_torque(motor))["pp_Nm"])


# -- closed form: slotless stator, radially magnetised surface magnets ---------------
def zhu_radial_br(fe: FEParams, p: int, r: float, harmonic_n: int = 1) -> float:
    """Amplitude of the (n p)-th harmonic of B_r at radius r in the air gap
    of a slotless machine with infinitely permeable rotor core and stator
    (scalar potential, radial magnetisation; Zhu et al., IEEE Trans. Magn.
    29(1), 1993, solved here per harmonic as a 4x4 linear system)."""
    R = Radii.of(fe)
    mu0 = 4e-7 * math.pi
    n = harmonic_n
    k = n * p
    M = 4 / (n * math.pi) * fe.Br / mu0 * math.sin(n * math.pi * fe.pole_arc / 2)
    mr = fe.mu_rec
    a = M / (mr * (1 - k ** 2))                   # particular solution a r cos(k theta)
    Rr, Rm, Rs = R.r_r, R.r_m, R.r_si
    # unknowns: phi_I = A r^k + B r^-k (air), phi_II = C r^k + D r^-k + a r (magnet)
    Mat = np.array([
        [Rs ** k, Rs ** -k, 0, 0],
        [0, 0, Rr ** k, Rr ** -k],
        [Rm ** k, Rm ** -k, -Rm ** k, -Rm ** -k],
        [-k * Rm ** (k - 1), k * Rm ** (-k - 1), mr * k * Rm ** (k - 1),
         -mr * k * Rm ** (-k - 1)],
    ])
    rhs = np.array([0, -a * Rr, a * Rm, -mr * a + M])
    A, B, _, _ = np.linalg.solve(Mat, rhs)
    return abs(-mu0 * k * (A * r ** (k - 1) - B * r ** (-k - 1)))


def test_slotless_gap_field_matches_closed_form():
    fe = FEParams(slotless=True, mu_iron=1e6, **COARSE)
    pb = build_problem(fe, 2)
    sol = solve(pb, 0)
    th, br = post.gap_radial_b(pb, sol)
    fe_b1 = abs(post.harmonic(th, br, 2))
    ref = zhu_radial_br(fe, 2, Radii.of(fe).r_a)
    err = abs(fe_b1 / ref - 1)
    assert err < 3e-4                      # target: 1 %; achieved 1.7e-4


# -- cogging: symmetry, period, mean -------------------------------------------------
def test_cogging_symmetry_period_and_mean(default):
    cog = default.cog
    T, pp = cog["torque_Nm"], cog["pp_Nm"]
    n = len(T)
    assert n >= 60 and math.isclose(cog["period_deg"], 15.0)
    # magnet centre on a tooth centre (0) and on a slot centre (half period): T = 0
    # target: 1 % of p-p; achieved 1e-13 and 2e-11 of p-p (solver tolerance level)
    assert abs(T[0]) < 1e-6 * pp and abs(T[n // 2]) < 1e-6 * pp
    sweep = cog["sweep_torque_Nm"]
    assert np.max(np.abs(sweep[:n] - sweep[n:2 * n])) < 1e-6 * pp  # achieved 7e-13 pp
    assert abs(cog["mean_Nm"]) < 1e-6 * pp                          # achieved 4e-11 pp
    # odd about the symmetric positions: T(-theta) = -T(theta)
    assert np.max(np.abs(T[1:] + T[1:][::-1])) < 1e-6 * pp         # achieved 2e-9 pp


def test_calibration_and_torque_constant(default):
    s = default.scalars
    assert math.isclose(s["psi_f_Wb"], PAPER.motor.psi_f, rel_tol=1e-9)
    # FE torque at rated i_q vs Eq. 7: achieved -0.36 %
    assert abs(s["torque_vs_eq7_pct"]) < 0.5
    # d-axis found: psi_q at no load ~ 0
    assert abs(default.inductance["psi_q0"]) < 2e-3 * abs(default.inductance["psi_d0"])  # 7e-4


def test_arkkio_matches_virtual_work_at_rated_current(default):
    assert default.vw["difference_pct"] < 0.02      # target: 2 %; achieved 0.006 %


# -- symmetry: the 90-degree sector against the 180-degree model ---------------------
def test_sector_matches_half_machine():
    pb1, pb2 = (build_problem(FEParams(sector_poles=n, **ROUGH), 2) for n in (1, 2))
    nl1, nl2 = no_load_sweep(pb1), no_load_sweep(pb2)
    c1, c2 = calibrate(pb1, nl1, 0.32, 1.0), calibrate(pb2, nl2, 0.32, 1.0)
    # target: 0.5 % and 3 %; achieved 1e-14 and 5e-14 (1e-14 and 4e-13 on COARSE): the
    # 180-degree mesh is the same mirrored pieces, so this checks the anti-periodic
    # constraints and the band's wrap, on any mesh
    assert abs(c1.psi1_per_turn / c2.psi1_per_turn - 1) < 1e-9
    g1, g2 = cogging(pb1, nl1, 9.55), cogging(pb2, nl2, 9.55)
    assert abs(g1["pp_Nm"] / g2["pp_Nm"] - 1) < 1e-9


# -- mesh refinement ------------------------------------------------------------------
def test_mesh_refinement_moves_results_little(default):
    # every element 0.7 x smaller (the band's node spacing stays 0.25 deg), the default
    # model's turns; only the no-load sweep, which is all that psi_f and cogging need
    psi_f, cogging_pp = no_load_results(FEParams(mesh_scale=0.7),
                                        default.scalars["turns_per_phase"])
    # target: 0.5 % and 5 %; achieved 0.02 % and 0.5 %
    assert abs(psi_f / default.scalars["psi_f_Wb"] - 1) < 5e-4
    assert abs(cogging_pp / default.scalars["cogging_pp_Nm"] - 1) < 0.01


# -- turns and energy -------------------------------------------------------------------
def test_flux_linkage_exactly_proportional_to_turns(coarse_problem):
    pb = coarse_problem
    i = phase_currents(0.0, 10.0, 0.3)
    s1 = solve(pb, 3, i, 100.0)
    s2 = solve(pb, 3, i / 2, 200.0)                 # same ampere-turns, same field
    psi1, psi2 = post.flux_linkage(pb, s1, 100.0), post.flux_linkage(pb, s2, 200.0)
    assert np.allclose(psi2, 2 * psi1, rtol=1e-12, atol=0)         # achieved exact


def test_linear_inductance_from_flux_linkage_equals_energy():
    fe = FEParams(mu_iron=1000.0, **COARSE)
    pb = build_problem(fe, 2)
    i, N = 2.0, 100.0
    s = solve(pb, 7, (i, 0.0, 0.0), N, magnets=0.0)
    L_psi = post.flux_linkage(pb, s, N)[0] / i
    L_W = 2 * post.stored_energy_linear(pb, s) / i ** 2
    assert abs(L_psi / L_W - 1) < 1e-9             # target: 1 %; achieved 2e-14


def test_own_assembly_matches_scikit_fem(coarse_problem):
    pb = coarse_problem
    nu = pb.nu_lin * (1 + np.arange(pb.mesh.n_tris) % 3)
    K1, K2 = full_matrix_own(pb, nu), linear_stiffness_skfem(pb, nu)
    assert abs(K1 - K2).max() < 1e-12 * abs(K2).max()             # achieved 3e-14


# -- parameters and the command line --------------------------------------------------------
@pytest.mark.parametrize("assignment, words", [
    ("Dsi=0.2", "Dsi"), ("magnet_thickness=0.03", "room"), ("tooth_width=0", "tooth_width"),
    ("tooth_width=0.012", "tooth_width"), ("slots=25", "slots"), ("gap=-0.001", "gap"),
    ("Br=0", "Br"), ("band_steps=100", "band_steps"), ("no_such=1", "no_such"),
])
def test_bad_input_exit_2_one_line_no_files(tmp_path, capsys, assignment, words):
    out = tmp_path / "out"
    assert main(["fe", "--out", str(out), "--set", assignment]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err
    assert not out.exists() or not any(out.iterdir())


def test_bh_table_must_increase():
    with pytest.raises(ParameterError, match="increase"):
        check_bh(np.array([0.0, 10.0, 5.0]), np.array([0.0, 0.5, 1.0]))


def test_fe_names_are_validated():
    with pytest.raises(ParameterError, match="magnetisation"):
        fe_from_flat({"magnetisation": "axial"})
    assert fe_from_flat({"turns_per_phase": "None"}).turns_per_phase is None


def test_read_inputs_file_then_sets(tmp_path):
    path = tmp_path / "motor_fe.yaml"
    path.write_text("Rs: 2.0\nband_steps: 180\ngap: 6e-4\n", encoding="utf-8")
    params, fe = read_inputs(path, {"band_steps": "144"})            # --set wins
    assert (params.motor.Rs, fe.band_steps, fe.gap) == (2.0, 144, 6e-4)
    assert read_inputs(None) == (PAPER, FEParams())
    with pytest.raises(ParameterError, match="band_steps"):           # FE rules, for p
        inputs_from_values({"band_steps": 100})
    with pytest.raises(ParameterError, match="no_such"):
        read_inputs(path, {"no_such": 1})


def test_fe_command_writes_files_tables_accepts(tmp_path):
    out = tmp_path / "fe"
    rc = main(["fe", "--out", str(out), "--set", "band_steps=72", "--set", "load_positions=4",
               "--set", "inductance_points=2"])
    assert rc == 0
    names = {p.name for p in out.iterdir()}
    assert names == {"fe_params.yaml", "fe_results.json", "cogging.csv", "back_emf.csv",
                     "inductance.csv"}
    params = load_parameters(out / "fe_params.yaml")
    assert math.isclose(params.motor.psi_f, 0.32, rel_tol=1e-5)
    assert 1e-3 < params.motor.Ld < 0.1
    import pandas as pd
    assert list(pd.read_csv(out / "cogging.csv").columns) == ["angle_mech_deg", "torque_Nm"]
    assert list(pd.read_csv(out / "back_emf.csv").columns) == ["angle_elec_deg", "e_a_V",
                                                                "e_b_V", "e_c_V"]
    assert list(pd.read_csv(out / "inductance.csv").columns) == ["axis", "i_A", "Ld_H", "Lq_H",
                                                                  "psi_d_Wb", "psi_q_Wb"]


def test_fe_figures_have_the_book_style(default):
    """The FE chapter's six figures at the book's width, text size, and with
    no legend over data (reuses the module's default check; about 3 s)."""
    from spmsm.report import figures
    from spmsm.report import figures_fe

    with matplotlib.rc_context(figures.BOOK_STYLE):
        figs = [fn(default) for fn in (figures_fe.mesh_figure, figures_fe.field_figure,
                                       figures_fe.emf_figure, figures_fe.cogging_figure,
                                       figures_fe.inductance_figure,
                                       figures_fe.load_torque_figure)]
        assert_all_book_style(figs)
