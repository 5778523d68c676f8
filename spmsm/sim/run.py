"""Run the closed loop: one scenario with its time series, or a batch.

A *scenario* is a gain set and a plant perturbation under one set of
:class:`~spmsm.model.parameters.Parameters`.  The controller always uses the
nominal motor values of ``params`` for its decoupling; a perturbation
multiplies the plant's values only, so it is a true mismatch.  A change of the
motor itself (``--set`` on the command line) goes into ``params`` and so into
plant and controller alike.

Single runs and batches go through the same compiled kernel
(:mod:`spmsm.sim.kernel`), so a scenario gives the same numbers in either.
Each run has one status of :mod:`spmsm.sim.status` (``ok``, ``limited``,
``not_settled``, ``not_reached``, ``unstable``); the kernel decides it
(:mod:`spmsm.sim.status` gives the rules).

With ``plant=fe`` the plant is a flux map (:mod:`spmsm.model.flux_map`):
either given to :func:`simulate`, :func:`run_rows` (and
:func:`spmsm.sim.batch.simulate_batch`) as a
:class:`~spmsm.model.flux_map.FluxMap`, or read from the folder of the
parameter ``fe_maps`` (:func:`resolve_flux_map`).  Its inverse is computed
once per map and shared by every scenario of a batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from spmsm.control.tuning import Gains, check_tuning_resolved
from spmsm.model.flux_map import FluxMap
from spmsm.model.flux_map_inverse import inverse_of
from spmsm.base.frames import inverse_park_cs
from spmsm.model.parameters import PAPER, ParameterError, Parameters
from spmsm.sim import kernel, layout, status
from spmsm.sim.configuration import (NO_FW_TABLE, FieldWeakeningLimits, field_weakening_limits,
                                     forced_floors, kernel_config, map_feedforward_table,
                                     switching_values)
from spmsm.sim.metrics import cost_F
from spmsm.sim.plant_map import resolve_flux_map

PLANT_NAMES = ("Rs", "Ld", "Lq", "psi_f", "J", "B")
"""Motor values a perturbation may scale."""
PERTURB_ALIASES = {"Ldq": ("Ld", "Lq")}
"""``Ldq`` scales both inductances, as in Table 6."""

TABLE5_METRICS = ("start_time_s", "overshoot_pct", "load_drop_rpm",
                  "recovery_time_s", "iq_error_A")
REPORTED_METRICS = (*TABLE5_METRICS, "iq_peak_A", "u_peak_V", "itae_load", "F")
"""The metrics the studies beyond the paper report per scenario: Table 5's
five (s, %, r/min, s, A), the peak |i_q| (A), the peak |u| (V), the ITAE of
the speed error over the load window (r/min s^2) and F of Eq. 14."""
LIMIT_METRICS = ("shortfall_rpm", "v_limit_time_s", "i_limit_time_s")
"""What the limits did: the speed missing at the end of a phase the drive
could not finish (r/min, 0 when reached) and how long the voltage and the
current limit acted (s)."""

JSON_METRICS = ("status", *TABLE5_METRICS, "F", "limit", *LIMIT_METRICS)
"""The metrics of one run that the ``simulate`` command prints."""
TRACE_COLUMNS = ("t_s", "n_rpm", "n_ref_rpm", "id_A", "iq_A", "iq_ref_A", "Te_Nm", "ud_V", "uq_V")
"""The trace columns a run's CSV keeps (s, r/min, r/min, A, A, A, N m, V, V)."""


Perturbation = Mapping[str, float]

FE_FIXED = ("Ld", "Lq", "psi_f")
"""Plant values a flux map replaces: with ``plant=fe`` they cannot be
perturbed (the controller's nominal values still come from the motor)."""
FE_SKIP_REASON = ("plant=fe: the flux map replaces Ld, Lq and psi_f, and scaling a "
                  "saturating, position-dependent map by a factor is not the motor the FE "
                  "gives, so these perturbations are not run")
"""The one line the studies print for the perturbations they leave out under
``plant=fe`` (Table 6's psi_f, Ldq and combined cases; the box's Ldq and
psi_f axes)."""


