"""Physics checks of the FE flux maps and the skew.

The maps are checked on the reduced grid of the session fixture
``fe_maps_reduced`` (tests/conftest.py, :data:`conftest.REDUCED_MAP`: 0.75 deg
rotor steps, elements twice the default's, 4 x 5 currents x 8 positions; about
5 s once, then a load from the cache), and the skew on tiny grids; about 13 s
in all when cold.  Each tolerance is just above what is
achieved there; the achieved value is in the comment.  The maps are
position-averaged (``.mean(axis=2)``) where a check holds in the mean only.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from conftest import REDUCED_MAP
from spmsm.fe import skew
from spmsm.fe.maps import COLUMNS, flux_maps, read_maps
from spmsm.fe.parameters import FEParams
from spmsm.fe.solver import build_problem
from spmsm.fe.study import no_load_sweep
from spmsm.model.parameters import PAPER


def cell_derivatives(maps) -> dict[str, np.ndarray]:
    """Position-averaged incremental inductances at the grid's cell centres
    (n_id - 1, n_iq - 1), H: each derivative the mean of the cell's two edge
    differences (second order at the centre, the same stencil for all)."""
    g = maps.grid
    psi_d, psi_q = maps.psi_d.mean(2), maps.psi_q.mean(2)
    did, diq = np.diff(g.i_d)[:, None], np.diff(g.i_q)[None, :]

    def along_iq(f):
        return 0.5 * ((f[:-1, 1:] - f[:-1, :-1]) + (f[1:, 1:] - f[1:, :-1])) / diq

    def along_id(f):
        return 0.5 * ((f[1:, :-1] - f[:-1, :-1]) + (f[1:, 1:] - f[:-1, 1:])) / did

    return {"Ldd": along_id(psi_d), "Ldq": along_iq(psi_d), "Lqd": along_id(psi_q),
            "Lqq": along_iq(psi_q)}


def test_grid_covers_the_current_limit_and_is_sorted(fe_maps_reduced):
    """The grid spans -iq_max .. 0.5 iq_max on i_d and +-1.2 iq_max on i_q,
    60 deg electrical of positions from 0, and the table is i_d-major, then
    i_q, then theta (no solve: the fixture's)."""
    g = fe_maps_reduced.grid
    iq_max = PAPER.motor.iq_max
    assert math.isclose(g.iq_max, iq_max)
    assert np.allclose([g.i_d[0], g.i_d[-1]], [-iq_max, 0.5 * iq_max])
    assert np.allclose([g.i_q[0], g.i_q[-1]], [-1.2 * iq_max, 1.2 * iq_max])
    assert np.allclose(g.theta_e_deg, 7.5 * np.arange(8))
    rows = fe_maps_reduced.table()
    assert rows.shape == (4 * 5 * 8, len(COLUMNS))
    cube = rows.reshape(4, 5, 8, 6)
    assert np.array_equal(cube[:, 0, 0, 0], g.i_d) and np.array_equal(cube[0, :, 0, 1], g.i_q)
    assert np.array_equal(cube[0, 0, :, 2], g.theta_e_deg)
    assert np.array_equal(cube[..., 3], fe_maps_reduced.psi_d)


def test_reciprocity(fe_maps_reduced):
    """d psi_d / d i_q = d psi_q / d i_d (the dq co-energy's mixed second
    derivative), position-averaged, at every cell centre.  About 5 s with the
    fixture, nothing after it.  What remains is the finite differences'
    truncation on a grid of 0.5 iq_max x 0.6 iq_max cells in saturating iron:
    achieved 0.34 % of the mean d psi_d/d i_d (the cross terms themselves are
    up to 0.5 mH, 8 % of it, so the check is not of two zeros)."""
    L = cell_derivatives(fe_maps_reduced)
    ref = L["Ldd"].mean()
    assert np.abs(L["Ldq"]).max() > 0.05 * ref                  # cross-saturation is there
    assert np.abs(L["Ldq"] - L["Lqd"]).max() < 0.005 * ref       # achieved 0.0034


def test_mean_torque_is_eq7_of_the_mean(fe_maps_reduced):
    """The position-mean Arkkio torque equals 1.5 p (psi_d i_q - psi_q i_d)
    position-averaged (Eq. 7), at every current.  It holds only in the mean:
    T = 1.5 p (psi_d i_q - psi_q i_d) + dW'(i_d, i_q, theta)/d theta_m, and the
    co-energy's derivative (cogging and ripple, up to 2.2 N m here) averages to
    zero over a period.  What remains is the rough mesh's Arkkio error (0.56 %
    against virtual work at rated current, 0.006 % on the default mesh) and
    the ripple's harmonics that 8 positions alias into the mean.  No solve:
    the fixture's.  Achieved 0.93 % of the largest mean torque."""
    m = fe_maps_reduced
    ID, IQ = np.meshgrid(m.grid.i_d, m.grid.i_q, indexing="ij")
    p = PAPER.motor.p
    T_mean = m.torque.mean(2)
    T_eq7 = 1.5 * p * (m.psi_d * IQ[..., None] - m.psi_q * ID[..., None]).mean(2)
    pointwise = np.abs(m.torque - 1.5 * p * (m.psi_d * IQ[..., None]
                                             - m.psi_q * ID[..., None])).max()
    scale = np.abs(T_mean).max()
    assert pointwise > 0.05 * scale                     # the ripple that averages out
    assert np.abs(T_mean - T_eq7).max() < 0.012 * scale  # achieved 0.0093


def test_no_load_psi_d_is_the_calibrated_psi_f(fe_maps_reduced):
    """At i_d = i_q = 0 the position-mean psi_d is the calibration's psi_f
    (0.32 Wb) and psi_q is 0.  At every rotor step the mean is exact to 1e-13;
    the 8 positions alias the flux linkage's 47th/49th harmonics into it:
    achieved -6.6e-5 relative, psi_q 1e-11 Wb.  No solve: the fixture's."""
    m = fe_maps_reduced
    i0, j0 = list(m.grid.i_d).index(0.0), list(m.grid.i_q).index(0.0)
    psi_f = PAPER.motor.psi_f
    assert abs(m.psi_d[i0, j0].mean() / psi_f - 1) < 1e-4
    assert abs(m.psi_q[i0, j0].mean()) < 1e-8 * psi_f


def test_symmetry_in_iq(fe_maps_reduced):
    """Mirroring the machine about the d axis turns (i_d, i_q, theta) into
    (i_d, -i_q, -theta): after averaging over the positions psi_q and T are
    odd in i_q, psi_d even.  No solve: the fixture's.  Achieved 3e-10 of the
    largest value (solver tolerance: the mesh is built symmetric), and
    position by position (theta -> -theta) 1.2e-9."""
    m = fe_maps_reduced
    pq, pd, T = m.psi_q.mean(2), m.psi_d.mean(2), m.torque.mean(2)
    assert np.abs(pq + pq[:, ::-1]).max() < 1e-8 * np.abs(pq).max()
    assert np.abs(pd - pd[:, ::-1]).max() < 1e-8 * np.abs(pd).max()
    assert np.abs(T + T[:, ::-1]).max() < 1e-8 * np.abs(T).max()
    n = m.grid.shape[2]
    mirrored = m.psi_q[:, ::-1][:, :, (-np.arange(n)) % n]
    assert np.abs(m.psi_q + mirrored).max() < 1e-8 * np.abs(m.psi_q).max()


# -- skew ------------------------------------------------------------------------------

def test_skew_factors():
    """The analytic factors: sin(x)/x, the n-slice mean of phasors tends to it,
    both 0 for one cogging period with n >= 2 slices, the n-th harmonic kept."""
    a = math.radians(15.0)
    assert skew.skew_factor(24, 0.0) == 1.0
    assert math.isclose(skew.skew_factor(12, a), math.sin(math.pi / 2) / (math.pi / 2))
    assert abs(skew.skew_factor(24, a)) < 1e-15 and abs(skew.skew_factor_slices(24, a, 5)) < 1e-15
    assert math.isclose(skew.skew_factor_slices(5 * 24, a, 5), 1.0)
    assert abs(skew.skew_factor_slices(12, a, 400) - skew.skew_factor(12, a)) < 1e-5


def cogging_harmonic(pb, nl, m: int = 1) -> complex:
    """The cogging torque's m-th harmonic (24 m cycles per revolution; m = 1
    the fundamental, period 15 deg mech), N m, from a no-load sweep."""
    theta = nl.k * pb.step
    return complex(2 * np.mean(nl.torque * np.exp(-1j * 24 * m * theta)))


def test_skew_lowers_cogging_by_the_slices_factor():
    """Skew by one cogging period (15 deg mech, 5 slices at -6, -3, 0, 3, 6
    deg): the cogging fundamental falls by the 5-slice factor, 0 (achieved
    2.6e-11 of the unskewed 0.53 N m; p-p 3.51 -> 0.041 N m on this mesh);
    by half a period (7.5 deg: -3 .. 3 deg) by the 5-slice factor 0.6472, not
    the continuous 0.6366 (achieved 8.5e-11 from the former, 1.7 % from the
    latter: what 5 slices allow).  The no-load sweeps shift one solution
    sweep per slice; the explicit multi-slice solve at one position (5
    solves) gives the same torque (achieved 3.5e-9 N m).  The 2nd-4th cogging
    harmonics vanish too and the 5th stays whole (factor 1): the residual
    cogging the 5 slices allow (on the default mesh 0.116 of 2.48 N m p-p, all
    of it the 5th harmonic's 0.058 N m amplitude).  The reduced mesh,
    3 sweeps of 40-56 steps: 2 s."""
    base = FEParams(band_steps=120, mesh_scale=2.0)
    out = {}
    for deg in (0.0, 15.0, 7.5):
        pb = build_problem(base.updated(skew_deg=deg), 2)
        nl = no_load_sweep(pb)
        out[deg] = (pb, nl, cogging_harmonic(pb, nl))
    c0 = abs(out[0.0][2])
    assert c0 > 0.2                                            # 0.53 N m unskewed
    a15, a75 = math.radians(15.0), math.radians(7.5)
    assert abs(out[15.0][2]) < 1e-9 * c0 + abs(skew.skew_factor_slices(24, a15, 5)) * c0
    ratio = out[7.5][2] / out[0.0][2]
    assert abs(ratio - skew.skew_factor_slices(24, a75, 5)) < 1e-9
    assert abs(ratio.real / skew.skew_factor(24, a75) - 1) > 0.01   # the slices' own error
    pb, nl, _ = out[15.0]
    pb0, nl0, _ = out[0.0]
    for m in (2, 3, 4, 5):            # 5 slices keep only every 5th harmonic, whole
        ratio_m = abs(cogging_harmonic(pb, nl, m)) / abs(cogging_harmonic(pb0, nl0, m))
        assert abs(ratio_m - skew.skew_factor_slices(24 * m, a15, 5)) < 1e-8
    k = 7
    sols = skew.solve_slices(pb, k)
    assert abs(skew.torque(pb, sols) - nl.torque[k]) < 1e-6


SMALL = dict(band_steps=60, load_positions=4, mesh_scale=2.0, map_n_id=4, map_n_iq=3)
"""A 4 x 3 current grid on 1.5 deg rotor steps with elements twice the default's."""


def _skewed_small():
    """The 15 deg, 5-slice FE map on :data:`SMALL` x 5 positions (300 solves,
    about 6 s once, through the results cache so both skew tests share it)."""
    from spmsm.studies import cache
    return cache.flux_maps(PAPER, FEParams(**SMALL, map_n_theta=5, skew_deg=15.0), workers=1)


def test_the_skew_of_a_map_is_the_fe_multi_slice_skew():
    """:func:`spmsm.model.skewed_map.skewed` (slices as the unskewed map turned
    and shifted) against the FE model's own multi-slice solution under load:
    on the same 4 x 3 current grid, at the FE map's five positions (exact
    nodes of the unskewed map's 20, so no interpolation in theta), psi_d,
    psi_q and T agree to 0.29 % of their largest value (achieved 0.25 %,
    0.27 %, 0.23 %; what remains is the bilinear interpolation in current of
    the turned currents on this coarse grid).  The unskewed map: 240 solves,
    about 6 s."""
    from spmsm.model.flux_map import flux_map_from_table
    from spmsm.model.skewed_map import skewed
    from spmsm.studies import cache
    fe_sk = _skewed_small()
    un = cache.flux_maps(PAPER, FEParams(**SMALL, map_n_theta=20), workers=1)
    m = skewed(flux_map_from_table(un.table()), 15.0, 5, PAPER.motor.p)
    nodes = [int(np.argmin(np.abs(m.theta_e_deg - t))) for t in fe_sk.grid.theta_e_deg]
    assert np.allclose(m.theta_e_deg[nodes], fe_sk.grid.theta_e_deg, atol=1e-9)
    for ours, fe in ((m.psi_d_Wb, fe_sk.psi_d), (m.psi_q_Wb, fe_sk.psi_q), (m.T_Nm, fe_sk.torque)):
        assert np.abs(ours[:, :, nodes] - fe).max() < 0.0029 * np.abs(fe).max()
    # and the test can tell: the unskewed map differs from the skewed FE by far more
    flat = flux_map_from_table(un.table())
    assert np.abs(flat.T_Nm[:, :, nodes] - fe_sk.torque).max() > 0.02 * np.abs(fe_sk.torque).max()


def test_skewed_map_solves_the_slices_under_load():
    """The skewed map's own path (each point 5 slices solved with the currents
    on, not shifted): with 15 deg of skew the no-load psi_d is the 5-slice
    factor of the fundamental (0.98906, 2 cycles per revolution) times psi_f
    (achieved -1.8e-4 relative: 5 positions alias the slot harmonics into the
    mean), the mean torque is still Eq. 7 of the mean (achieved 0.13 % of the
    largest) and psi_q odd in i_q (2e-11 Wb).  A 4 x 3 x 5 grid on 1.5 deg
    steps and elements twice the default's, 300 solves: 6 s."""
    m = _skewed_small()
    assert m.skew["slice_offsets_deg"] == [-6.0, -3.0, 0.0, 3.0, 6.0]
    g = m.grid
    i0, j0 = list(g.i_d).index(0.0), list(g.i_q).index(0.0)
    k_sk = skew.skew_factor_slices(PAPER.motor.p, math.radians(15.0), 5)
    assert 1 - k_sk > 0.01                                   # the check can tell skew apart
    assert abs(m.psi_d[i0, j0].mean() / (k_sk * PAPER.motor.psi_f) - 1) < 3e-4
    ID, IQ = np.meshgrid(g.i_d, g.i_q, indexing="ij")
    T_eq7 = 1.5 * PAPER.motor.p * (m.psi_d * IQ[..., None] - m.psi_q * ID[..., None]).mean(2)
    T_mean = m.torque.mean(2)
    assert np.abs(T_mean - T_eq7).max() < 0.002 * np.abs(T_mean).max()
    pq = m.psi_q.mean(2)
    assert np.abs(pq + pq[:, ::-1]).max() < 1e-8 * np.abs(pq).max()


# -- the command line ------------------------------------------------------------------

TINY = ["--set", "band_steps=72", "--set", "load_positions=4", "--set", "mesh_scale=2",
        "--set", "map_n_id=2",
        "--set", "map_n_iq=3", "--set", "map_n_theta=3"]
"""A 2 x 3 x 3 grid on the roughest mesh (1.25 deg steps): 18 solves."""


def test_fe_maps_command_writes_the_contract(tmp_path, cli):
    """``fe-maps --out`` writes flux_map.csv with exactly the contract's
    columns, one row per point in order, and fe_maps.json with the grid, turns,
    skew, inputs and times; two worker processes give the same numbers as one
    (each i_d row is its own chain of warm starts).  Two tiny runs: 3 s."""
    out = tmp_path / "maps"
    r = cli("fe-maps", "--out", out, "--workers", "2", *TINY)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["fe_maps.json", "flux_map.csv"]
    header = (out / "flux_map.csv").read_text(encoding="utf-8").splitlines()[0]
    assert header == "id_A,iq_A,theta_e_deg,psi_d_Wb,psi_q_Wb,T_Nm"
    rows, meta = read_maps(out)
    assert rows.shape == (18, 6) and meta["grid"]["shape"] == [2, 3, 3]
    assert np.allclose(rows[:, 0].reshape(2, 3, 3)[:, 0, 0], meta["grid"]["id_A"], rtol=1e-9)
    assert meta["skew"]["skew_deg"] == 0 and meta["inputs"]["fe"]["band_steps"] == 72
    assert meta["turns_per_phase"] > 0 and meta["timing_s"]["maps_s"] > 0
    assert meta["inputs"]["motor"]["psi_f"] == PAPER.motor.psi_f
    one = flux_maps(PAPER, FEParams(band_steps=72, load_positions=4, mesh_scale=2, map_n_id=2,
                                    map_n_iq=3,
                                    map_n_theta=3), workers=1)
    assert np.allclose(rows, one.table(), rtol=1e-9, atol=1e-12)


def test_write_maps_is_all_or_nothing(fe_maps_reduced, tmp_path, monkeypatch):
    """A failure while writing (here: the JSON) leaves neither file and no
    temporary folder; a second write replaces both.  No solve: the fixture's."""
    from spmsm.fe import maps

    def fail(value):
        raise OSError("disk full")

    out = tmp_path / "maps"
    monkeypatch.setattr(maps, "_json_ready", fail)
    with pytest.raises(OSError):
        maps.write_maps(fe_maps_reduced, out)
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    maps.write_maps(fe_maps_reduced, out)
    maps.write_maps(fe_maps_reduced, out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["maps"]
    rows, meta = read_maps(out)
    assert np.allclose(rows, fe_maps_reduced.table(), rtol=1e-9, atol=1e-12)


def test_fe_maps_bench_prints_times(cli):
    """``fe-maps --bench`` prints the step times as JSON (no file).  1 s."""
    r = cli("fe-maps", "--bench", "--workers", "1", *TINY)
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert {"mesh_s", "no_load_calibration_s", "maps_s", "total_s", "grid"} <= set(doc)


@pytest.mark.parametrize("assignment, words", [
    ("map_id_min=-0.5", "map_id_min"),         # i_d does not reach -iq_max
    ("map_iq_max=0.9", "map_iq_max"),          # i_q does not reach iq_max
    ("map_n_theta=7", "map_n_theta"),          # not whole rotor steps
    ("map_n_iq=1", "map_n_iq"),
    ("skew_slices=0", "skew_slices"),
    ("skew_deg=-1", "skew_deg"),
    ("skew_deg=1", "skew_deg"),                # offsets of 0.4 deg: not whole 0.25 deg steps
])
def test_fe_maps_bad_input_exit_2_one_line_no_files(tmp_path, cli, assignment, words):
    """Bad input: exit 2, one line naming the parameter, no files.  Before
    anything is meshed: milliseconds each."""
    out = tmp_path / "out"
    r = cli("fe-maps", "--out", out, "--set", assignment)
    assert r.returncode == 2
    err = r.stderr.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    assert not out.exists() or not any(out.iterdir())


def test_fe_rejects_bad_skew_too(tmp_path, cli):
    """``fe`` takes the skew names with the same rules.  Milliseconds."""
    r = cli("fe", "--out", tmp_path / "o", "--set", "skew_slices=0")
    assert r.returncode == 2 and "skew_slices" in r.stderr


def test_a_scheduler_that_cannot_be_reached_is_one_line_and_exit_2(cli):
    """``fe-maps --scheduler`` with nobody listening: one line naming the
    option, exit status 2, no file written."""
    import socket
    with socket.socket() as s:                          # a free port, then closed
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    got = cli("fe-maps", "--bench", "--set", "band_steps=120", "--set", "mesh_scale=2.0",
              "--set", "map_n_id=2", "--set", "map_n_iq=3", "--set", "map_n_theta=4",
              "--scheduler", f"tcp://127.0.0.1:{port}")
    assert got.returncode == 2, got.stderr
    lines = got.stderr.strip().splitlines()
    assert len(lines) == 1 and "option 'scheduler'" in lines[0] and str(port) in lines[0]
