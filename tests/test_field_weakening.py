"""Field weakening in the kernel, checked against
the envelope's physics (:mod:`spmsm.model.envelope`), not against the kernel.

* Below base speed (Table 5's 1500 r/min, Table 6's plants) neither method
  acts: i_d* = 0 exactly, and every metric and trace value equals
  ``field_weakening=none`` bit for bit, so Tables 5/6 do not move.
* Inside the envelope above base speed (5000 r/min, 1.45 x the I_max base
  speed, with a 5 N m load the envelope allows there), each method settles
  in the band to the steady state of Eq. 5-6 the envelope module predicts:
  i_q from the torque balance (Eq. 7-8), i_d from the voltage ellipse at
  fw_margin u_max (:func:`~spmsm.model.steady_state.id_at_voltage_limit`), and
  |u| <= u_max.
* Beyond the envelope: with ``none`` a speed above base speed is still
  ``not_reached`` with a shortfall; with field weakening a speed beyond the
  envelope's load limit is ``not_reached``, names the envelope's binding
  constraints, and falls at least as short as the envelope says; short of
  a point within the envelope (but beyond it at fw_margin u_max) it is
  ``not_settled``.
* ``plant=fe``: the feedforward reads a table of the map's steady state;
  with the dq model as a map it gives the dq steady state (the table equals
  the closed form at its nodes), with the FE map the map's own.
* An unknown option value exits 2 with one line.

Cost: about 21 s with the kernel compiled (Tables 5/6 three times, ten
single dq runs, two CLI calls: 6 s; one plant=fe run with its envelope: 8 s;
the table check 1 s; one run on the reduced FE map 6 s).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import run_cli
from spmsm.model.envelope import load_limit
from spmsm.model.steady_state import id_at_voltage_limit, steady_motor
from spmsm.base.frames import rpm_to_rad_s
from spmsm.model.parameters import PAPER, ParameterError
from spmsm.sim import status
from spmsm.sim.run import simulate
from spmsm.studies import tables

METHODS = ("feedforward", "voltage_loop")

STEADY_TOL_A = 1e-11
"""|i - i_envelope| at the end of a window, A (achieved: 4e-12 A; the
dq plant under constant dq voltage settles exactly, the rest is the
settling left after 0.2 s)."""

N_INSIDE, T_INSIDE = 5000.0, 5.0
"""A point inside the envelope above base speed: 5000 r/min (the I_max base
speed is 3459 r/min, the rated-torque one 4109), 5 N m (the envelope allows
14.3 N m there)."""


def _predicted(params, n_rpm, T_load):
    """The steady state the envelope's equations give at ``n_rpm`` under
    ``T_load``: i_q from T_e = 1.5 p psi_f i_q = T_L + B omega_m (Eq. 7-8,
    Ld = Lq), i_d from the voltage ellipse at fw_margin u_max (0 where i_d
    = 0 fits)."""
    mot = steady_motor(params)
    w_m = rpm_to_rad_s(n_rpm)
    i_q = (T_load + params.motor.B * w_m) / (1.5 * mot.p * mot.psi_f_Wb)
    i_d, reached = id_at_voltage_limit(mot.Rs_ohm, mot.Ld_H, mot.Lq_H, mot.psi_f_Wb,
                                       mot.p * w_m, i_q, params.reading.fw_margin * mot.u_max_V)
    assert reached
    return i_d, i_q


def _tail(run, t0, t1):
    tr = run.trace
    return tr[(tr.t_s >= t0) & (tr.t_s < t1)]


@pytest.mark.parametrize("method", METHODS)
def test_below_base_speed_field_weakening_never_acts(method):
    base5, base6 = tables.table5(PAPER), tables.table6(PAPER)
    p = PAPER.updated({"field_weakening": method})
    t5, t6 = tables.table5(p), tables.table6(p)
    assert t5.equals(base5) and t6.equals(base6)                     # bit for bit
    run, ref = simulate(p), simulate(PAPER)
    assert (run.trace["id_ref_A"] == 0.0).all()
    assert run.trace.equals(ref.trace)
    same = {k: v for k, v in run.metrics.items()
            if not (isinstance(v, float) and math.isnan(v))}
    assert same == {k: v for k, v in ref.metrics.items()
                    if not (isinstance(v, float) and math.isnan(v))}


@pytest.mark.parametrize("method", METHODS)
def test_inside_the_envelope_each_method_settles_to_the_predicted_steady_state(method):
    p = PAPER.updated({"field_weakening": method, "n_ref": N_INSIDE, "T_load": T_INSIDE})
    assert load_limit(p, T_INSIDE).n_rpm > N_INSIDE                # inside the envelope
    run = simulate(p)
    m = run.metrics
    assert status.is_valid(m["status"]) and m["shortfall_rpm"] == 0.0
    assert math.isfinite(m["start_time_s"]) and math.isfinite(m["recovery_time_s"])
    u_max = steady_motor(p).u_max_V
    s = p.scenario
    for (t0, t1), T in (((s.t_load_off - 0.01, s.t_load_off), T_INSIDE),   # loaded
                        ((s.t_end - 0.01, s.t_end + 1.0), 0.0)):          # unloaded end
        tail = _tail(run, t0, t1)
        i_d, i_q = _predicted(p, N_INSIDE, T)
        assert i_d < -1.0                                    # field weakening is needed here
        assert np.abs(tail["n_rpm"] - N_INSIDE).max() < s.band * N_INSIDE
        assert np.abs(tail["id_A"] - i_d).max() < STEADY_TOL_A
        assert np.abs(tail["iq_A"] - i_q).max() < STEADY_TOL_A
        assert np.hypot(tail["ud_V"], tail["uq_V"]).max() <= u_max
    # the current circle holds throughout
    tr = run.trace
    assert (np.hypot(tr["id_ref_A"], tr["iq_ref_A"]) <= p.motor.iq_max * (1 + 1e-12)).all()


def test_beyond_base_speed_without_field_weakening_is_still_not_reached():
    run = simulate(PAPER.updated({"n_ref": 6000.0}))
    m = run.metrics
    assert m["status"] == status.NOT_REACHED and m["shortfall_rpm"] > 1000.0
    assert "voltage" in m["limit"]


@pytest.mark.parametrize("method", METHODS)
def test_beyond_the_envelope_field_weakening_is_not_reached_and_names_the_limit(method):
    T = 5.0
    p = PAPER.updated({"field_weakening": method, "n_ref": 9000.0, "T_load": T})
    lim = load_limit(p, T)
    assert lim.n_rpm < 9000.0 < load_limit(p, 0.0).n_rpm        # beyond under load only
    m = simulate(p).metrics
    assert m["status"] == status.NOT_REACHED
    assert m["limit"] == "+".join(n for n in ("voltage", "current") if n in lim.binding)
    assert m["shortfall_rpm"] >= 9000.0 - lim.n_rpm                # no faster than the envelope


@pytest.mark.parametrize("extra, message", [
    (["--set", "field_weakening=bogus"], "'field_weakening'"),
    (["--set", "fw_margin=1.2"], "'fw_margin' must be within (0, 1]"),
])
def test_a_bad_field_weakening_value_exits_2_with_one_line(tmp_path, extra, message):
    r = run_cli("simulate", "--scheme", "matched", *extra, "--out", str(tmp_path / "x.csv"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], r.stderr


def test_the_voltage_loop_bandwidth_must_stay_below_the_current_loop():
    with pytest.raises(ParameterError, match="'fw_bandwidth' must be below"):
        PAPER.updated({"fw_bandwidth": 5000.0})


TABLE_TOL_A = 2.5e-4
"""|i_d - i_d,envelope| of the feedforward reading the map's table, A
(achieved: 1.7e-4 A, the table's bilinear reading of i_d(omega_e, i_q)
between its nodes, 0.25 A and 8 rad/s apart)."""


def test_with_a_flux_map_of_the_dq_constants_the_feedforward_gives_the_dq_steady_state():
    """``plant=fe`` with the dq model as a map (:func:`flux_map_from_constants`):
    the feedforward, now from the table of the map's steady state, reaches
    the steady state the envelope's closed form predicts as the dq plant does,
    to the table's interpolation (i_d: :data:`TABLE_TOL_A`; i_q 3.6e-12 A,
    the torque balance the speed loop closes).  About 8 s (the map's
    numerical envelope for the not_reached verdict, the forced-ripple bound,
    the table)."""
    from spmsm.model.flux_map import flux_map_from_constants
    n, T = 5188.0, 9.55
    p = PAPER.updated({"plant": "fe", "field_weakening": "feedforward", "n_ref": n,
                       "T_load": T})
    run = simulate(p, flux_map=flux_map_from_constants(PAPER))
    assert status.is_valid(run.metrics["status"])
    tail = _tail(run, p.scenario.t_load_off - 0.01, p.scenario.t_load_off)
    i_d, i_q = _predicted(PAPER.updated({"n_ref": n, "T_load": T}), n, T)
    assert np.abs(tail["id_A"] - i_d).max() < TABLE_TOL_A
    assert np.abs(tail["iq_A"] - i_q).max() < STEADY_TOL_A


def test_the_feedforward_table_of_the_dq_map_is_the_closed_form():
    """At its nodes the table of a map of the dq constants holds the closed
    form's i_d (:func:`id_at_voltage_limit`, achieved 2.3e-14 A), and read
    by the kernel's rule at its nodes it gives the closed-form feedforward's
    i_d* and i_q limit, on the current circle too (achieved 2.6e-13 A;
    between the nodes it is bilinear, :data:`TABLE_TOL_A`).  About 1 s."""
    from spmsm.control import field_weakening as cfw
    from spmsm.model.flux_map import flux_map_from_constants
    from spmsm.base.frames import u_max
    m = PAPER.motor
    u_t = PAPER.reading.fw_margin * float(u_max(m.Vdc))
    w_top = cfw.table_top_speed(PAPER)
    table = cfw.feedforward_table(flux_map_from_constants(PAPER), m.Rs, u_t, m.iq_max, w_top)
    n_q = table.shape[1] - 2
    speeds, currents = np.linspace(0.0, w_top, table.shape[0]), np.linspace(-m.iq_max, m.iq_max, n_q)
    worst = 0.0
    for k in range(0, speeds.size, 8):
        for j in range(0, n_q, 8):
            d, _ = id_at_voltage_limit(m.Rs, m.Ld, m.Lq, m.psi_f, speeds[k], currents[j], u_t)
            worst = max(worst, abs(max(d, -m.iq_max) - table[k, j]))
        for demand in (currents[3 * n_q // 4], 50.0, -50.0):   # a node inside, far outside
            a = cfw.fw_feedforward(demand, speeds[k], m.Rs, m.Ld, m.Lq, m.psi_f, u_t, m.iq_max)
            b = cfw.fw_feedforward_table(demand, speeds[k], table, w_top, m.iq_max)
            worst = max(worst, abs(a[0] - b[0]), abs(a[1] - b[1]))
    assert worst < 1e-12
    # up to twice the paper's speed, below base speed at fw_margin u_max: exactly 0
    assert (table[: speeds.searchsorted(m.p * rpm_to_rad_s(3000.0)), :n_q] == 0.0).all()


def test_on_the_fe_map_the_feedforward_reaches_the_maps_steady_state(fe_maps_reduced):
    """``plant=fe`` (the reduced FE map): the flux map replaces the
    constants, so the feedforward settles to the map's own steady state at
    fw_margin u_max (:func:`spmsm.studies.field_weakening.map_steady_state`),
    not the dq constants' (achieved on this map: i_d within 0.01 A, |u|
    within 0.1 % of fw_margin u_max; the dq constants' i_d is 2.6 A
    away); without field weakening the run is ``not_reached``.  About 8 s."""
    from spmsm.fe.parameters import FEParams
    from spmsm.studies import field_weakening as sfw
    from spmsm.studies.plant_maps import fe_flux_map

    from conftest import REDUCED_MAP
    fmap = fe_flux_map(PAPER.updated({"plant": "fe"}), FEParams(**REDUCED_MAP))
    both = sfw.fe_closed_loop(PAPER, fmap, 1.5, methods=("none", "feedforward")).set_index("method")
    # without field weakening the FE plant is not_reached, as the dq plant: the
    # current ripple the back-EMF harmonics force while the voltage limit holds
    # the PIs (0.25 A p-p measured) is not a current-loop limit cycle
    assert both.loc["none", "status"] == "not_reached" and both.loc["none", "shortfall_rpm"] > 0
    assert both.loc["none", "osc_iq_pp_A"] < 1.5 * both.loc["none", "fe_forced_iq_pp_A"]
    out = both.loc["feedforward"]
    assert out["status"] == "limited"
    assert abs(out["id_err_A"]) < 0.02 and abs(out["iq_err_A"]) < 0.02
    assert abs(out["u_over_umax"] / PAPER.reading.fw_margin - 1) < 2e-3
    i_d_dq, _ = _predicted(PAPER.updated({"n_ref": out["n_ref_rpm"], "T_load": out["T_load_Nm"]}),
                           out["n_ref_rpm"], out["T_load_Nm"])
    assert abs(out["id_pred_A"] - i_d_dq) > 1.0              # the map is not the constants


@pytest.mark.parametrize("method", METHODS)
def test_short_of_a_point_within_the_envelope_is_not_settled_not_not_reached(method):
    """9000 r/min under 0.5 N m is within the envelope (u_max) but beyond the
    envelope at fw_margin u_max, where both methods put the steady state: the
    run falls short by the controller's margin, not by the drive, so it is
    not ``not_reached``."""
    T = 0.5
    p = PAPER.updated({"field_weakening": method, "n_ref": 9000.0, "T_load": T})
    k = p.reading.fw_margin
    assert load_limit(p.updated({"Vdc": k * p.motor.Vdc}), T).n_rpm < 9000.0 \
        < load_limit(p, T).n_rpm
    m = simulate(p).metrics
    assert m["status"] == status.NOT_SETTLED and m["shortfall_rpm"] == 0.0
