"""Newton's method of the FE solver (spmsm.fe.solver) and the B-H curve it
differentiates (spmsm.fe.materials), the kept preconditioner, and the flux
maps' workers (spmsm.fe.maps: spawn-started processes, a Dask cluster).

Tolerances are just above what is achieved; the achieved values are in the
comments.  The model is the reduced one (band_steps 120, mesh_scale 2).
"""

from __future__ import annotations

import ctypes
import multiprocessing
import pickle
import signal
import sys

import numpy as np
import pytest

from spmsm.fe import maps
from spmsm.fe.materials import B_LOW, Iron
from spmsm.fe.parameters import MU0, FEParams
from spmsm.fe.solver import build_problem, solve
from spmsm.fe.study import calibrate, no_load_sweep, phase_currents, theta_e
from spmsm.base import processes
from spmsm.model.parameters import PAPER
from spmsm.model.rated import rated_iq

REDUCED = {"band_steps": 120, "mesh_scale": 2.0}
TINY_MAP = {**REDUCED, "map_n_id": 2, "map_n_iq": 3, "map_n_theta": 4}
"""12 solves: the flux map whose workers are checked."""


@pytest.fixture(scope="module")
def iron() -> Iron:
    return Iron.from_params("m19_24g", None)


@pytest.fixture(scope="module")
def loaded():
    """The reduced problem and its turns calibration (about 5 s)."""
    pb = build_problem(FEParams(**REDUCED), PAPER.motor.p)
    cal = calibrate(pb, no_load_sweep(pb), PAPER.motor.psi_f, None)
    return pb, cal


def load_solve(pb, cal, k: int, factor: float, A0=None):
    """i_d = 0, i_q = ``factor`` x the rated-torque current at rotor step ``k``."""
    i_abc = phase_currents(0.0, factor * rated_iq(PAPER.motor), theta_e(pb, cal, k))
    return solve(pb, k, i_abc, cal.turns, A0=A0)


# -- the B-H curve -------------------------------------------------------------------

def test_bh_curve_is_c1_and_monotone_beyond_both_ends(iron):
    """H(B) is the table's PCHIP between B_LOW and the last point, an odd
    cubic below, and beyond the last point a segment whose slope goes
    continuously to 1/mu0: H' has no jump at either junction (achieved
    2e-13 of H' at B_LOW, 4e-16 at the last point)."""
    from scipy.interpolate import PchipInterpolator
    pp = PchipInterpolator(iron.B_tab, iron.H_tab)
    B = np.linspace(B_LOW, iron.B_tab[-1], 20001)
    assert np.array_equal(iron.H(B), pp(B))
    for b in (B_LOW, iron.B_tab[-1]):
        left, right = iron.dHdB(np.array([b * (1 - 1e-12), b * (1 + 1e-12)]))
        assert abs(left - right) <= 1e-7 * left
    B = np.linspace(0.0, 8.0, 400001)
    assert np.all(np.diff(iron.H(B)) > 0) and iron.dHdB(B).min() > 0
    assert iron.dHdB(np.array([8.0]))[0] == pytest.approx(1 / MU0, rel=1e-9)


def test_bh_derivatives_and_energy_are_consistent(iron):
    """dH/dB, d nu/d(B^2) and dw/dB = H against central differences, at
    points away from the table's knots (achieved 2e-10; 3e-6 of the
    largest |d nu/d(B^2)|; 2e-10)."""
    B = np.concatenate([np.linspace(2e-3, 0.9 * B_LOW, 6), [0.3, 0.9, 1.25, 1.75, 2.2, 4.7, 6.0]])
    B = B[np.min(np.abs(B[:, None] - iron.B_tab[None, :]), 1) > 1e-3]
    h = 1e-6
    dH = (iron.H(B + h) - iron.H(B - h)) / (2 * h)
    assert np.allclose(dH, iron.dHdB(B), rtol=1e-7)
    b2, h2 = B ** 2, 1e-9
    nu, dnu = iron.nu(b2)
    fd = (iron.nu(b2 + h2)[0] - iron.nu(b2 - h2)[0]) / (2 * h2)
    assert np.allclose(fd, dnu, rtol=1e-6, atol=1e-6 * np.abs(dnu).max())
    assert np.allclose(nu, iron.H(B) / B, rtol=1e-13)
    dw = (iron.energy((B + h) ** 2) - iron.energy((B - h) ** 2)) / (2 * h)
    assert np.allclose(dw, iron.H(B), rtol=1e-7)


def test_reluctivity_is_smooth_at_zero_field(iron):
    """nu(B^2) = a + c B^2 below B_LOW: finite at B = 0, its slope the
    constant c, so Newton's Jacobian is Lipschitz also where B passes 0."""
    nu, dnu = iron.nu(np.array([0.0, 1e-12, 0.25 * B_LOW ** 2]))
    assert np.isfinite(nu).all() and nu[0] > 0
    assert dnu[0] == dnu[1] == dnu[2]
    assert nu[2] == pytest.approx(nu[0] + dnu[0] * 0.25 * B_LOW ** 2, rel=1e-14)


