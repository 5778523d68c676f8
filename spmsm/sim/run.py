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
``not_settled``, ``not_reached``, ``unstable``); the kernel decides it (its
module text gives the rules) and :func:`previous_rule_status` gives what the
project's earlier, coarser rule would have said.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from spmsm.sim import kernel, status
from spmsm.control.pi import ANTI_WINDUP_CODES, INTEGRATOR_CODES, VOLTAGE_LIMIT_CODES
from spmsm.sim.metrics import cost_F
from spmsm.model.parameters import (DEAD_TIME_COMPENSATIONS, INVERTER_MODELS, PAPER,
                                    SPEED_MEASUREMENTS, ParameterError, Parameters)
from spmsm.control.tuning import Gains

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
    """The kernel's input row (see :data:`spmsm.sim.kernel.ROW`)."""
    m = params.motor
    f = check_perturbation(perturb)
    plant = [getattr(m, n) * f.get(n, 1.0) for n in PLANT_NAMES]
    return np.array(plant + [m.p, m.Rs, m.Ld, m.Lq, m.psi_f,
                             *check_gains(gains).as_tuple(), m.Vdc, m.iq_max],
                    dtype=np.float64)


def kernel_config(params: Parameters) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's shared configuration and option arrays."""
    t, s, r, inv = params.timing, params.scenario, params.reading, params.inverter
    cfg = np.array([t.h, params.n_steps, params.steps_per_current_sample,
                    params.current_samples_per_speed_sample, s.n_ref, s.t_ramp,
                    s.T_load, round(s.t_load_on / t.h), round(s.t_load_off / t.h),
                    s.band, params.steps_per_carrier if inv.switching else 0,
                    inv.t_dead, r.encoder_counts], dtype=np.float64)
    opt = np.array([INTEGRATOR_CODES[r.current_integrator], r.current_delay,
                    r.speed_delay, ANTI_WINDUP_CODES[r.anti_windup],
                    SPEED_MEASUREMENTS.index(r.speed_measurement),
                    INTEGRATOR_CODES[r.speed_integrator],
                    VOLTAGE_LIMIT_CODES[r.voltage_limit],
                    INVERTER_MODELS.index(inv.inverter),
                    DEAD_TIME_COMPENSATIONS.index(inv.dead_time_comp)], dtype=np.int64)
    return cfg, opt


_STATUS_NAMES = np.array(status.STATUSES, dtype=object)
_LIMIT_NAMES = np.array(["", "voltage", "current", "voltage+current"], dtype=object)


def limit_name(v_limit_time_s, i_limit_time_s):
    """Which limit acted: ``"voltage"``, ``"current"``, ``"voltage+current"``
    or ``""``, from the times (s) each one acted.  Scalars or arrays."""
    code = (np.asarray(v_limit_time_s) > 0).astype(int) + 2 * (np.asarray(i_limit_time_s) > 0)
    names = _LIMIT_NAMES[code]
    return str(names) if names.ndim == 0 else names


def _metrics_frame(raw: np.ndarray) -> pd.DataFrame:
    """The kernel's metrics rows (n, len(kernel.METRICS)) as a frame: status
    name, the indicators with F (Eq. 14) before ``shortfall_rpm``, the name
    of the limit that acted and the status evidence (see
    :mod:`spmsm.sim.kernel`).  Built from one float block, which is what
    keeps a single run's Python overhead small."""
    n_ind = len(kernel.INDICATORS)                  # raw: status, indicators, evidence, energies
    col = kernel.METRICS.index
    block = np.empty((raw.shape[0], raw.shape[1]))  # indicators + F + evidence
    block[:, :n_ind - 1] = raw[:, 1:n_ind]
    block[:, n_ind - 1] = cost_F(raw[:, col("overshoot_pct")], raw[:, col("load_drop_rpm")],
                                 raw[:, col("recovery_time_s")], raw[:, col("iq_error_A")])
    block[:, n_ind:] = raw[:, n_ind:]
    df = pd.DataFrame(block, columns=[*kernel.INDICATORS[:-1], "F", kernel.INDICATORS[-1],
                                      *kernel.EVIDENCE, *kernel.ENERGIES])
    df.insert(0, "status", _STATUS_NAMES[raw[:, 0].astype(np.int64)])
    df.insert(n_ind + 2, "limit", limit_name(raw[:, col("v_limit_time_s")],
                                             raw[:, col("i_limit_time_s")]))
    return df