def replaced_by_map(perturb: Perturbation | None) -> bool:
    """Whether ``perturb`` moves a value the flux map replaces
    (:data:`FE_FIXED`, aliases expanded)."""
    return any(n in FE_FIXED for n in check_perturbation(perturb))


def check_perturbation(perturb: Perturbation | None) -> dict[str, float]:
    """Expand aliases and check a ``{name: factor}`` perturbation."""
    out: dict[str, float] = {}
    for name, factor in (perturb or {}).items():
        targets = PERTURB_ALIASES.get(name, (name,))
        for target in targets:
            if target not in PLANT_NAMES:
                raise ParameterError(
                    f"unknown perturbation '{name}' (known: "
                    f"{', '.join(PLANT_NAMES + tuple(PERTURB_ALIASES))})")
        try:
            f = float(factor)
        except (TypeError, ValueError):
            raise ParameterError(f"perturbation '{name}' must be a number "
                                 f"(got {factor!r})") from None
        if not math.isfinite(f) or f <= 0:
            raise ParameterError(f"perturbation '{name}' must be a positive "
                                 f"finite factor (got {factor!r})")
        for target in targets:
            out[target] = out.get(target, 1.0) * f
    return out


def check_gains(gains: Gains) -> Gains:
    """Gains must be finite and not negative (zero integral gain is allowed)."""
    for name, value in gains.as_dict().items():
        if not math.isfinite(value) or value < 0:
            raise ParameterError(f"gain '{name}' must be a finite number >= 0 "
                                 f"(got {value})")
    return gains


def scenario_row(params: Parameters, gains: Gains,
                 perturb: Perturbation | None = None) -> np.ndarray:
    """The kernel's input row, built by name (:data:`spmsm.sim.layout.ROW`):
    the plant's motor values times ``perturb`` (and, for the temperatures
    of ``params.plant``, Rs times its copper factor and, on the dq plant,
    psi_f times the magnets' remanence factor: :mod:`spmsm.model.temperature`),
    the controller's nominal ones, the gains, the limits."""
    m = params.motor
    check_tuning_resolved(params)                   # the decoupling's Ld, Lq
    f = check_perturbation(perturb)
    if params.plant.fe and any(n in f for n in FE_FIXED):
        raise ParameterError(f"plant=fe: the flux map replaces {', '.join(FE_FIXED)}; "
                             f"they cannot be perturbed (got {', '.join(sorted(f))})")
    values = {n: getattr(m, n) * f.get(n, 1.0) for n in PLANT_NAMES}
    values["Rs"] *= params.plant.Rs_factor          # the hot winding (model.temperature)
    if not params.plant.fe:                         # the hot magnets; a flux map has its own
        values["psi_f"] *= params.plant.Br_factor
    values.update(p=m.p, Rs_c=m.Rs, Ld_c=m.Ld, Lq_c=m.Lq, psi_c=m.psi_f, Vdc=m.Vdc,
                  iq_max=m.iq_max, fe_forced_pp_rpm=0.0, fe_forced_iq_pp_A=0.0,
                  **check_gains(gains).as_dict())
    return layout.pack(layout.ROW, values)


_STATUS_NAMES = np.array(status.STATUSES, dtype=object)
_LIMIT_NAMES = np.array(["", "voltage", "current", "voltage+current"], dtype=object)


def limit_name(v_limit_time_s, i_limit_time_s):
    """Which limit acted: ``"voltage"``, ``"current"``, ``"voltage+current"``
    or ``""``, from the times (s) each one acted.  Scalars or arrays.  (With
    field weakening, :func:`run_rows` names a ``not_reached`` run's limit
    from the envelope instead: :meth:`FieldWeakeningLimits.limit`.)"""
    code = (np.asarray(v_limit_time_s) > 0).astype(int) + 2 * (np.asarray(i_limit_time_s) > 0)
    names = _LIMIT_NAMES[code]
    return str(names) if names.ndim == 0 else names