# -- Newton's method ----------------------------------------------------------------

@pytest.mark.parametrize("k, factor", [(0, 1.0), (5, 2.0)])
def test_newton_converges_quadratically(loaded, k, factor):
    """From A = 0 at rated and twice rated i_q: 8 Newton iterations, and
    once the relative residual is below 1e-3 each step but the last squares
    it, r_(k+1) <= C r_k^2 with C = 300 (achieved C <= 190 cold; warm from
    the next rotor step's field 4 iterations, C <= 1.4e3, bound 3e3)."""
    pb, cal = loaded
    pb.reset_preconditioner()
    cold = load_solve(pb, cal, k, factor)
    warm = load_solve(pb, cal, k + 1, factor, A0=cold.A)
    for sol, its, C in ((cold, 8, 300.0), (warm, 4, 3e3)):
        h = np.array(sol.history)
        assert sol.iterations <= its and len(h) == sol.iterations + 1
        assert h[-1] <= pb.fe.newton_tol and h[-1] == sol.residual
        late = np.nonzero(h[:-2] < 1e-3)[0]
        assert late.size and np.all(h[late + 1] <= C * h[late] ** 2)


def test_reduced_map_needs_at_most_8_newton_iterations(fe_maps_reduced):
    """The reduced map's 160 solves: at most 8 Newton iterations each
    (mean 5.03; the line search's sufficient decrease stops the two-state
    cycles that took up to 11)."""
    s = fe_maps_reduced.solver
    assert s["newton_iterations_max"] <= 8 and s["newton_iterations_mean"] <= 5.2
    assert s["newton_residual_max"] <= 1e-8


def test_solution_does_not_depend_on_kept_factors(loaded):
    """A warm start after other solves (stale kept factors) equals a cold
    solve to the Newton tolerance; a cold solve is a function of its inputs
    alone (bitwise)."""
    pb, cal = loaded
    pb.reset_preconditioner()
    fresh = load_solve(pb, cal, 3, 1.5)
    for k in (0, 2, 3, 7):
        start = load_solve(pb, cal, k, 0.5).A
    stale = load_solve(pb, cal, 3, 1.5, A0=start)
    assert np.max(np.abs(stale.A - fresh.A)) <= 1e-7 * np.max(np.abs(fresh.A))
    assert np.array_equal(load_solve(pb, cal, 3, 1.5).A, fresh.A)


def test_linear_iron_is_solved_exactly():
    """With linear iron one step solves the system to the Newton tolerance."""
    pb = build_problem(FEParams(**REDUCED, mu_iron=1000.0), PAPER.motor.p)
    sol = solve(pb, 2, (3.0, -1.5, -1.5), 30.0)
    assert sol.iterations == 1 and sol.residual <= pb.fe.newton_tol


def test_problem_pickles_without_factors(loaded):
    """The problem pickles after solves (its SuperLU factors are left out)
    and the copy solves the same field."""
    pb, cal = loaded
    sol = load_solve(pb, cal, 4, 1.0)
    copy = pickle.loads(pickle.dumps(pb))
    assert "_pc" not in copy.__dict__
    again = load_solve(copy, cal, 4, 1.0)
    assert np.max(np.abs(again.A - sol.A)) <= 1e-7 * np.max(np.abs(sol.A))


# -- workers ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def tiny_map():
    return maps.flux_maps(PAPER, FEParams(**TINY_MAP), workers=1)


def same_map(a, b) -> None:
    for name in ("psi_d", "psi_q", "torque"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.max(np.abs(x - y)) <= 1e-12 * np.max(np.abs(y)), name


def test_spawned_workers_give_the_serial_map(tiny_map, monkeypatch):
    """Workers started by 'spawn' (the problem pickled to them) compute the
    map of one process, to 1e-12 (achieved: identical)."""
    monkeypatch.setattr(maps, "START_METHOD", "spawn")
    same_map(maps.flux_maps(PAPER, FEParams(**TINY_MAP), workers=2), tiny_map)


def test_dask_cluster_gives_the_serial_map(tiny_map):
    """``scheduler``: the chains on a two-process Dask cluster give the map
    of one process, to 1e-12 (achieved: identical)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=2, processes=True,
                                  dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            same_map(maps.flux_maps(PAPER, FEParams(**TINY_MAP), scheduler=client), tiny_map)
        same_map(maps.flux_maps(PAPER, FEParams(**TINY_MAP), scheduler=cluster.scheduler_address),
                 tiny_map)


def _death_signal(queue) -> None:
    import os
    processes.die_with_parent(os.getppid())
    sig = ctypes.c_int(0)
    ctypes.CDLL(None).prctl(2, ctypes.byref(sig), 0, 0, 0)      # PR_GET_PDEATHSIG
    queue.put(sig.value)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prctl is Linux's")
def test_worker_dies_with_its_parent():
    """A worker asks the kernel for SIGTERM when its parent dies."""
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    proc = ctx.Process(target=_death_signal, args=(queue,))
    proc.start()
    proc.join(30)
    assert queue.get(timeout=5) == signal.SIGTERM
