"""Flux maps of the finite-element motor: psi_d, psi_q and torque on a grid
of i_d x i_q x rotor position, for a plant that carries
saturation, cross-saturation, cogging and the EMF harmonics.

The grid (:class:`MapGrid`, FE names ``map_*`` of
:class:`~spmsm.fe.parameters.FEParams`):

* i_d: ``map_n_id`` values evenly from ``map_id_min`` x iq_max to
  ``map_id_max`` x iq_max (default 7, -iq_max .. +0.5 iq_max, steps of
  0.25 iq_max, i_d = 0 among them);
* i_q: ``map_n_iq`` values evenly from -``map_iq_max`` x iq_max to
  +``map_iq_max`` x iq_max (default 9, -1.2 .. 1.2 iq_max, steps of
  0.3 iq_max, i_q = 0 among them);
* theta_e: ``map_n_theta`` positions of the rotor's d axis (electrical)
  evenly over [0, 60) deg, the end left out: 60 deg elec is the period of
  every dq quantity of a symmetric three-phase winding (its 6k-th
  harmonics), and it holds whole periods of the slot ripple (30 deg elec for
  24 slots and 4 poles).  Default 24 (2.5 deg elec = 1.25 deg mech steps, 12
  per slot-ripple period).  A reader interpolates periodically in theta.

iq_max is the drive's current limit, ``params.motor.iq_max`` (2 x the
rated-torque current T_N/K_t unless set: 19.9 A for the paper's motor).

Each point is one nonlinear solve of :func:`spmsm.fe.solver.solve` (the
same mesh, band, Newton method and turns calibration as ``python -m spmsm
fe``; with skew one per slice, :mod:`spmsm.fe.skew`): the phase currents
``dq_to_abc(i_d, i_q, theta_e)`` at the rotor position of theta_e, the phase
flux linkages to (psi_d, psi_q) by the amplitude-invariant Park transform
(:mod:`spmsm.base.frames`) and the torque by Arkkio's method.  The torque
of the dq model is Eq. 7, T = 1.5 p (psi_d i_q - psi_q i_d); the map's
torque differs from it at each position by dW'/dtheta (cogging and
ripple), and equals it in the mean over a period.

Solutions are reused: the mesh, its element matrices and the no-load sweep
(the calibration) once; each i_d row is two chains of warm starts, from
i_q = 0 upwards and from just below it downwards; the first position of
each i_q starts from the previous i_q's, the others from the bilinear
predictor A(i_q', theta) + A(i_q, theta') - A(i_q', theta') of the three
neighbours solved before (i_q' the previous current, theta' the previous
position), which saves about one Newton iteration in five.  The chains run
in parallel processes (``workers``; :data:`START_METHOD`) or on a Dask
cluster (``scheduler``), each from a fresh preconditioner, so the result
does not depend on how they are spread.

:func:`flux_maps` returns a :class:`FluxMapData`; :func:`write_maps` writes
``flux_map.csv`` (columns :data:`COLUMNS`, one row per grid point, sorted
i_d-major, then i_q, then theta: ``values.reshape(n_id, n_iq, n_theta)``)
and ``fe_maps.json`` (grid, turns, skew, every input, times), atomically.
``spmsm.studies.cache.flux_maps`` keeps the result per set of inputs.
"""

from __future__ import annotations

import copy
import json
import math
import os
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from spmsm.fe import skew as skewmod
from spmsm.fe.parameters import FEParams
from spmsm.fe.solver import Problem, build_problem
from spmsm.fe.study import Calibration, calibrate, dq_flux, no_load_sweep, phase_currents, theta_e
from spmsm.model.parameters import ParameterError, Parameters
from spmsm.base.processes import CONNECT_TIMEOUT_S, die_with_parent

COLUMNS = ("id_A", "iq_A", "theta_e_deg", "psi_d_Wb", "psi_q_Wb", "T_Nm")
"""The columns of ``flux_map.csv``, in this order (the contract with the
plant that reads it)."""

THETA_SPAN_DEG = 60.0
"""The map's span of rotor positions, deg electrical (the dq period)."""

