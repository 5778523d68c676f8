"""Quantities from a solved field: Arkkio torque over the air gap, phase
flux linkages from A averaged over each coil side, the magnetic co-energy
(for virtual work), B per element in the stator frame, and the air-gap
B_r(theta) on the band circle.  Whole-machine values (all sectors), SI.
"""

from __future__ import annotations

import math

import numpy as np

from spmsm.fe import band as bandmod
from spmsm.fe.mesh import REGIONS
from spmsm.fe.parameters import MU0
from spmsm.fe.solver import NU0, Problem, Solution, current_source, element_b


def full_potential(pb: Problem, sol: Solution) -> np.ndarray:
    """A at every mesh node (n_nodes,), Wb/m."""
    return pb.red.P @ sol.A


def flux_linkage(pb: Problem, sol: Solution, turns: float) -> np.ndarray:
    """Phase flux linkages (3,), Wb: psi = L * sum_sides sign * n_side *
    (1/S) integral_S A dS, times the number of sectors."""
    if pb.side_area.size == 0:
        return np.zeros(3)
    mean_A = (pb.side_phi.T @ full_potential(pb, sol)) / pb.side_area
    n_side = pb.winding.conductors_per_turn * turns
    return pb.fe.L_stk * pb.multiplicity * n_side * (pb.winding.matrix() @ mean_A)


def _gap_elements(pb: Problem, sol: Solution):
    """Centroids (t, 2), areas (t,) and B (t, 2) of every air-gap element
    (rotor-side gap, band, stator-side gap), each in its own frame (the
    polar components do not depend on the frame)."""
    mesh = pb.mesh
    A = full_potential(pb, sol)
    sel = (mesh.region == REGIONS["rotor_gap"]) | (mesh.region == REGIONS["stator_gap"])
    B_fix = element_b(pb, A)[sel]
    c_fix = mesh.nodes[mesh.tris[sel]].mean(1)
    area_b, B_b = bandmod.band_field(sol.band, pb.red, sol.A)
    return (np.vstack([c_fix, sol.band.xy.mean(1)]), np.r_[pb.area[sel], area_b],
            np.vstack([B_fix, B_b]))


def band_energy(pb: Problem, sol: Solution) -> float:
    """Field energy of the sliding band's air, 1/2 nu0 integral |B|^2 dS, J
    per metre of core length, in the modelled sector."""
    area_b, B_b = bandmod.band_field(sol.band, pb.red, sol.A)
    return float(0.5 * NU0 * np.sum(area_b * (B_b ** 2).sum(1)))


def arkkio_torque(pb: Problem, sol: Solution) -> float:
    """Torque on the rotor, N m (positive in the direction of increasing
    angle): T = L / (mu0 (r_o - r_i)) integral r B_r B_theta dS over the
    whole gap annulus r_i = r_m (magnet surface) to r_o = bore."""
    from spmsm.fe.geometry import Radii
    R = Radii.of(pb.fe)
    c, a, B = _gap_elements(pb, sol)
    r = np.hypot(c[:, 0], c[:, 1])
    th = np.arctan2(c[:, 1], c[:, 0])
    Br = B[:, 0] * np.cos(th) + B[:, 1] * np.sin(th)
    Bt = -B[:, 0] * np.sin(th) + B[:, 1] * np.cos(th)
    T = pb.fe.L_stk / (MU0 * (R.r_si - R.r_m)) * np.sum(a * r * Br * Bt)
    return float(T * pb.multiplicity)


