"""The FE motor in the loop (issue 15's chapter, spmsm.studies.fe_in_loop):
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
