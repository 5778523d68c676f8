"""The finite-element check as a study: no-load sweep (back-EMF, cogging,
flux density), the one calibration (turns per phase so that the flux
linkage's fundamental is the motor's psi_f), the rated-load torque sweep,
the Ld/Lq map (apparent and frozen permeability), and
:func:`run_fe`, which returns everything as an :class:`FEResult`.

Angles: ``k`` counts rotor steps (``Problem.step`` rad mechanical); the
electrical angle of the rotor's d-axis is theta_e = p * k * step - phi,
with phi from the no-load flux linkage of phase a, so that
psi_a = psi_f cos(theta_e) + harmonics.  Phase and dq values are related
by the project's one amplitude-invariant Park transform
(:mod:`spmsm.base.frames`: T = 1.5 p psi_f i_q, Eq. 7).

Skew (``skew_deg`` > 0, :mod:`spmsm.fe.skew`): every no-load and load
quantity (flux linkages, back-EMF, cogging, rated-load torque, the Ld/Lq
map) is the mean over the slices.  The turns are calibrated on the
unskewed rotor (a winding property: with the same turns, skew lowers the
EMF fundamental by its skew factor), so with skew the reported ``psi_f_Wb``
is the skewed machine's.  The virtual-work check, the energy split and the
field plots are of the middle (unturned) slice's rotor position.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np

from spmsm.fe import post
from spmsm.fe import skew as skewmod
from spmsm.fe.mesh import REGIONS
from spmsm.fe.parameters import FEParams
from spmsm.fe.solver import Problem, Solution, build_problem, element_b, solve
from spmsm.fe.winding import resistance_estimate
from spmsm.base.frames import abc_to_dq, dq_to_abc, rpm_to_rad_s
from spmsm.model.parameters import ParameterError, Parameters
from spmsm.model.torque import torque
from spmsm.model.rated import rated_iq, rated_torque


def phase_currents(i_d: float, i_q: float, theta_e: float) -> np.ndarray:
    """The phase currents (3,) A, as :func:`~spmsm.fe.solver.solve` takes
    them, of the dq current (i_d, i_q) A with the d axis at ``theta_e``
    (rad, electrical): :func:`spmsm.base.frames.dq_to_abc`."""
    return np.array(dq_to_abc(i_d, i_q, theta_e))


def dq_flux(psi_abc: np.ndarray, theta_e: float) -> tuple[float, float]:
    """(psi_d, psi_q), Wb, of the phase flux linkages ``psi_abc`` (3,) Wb
    with the d axis at ``theta_e`` (rad, electrical):
    :func:`spmsm.base.frames.abc_to_dq`."""
    psi_d, psi_q = abc_to_dq(psi_abc[0], psi_abc[1], psi_abc[2], theta_e)
    return float(psi_d), float(psi_q)


def sweep_steps(pb: Problem) -> int:
    """Rotor steps in the no-load sweep (``sweep_deg``): a whole number,
    covering at least 60 electrical degrees (one sixth of a period: with
    three phases and half-wave symmetry, a full period of phase a)."""
    fe = pb.fe
    K = fe.sweep_deg * math.pi / 180 / pb.step
    if abs(K - round(K)) > 1e-6 or fe.sweep_deg * pb.p < 60 - 1e-9:
        raise ParameterError(f"parameter 'sweep_deg' must be a whole number of rotor steps "
                             f"({math.degrees(pb.step):g} deg) and at least 60 electrical "
                             f"degrees ({60 / pb.p:g} deg mech) (got {fe.sweep_deg:g})")
    return int(round(K))


def period_of_phase_a(pb: Problem, psi: np.ndarray) -> np.ndarray:
    """Phase a's flux linkage over one electrical period (S = 2 pi/(p step)
    samples) from the sweep's (K, 3) phase values: psi_b(theta) =
    psi_a(theta - 2 pi/(3p)), psi_c(theta) = psi_a(theta + 2 pi/(3p)), and
    psi_a(theta + pi/p) = -psi_a(theta); overlaps are averaged."""
    S = int(round(2 * math.pi / pb.p / pb.step))
    third, half = S // 3, S // 2
    acc, cnt = np.zeros(S), np.zeros(S)
    k = np.arange(len(psi))
    for col, shift in ((0, 0), (1, -third), (2, third)):
        for sgn, extra in ((1.0, 0), (-1.0, half)):
            idx = (k + shift + extra) % S
            np.add.at(acc, idx, sgn * psi[:, col])
            np.add.at(cnt, idx, 1)
    if (cnt == 0).any():
        raise ParameterError("parameter 'sweep_deg' too short to cover an electrical period")
    return acc / cnt


@dataclass
class NoLoad:
    """No-load sweep.  ``k`` (K,) steps; ``torque`` (K,) N m; ``psi_per_turn``
    (K, 3) Wb per series turn; ``iterations`` (K,); ``residual`` (K,);
    ``first`` the solution at k = 0 (for the field plots).  With skew,
    ``torque`` and ``psi_per_turn`` are the means over the slices and
    ``psi_per_turn_unskewed`` (K, 3) the unskewed rotor's (the calibration's);
    without, both are the same array."""

    k: np.ndarray
    torque: np.ndarray
    psi_per_turn: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    first: Solution
    seconds: float
    psi_per_turn_unskewed: np.ndarray | None = None


def no_load_sweep(pb: Problem, progress: Callable[[str], None] | None = None) -> NoLoad:
    """Solve every rotor step of the sweep at no load (warm starts).

    With skew, the steps are extended by the slices' offsets (o_min ..
    o_max) and slice k's value at step j is the unskewed value at j + o_k:
    at no load a slice *is* the unskewed machine turned by its offset, so
    the means over the slices come from the one sweep, without a solve per
    slice."""
    t0 = time.perf_counter()
    K = sweep_steps(pb)
    offs = skewmod.offset_steps(pb)
    lo, hi = min(offs), max(offs)
    T, psi, its, res = [], [], [], []
    sol, first = None, None
    for k in range(lo, K + hi):
        sol = solve(pb, k, A0=None if sol is None else sol.A)
        if k == 0:
            first = sol
        T.append(post.arkkio_torque(pb, sol))
        psi.append(post.flux_linkage(pb, sol, 1.0))
        its.append(sol.iterations), res.append(sol.residual)
        if progress and (k - lo + 1) % 20 == 0:
            progress(f"no-load sweep {k - lo + 1}/{K + hi - lo}")
    T, psi = np.array(T), np.array(psi)
    base = np.arange(K) - lo                        # index of step j in the extended sweep
    T_sk = np.mean([T[base + o] for o in offs], axis=0)
    psi_sk = np.mean([psi[base + o] for o in offs], axis=0)
    psi_0 = psi[base]
    return NoLoad(np.arange(K), T_sk, psi_sk, np.array(its), np.array(res), first,
                  time.perf_counter() - t0, psi_0)


@dataclass
class Calibration:
    """``psi1_per_turn`` fundamental amplitude of psi_a per turn, Wb;
    ``phi`` its electrical phase, rad (theta_e = p theta_m - phi);
    ``turns`` series turns per phase used."""

    psi1_per_turn: float
    phi: float
    turns: float


def calibrate(pb: Problem, nl: NoLoad, psi_f: float, turns: float | None) -> Calibration:
    """The one calibration: turns = psi_f / (fundamental of psi_a per
    turn), unless ``turns`` is given (flux linkage is proportional to turns).
    On the unskewed rotor's flux linkage (see the module text)."""
    unskewed = nl.psi_per_turn if nl.psi_per_turn_unskewed is None else nl.psi_per_turn_unskewed
    per = period_of_phase_a(pb, unskewed)
    theta = np.arange(len(per)) * pb.step
    c = post.harmonic(theta, per, pb.p)
    psi1 = abs(c)                        # psi_a ~ psi1 cos(p theta + arg c)
    return Calibration(psi1, -float(np.angle(c)), psi_f / psi1 if turns is None else turns)


