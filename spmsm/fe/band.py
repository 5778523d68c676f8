"""The sliding air-gap band and the symmetry constraints.

The band is the middle third of the air gap: one ring of triangles between
the rotor's band circle (radius r_a, nodes fixed to the rotor) and the
stator's (r_b), both with ``N = band_steps * sector_poles`` equal segments
over the sector.  Turning the rotor by k steps (k * sector / N) re-links
rotor node i to stator node i + k: the band's triangles keep their shape at
every position, and nothing else is re-meshed.  A stator index past the
sector's edge is the (anti-)periodic image of a node inside it, with the
sign ``mesh.sign`` (-1 for one pole pitch).

:class:`Reduction` is the sparse map A_full = P A_red that imposes
A = 0 on the Dirichlet nodes and A(edge_hi) = sign * A(edge_lo).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from spmsm.fe.mesh import SectorMesh


@dataclass(frozen=True)
class Reduction:
    """``dof`` (n_nodes,) reduced index of each node (-1: A = 0) and
    ``sgn`` (n_nodes,) its sign; ``P`` (n_nodes, n_red) sparse."""

    dof: np.ndarray
    sgn: np.ndarray
    P: sp.csr_matrix

    @property
    def n_red(self) -> int:
        return self.P.shape[1]

    @classmethod
    def of(cls, mesh: SectorMesh) -> "Reduction":
        n = mesh.n_nodes
        free = np.ones(n, bool)
        free[mesh.dirichlet] = False
        free[mesh.edge_hi] = False
        dof = -np.ones(n, int)
        dof[free] = np.arange(free.sum())
        sgn = np.where(free, 1.0, 0.0)
        dof[mesh.edge_hi] = dof[mesh.edge_lo]
        sgn[mesh.edge_hi] = mesh.sign
        keep = dof >= 0
        P = sp.csr_matrix((sgn[keep], (np.flatnonzero(keep), dof[keep])),
                          shape=(n, int(free.sum())))
        return cls(dof, sgn, P)


@dataclass(frozen=True)
class Band:
    """The band's triangles at one rotor step.

    ``xy`` (t, 3, 2) vertex coordinates (stator frame), m; ``node`` (t, 3)
    mesh node of each vertex; ``vsign`` (t, 3) sign of the image (+1 inside
    the sector); ``weight`` (t,) each triangle's weight in an integral over
    the band, 0.5: every segment is split along both diagonals, so the
    triangles cover the ring twice.
    """

    xy: np.ndarray
    node: np.ndarray
    vsign: np.ndarray
    weight: np.ndarray


def step_angle(mesh: SectorMesh) -> float:
    """Angle of one rotor step, rad (sector / N)."""
    return mesh.sector / (len(mesh.band_rotor) - 1)


def rotate(xy: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return xy @ np.array([[c, -s], [s, c]]).T


def band_at(mesh: SectorMesh, k: int) -> Band:
    """The band triangles with the rotor turned by ``k`` steps (any integer)."""
    N = len(mesh.band_rotor) - 1
    d = step_angle(mesh)
    rot = rotate(mesh.nodes[mesh.band_rotor], k * d)
    i = np.arange(N)
    m = i + k                                    # stator index under rotor node i
    wraps0, wraps1 = np.floor_divide(m, N), np.floor_divide(m + 1, N)
    s0, s1 = mesh.band_stator[m - wraps0 * N], mesh.band_stator[m + 1 - wraps1 * N]
    xs0 = rotate_each(mesh.nodes[s0], wraps0 * mesh.sector)
    xs1 = rotate_each(mesh.nodes[s1], wraps1 * mesh.sector)
    sg0, sg1 = mesh.sign ** wraps0, mesh.sign ** wraps1
    r0, r1 = mesh.band_rotor[i], mesh.band_rotor[i + 1]
    one = np.ones(N)
    tri_a = (np.stack([rot[i], rot[i + 1], xs1], 1), np.stack([r0, r1, s1], 1),
             np.stack([one, one, sg1], 1))
    tri_b = (np.stack([rot[i], xs1, xs0], 1), np.stack([r0, s1, s0], 1),
             np.stack([one, sg1, sg0], 1))
    tri_c = (np.stack([rot[i], rot[i + 1], xs0], 1), np.stack([r0, r1, s0], 1),
             np.stack([one, one, sg0], 1))
    tri_d = (np.stack([rot[i + 1], xs1, xs0], 1), np.stack([r1, s1, s0], 1),
             np.stack([one, sg1, sg0], 1))
    parts = (tri_a, tri_b, tri_c, tri_d)
    return Band(*(np.concatenate([t[j] for t in parts]) for j in range(3)),
                np.full(4 * N, 0.5))


def rotate_each(xy: np.ndarray, angles: np.ndarray) -> np.ndarray:
    c, s = np.cos(angles), np.sin(angles)
    return np.stack([c * xy[:, 0] - s * xy[:, 1], s * xy[:, 0] + c * xy[:, 1]], 1)


def p1_gradients(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Areas (t,) and gradients (t, 2, 3) of the linear shape functions of
    triangles with vertices ``xy`` (t, 3, 2)."""
    x, y = xy[..., 0], xy[..., 1]
    b = np.stack([y[:, 1] - y[:, 2], y[:, 2] - y[:, 0], y[:, 0] - y[:, 1]], 1)
    c = np.stack([x[:, 2] - x[:, 1], x[:, 0] - x[:, 2], x[:, 1] - x[:, 0]], 1)
    det = x[:, 0] * b[:, 0] + x[:, 1] * b[:, 1] + x[:, 2] * b[:, 2]
    return np.abs(det) / 2, np.stack([b, c], 1) / det[:, None, None]


def band_matrix(band: Band, red: Reduction, nu0: float) -> sp.csr_matrix:
    """Stiffness of the band's air (reluctivity ``nu0``) in reduced dofs."""
    area, G = p1_gradients(band.xy)
    Ke = nu0 * (band.weight * area)[:, None, None] * np.einsum("tia,tib->tab", G, G)
    dof = red.dof[band.node]
    s = red.sgn[band.node] * band.vsign
    ok = dof >= 0
    rows = np.broadcast_to(dof[:, :, None], Ke.shape)
    cols = np.broadcast_to(dof[:, None, :], Ke.shape)
    vals = Ke * s[:, :, None] * s[:, None, :]
    mask = ok[:, :, None] & ok[:, None, :]
    n = red.n_red
    return sp.csr_matrix((vals[mask], (rows[mask], cols[mask])), shape=(n, n))


def band_values(band: Band, red: Reduction, A_red: np.ndarray) -> np.ndarray:
    """A at the band triangles' vertices (t, 3), signs applied."""
    dof = red.dof[band.node]
    return np.where(dof >= 0, A_red[np.maximum(dof, 0)], 0.0) * red.sgn[band.node] * band.vsign


def band_field(band: Band, red: Reduction, A_red: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The field in the band's triangles from the reduced potentials
    ``A_red`` (n_red,), Wb/m: their weighted areas (t,), m^2 (area times
    ``band.weight``, so that a sum over the band is an integral over its
    ring), and B = curl(A e_z) = (dA/dy, -dA/dx) (t, 2), T, in the stator
    frame.  |B|^2 = |grad A|^2."""
    area, G = p1_gradients(band.xy)
    grad_A = np.einsum("tia,ta->ti", G, band_values(band, red, A_red))
    return band.weight * area, np.stack([grad_A[:, 1], -grad_A[:, 0]], 1)