def _metrics_frame(raw: np.ndarray) -> pd.DataFrame:
    """The kernel's metrics rows (n, len(layout.METRICS)) as a frame: status
    name, the indicators with F (Eq. 14) before ``shortfall_rpm``, the name
    of the limit that acted and the status evidence (see
    :mod:`spmsm.sim.kernel`).  Built from one float block, which is what
    keeps a single run's Python overhead small."""
    n_ind = len(layout.INDICATORS)                  # raw: status, indicators, evidence, energies
    col = layout.METRICS.index
    block = np.empty((raw.shape[0], raw.shape[1]))  # indicators + F + evidence
    block[:, :n_ind - 1] = raw[:, 1:n_ind]
    block[:, n_ind - 1] = cost_F(raw[:, col("overshoot_pct")], raw[:, col("load_drop_rpm")],
                                 raw[:, col("recovery_time_s")], raw[:, col("iq_error_A")])
    block[:, n_ind:] = raw[:, n_ind:]
    df = pd.DataFrame(block, columns=[*layout.INDICATORS[:-1], "F", layout.INDICATORS[-1],
                                      *layout.EVIDENCE, *layout.ENERGIES])
    df.insert(0, "status", _STATUS_NAMES[raw[:, 0].astype(np.int64)])
    df.insert(n_ind + 2, "limit", limit_name(raw[:, col("v_limit_time_s")],
                                             raw[:, col("i_limit_time_s")]))
    return df


@dataclass
class Run:
    """One simulated scenario.

    ``trace``: one row per plant step (columns :data:`spmsm.sim.layout.TRACE`:
    t_s, n_rpm, n_ref_rpm, id_A, iq_A, iq_ref_A, Te_Nm, ud_V, uq_V, omega_m
    in rad/s, the load T_L_Nm, the rotor angle theta_m_rad and the phase-a
    columns ia_A, ua_V, ua_ref_V); the voltages of a row are those applied
    from that instant to the next.  ``metrics``: the indicators (NaN where
    undefined), ``status``, ``limit`` and the status evidence (columns of
    :func:`run_rows`).

    Whether a run "worked" has two answers: :attr:`bounded` (it neither
    diverged nor oscillated, so the loop is stable, though the drive may
    still miss its reference: ``not_settled``, ``not_reached``) and
    :attr:`valid` (``ok`` or ``limited``: it settled, and every metric is
    defined).
    """

    params: Parameters
    gains: Gains
    perturb: dict[str, float]
    trace: pd.DataFrame
    metrics: dict

    @property
    def status(self) -> str:
        """One of :data:`spmsm.sim.status.STATUSES`."""
        return self.metrics["status"]

    @property
    def bounded(self) -> bool:
        """Neither diverged nor oscillating (status is not ``unstable``).  True
        also for a ``not_settled`` or ``not_reached`` run: see :attr:`valid`."""
        return self.metrics["status"] != status.UNSTABLE

    @property
    def valid(self) -> bool:
        """``ok`` or ``limited``: bounded, settled, every metric defined."""
        return status.is_valid(self.metrics["status"])


def run_rows(params: Parameters, rows: np.ndarray, n_record: int = 0,
             flux_map: FluxMap | None = None) -> tuple[pd.DataFrame, np.ndarray]:
    """Low level: simulate kernel rows (n, len(layout.ROW)); ``flux_map``
    for ``plant=fe`` (:func:`resolve_flux_map`).

    Returns the metrics frame (one row per scenario: ``status``, the
    indicators of :data:`spmsm.sim.layout.INDICATORS` with ``F`` before
    ``shortfall_rpm``, ``limit`` and :data:`spmsm.sim.layout.EVIDENCE`) and
    the traces, shape (max(n_record, 1), n_steps+1 or 1, len(layout.TRACE)).
    """
    fmap = resolve_flux_map(params, flux_map)
    inverse = None if fmap is None else inverse_of(fmap)
    fw_limits = None if params.reading.field_weakening == "none" else \
        field_weakening_limits(params, fmap)
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    metrics = np.zeros((rows.shape[0], len(layout.METRICS)))
    shape = (max(n_record, 1), params.n_steps + 1 if n_record else 1, len(layout.TRACE))
    trace = np.zeros(shape)
    if fmap is not None:                         # the forced ripple of each row's gains
        rows = rows.copy()
        rows[:, [layout.R.fe_forced_pp_rpm, layout.R.fe_forced_iq_pp_A]] = \
            forced_floors(params, rows, fmap)
    fw_table = map_feedforward_table(params, fmap)
    cfg, opt = kernel_config(params, inverse, fw_limits, fw_table is not None)
    kernel.run_batch(rows, cfg, opt, metrics, trace, n_record,
                     None if inverse is None else inverse.table,
                     NO_FW_TABLE if fw_table is None else fw_table, switching_values(params))
    frame = _metrics_frame(metrics)
    if fw_limits is not None:      # not_reached with field weakening: the envelope's constraint
        frame.loc[frame["status"] == status.NOT_REACHED, "limit"] = fw_limits.limit()
    return frame, trace