def coenergy(pb: Problem, sol: Solution, currents, turns: float, magnets: float = 1.0) -> float:
    """Magnetic co-energy W' = -Pi(A) at the solution, J, with
    Pi = integral [w(B) - nu_m B_rem . B] - integral J A (whole machine,
    up to a constant): T = dW'/d theta at constant current."""
    from spmsm.fe.solver import magnet_remanence
    A = full_potential(pb, sol)
    B = element_b(pb, A)
    b2 = (B ** 2).sum(1)
    w = 0.5 * pb.nu_lin * b2
    w[pb.is_iron] = pb.iron.energy(b2[pb.is_iron])
    is_mag = pb.mesh.region == REGIONS["magnet"]
    cent = pb.mesh.nodes[pb.mesh.tris].mean(1)
    Brem = magnet_remanence(pb.fe, pb.p, cent) * is_mag[:, None] * magnets
    w = w - pb.nu_lin * (Brem * B).sum(1)
    JA = current_source(pb, currents, turns) @ A
    Pi = np.sum(pb.area * w) + band_energy(pb, sol) - JA
    return float(-Pi * pb.fe.L_stk * pb.multiplicity)


def stored_energy_linear(pb: Problem, sol: Solution) -> float:
    """Energy 1/2 integral nu B^2 of a linear field without magnets, J."""
    A = full_potential(pb, sol)
    b2 = (element_b(pb, A) ** 2).sum(1)
    W = 0.5 * np.sum(pb.area * sol.nu * b2) + band_energy(pb, sol)
    return float(W * pb.fe.L_stk * pb.multiplicity)


def b_field_stator_frame(pb: Problem, sol: Solution) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Node coordinates (n, 2) with the rotor turned, triangles, and B
    (t, 2) per fixed-mesh element in the stator frame, for plots."""
    A = full_potential(pb, sol)
    ang = sol.k * pb.step
    xy = pb.mesh.nodes.copy()
    xy[pb.mesh.is_rotor] = bandmod.rotate(xy[pb.mesh.is_rotor], ang)
    B = element_b(pb, A)
    rot = pb.mesh.is_rotor[pb.mesh.tris[:, 0]]
    B[rot] = bandmod.rotate(B[rot], ang)
    return xy, pb.mesh.tris, B


def gap_radial_b(pb: Problem, sol: Solution) -> tuple[np.ndarray, np.ndarray]:
    """B_r on the rotor's band circle r_a (stator frame), from the nodal A:
    B_r = (1/r) dA/d theta between neighbouring nodes.  Returns angles (N,)
    rad (mechanical, stator frame) and B_r (N,) T over the sector."""
    from spmsm.fe.geometry import Radii
    r_a = Radii.of(pb.fe).r_a
    A = full_potential(pb, sol)[pb.mesh.band_rotor]
    d = pb.step
    theta = (np.arange(len(A) - 1) + 0.5 + sol.k) * d
    return theta, np.diff(A) / (r_a * d)


def harmonic(theta: np.ndarray, values: np.ndarray, order: float) -> complex:
    """Complex Fourier coefficient of ``values`` sampled uniformly at
    ``theta`` over whole periods of ``order``: amplitude abs(), phase angle()."""
    return complex(2 * np.mean(values * np.exp(-1j * order * theta)))


def peak_iron_b(pb: Problem, sol: Solution) -> tuple[float, float]:
    """(tooth, yoke) no-load flux density, T: the 99th percentile of |B| in
    the stator iron inside / outside the slot-bottom radius."""
    from spmsm.fe.geometry import Radii
    R = Radii.of(pb.fe)
    A = full_potential(pb, sol)
    Bm = np.hypot(*element_b(pb, A).T)
    c = pb.mesh.nodes[pb.mesh.tris].mean(1)
    r = np.hypot(c[:, 0], c[:, 1])
    st = pb.mesh.region == REGIONS["stator_iron"]
    r_sb = R.r_si + (pb.fe.slot_depth if not pb.fe.slotless else 0.0)
    tooth = st & (r < r_sb) & (r > R.r_si + pb.fe.slot_opening_depth
                               + pb.fe.tooth_tip_depth)
    yoke = st & (r > r_sb)
    pct = lambda m: float(np.percentile(Bm[m], 99)) if m.any() else math.nan
    return pct(tooth), pct(yoke)
