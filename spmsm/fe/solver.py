"""2-D nonlinear magnetostatics in A_z on the sector, with the sliding band.

Weak form, for every test function v of the reduced (constrained) space:

    integral nu(|B|^2) grad A . grad v  =  integral J v  +  integral nu_m B_rem . curl v

with B = curl(A e_z) = (dA/dy, -dA/dx), nu_m = 1/(mu0 mu_rec) in the
magnets, B_rem the remanence vector (the magnets are magnetisation
sources), nu from the iron's B-H table, nu0 in air and copper.  Newton's
method with the exact Jacobian

    nu grad dA . grad v + 2 (d nu / d B^2) (grad A . grad dA)(grad A . grad v)

(symmetric positive definite for a monotone B-H curve), each step solved
inexactly by conjugate gradients preconditioned with kept LU factors (to
the forcing term :data:`ETA_GAMMA`), and a backtracking line search with
sufficient decrease on the residual; it stops at a relative residual below
``newton_tol``.  P1 triangles; the fixed mesh's element matrices are
precomputed once (the rotor turns rigidly, so they do not change); the
band's are rebuilt per step.  Sources and the linear reference assembly use
scikit-fem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from spmsm.fe import band as bandmod
from spmsm.fe.materials import Iron
from spmsm.fe.mesh import REGIONS, SectorMesh, build_mesh
from spmsm.fe.parameters import MU0, FEParams
from spmsm.fe.winding import Winding

NU0 = 1.0 / MU0


@dataclass
class Solution:
    """One solve: ``A`` (n_red,) reduced potentials, Wb/m; ``k`` rotor step;
    ``band`` the band at k; ``nu`` (t,) reluctivity per fixed-mesh element;
    ``iterations``, ``residual`` (relative) of Newton's method and
    ``history`` its relative residual before each step and at the end."""

    A: np.ndarray
    k: int
    band: bandmod.Band
    nu: np.ndarray
    iterations: int
    residual: float
    history: tuple[float, ...] = ()


@dataclass
class Problem:
    """Everything that does not change with the rotor position.

    Attributes
    ----------
    fe, p
        FE parameters and pole pairs.
    mesh, red, winding, iron
        Mesh, constraint map, winding layout, iron material.
    area (t,), G (t, 2, 3), GG (t, 3, 3)
        Element areas, shape-function gradients (in each part's own frame)
        and area-weighted gradient products of the fixed mesh.
    is_iron, nu_lin (t,)
        Iron elements; reluctivity of the linear elements.
    f_mag (n_nodes,)
        Magnet source vector at full remanence, A.
    side_phi (n_nodes, n_sides)
        Integral of each shape function over each coil side, m^2;
        ``side_area`` (n_sides,).
    """

    fe: FEParams
    p: int
    mesh: SectorMesh
    red: bandmod.Reduction
    winding: Winding
    iron: Iron
    area: np.ndarray
    G: np.ndarray
    GG: np.ndarray
    is_iron: np.ndarray
    nu_lin: np.ndarray
    f_mag: np.ndarray
    side_phi: sp.csr_matrix
    side_area: np.ndarray
    _rows: np.ndarray = field(repr=False, default=None)
    _cols: np.ndarray = field(repr=False, default=None)

    @property
    def multiplicity(self) -> int:
        """Sectors in the whole machine."""
        return 2 * self.p // self.fe.sector_poles

    @property
    def step(self) -> float:
        """Rotor step, rad (mechanical)."""
        return bandmod.step_angle(self.mesh)

    def preconditioner(self) -> "Preconditioner":
        """The LU factors kept for the Newton steps (empty at first)."""
        pc = self.__dict__.get("_pc")
        if pc is None:
            pc = self.__dict__["_pc"] = Preconditioner()
        return pc

    def reset_preconditioner(self) -> None:
        """Drop the kept factors: the next solve factorises afresh, so what
        follows does not depend on what was solved before."""
        self.__dict__.pop("_pc", None)

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state.pop("_pc", None)                 # SuperLU factors do not pickle
        return state


def magnet_remanence(fe: FEParams, p: int, centroids: np.ndarray) -> np.ndarray:
    """Remanence vector (t, 2), T, at element centroids in the rotor frame:
    pole j of the sector (d-axis at (j + 1/2) pi/p) points outwards for even
    j; radial or parallel to the pole's d-axis."""
    th = np.arctan2(centroids[:, 1], centroids[:, 0])
    pole = np.floor(th / (math.pi / p)).astype(int)
    sgn = np.where(pole % 2 == 0, 1.0, -1.0)
    if fe.magnetisation == "radial":
        d = th
    else:
        d = (pole + 0.5) * math.pi / p
    return fe.Br * sgn[:, None] * np.stack([np.cos(d), np.sin(d)], 1)


def build_problem(fe: FEParams, p: int) -> Problem:
    """Mesh and precompute (call :meth:`FEParams.check` first)."""
    from skfem import Basis, ElementTriP1, LinearForm, MeshTri, asm

    iron = Iron.from_params(fe.steel, fe.mu_iron)      # checks the B-H table first
    mesh = build_mesh(fe, p)
    red = bandmod.Reduction.of(mesh)
    winding = Winding.of(fe, p)
    xy = mesh.nodes[mesh.tris]
    area, G = bandmod.p1_gradients(xy)
    GG = area[:, None, None] * np.einsum("tia,tib->tab", G, G)
    reg = mesh.region
    is_iron = (reg == REGIONS["rotor_iron"]) | (reg == REGIONS["stator_iron"])
    is_mag = reg == REGIONS["magnet"]
    nu_lin = np.where(is_mag, NU0 / fe.mu_rec, NU0)

    skmesh = MeshTri(mesh.nodes.T.copy(), mesh.tris.T.copy())
    basis = Basis(skmesh, ElementTriP1())
    cent = xy.mean(axis=1)
    Brem = magnet_remanence(fe, p, cent) * is_mag[:, None]
    nq = basis.X.shape[1]
    bx = np.repeat((Brem[:, 0] * nu_lin)[:, None], nq, 1)
    by = np.repeat((Brem[:, 1] * nu_lin)[:, None], nq, 1)

    @LinearForm
    def magnet_source(v, w):
        # nu_m B_rem . curl v, curl v = (dv/dy, -dv/dx)
        return w["bx"] * v.grad[1] - w["by"] * v.grad[0]

    f_mag = asm(magnet_source, basis, bx=bx, by=by)

    n_sides = 0 if fe.slotless else len(winding.phase)     # a slotless model has no coils
    cols = []
    for s in range(n_sides):
        ind = np.repeat((mesh.side == s).astype(float)[:, None], nq, 1)

        @LinearForm
        def side_integral(v, w):
            return w["ind"] * v

        cols.append(asm(side_integral, basis, ind=ind))
    side_phi = sp.csr_matrix(np.stack(cols, 1)) if cols else sp.csr_matrix((mesh.n_nodes, 0))
    side_area = np.array([area[mesh.side == s].sum() for s in range(n_sides)])
    rows = np.broadcast_to(mesh.tris[:, :, None], GG.shape).ravel()
    colsi = np.broadcast_to(mesh.tris[:, None, :], GG.shape).ravel()
    pb = Problem(fe, p, mesh, red, winding, iron, area, G, GG, is_iron, nu_lin, f_mag,
                 side_phi, side_area, rows, colsi)
    _pattern(pb)
    return pb


def _pattern(pb: Problem) -> None:
    """Sparsity pattern of the reduced stiffness of the fixed mesh, and for
    every element-matrix entry its slot in the CSR data and its sign."""
    dof, sgn = pb.red.dof[pb._rows], pb.red.dof[pb._cols]
    s = pb.red.sgn[pb._rows] * pb.red.sgn[pb._cols]
    ok = (dof >= 0) & (sgn >= 0)
    n = pb.red.n_red
    key = dof[ok].astype(np.int64) * n + sgn[ok]
    uniq, inv = np.unique(key, return_inverse=True)
    r, c = np.divmod(uniq, n)
    indptr = np.r_[0, np.cumsum(np.bincount(r, minlength=n))]
    pb.__dict__["_csr"] = (indptr, c.astype(np.int32), ok, inv, s[ok], len(uniq))


def current_source(pb: Problem, currents: np.ndarray, turns: float) -> np.ndarray:
    """Source vector (n_nodes,) of phase currents ``currents`` (3,) A with
    ``turns`` series turns per phase: J = sign * n_side * i / S_side."""
    if pb.side_area.size == 0:
        return np.zeros(pb.mesh.n_nodes)
    n_side = pb.winding.conductors_per_turn * turns
    i_side = pb.winding.sign * n_side * np.asarray(currents, float)[pb.winding.phase]
    return pb.side_phi @ (i_side / pb.side_area)


def element_b(pb: Problem, A_full: np.ndarray) -> np.ndarray:
    """B (t, 2), T, per fixed-mesh element in its part's own frame."""
    g = np.einsum("tia,ta->ti", pb.G, A_full[pb.mesh.tris])
    return np.stack([g[:, 1], -g[:, 0]], 1)


def _stiffness(pb: Problem, nu: np.ndarray, extra: np.ndarray | None = None) -> sp.csr_matrix:
    """Reduced stiffness sum_e nu_e K_e (+ ``extra`` (t, 3, 3)) of the fixed mesh."""
    indptr, indices, ok, inv, sgn, nnz = pb.__dict__["_csr"]
    data = (nu[:, None, None] * pb.GG)
    if extra is not None:
        data = data + extra
    vals = np.bincount(inv, weights=data.ravel()[ok] * sgn, minlength=nnz)
    n = pb.red.n_red
    return sp.csr_matrix((vals, indices, indptr), shape=(n, n))


def _apply(pb: Problem, nu: np.ndarray, A: np.ndarray) -> np.ndarray:
    """Reduced K(nu) A without assembling K."""
    Ae = (pb.red.P @ A)[pb.mesh.tris]
    y = np.einsum("tab,tb->ta", nu[:, None, None] * pb.GG, Ae)
    full = np.bincount(pb.mesh.tris.ravel(), weights=y.ravel(), minlength=pb.mesh.n_nodes)
    return pb.red.P.T @ full


ETA_MAX = 1e-4
"""Loosest relative tolerance of an inner (linear) solve of Newton's method."""
ETA_GAMMA = 0.1
"""Forcing term of the inner solves (Eisenstat and Walker's second choice):
eta_k = ETA_GAMMA (r_k / r_(k-1))^2, at most :data:`ETA_MAX`, so that the
inner error stays a fraction of the linearisation error and the outer
iteration keeps Newton's quadratic rate."""
REFACTOR_CG = 20
"""Conjugate-gradient iterations beyond which the preconditioner is
refactorised before the next Newton step."""
CG_MAXIT = 60
"""Most conjugate-gradient iterations of one inner solve."""
KEPT_FACTORS = 48
"""Most rotor steps whose factors a :class:`Preconditioner` keeps."""
ARMIJO = 0.5
"""Sufficient decrease of the line search: a step of length alpha is taken
when it shrinks the residual by the factor 1 - ARMIJO alpha (a weaker rule
lets Newton's method cycle between two states)."""


class Preconditioner:
    """LU factors (SuperLU, symmetric mode, minimum-degree order) of earlier
    Jacobians, one per rotor step ``k`` (``lu``): at one step the Jacobian
    changes little between Newton steps and between neighbouring currents."""

    def __init__(self) -> None:
        self.lu: dict = {}
        self.factorisations = 0

    def get(self, k: int):
        """The factors kept for step ``k``, or None."""
        return self.lu.get(k)

    def factor(self, J: sp.spmatrix, k: int):
        """Factorise ``J`` and keep the factors for step ``k``; returns them."""
        from scipy.sparse.linalg import splu
        lu = splu(J.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                  options=dict(SymmetricMode=True))
        self.lu.pop(k, None)
        self.lu[k] = lu
        while len(self.lu) > KEPT_FACTORS:               # the oldest go first
            del self.lu[next(iter(self.lu))]
        self.factorisations += 1
        return lu


def _pcg(J: sp.spmatrix, b: np.ndarray, lu, rtol: float,
         maxiter: int) -> tuple[np.ndarray, int]:
    """Conjugate gradients for the SPD system J x = b, preconditioned by the
    factors ``lu``, from x = 0 to ||b - J x|| <= rtol ||b||: (x, iterations),
    -1 when not converged."""
    x = np.zeros_like(b)
    r = b.copy()
    stop = rtol * np.linalg.norm(b)
    z = lu.solve(r)
    p = z.copy()
    rz = r @ z
    for it in range(1, maxiter + 1):
        q = J @ p
        alpha = rz / (p @ q)
        x += alpha * p
        r -= alpha * q
        if np.linalg.norm(r) <= stop:
            return x, it
        z = lu.solve(r)
        rz, rz_old = r @ z, rz
        p = z + (rz / rz_old) * p
    return x, -1


def _newton_step(pb: Problem, J: sp.spmatrix, b: np.ndarray, rtol: float, k: int) -> np.ndarray:
    """Solve J x = b to relative accuracy ``rtol`` (an inexact Newton step)
    by conjugate gradients preconditioned with the problem's kept factors at
    rotor step ``k`` (:meth:`Problem.preconditioner`), refactorised when they
    fail or after a step that needed more than :data:`REFACTOR_CG` iterations."""
    M = pb.preconditioner()
    lu = M.get(k)
    fresh = lu is None or lu.shape != J.shape
    if fresh:
        lu = M.factor(J, k)
    x, n = _pcg(J, b, lu, rtol, CG_MAXIT)
    if n < 0 and not fresh:
        x, n = _pcg(J, b, M.factor(J, k), rtol, CG_MAXIT)
    if n < 0 or n > REFACTOR_CG:
        M.lu.pop(k, None)
    return x if n >= 0 else _lu_solve(J, b)


def _lu_solve(K: sp.spmatrix, b: np.ndarray) -> np.ndarray:
    """Solve the symmetric positive definite system K x = b (SuperLU,
    symmetric mode, minimum-degree ordering of K + K^T)."""
    from scipy.sparse.linalg import splu
    lu = splu(K.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options=dict(SymmetricMode=True))
    return lu.solve(b)


def solve(pb: Problem, k: int, currents=(0.0, 0.0, 0.0), turns: float = 1.0,
          A0: np.ndarray | None = None, magnets: float = 1.0,
          frozen_nu: np.ndarray | None = None) -> Solution:
    """Field with the rotor turned by ``k`` steps, phase currents
    ``currents`` (A, with ``turns`` series turns per phase), magnets at
    ``magnets`` times their remanence.  ``frozen_nu`` (t,): a linear solve
    with these reluctivities (frozen permeability); ``A0`` a start (then the
    factors kept at step ``k`` precondition the first Newton step)."""
    bd = bandmod.band_at(pb.mesh, k)
    Kb = bandmod.band_matrix(bd, pb.red, NU0)
    f = pb.red.P.T @ (magnets * pb.f_mag + current_source(pb, currents, turns))
    fnorm = max(np.linalg.norm(f), 1e-30)
    if frozen_nu is not None:
        A = _lu_solve(_stiffness(pb, frozen_nu) + Kb, f)
        return Solution(A, k, bd, frozen_nu, 1, 0.0)
    nonlinear = pb.fe.mu_iron is None
    if A0 is None:                     # a cold start factorises afresh: a function of its inputs
        pb.preconditioner().lu.pop(k, None)
    A = np.zeros(pb.red.n_red) if A0 is None else A0.copy()
    nu = pb.nu_lin.copy()

    def reluctivity(A):
        B = element_b(pb, pb.red.P @ A)
        b2 = (B ** 2).sum(1)
        nu_i, dnu_i = pb.iron.nu(b2[pb.is_iron])
        out, dout = pb.nu_lin.copy(), np.zeros_like(b2)
        out[pb.is_iron], dout[pb.is_iron] = nu_i, dnu_i
        return out, dout

    def residual(A, nu):
        return _apply(pb, nu, A) + Kb @ A - f

    nu, dnu = reluctivity(A)
    r = residual(A, nu)
    res = np.linalg.norm(r) / fnorm
    tol = pb.fe.newton_tol
    eta, it = ETA_MAX, 0
    history = [float(res)]
    while res > tol and it < pb.fe.newton_maxit:
        if not nonlinear:
            eta = 0.1 * tol / res                  # one step: the exact solution
        elif it:
            eta = min(ETA_MAX, ETA_GAMMA * (history[-1] / history[-2]) ** 2)
        eta = max(eta, 0.1 * tol / res)           # no more accuracy than the last step needs
        it += 1
        extra = None
        if nonlinear:
            g = np.einsum("tia,ta->ti", pb.G, (pb.red.P @ A)[pb.mesh.tris])
            gp = np.einsum("ti,tia->ta", g, pb.G)
            extra = (2 * dnu * pb.area)[:, None, None] * gp[:, :, None] * gp[:, None, :]
        J = _stiffness(pb, nu, extra) + Kb
        dA = _newton_step(pb, J, -r, eta, k)
        alpha = 1.0
        for _ in range(8):
            A_new = A + alpha * dA
            nu_new, dnu_new = reluctivity(A_new)
            r_new = residual(A_new, nu_new)
            if np.linalg.norm(r_new) <= (1 - ARMIJO * alpha) * np.linalg.norm(r) or not nonlinear:
                break
            alpha /= 2
        A, nu, dnu, r = A_new, nu_new, dnu_new, r_new
        res = np.linalg.norm(r) / fnorm
        history.append(float(res))
        if not nonlinear:
            break
    return Solution(A, k, bd, nu, it, float(res), tuple(history))


def linear_stiffness_skfem(pb: Problem, nu: np.ndarray) -> sp.csr_matrix:
    """The fixed mesh's stiffness with element reluctivities ``nu``,
    assembled by scikit-fem (full nodes; a check of :func:`_stiffness`)."""
    from skfem import Basis, BilinearForm, ElementTriP1, MeshTri, asm
    from skfem.helpers import dot, grad
    basis = Basis(MeshTri(pb.mesh.nodes.T.copy(), pb.mesh.tris.T.copy()), ElementTriP1())
    nq = basis.X.shape[1]

    @BilinearForm
    def stiffness(u, v, w):
        return w["nu"] * dot(grad(u), grad(v))

    return asm(stiffness, basis, nu=np.repeat(nu[:, None], nq, 1))


def full_matrix_own(pb: Problem, nu: np.ndarray) -> sp.csr_matrix:
    """The fixed mesh's stiffness by the precomputed element matrices (full nodes)."""
    n = pb.mesh.n_nodes
    return sp.csr_matrix(((nu[:, None, None] * pb.GG).ravel(), (pb._rows, pb._cols)),
                         shape=(n, n))