def theta_e(pb: Problem, cal: Calibration, k: int) -> float:
    return pb.p * k * pb.step - cal.phi


def back_emf(pb: Problem, nl: NoLoad, cal: Calibration, n_rpm: float) -> dict:
    """No-load back-EMF at ``n_rpm``: e = d psi / dt (spectral derivative
    over one electrical period).  Returns angles (deg elec), e_a, e_b, e_c
    (V), the fundamental's RMS E1, THD (%) and psi_f by Eq. 3."""
    psi_a = cal.turns * period_of_phase_a(pb, nl.psi_per_turn)
    S = len(psi_a)
    w_m = rpm_to_rad_s(n_rpm)
    h = np.fft.rfftfreq(S, d=1.0 / S)                    # harmonic order (electrical)
    spec = np.fft.rfft(psi_a)
    w_e = pb.p * w_m
    e_spec = 1j * h * w_e * spec                          # d/dt of each harmonic
    e_a = np.fft.irfft(e_spec, S)
    amp = 2 * np.abs(e_spec) / S
    E1_peak = amp[1]
    thd = 100 * math.sqrt(float(np.sum(amp[2:] ** 2))) / E1_peak
    third = S // 3
    e_b, e_c = np.roll(e_a, third), np.roll(e_a, -third)
    E1_rms = E1_peak / math.sqrt(2)
    # Eq. 3, psi_f = E1 / omega_e, with E1 the fundamental's peak (sqrt 2 x
    # its RMS): the project's psi_f is the peak flux linkage per phase.
    psi_f = math.sqrt(2) * E1_rms / w_e
    ang = np.degrees(np.arange(S) * 2 * math.pi / S)
    line = e_a - e_b
    return {"angle_elec_deg": ang, "e_a": e_a, "e_b": e_b, "e_c": e_c, "e_ab": line,
            "E1_rms_V": E1_rms, "E_line_rms_V": float(np.sqrt(np.mean(line ** 2))),
            "thd_pct": thd, "psi_f_Wb": psi_f, "omega_e": w_e}