def previous_rule_status(metrics):
    """The status the project's earlier rule gave a run: ``unstable`` when it
    diverged, when a limit acted or the speed left the band in the last
    quarter of the unloaded end; else ``not_settled`` when a start or
    recovery time is undefined; else ``ok``.

    ``metrics``: a metrics frame (returns an array of names) or one run's
    metrics dict (returns a name).
    """
    def flag(name):
        return np.asarray(metrics[name], dtype=float) > 0.5
    old_unstable = flag("diverged") | flag("limit_in_final_quarter") | \
        flag("out_of_band_in_final_quarter")
    names = np.where(old_unstable, status.UNSTABLE,
                     np.where(flag("start_and_recovery_defined"), status.OK,
                              status.NOT_SETTLED)).astype(object)
    return str(names) if names.ndim == 0 else names


@dataclass
class Run:
    """One simulated scenario.

    ``trace``: one row per plant step (columns :data:`spmsm.sim.kernel.TRACE`:
    t_s, n_rpm, n_ref_rpm, id_A, iq_A, iq_ref_A, Te_Nm, ud_V, uq_V and also
    omega_m in rad/s and the load T_L_Nm); the voltages of a row are those
    applied from that instant to the next.  ``metrics``: the indicators
    (NaN where undefined), ``status``, ``limit`` and the status evidence
    (columns of :func:`run_rows`).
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
    def stable(self) -> bool:
        """Neither diverged nor oscillating."""
        return self.metrics["status"] != status.UNSTABLE


def run_rows(params: Parameters, rows: np.ndarray, n_record: int = 0
             ) -> tuple[pd.DataFrame, np.ndarray]:
    """Low level: simulate kernel rows (n, len(kernel.ROW)).

    Returns the metrics frame (one row per scenario: ``status``, the
    indicators of :data:`spmsm.sim.kernel.INDICATORS` with ``F`` before
    ``shortfall_rpm``, ``limit`` and :data:`spmsm.sim.kernel.EVIDENCE`) and
    the traces, shape (max(n_record, 1), n_steps+1 or 1, len(kernel.TRACE)).
    """
    cfg, opt = kernel_config(params)
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    metrics = np.zeros((rows.shape[0], len(kernel.METRICS)))
    shape = (max(n_record, 1), params.n_steps + 1 if n_record else 1, len(kernel.TRACE))
    trace = np.zeros(shape)
    kernel.run_batch(rows, cfg, opt, metrics, trace, n_record)
    return _metrics_frame(metrics), trace


def simulate(params: Parameters = PAPER, gains: Gains | None = None,
             perturb: Perturbation | None = None) -> Run:
    """Simulate one scenario and keep its time series.

    ``gains`` defaults to the matched scheme of ``params``.
    """
    from spmsm.control.tuning import matched
    gains = matched(params) if gains is None else gains
    row = scenario_row(params, gains, perturb)[None, :]
    frame, trace = run_rows(params, row, n_record=1)
    tr = pd.DataFrame(trace[0], columns=list(kernel.TRACE))
    if frame.loc[0, "status"] == status.UNSTABLE:
        tr = tr.dropna()
    return Run(params, gains, check_perturbation(perturb), tr, frame.iloc[0].to_dict())


def scenario_rows(params: Parameters, gains: Sequence[Gains],
                  perturbs: Sequence[Perturbation | None] | None = None) -> np.ndarray:
    """Kernel rows of ``len(gains)`` scenarios; ``perturbs`` (same length) or none."""
    if perturbs is None:
        perturbs = [None] * len(gains)
    if len(perturbs) != len(gains):
        raise ValueError("gains and perturbs must have the same length")
    rows = np.array([scenario_row(params, g, p) for g, p in zip(gains, perturbs)])
    return rows.reshape(len(gains), len(kernel.ROW))
