"""The FE motor in the loop (chapter 08b, spmsm.studies.fe_in_loop):
the speed ripple a position-locked torque forces, checked against physics
on the synthetic cogging map of tests/test_fe_plant.py (2.5 N m p-p at 24x
the rotation frequency, from one co-energy; no FE solve); about 2 s."""

from __future__ import annotations

from spmsm.model.parameters import PAPER
from spmsm.sim.run import simulate
from spmsm.studies import fe_in_loop as fl
from spmsm.studies.schemes import scheme

from test_fe_plant import cogging_map


def _ripple(fmap, J: float, n_rpm: float) -> dict[str, float]:
    p = PAPER.updated({"plant": "fe", "n_ref": n_rpm, "T_load": 0.0, "J": J})
    run = simulate(p, scheme("matched", PAPER), flux_map=fmap)
    t_end = p.scenario.t_end
    return fl.speed_ripple(run.trace, (t_end - 0.1, t_end), f_line_Hz=24 * n_rpm / 60)


def test_cogging_ripple_is_locked_to_24x_rotation_and_scales_as_one_over_J():
    """At no load and 1500 r/min the cogging line (24 per turn: 600 Hz) lies
    far above the speed loop's crossover (about 95 Hz), where only the
    inertia filters it: the speed ripple's main line is 24 x the rotation
    frequency (to the 10 Hz resolution of a 100 ms window), and doubling J
    halves that line, to 5 % (achieved 3.9 %: the 1 kHz speed loop still
    answers the line's 400 Hz alias; from 2 J to 4 J the ratio is 2.03),
    where the dq plant's speed does not ripple at all.  The gains stay the
    nominal motor's (J in the controller too would move them)."""
    fmap = cogging_map(PAPER)
    n = 1500.0
    f_cog = 24 * n / 60
    one, two = _ripple(fmap, PAPER.motor.J, n), _ripple(fmap, 2 * PAPER.motor.J, n)
    assert abs(one["f_peak_Hz"] - f_cog) <= 10.0
    assert one["pp_rpm"] > 1.0                                     # a ripple to measure
    assert abs(one["line_rpm"] / two["line_rpm"] - 2.0) < 0.1
    dq = simulate(PAPER.updated({"n_ref": n, "T_load": 0.0}), scheme("matched", PAPER))
    assert fl.speed_ripple(dq.trace, (0.5, 0.6))["pp_rpm"] < 1e-9


def test_the_maps_inductances_are_the_slopes_and_ratios_of_its_flux():
    """:func:`spmsm.model.flux_map.inductances`: on the dq model's own map
    both the incremental and the apparent inductances are Ld and Lq to
    rounding; on the synthetic map with q-axis saturation
    psi_q = Lq (i_q - sat i_q^3 / I^2) the incremental one, taken in the
    middle of a grid cell, is the secant of that cubic,
    Lq (1 - sat (3 i_q^2 + h^2/4) / I^2), to rounding (the bilinear
    interpolant's slope is exactly that secant), and below the apparent
    Lq (1 - sat i_q^2 / I^2), as saturation makes it."""
    import numpy as np
    from spmsm.model.flux_map import flux_map_from_constants, inductances
    from test_fe_plant import synthetic_map

    m = PAPER.motor
    L = inductances(flux_map_from_constants(PAPER), -3.0, 9.0)
    for key, want in (("Ld_inc", m.Ld), ("Lq_inc", m.Lq), ("Ld_app", m.Ld), ("Lq_app", m.Lq)):
        assert abs(L[key] - want) < 1e-15, key
    fmap = synthetic_map(PAPER)
    h = fmap.iq_A[1] - fmap.iq_A[0]
    j = int(np.searchsorted(fmap.iq_A, 0.5 * m.iq_max))
    iq = 0.5 * (fmap.iq_A[j] + fmap.iq_A[j + 1])             # the middle of a cell
    sat, I = 0.15, m.iq_max
    L = inductances(fmap, 0.0, iq)
    assert abs(L["Lq_inc"] - m.Lq * (1 - sat * (3 * iq ** 2 + h ** 2 / 4) / I ** 2)) < 1e-12
    assert L["Lq_inc"] < L["Lq_app"] < m.Lq