CSV_NAME, JSON_NAME = "flux_map.csv", "fe_maps.json"


@dataclass(frozen=True)
class MapGrid:
    """The grid: ``i_d`` (n_id,) A, ``i_q`` (n_iq,) A, ``theta_e_deg``
    (n_theta,) deg electrical over [theta0, theta0 + 60), ``k`` (n_theta,) the
    rotor steps of those positions, ``iq_max`` A the current limit."""

    i_d: np.ndarray
    i_q: np.ndarray
    theta_e_deg: np.ndarray
    k: np.ndarray
    iq_max: float

    @property
    def shape(self) -> tuple[int, int, int]:
        return len(self.i_d), len(self.i_q), len(self.theta_e_deg)


@dataclass
class FluxMapData:
    """The flux maps and what they were made from.

    ``psi_d``, ``psi_q`` (n_id, n_iq, n_theta) Wb and ``torque`` (same
    shape) N m on ``grid``; ``turns_per_phase`` the series turns used;
    ``psi_f`` the calibration's target, Wb; ``skew`` the skew (deg, slices,
    the offsets solved); ``inputs`` every FE input (:class:`FEParams` as a
    dict) and the motor's parameters; ``solver`` Newton statistics;
    ``timing`` seconds per part.
    """

    grid: MapGrid
    psi_d: np.ndarray
    psi_q: np.ndarray
    torque: np.ndarray
    turns_per_phase: float
    psi_f: float
    skew: dict
    inputs: dict
    solver: dict
    timing: dict = field(default_factory=dict)

    def table(self) -> np.ndarray:
        """(n_id n_iq n_theta, 6) rows of :data:`COLUMNS`, i_d-major, then
        i_q, then theta."""
        I, Q, TH = np.meshgrid(self.grid.i_d, self.grid.i_q, self.grid.theta_e_deg,
                               indexing="ij")
        return np.stack([a.ravel() for a in (I, Q, TH, self.psi_d, self.psi_q, self.torque)], 1)

    def metadata(self) -> dict:
        """The content of ``fe_maps.json``."""
        g = self.grid
        return {
            "columns": list(COLUMNS),
            "order": "id-major, then iq, then theta: values.reshape(n_id, n_iq, n_theta)",
            "grid": {"id_A": g.i_d.tolist(), "iq_A": g.i_q.tolist(),
                     "theta_e_deg": g.theta_e_deg.tolist(), "shape": list(g.shape),
                     "theta_period_e_deg": THETA_SPAN_DEG, "theta_endpoint": False,
                     "rotor_steps": g.k.tolist(), "iq_max_A": g.iq_max},
            "turns_per_phase": self.turns_per_phase,
            "psi_f_target_Wb": self.psi_f,
            "skew": self.skew,
            "inputs": self.inputs,
            "solver": self.solver,
            "timing_s": self.timing,
        }


def map_grid(params: Parameters, fe: FEParams, pb: Problem, cal: Calibration) -> MapGrid:
    """The grid of ``fe``'s ``map_*`` names for the current limit
    ``params.motor.iq_max``; the positions are whole rotor steps, the first
    the step nearest theta_e = 0 (mod 60 deg), so theta_e starts at 0 when the
    winding's axis lies on a rotor step (it does for the default model)."""
    iq_max = float(params.motor.iq_max)
    i_d = np.linspace(fe.map_id_min, fe.map_id_max, fe.map_n_id) * iq_max
    i_q = np.linspace(-fe.map_iq_max, fe.map_iq_max, fe.map_n_iq) * iq_max
    for a in (i_d, i_q):
        a[np.abs(a) < 1e-12 * iq_max] = 0.0          # an exact zero where the grid has one
    step_e = pb.p * pb.step                             # rad electrical per rotor step
    per = int(round(math.radians(THETA_SPAN_DEG) / step_e))
    k0 = int(round(cal.phi / step_e)) % per             # theta_e(k0) = 0 (mod 60 deg)
    dk = per // fe.map_n_theta
    k = k0 + dk * np.arange(fe.map_n_theta)
    th0 = math.degrees(theta_e(pb, cal, k0))
    th0 = (th0 + THETA_SPAN_DEG / 2) % THETA_SPAN_DEG - THETA_SPAN_DEG / 2
    if abs(th0) < 1e-7:
        th0 = 0.0
    theta = th0 + math.degrees(step_e) * dk * np.arange(fe.map_n_theta)
    return MapGrid(i_d, i_q, theta, k, iq_max)