def simulate(params: Parameters = PAPER, gains: Gains | None = None,
             perturb: Perturbation | None = None, flux_map: FluxMap | None = None) -> Run:
    """Simulate one scenario and keep its time series.

    ``gains`` defaults to the matched scheme of ``params``; ``flux_map``
    the plant of ``plant=fe`` when not read from ``fe_maps``
    (:func:`resolve_flux_map`).
    """
    from spmsm.control.tuning import matched
    gains = matched(params) if gains is None else gains
    row = scenario_row(params, gains, perturb)[None, :]
    frame, trace = run_rows(params, row, n_record=1, flux_map=flux_map)
    tr = trace[0]
    if not params.inverter.switching:
        add_stationary_columns(tr, params.motor.p)
    tr = pd.DataFrame(tr, columns=list(layout.TRACE), copy=False)   # the frame owns it
    if frame.loc[0, "status"] == status.UNSTABLE:
        tr = tr.dropna()
    return Run(params, gains, check_perturbation(perturb), tr, frame.iloc[0].to_dict())


def add_stationary_columns(trace: np.ndarray, p: int) -> None:
    """Fill the phase-a columns (:data:`spmsm.sim.layout.STATIONARY_TRACE`)
    of an average-inverter trace (shape (n, len(TRACE))) in place, from its dq
    columns at the electrical angle p theta_m: i_a and u_a by the inverse
    Park and Clarke transforms, and u_a* = u_a (the average inverter applies
    its command).  Vectorised over the run; the switching kernel writes these
    columns itself."""
    T = layout.T
    theta_e = p * trace[:, T.theta_m_rad]
    cos_th, sin_th = np.cos(theta_e), np.sin(theta_e)        # once for both vectors
    # phase a is alpha (inverse Clarke of a zero-sequence-free set)
    trace[:, T.ia_A] = inverse_park_cs(trace[:, T.id_A], trace[:, T.iq_A], cos_th, sin_th)[0]
    trace[:, T.ua_V] = inverse_park_cs(trace[:, T.ud_V], trace[:, T.uq_V], cos_th, sin_th)[0]
    trace[:, T.ua_ref_V] = trace[:, T.ua_V]


def scenario_rows(params: Parameters, gains: Sequence[Gains],
                  perturbs: Sequence[Perturbation | None] | None = None) -> np.ndarray:
    """Kernel rows of ``len(gains)`` scenarios; ``perturbs`` (same length) or none."""
    if perturbs is None:
        perturbs = [None] * len(gains)
    if len(perturbs) != len(gains):
        raise ValueError("gains and perturbs must have the same length")
    rows = np.array([scenario_row(params, g, p) for g, p in zip(gains, perturbs)])
    return rows.reshape(len(gains), len(layout.ROW))


__all__ = ["PLANT_NAMES", "PERTURB_ALIASES", "TABLE5_METRICS", "REPORTED_METRICS",
           "LIMIT_METRICS", "JSON_METRICS", "TRACE_COLUMNS", "Perturbation", "FE_FIXED",
           "FE_SKIP_REASON", "replaced_by_map", "check_perturbation", "check_gains",
           "scenario_row", "limit_name", "Run", "run_rows", "simulate",
           "add_stationary_columns", "scenario_rows", "resolve_flux_map", "kernel_config",
           "forced_floors", "field_weakening_limits", "FieldWeakeningLimits"]
