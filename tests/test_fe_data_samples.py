"""A sample of every shipped FE result, recomputed from scratch by the FE
solver (spmsm.studies.fe_data).

Each shipped file is checked by a few solves of its own study's code on its
own stored arguments, not against itself:

* a flux map: the corners of its grid at the first rotor position, solved
  by the same study on a 2 x 2 x 1 grid (a cold start where the map had
  warm starts along its chains);
* an FE check (``run_fe``): the no-load potential at rotor step 0;
* the cogging sweep, the sensitivity ranges, the load sampling: one row
  (one geometry, one sampling) of the same study;
* the inverse calibration: the inductance of the model at the unknown's
  value it found, which must be the target.

The tolerances stand just above what is achieved: Newton stops at a
relative residual of ``newton_tol`` = 1e-8, so two solves of one point
from different starts agree to that or better (each constant states what
it achieved).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from spmsm.studies import fe_data, fe_data_refresh

SHIPPED = fe_data.entries()

REL_MAP = 5e-10
"""Flux map corners, relative to the largest |value| of the map's quantity
(achieved: 2.2e-10, the torque; the fluxes 7e-11)."""
REL_POTENTIAL = 2e-8
"""No-load potential, relative to its largest |value| (achieved: 1.0e-8 for
the skewed rotor, whose sweep reaches step 0 by warm starts; 0 unskewed)."""
REL_SCALAR = 2e-9
"""A row of a sweep (inductances, cogging, torque), relative (achieved: 6.8e-10,
the load sampling's torque from another start; 0 for the others)."""


def _study(entry) -> str:
    return entry.key.study.rsplit(".", 1)[-1]


def _by(name: str) -> list:
    return [e for e in SHIPPED if _study(e) == name]


SAMPLED = {"flux_maps", "run_fe", "cogging_sweep", "sensitivity_with_end_winding",
           "load_sampling", "inverse_calibration"}


def test_every_shipped_study_has_a_sample_here() -> None:
    assert {_study(e) for e in SHIPPED} <= SAMPLED


def _close(a, b, scale: float, rel: float, what: str) -> None:
    err = float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float)))) / scale
    assert err <= rel, f"{what}: {err:.2e} of its scale (allowed {rel:g})"


@functools.lru_cache(maxsize=None)
def _corner_map(params, corners_fe):
    """The map of ``corners_fe`` (a 2 x 2 x 1 grid: the corners at the first
    rotor position), once per set of inputs: the maps of one motor that
    differ only in their grid's density share these solves (four of the
    five shipped maps)."""
    from spmsm.fe.maps import flux_maps
    return flux_maps(params, corners_fe, workers=1)


@pytest.mark.parametrize("entry", _by("flux_maps"), ids=lambda e: e.path.name)
def test_flux_map_corners_recomputed(entry) -> None:
    args = fe_data_refresh.arguments_of(entry)
    data = fe_data.load(entry.path)
    corners = _corner_map(args["params"],
                          args["fe"].updated(map_n_id=2, map_n_iq=2, map_n_theta=1))
    ia, ib = [0, -1], [0, -1]
    for q in ("psi_d", "psi_q", "torque"):
        full = getattr(data, q)
        _close(getattr(corners, q)[:, :, 0], full[np.ix_(ia, ib, [0])][:, :, 0],
               float(np.max(np.abs(full))), REL_MAP, f"{entry.path.name} {q}")


@pytest.mark.parametrize("entry", _by("run_fe"), ids=lambda e: e.path.name)
def test_fe_check_no_load_field_recomputed(entry) -> None:
    from spmsm.fe import post
    from spmsm.fe.solver import build_problem, solve
    args = fe_data_refresh.arguments_of(entry)
    result = fe_data.load(entry.path)
    pb = build_problem(args["fe"], args["params"].motor.p)
    A = post.full_potential(pb, solve(pb, 0))
    shipped = result.field_plot["A"]
    _close(A, shipped, float(np.max(np.abs(shipped))), REL_POTENTIAL, entry.path.name)


@pytest.mark.parametrize("entry", _by("cogging_sweep"), ids=lambda e: e.path.name)
def test_cogging_sweep_row_recomputed(entry) -> None:
    from spmsm.fe.cogging_sweep import cogging_sweep
    args = fe_data_refresh.arguments_of(entry)
    rows = fe_data.load(entry.path)
    first = rows[0]
    [again] = cogging_sweep(args["params"], args["fe"], (first["pole_arc"],),
                            (first["slot_opening_m"],), args["band_steps"])
    _close(again["pp_Nm"], first["pp_Nm"], abs(first["pp_Nm"]), REL_SCALAR, "cogging p-p")


@pytest.mark.parametrize("entry", _by("sensitivity_with_end_winding"), ids=lambda e: e.path.name)
def test_sensitivity_row_recomputed(entry) -> None:
    from spmsm.fe.calibration import sensitivity_with_end_winding
    args = fe_data_refresh.arguments_of(entry)
    shipped = fe_data.load(entry.path)["rows"]
    name, values = next(iter(args["changes"].items()))
    again = sensitivity_with_end_winding(args["params"], args["fe"], {name: (values[0],)},
                                         args.get("coarse"))["rows"]
    want = [r for r in shipped if r["parameter"] in ("base", name)][:2]
    for got, ref in zip(again, want):
        for k in ("turns_per_phase", "Ld_H", "Lq_H"):
            _close(got[k], ref[k], abs(ref[k]), REL_SCALAR, f"{ref['parameter']} {k}")


@pytest.mark.parametrize("entry", _by("load_sampling"), ids=lambda e: e.path.name)
def test_load_sampling_recomputed(entry) -> None:
    from spmsm.fe.load_sampling import load_sampling
    args = fe_data_refresh.arguments_of(entry)
    shipped = fe_data.load(entry.path)["by_positions"]
    n = min(shipped)
    again = load_sampling(args["params"], args["fe"], (n,))["by_positions"][n]
    T = shipped[n]["torque_Nm"]
    _close(again["torque_Nm"], T, float(np.max(np.abs(T))), REL_SCALAR, f"torque at {n}")


@pytest.mark.parametrize("entry", _by("inverse_calibration"), ids=lambda e: e.path.name)
def test_inverse_calibration_meets_its_target(entry) -> None:
    """The model at the value found has the stored inductance, and that is
    the target (to the root's tolerance)."""
    from spmsm.fe.calibration import COARSE, inductances_at
    args = fe_data_refresh.arguments_of(entry)
    row = fe_data.load(entry.path)[0]
    coarse = dict(COARSE if args.get("coarse") is None else args["coarse"])
    r = inductances_at(args["params"], args["fe"].updated(**coarse, **{row["unknown"]: row["value"]}))
    _close(r["Ld_H"], row["Ld_H"], row["Ld_H"], REL_SCALAR, "Ld at the root")
    total = r["Ld_H"] + (r["L_ew_H"] if row["end_winding"] else 0.0)
    assert abs(total / row["target_H"] - 1) < 1e-3