# -- one i_d row --------------------------------------------------------------------

START_METHOD = "fork"
"""How the worker processes start (:mod:`multiprocessing`): ``fork`` where
the platform has it (the problem is inherited, not pickled), else ``spawn``
(each worker imports the package, seconds, and unpickles the problem, about
7 MB for the default mesh)."""

_SHARED: dict = {}
"""The problem, calibration and grid in a worker process (:func:`_init_worker`)."""


def _chains(grid: MapGrid) -> list[tuple[int, tuple[int, ...]]]:
    """The tasks: for each i_d row ``a`` two chains of i_q indices, from the
    smallest i_q >= 0 upwards and from the one below it downwards, so that
    each chain starts near no load and the tasks balance on the workers."""
    n_iq = len(grid.i_q)
    mid = int(np.searchsorted(grid.i_q, 0.0))
    halves = [tuple(range(mid, n_iq)), tuple(range(mid - 1, -1, -1))]
    return [(a, h) for a in range(len(grid.i_d)) for h in halves if h]


def _chain(pb: Problem, cal: Calibration, grid: MapGrid, task: tuple[int, tuple[int, ...]]
           ) -> tuple:
    """Solve one chain (i_d row ``a``, i_q indices ``js``) from a fresh
    preconditioner, so that its results do not depend on what ran before:
    (a, js, psi_d, psi_q, T (len(js), n_theta), Newton iterations, largest
    residual)."""
    a, js = task
    pb = copy.copy(pb)                             # own factors, also among threads
    pb.reset_preconditioner()
    n_s = len(skewmod.offset_steps(pb))
    n_th = len(grid.k)
    psi_d, psi_q, T = (np.empty((len(js), n_th)) for _ in range(3))
    its, res = [], 0.0
    i_d = float(grid.i_d[a])
    prev = None                                    # [theta][slice] potentials of the last i_q
    for b, i_q in enumerate(grid.i_q[list(js)]):
        row: list[list[np.ndarray]] = []
        for j, k in enumerate(grid.k):
            th = theta_e(pb, cal, int(k))
            if prev is None:
                starts = row[j - 1] if j else [None] * n_s
            elif j == 0:
                starts = prev[0]
            else:                                  # bilinear predictor
                starts = [p1 + r0 - p0 for p1, r0, p0 in zip(prev[j], row[j - 1], prev[j - 1])]
            sols = skewmod.solve_slices(pb, int(k), phase_currents(i_d, float(i_q), th),
                                        cal.turns, starts)
            psi_d[b, j], psi_q[b, j] = dq_flux(skewmod.flux_linkage(pb, sols, cal.turns), th)
            T[b, j] = skewmod.torque(pb, sols)
            its.extend(s.iterations for s in sols)
            res = max(res, max(s.residual for s in sols))
            row.append([s.A for s in sols])
        prev = row
    return a, js, psi_d, psi_q, T, its, res


def _init_worker(parent: int, pb: Problem, cal: Calibration, grid: MapGrid) -> None:
    """Worker-process initializer: tie the worker to its parent, keep the map's inputs."""
    die_with_parent(parent)
    _SHARED.update(pb=pb, cal=cal, grid=grid)


def _chain_in_worker(task: tuple[int, tuple[int, ...]]) -> tuple:
    return _chain(_SHARED["pb"], _SHARED["cal"], _SHARED["grid"], task)


