"""The loop figures of :mod:`spmsm.control.loops` for the study's cases: per
scheme, per implementation reading, per plant perturbation, and Table 4
beside the paper's printed gains."""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np
import pandas as pd

from spmsm.control.loops import (current_closed_loop, current_margins, current_open_loop,
                                 speed_closed_loop, speed_margins, speed_open_loop)
from spmsm.control.margins import nyquist_frequency, response
from spmsm.control.tuning import Gains
from spmsm.model.parameters import Parameters
from spmsm.paper.compare import deviation_pct
from spmsm.paper.printed import TABLE4
from spmsm.studies.schemes import SCHEMES, scheme


def margins_table(params: Parameters, schemes: Iterable[str] = SCHEMES,
                  gains: dict[str, Gains] | None = None) -> pd.DataFrame:
    """One row per (scheme, loop) with the fields of :class:`LoopMargins`.

    ``gains`` maps names to gain sets; by default the Table 4 schemes of
    ``params`` (:func:`spmsm.studies.schemes.scheme`).
    """
    if gains is None:
        gains = {name: scheme(name, params) for name in schemes}
    rows = []
    for name, g in gains.items():
        for loop, fn in (("current", current_margins), ("speed", speed_margins)):
            rows.append({"scheme": name, "loop": loop, **fn(params, g).as_dict()})
    return pd.DataFrame(rows).set_index(["scheme", "loop"])


def reading_table(params: Parameters, gains: Gains,
                  readings: Sequence[dict]) -> pd.DataFrame:
    """Margins of one gain set under several readings of the discrete PI.

    ``readings``: dicts of :class:`spmsm.model.reading.Reading` fields to change,
    e.g. ``{"current_delay": 1}``.  One row per (reading, loop).
    """
    rows = []
    for change in readings:
        p = params.updated(change)
        label = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                          for k, v in change.items()) or "default"
        for loop, fn in (("current", current_margins), ("speed", speed_margins)):
            rows.append({"reading": label, "loop": loop, **fn(p, gains).as_dict()})
    return pd.DataFrame(rows).set_index(["reading", "loop"])


def perturbation_table(params: Parameters, gains: Gains,
                       perturbs: dict[str, dict[str, float]]) -> pd.DataFrame:
    """Margins of one gain set when the motor differs from its nominal values.

    ``perturbs`` maps a label to ``{motor field: factor}``, e.g.
    ``{"J+50%": {"J": 1.5}}``; ``Ldq`` scales both inductances (Table 6).
    The gains stay those given, so this is the linear counterpart of the
    paper's perturbation test.  (The decoupling is still taken as exact.)
    One row per (case, loop).
    """
    rows = []
    for label, factors in perturbs.items():
        expanded: dict[str, float] = {}
        for name, f in factors.items():
            for target in (("Ld", "Lq") if name == "Ldq" else (name,)):
                expanded[target] = getattr(params.motor, target) * f
        p = params.updated(expanded)
        for loop, fn in (("current", current_margins), ("speed", speed_margins)):
            rows.append({"case": label, "loop": loop, **fn(p, gains).as_dict()})
    return pd.DataFrame(rows).set_index(["case", "loop"])


def bode_frame(sys, omega: np.ndarray | None = None, n: int = 600) -> pd.DataFrame:
    """Magnitude (dB) and unwrapped phase (deg) of ``sys`` up to Nyquist."""
    if omega is None:
        w_hi = nyquist_frequency(sys)
        omega = np.geomspace(w_hi * 1e-4, w_hi * 0.999, n)
    h = response(sys, omega)
    return pd.DataFrame({"omega_rad_s": omega,
                         "magnitude_dB": 20.0 * np.log10(np.abs(h)),
                         "phase_deg": np.degrees(np.unwrap(np.angle(h)))})


def bode_frames(params: Parameters, loop: str, kind: str = "open",
                schemes: Iterable[str] = SCHEMES) -> dict[str, pd.DataFrame]:
    """Bode data of one loop (``current``/``speed``), ``open`` or ``closed``,
    for each scheme."""
    builders = {("current", "open"): current_open_loop, ("current", "closed"): current_closed_loop,
                ("speed", "open"): speed_open_loop, ("speed", "closed"): speed_closed_loop}
    if (loop, kind) not in builders:
        raise ValueError(f"unknown loop/kind {loop!r}/{kind!r}")
    fn = builders[(loop, kind)]
    return {name: bode_frame(fn(params, scheme(name, params))) for name in schemes}


def gains_table(params: Parameters, schemes: Iterable[str] = SCHEMES,
                ref: pd.DataFrame = TABLE4) -> pd.DataFrame:
    """Table 4: the gains of each scheme beside the paper's, deviation in %.

    Columns ``(gain, 'reproduced' | 'paper' | 'deviation_pct')``.  The manual
    gains are the paper's input, so they agree by construction.
    """
    cols = {}
    for name in ("Kpi", "Kii", "Kpw", "Kiw"):
        ours = pd.Series({s: getattr(scheme(s, params), name) for s in schemes})
        theirs = ref.loc[list(schemes), name]
        cols[(name, "reproduced")] = ours
        cols[(name, "paper")] = theirs
        cols[(name, "deviation_pct")] = deviation_pct(ours, theirs)
    df = pd.DataFrame(cols)
    df.index.name = "scheme"
    return df
