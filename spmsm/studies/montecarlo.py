"""How the Table 5 metrics are distributed when the plant is drawn at random
from the paper's box of perturbations."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import pandas as pd

from spmsm.studies.schemes import SCHEMES, scheme
from spmsm.model.parameters import ParameterError, Parameters
from spmsm.sim import status
from spmsm.studies.perturbation_box import METRIC_COLUMNS, PAPER_BOX, Box, run_plants


# -- Monte Carlo -------------------------------------------------------------------
def distribution(box: Box = PAPER_BOX) -> str:
    """The Monte Carlo distribution over ``box``, in words."""
    axes = ", ".join(f"{n} ~ U({lo:g}, {hi:g})" for n, (lo, hi) in box.ranges.items())
    return (f"independent uniform factors over each range of the box: {axes} "
            f"(Ldq: one factor for L_d and L_q together); all drawn up front as one "
            f"(samples x {len(box.names)}) array by numpy.random.default_rng(seed)"
            f".uniform, row by row; the same plants for every scheme")


MC_DISTRIBUTION = distribution(PAPER_BOX)
"""For the paper's box: Rs ~ U(0.8, 1.2), Ldq ~ U(0.8, 1.2), psi_f ~
U(0.9, 1.0), J ~ U(1.0, 1.5), independent."""

SUMMARY_STATS = ("p5", "median", "p95")


@dataclass
class MonteCarlo:
    """A Monte Carlo run.

    ``frame``: one row per (scheme, sample) — ``sample``, ``scheme``, the
    box's factors, ``status`` and :data:`METRIC_COLUMNS`, NaN where undefined;
    ``summary``: per scheme the 5th percentile, median and 95th percentile
    of every metric over the runs where it is defined, and the shares of
    unstable and not-settled runs (see :func:`summarise`).
    """

    frame: pd.DataFrame
    summary: dict[str, Any]
    wall_time_s: float = field(default=math.nan)


def draw_plants(samples: int, seed: int, box: Box = PAPER_BOX) -> np.ndarray:
    """The Monte Carlo plants: shape (samples, len(box.names)), see
    :func:`distribution`.  Rows are drawn in order, so the first ``k``
    plants of a larger draw with the same seed are the plants of a draw of
    ``k``."""
    check_samples(samples)
    check_seed(seed)
    rng = np.random.default_rng(seed)
    d = len(box.names)
    return rng.uniform(box.low, box.high, size=(samples, d))


def check_samples(samples: Any) -> int:
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ParameterError(f"option 'samples' must be a whole number >= 1 (got {samples!r})")
    return int(samples)


def check_seed(seed: Any) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"option 'seed' must be a whole number >= 0 (got {seed!r})")
    return int(seed)


def montecarlo(params: Parameters, samples: int, seed: int, box: Box = PAPER_BOX,
               schemes: Sequence[str] = SCHEMES, **scale) -> MonteCarlo:
    """``samples`` random plants from ``box`` (:func:`distribution`), each
    under every scheme of ``schemes`` (gains from ``params``).

    The plants are drawn before anything runs and the runs are independent,
    so the same seed gives the same frame whatever ``workers``,
    ``scheduler`` or ``chunk_size``.  Returns a :class:`MonteCarlo`; its
    frame is ordered by scheme, then sample.
    """
    box = box.for_plant(params)                    # plant=fe: without the map's axes
    x = draw_plants(samples, seed, box)
    gains = [scheme(name, params) for name in schemes]
    perturbs = [box.perturbation(row) for row in x]
    t0 = time.perf_counter()
    res = run_plants(params, [g for g in gains for _ in perturbs], perturbs * len(gains),
                      "monte carlo", **scale)
    wall = time.perf_counter() - t0
    head = pd.DataFrame({"sample": np.tile(np.arange(samples), len(gains)),
                         "scheme": np.repeat(list(schemes), samples)})
    facs = pd.DataFrame(np.tile(x, (len(gains), 1)), columns=list(box.names))
    frame = pd.concat([head, facs, res[["status", *METRIC_COLUMNS]]], axis=1)
    summary = summarise(frame)
    summary.update({"samples": samples, "seed": seed, "runs": len(frame),
                    "distribution": distribution(box), "box": box.as_dict()})
    return MonteCarlo(frame, summary, wall)


def summarise(frame: pd.DataFrame, metrics: Sequence[str] = METRIC_COLUMNS) -> dict[str, Any]:
    """Per scheme: ``share_limited``, ``share_not_settled``, ``share_not_reached``,
    ``share_unstable`` (fractions of the runs) and for each metric
    ``{"p5", "median", "p95"}`` over the runs where it is defined (NaN if it
    is defined nowhere), plus ``n`` of them.
    Percentiles by linear interpolation (``numpy.percentile``)."""
    out: dict[str, Any] = {"schemes": {}}
    for name, g in frame.groupby("scheme", sort=False):
        s: dict[str, Any] = {
            "runs": len(g),
            **{f"share_{name}": float((g["status"] == name).mean())
               for name in status.STATUSES if name != status.OK},
        }
        for m in metrics:
            v = g[m].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            if len(v):
                p5, med, p95 = np.percentile(v, [5, 50, 95])
                s[m] = {"p5": float(p5), "median": float(med), "p95": float(p95), "n": len(v)}
            else:
                s[m] = {"p5": math.nan, "median": math.nan, "p95": math.nan, "n": 0}
        out["schemes"][str(name)] = s
    return out