def _run_local(pb: Problem, cal: Calibration, grid: MapGrid, tasks: list, n_workers: int):
    """The chains' results in task order, on ``n_workers`` local processes (1: this one)."""
    if n_workers == 1:
        yield from (_chain(pb, cal, grid, t) for t in tasks)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    method = START_METHOD if START_METHOD in multiprocessing.get_all_start_methods() else "spawn"
    with ProcessPoolExecutor(n_workers, mp_context=multiprocessing.get_context(method),
                             initializer=_init_worker,
                             initargs=(os.getpid(), pb, cal, grid)) as pool:
        yield from pool.map(_chain_in_worker, tasks)


def _run_dask(pb: Problem, cal: Calibration, grid: MapGrid, tasks: list, scheduler):
    """The chains' results in task order on a Dask cluster: ``scheduler`` a
    ``distributed.Client`` or a scheduler's address."""
    try:
        from distributed import Client
    except ImportError:                                   # pragma: no cover
        raise ParameterError("option 'scheduler' needs dask.distributed installed") from None
    own = not isinstance(scheduler, Client)
    if own:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise ParameterError(f"option 'scheduler': cannot reach '{scheduler}' ({exc})"
                                 ) from None
    else:
        client = scheduler
    try:
        shared = client.scatter([pb, cal, grid], broadcast=True)
        futures = [client.submit(_chain, *shared, t, pure=False) for t in tasks]
        for future in futures:                      # in order; the rest run meanwhile
            yield future.result()
    finally:
        if own:
            client.close()


def _workers(workers: int | None, tasks: int) -> int:
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    n = (cores or 1) if workers is None else workers
    if n < 1:
        raise ParameterError(f"option 'workers' must be at least 1 (got {workers})")
    return max(1, min(n, tasks))


def flux_maps(params: Parameters, fe: FEParams, workers: int | None = None,
              progress: Callable[[str], None] | None = None,
              scheduler=None) -> FluxMapData:
    """The flux maps of the motor ``params.motor`` (its ``p``, ``psi_f`` for
    the turns calibration, ``iq_max`` for the grid) on the FE model ``fe``,
    with the magnets at ``params.plant.T_magnet_C`` (remanence times
    ``params.plant.Br_factor``; the turns calibrated on the 20 deg C magnets,
    :mod:`spmsm.model.temperature`).

    ``workers``: processes for the i_d rows (``None``: every core this
    process may use; 1: this process); ``scheduler``: instead, a Dask
    cluster (a ``distributed.Client`` or a scheduler's address); both
    result-neutral.  Checks
    ``fe`` (:meth:`FEParams.check`, :meth:`FEParams.check_maps`) before
    anything is meshed; a broken rule is a one-line ParameterError."""
    motor = params.motor
    fe.check(motor.p)
    fe.check_maps(motor.p)
    n_workers = _workers(workers, 2 * fe.map_n_id)
    t0 = time.perf_counter()
    pb = build_problem(fe, motor.p)
    t_mesh = time.perf_counter() - t0
    nl = no_load_sweep(pb)
    cal = calibrate(pb, nl, motor.psi_f, fe.turns_per_phase)
    k_br = params.plant.Br_factor
    if k_br != 1.0:
        # The hot magnets (T_magnet_C): the turns and the d-axis position are
        # the cold motor's, calibrated above at 20 deg C; the magnets' source
        # is linear in Br at a fixed recoil permeability (model.temperature).
        # (a shallow copy keeps the assembled matrices the Problem caches)
        pb = copy.copy(pb)
        pb.fe, pb.f_mag = fe.updated(Br=fe.Br * k_br), pb.f_mag * k_br
    t_cal = time.perf_counter() - t0 - t_mesh
    grid = map_grid(params, fe, pb, cal)
    if progress:
        progress(f"mesh {pb.mesh.n_nodes} nodes; calibrated {cal.turns:.4g} turns; grid "
                 f"{grid.shape} x {len(skewmod.offset_steps(pb))} slice(s) on {n_workers} "
                 f"worker(s)")
    shape = grid.shape
    psi_d, psi_q, T = (np.empty(shape) for _ in range(3))
    its: list[int] = []
    res = 0.0
    tasks = _chains(grid)
    t1 = time.perf_counter()
    if scheduler is not None:
        results = _run_dask(pb, cal, grid, tasks, scheduler)
    else:
        results = _run_local(pb, cal, grid, tasks, n_workers)
    for done, (a, js, pd_, pq_, T_, it_, r_) in enumerate(results, 1):
        psi_d[a, list(js)], psi_q[a, list(js)], T[a, list(js)] = pd_, pq_, T_
        its.extend(it_)
        res = max(res, r_)
        if progress:
            progress(f"flux map: chain {done}/{len(tasks)} (i_d row {a + 1})")
    t_maps = time.perf_counter() - t1
    offs = skewmod.offsets_deg(pb)
    return FluxMapData(
        grid=grid, psi_d=psi_d, psi_q=psi_q, torque=T, turns_per_phase=float(cal.turns),
        psi_f=float(motor.psi_f),
        skew={"skew_deg": fe.skew_deg, "skew_slices": fe.skew_slices,
              "slices_solved": len(offs), "slice_offsets_deg": [float(o) for o in offs],
              "offsets_rule": "((k + 0.5)/n - 0.5) x skew_deg, k = 0 .. n-1"},
        inputs={"fe": asdict(fe), "motor": asdict(motor), "p": motor.p,
                "turns_calibrated": fe.turns_per_phase is None,
                "T_magnet_C": params.plant.T_magnet_C, "alpha_Br": params.plant.alpha_Br,
                "Br_at_T_magnet": fe.Br * k_br},
        solver={"nodes": pb.mesh.n_nodes, "dofs": pb.red.n_red, "solves": len(its),
                "newton_iterations_mean": float(np.mean(its)),
                "newton_iterations_max": int(np.max(its)), "newton_residual_max": res,
                "workers": n_workers, "step_deg": math.degrees(pb.step)},
        timing={"mesh_s": t_mesh, "no_load_calibration_s": t_cal, "maps_s": t_maps,
                "total_s": time.perf_counter() - t0})