def cogging(pb: Problem, nl: NoLoad, T_rated: float) -> dict:
    """Cogging torque over one period 2 pi / lcm(Q, 2p) (mechanical),
    averaging the periods in the sweep; peak-to-peak and Eq. 4's ratio."""
    period = 2 * math.pi / math.lcm(pb.fe.slots, 2 * pb.p)
    n = int(round(period / pb.step))
    reps = len(nl.torque) // n
    T = nl.torque[:reps * n].reshape(reps, n).mean(0)
    pp = float(T.max() - T.min())
    return {"angle_mech_deg": np.degrees(np.arange(n) * pb.step), "torque_Nm": T,
            "pp_Nm": pp, "pct_rated": 100 * pp / T_rated,          # Eq. 4
            "mean_Nm": float(T.mean()), "period_deg": math.degrees(period),
            "sweep_torque_Nm": nl.torque, "sweep_angle_mech_deg": np.degrees(nl.k * pb.step)}


def rated_load(pb: Problem, cal: Calibration, iq: float,
               A0: np.ndarray | list[np.ndarray] | None) -> dict:
    """Torque with i_d = 0, i_q = ``iq`` (currents turning with the rotor)
    at ``load_positions`` positions over the sweep: mean, ripple.  ``A0``
    a start for the first position (one, or one per skew slice)."""
    K = sweep_steps(pb)
    n = pb.fe.load_positions
    ks = np.unique(np.round(np.linspace(0, K, n, endpoint=False)).astype(int))
    T, sols = [], None
    for k in ks:
        i_abc = phase_currents(0.0, iq, theta_e(pb, cal, k))
        if sols is not None:
            starts = [s.A for s in sols]
        else:
            starts = A0 if isinstance(A0, list) else [A0] * len(skewmod.offset_steps(pb))
        sols = skewmod.solve_slices(pb, int(k), i_abc, cal.turns, starts)
        T.append(skewmod.torque(pb, sols))
    T = np.array(T)
    mean = float(T.mean())
    return {"angle_mech_deg": np.degrees(ks * pb.step), "torque_Nm": T, "mean_Nm": mean,
            "ripple_pct": 100 * float(T.max() - T.min()) / mean}


def virtual_work_check(pb: Problem, cal: Calibration, iq: float, k: int = 10) -> dict:
    """Arkkio torque at step ``k`` against co-energy difference over +-1
    step at the same (fixed) phase currents, rated i_q."""
    i_abc = phase_currents(0.0, iq, theta_e(pb, cal, k))
    s0 = solve(pb, k, i_abc, cal.turns)
    T_a = post.arkkio_torque(pb, s0)
    W = [post.coenergy(pb, solve(pb, k + d, i_abc, cal.turns, A0=s0.A), i_abc, cal.turns)
         for d in (-1, 1)]
    T_v = (W[1] - W[0]) / (2 * pb.step)
    return {"arkkio_Nm": T_a, "virtual_work_Nm": T_v,
            "difference_pct": 100 * abs(T_a - T_v) / abs(T_v)}


def frozen_inductances(pb: Problem, cal: Calibration, op: Solution | list[Solution], k: int
                       ) -> tuple[float, float]:
    """Ld, Lq, H, by frozen permeability: the reluctivities of the
    operating point ``op``, magnets off, 1 A on d and then on q.  ``op`` a
    list (one solution per skew slice): each slice frozen at its own
    reluctivities, the flux linkages averaged over the slices."""
    out = []
    th = theta_e(pb, cal, k)
    ops = op if isinstance(op, list) else [op]
    offs = skewmod.offset_steps(pb) if isinstance(op, list) else (0,)
    for d, q in ((1.0, 0.0), (0.0, 1.0)):
        i_abc = phase_currents(d, q, th)
        psi = np.mean([post.flux_linkage(pb, solve(pb, k + o, i_abc, cal.turns, magnets=0.0,
                                                   frozen_nu=s.nu), cal.turns)
                       for o, s in zip(offs, ops)], axis=0)
        psi_d, psi_q = dq_flux(psi, th)
        out.append(psi_d if d else psi_q)
    return out[0], out[1]


def energy_split(pb: Problem, cal: Calibration, op: Solution, k: int) -> dict:
    """Where a frozen-permeability 1 A q-axis field stores its energy (%):
    air gap and magnets (magnetising inductance), slots and openings (slot
    and tooth-tip leakage), iron."""
    th = theta_e(pb, cal, k)
    s = solve(pb, k, phase_currents(0.0, 1.0, th), cal.turns, magnets=0.0, frozen_nu=op.nu)
    A = post.full_potential(pb, s)
    w = 0.5 * s.nu * (element_b(pb, A) ** 2).sum(1) * pb.area
    reg = pb.mesh.region
    groups = {"gap_and_magnets": [REGIONS["rotor_gap"], REGIONS["stator_gap"],
                                  REGIONS["magnet"], REGIONS["rotor_air"]],
              "slots_and_openings": [REGIONS["coil"], REGIONS["opening"]],
              "iron": [REGIONS["rotor_iron"], REGIONS["stator_iron"]]}
    parts = {name: float(w[np.isin(reg, codes)].sum()) for name, codes in groups.items()}
    parts["gap_and_magnets"] += post.band_energy(pb, s)
    total = sum(parts.values())
    return {name: 100 * v / total for name, v in parts.items()}


def inductance_map(pb: Problem, cal: Calibration, i_rated: float, k: int = 0) -> dict:
    """Ld, Lq against current 0 .. 2 x rated on each axis at rotor step
    ``k``: apparent ((psi_d - psi_d0)/i_d, psi_q / i_q) and frozen
    permeability at each operating point.  Rows as dicts."""
    th = theta_e(pb, cal, k)
    currents = np.linspace(0, 2 * i_rated, pb.fe.inductance_points)
    s0 = skewmod.solve_slices(pb, k, (0, 0, 0), cal.turns)
    psi_d0, psi_q0 = dq_flux(skewmod.flux_linkage(pb, s0, cal.turns), th)
    rows = []
    for axis in ("d", "q"):
        prev = s0
        for i in currents:
            d, q = (i, 0.0) if axis == "d" else (0.0, i)
            s = skewmod.solve_slices(pb, k, phase_currents(d, q, th), cal.turns,
                                     [a.A for a in prev]) if i else s0
            prev = s
            psi_d, psi_q = dq_flux(skewmod.flux_linkage(pb, s, cal.turns), th)
            Ld_fp, Lq_fp = frozen_inductances(pb, cal, s, k)
            app = ((psi_d - psi_d0) / i if axis == "d" else (psi_q - psi_q0) / i) if i \
                else math.nan
            rows.append({"axis": axis, "i_A": float(i), "psi_d_Wb": psi_d, "psi_q_Wb": psi_q,
                         "Ld_H": Ld_fp, "Lq_H": Lq_fp, "L_apparent_H": app,
                         "iterations": max(a.iterations for a in s)})
    return {"rows": rows, "psi_d0": psi_d0, "psi_q0": psi_q0}