# -- writing ------------------------------------------------------------------------

def write_maps(data: FluxMapData, out_dir: str | os.PathLike) -> Path:
    """Write ``flux_map.csv`` and ``fe_maps.json`` into ``out_dir``
    atomically: both go to a temporary folder beside it first, then are
    renamed into place (the folder itself when it does not exist yet), so a
    failure leaves neither half-written.  Returns the folder."""
    out = Path(out_dir)
    parent = out.parent if str(out.parent) else Path(".")
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=parent))
    try:
        np.savetxt(tmp / CSV_NAME, data.table(), fmt="%.10g", delimiter=",",
                   header=",".join(COLUMNS), comments="")
        (tmp / JSON_NAME).write_text(json.dumps(_json_ready(data.metadata()), indent=2,
                                                allow_nan=False) + "\n", encoding="utf-8")
        if not out.exists():
            os.rename(tmp, out)
        else:
            for name in (CSV_NAME, JSON_NAME):
                os.replace(tmp / name, out / name)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return out


def _json_ready(value):
    """JSON-safe copy: numpy scalars and arrays as numbers and lists, NaN
    and inf as None."""
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_json_ready(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def read_maps(folder: str | os.PathLike) -> tuple[np.ndarray, dict]:
    """(rows (N, 6) of :data:`COLUMNS`, metadata) of a folder written by
    :func:`write_maps` (a check of the contract; the plant has its own
    reader)."""
    folder = Path(folder)
    with open(folder / CSV_NAME, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    if tuple(header) != COLUMNS:
        raise ParameterError(f"'{folder / CSV_NAME}' must have the columns {','.join(COLUMNS)} "
                             f"(got {','.join(header)})")
    rows = np.loadtxt(folder / CSV_NAME, delimiter=",", skiprows=1, ndmin=2)
    meta = json.loads((folder / JSON_NAME).read_text(encoding="utf-8"))
    return rows, meta


__all__ = ["COLUMNS", "MapGrid", "FluxMapData", "flux_maps", "map_grid", "write_maps",
           "read_maps"]