@dataclass
class FEResult:
    """All results of :func:`run_fe` (SI units; angles in degrees).

    ``scalars``: the headline numbers (``psi_f_Wb``, ``Ld_H``, ``Lq_H`` at
    the rated point by frozen permeability, ``emf_thd_pct``,
    ``cogging_pp_Nm``, ``cogging_pct_rated``, ``torque_rated_Nm``,
    ``torque_eq7_Nm``, ``ripple_rated_pct``, ``B_tooth_T``, ``B_yoke_T``,
    ...); ``inputs``: every geometry, material, winding and mesh value used
    (incl. the turns per phase); the other fields hold the curves.
    """

    scalars: dict
    inputs: dict
    emf: dict
    cog: dict
    load: dict
    inductance: dict
    gap_b: dict
    field_plot: dict
    vw: dict
    energy: dict
    timing: dict
    problem: Problem = field(repr=False)


def run_fe(params: Parameters, fe: FEParams, progress: Callable[[str], None] | None = None
           ) -> FEResult:
    """The whole check: mesh, no-load sweep, calibration, back-EMF,
    cogging, rated load, Ld/Lq map, virtual-work check."""
    motor = params.motor
    fe.check(motor.p)
    t0 = time.perf_counter()
    pb = build_problem(fe, motor.p)
    t_mesh = time.perf_counter() - t0
    if progress:
        progress(f"mesh: {pb.mesh.n_nodes} nodes, {pb.mesh.n_tris} triangles")
    nl = no_load_sweep(pb, progress)
    cal = calibrate(pb, nl, motor.psi_f, fe.turns_per_phase)
    emf = back_emf(pb, nl, cal, motor.n_N)
    T_N = rated_torque(motor)
    cog = cogging(pb, nl, T_N)
    i_rated = rated_iq(motor)
    t1 = time.perf_counter()
    ind = inductance_map(pb, cal, i_rated)
    t_ind = time.perf_counter() - t1
    if progress:
        progress("inductance map done")
    slices_rated = skewmod.solve_slices(pb, 0, phase_currents(0.0, i_rated, theta_e(pb, cal, 0)),
                                        cal.turns)
    skewed = len(slices_rated) > 1
    # the unskewed rotor at its mean position (the energy split's operating point)
    s_rated = solve(pb, 0, phase_currents(0.0, i_rated, theta_e(pb, cal, 0)), cal.turns,
                    A0=slices_rated[len(slices_rated) // 2].A) if skewed else slices_rated[0]
    Ld_r, Lq_r = frozen_inductances(pb, cal, slices_rated, 0)
    Ld_0, Lq_0 = frozen_inductances(pb, cal, skewmod.solve_slices(pb, 0) if skewed
                                    else [nl.first], 0)
    t2 = time.perf_counter()
    load = rated_load(pb, cal, i_rated, [s.A for s in slices_rated])
    t_load = time.perf_counter() - t2
    vw = virtual_work_check(pb, cal, i_rated)
    energy = energy_split(pb, cal, s_rated, 0)
    B_tooth, B_yoke = post.peak_iron_b(pb, nl.first)
    th_g, br_g = post.gap_radial_b(pb, nl.first)
    b1 = post.harmonic(th_g, br_g, pb.p)
    xy, tris, B = post.b_field_stator_frame(pb, nl.first)
    T_eq7 = torque(0.0, i_rated, emf["psi_f_Wb"], motor.Ld, motor.Lq, motor.p)  # i_d = 0
    Rs_est = resistance_estimate(fe, motor.p, cal.turns) if not fe.slotless else math.nan
    scalars = {
        "psi_f_Wb": emf["psi_f_Wb"], "Ld_H": Ld_r, "Lq_H": Lq_r,
        "Ld_noload_H": Ld_0, "Lq_noload_H": Lq_0, "saliency_rated": Lq_r / Ld_r,
        "E1_rms_V": emf["E1_rms_V"], "E_line_rms_V": emf["E_line_rms_V"],
        "emf_thd_pct": emf["thd_pct"], "cogging_pp_Nm": cog["pp_Nm"],
        "cogging_pct_rated": cog["pct_rated"], "cogging_mean_Nm": cog["mean_Nm"],
        "torque_rated_Nm": load["mean_Nm"], "torque_eq7_Nm": T_eq7,
        "torque_vs_eq7_pct": 100 * (load["mean_Nm"] - T_eq7) / T_eq7,
        "ripple_rated_pct": load["ripple_pct"], "B_tooth_T": B_tooth, "B_yoke_T": B_yoke,
        "B_gap1_T": abs(b1), "i_rated_A": i_rated, "T_rated_Nm": T_N,
        "turns_per_phase": cal.turns,
        "turns_per_coil": 3 * cal.turns / fe.slots * (2 if fe.layers == 1 else 1),
        "Rs_estimate_ohm": Rs_est,
        "arkkio_vs_virtual_work_pct": vw["difference_pct"],
        "nodes": pb.mesh.n_nodes, "triangles": pb.mesh.n_tris, "dofs": pb.red.n_red,
        "newton_iterations_max": int(nl.iterations.max()),
        "newton_iterations_mean": float(nl.iterations.mean()),
        "newton_residual_max": float(nl.residual.max()),
        "sweep_positions": len(nl.k), "step_deg": math.degrees(pb.step),
        "skew_deg": fe.skew_deg, "skew_slices_solved": len(skewmod.offset_steps(pb)),
    }
    inputs = {**asdict(fe), "p": motor.p,
              "skew_offsets_deg": [float(o) for o in skewmod.offsets_deg(pb)], "turns_per_phase": cal.turns,
              "turns_calibrated": fe.turns_per_phase is None, "psi_f_target_Wb": motor.psi_f,
              "n_N_rpm": motor.n_N}
    timing = {"mesh_s": t_mesh, "no_load_sweep_s": nl.seconds, "inductance_map_s": t_ind,
              "rated_load_s": t_load, "total_s": time.perf_counter() - t0}
    return FEResult(
        scalars=scalars, inputs=inputs, emf=emf, cog=cog, load=load, inductance=ind,
        gap_b={"theta_deg": np.degrees(th_g), "B_r_T": br_g, "B1_T": abs(b1),
               "B1_phase": float(np.angle(b1))},
        field_plot={"xy": xy, "tris": tris, "B": B, "A": post.full_potential(pb, nl.first)},
        vw=vw, energy=energy, timing=timing, problem=pb)


def sensitivity(params: Parameters, fe: FEParams, changes: dict[str, tuple[float, float]],
                coarse: dict | None = None) -> list[dict]:
    """Re-run calibration and rated-point Ld, Lq (frozen permeability) with
    one parameter at a time set to each of its two values, on a coarser
    band (``coarse``, default 72 steps per pole, 30-degree sweep).  Rows:
    name, value, turns, Ld_H, Lq_H."""
    coarse = {"band_steps": 72, "load_positions": 6} if coarse is None else coarse
    rows = []
    base = fe.updated(**coarse)
    for name, values in [("base", (None,))] + list(changes.items()):
        for v in values:
            f = base if name == "base" else base.updated(**{name: v})
            f.check(params.motor.p)
            pb = build_problem(f, params.motor.p)
            nl = no_load_sweep(pb)
            cal = calibrate(pb, nl, params.motor.psi_f, f.turns_per_phase)
            i_r = rated_iq(params.motor)
            s = solve(pb, 0, phase_currents(0.0, i_r, theta_e(pb, cal, 0)), cal.turns)
            Ld, Lq = frozen_inductances(pb, cal, s, 0)
            rows.append({"parameter": name, "value": v if v is not None else math.nan,
                         "turns_per_phase": cal.turns, "Ld_H": Ld, "Lq_H": Lq})
    return rows


__all__ = ["run_fe", "FEResult", "sensitivity", "phase_currents", "dq_flux"]
