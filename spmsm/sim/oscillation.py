"""The oscillation test of the run status: a swing tracker with
hysteresis, compiled with numba and inlined into the kernel
(:mod:`spmsm.sim.kernel`, which decides ``unstable`` from its verdict).

Observed: the second half of the unloaded end of the run,
[t_load_off + (t_end - t_load_off)/2, t_end] (0.5-0.6 s, 100 ms, in the
paper's scenario), split into :data:`OSC_WINDOWS` = 4 equal windows (25 ms).
Two signals are followed there, the speed error e = n_ref - n (r/min; n_ref
is constant there, so its swings are those of n) and the q-axis current i_q
(A), each with a hysteresis: a *reversal* is counted when the signal has
come back from its last extreme by more than the floor, and the *swing* is
the height from the turning point before.  A sign change of e about its own
mean happens once per half period, as a reversal does, so this counts the
sign changes of the oscillating part of e without knowing its mean in
advance, and a swing smaller than the floor never counts.

Floors: ``OSC_FLOOR_OF_BAND`` x band x n_ref for the speed (1e-4 of the
band: 0.003 r/min for 1500 r/min and +-2 %), ``OSC_IQ_FLOOR_OF_MAX`` x
iq_max for the current (2.5e-4: 5 mA for 20 A).  A settled run is constant
in these windows to 1e-10 r/min and 1e-12 A (the model is a noise-free
average model), so numerical noise never counts; the smallest oscillations
met, current loops in a limit cycle at the voltage limit (Kpi, Kii x 5 to
x 40), swing by 0.005-0.008 r/min and 0.028-0.031 A, speed-loop limit cycles
by 30-470 r/min.

With the switching inverter (``inverter=switching``) the speed floor is
:data:`OSC_FLOOR_SWITCHING_OF_BAND` x band x n_ref instead (0.05: 1.5 r/min
for 1500 r/min and +-2 %): the carrier and the dead time make the speed
ripple as a forced response, 0.03-0.43 r/min peak to peak in the paper's
scenario (the most with dead time, sign compensation and the manual gains at
no load), which is not an oscillation of the loop; the smallest speed-loop
limit cycles met swing by 30 r/min.  The current's carrier ripple reverses in
every window, but the current test also needs the voltage limit to hold it.

With an encoder (``speed_measurement=encoder``) the measured speed moves in
steps of 2 pi/(encoder_counts Tsw) rad/s (6 r/min for 10 000 counts and
1 ms), and a loop that is stable dithers between neighbouring steps for ever:
a forced limit cycle whose size the quantiser sets (2-6 r/min mean swing for
the paper's three schemes with 10 000 counts; 0.02-0.1 r/min with 10^6).
The speed floor is then at least :data:`OSC_ENCODER_STEPS` = 2 such steps
(12 r/min), still well below the 30 r/min of the smallest speed-loop limit
cycles met.

With the flux-map plant (``plant=fe``) the speed floor is at least
:data:`OSC_FORCED_MARGIN` = 2 times the speed ripple that the map's
position-locked torque forces on the inertia at the reference speed,

    Delta n_forced = W_pp / (J omega_ref)      (rad/s; shown in r/min)

with W_pp the peak-to-peak work of the zero-current torque over one theta
period of the map (:func:`spmsm.model.flux_map.ripple_work`; 2 A/N for a
cogging A sin(N theta_m)).  The physical ground: J omega dw = (T - mean T)
d theta_m, so a ripple forced by the rotor position is bounded by that work
and locked to the position (its fundamental at the map's theta period times
the rotation frequency: 24x for 24 slots), and it neither grows nor decays;
it is a forced response, not an oscillation of the loop, exactly as the
carrier ripple above.  The margin 2 covers the speed loop's amplification of
the forced ripple and the torque of the currents the EMF harmonics drive:
on synthetic maps with 0.8 and 2.5 N m p-p cogging at 24x and a 6th flux
harmonic, the swing met is 1.0-1.13 Delta n_forced for the paper's three
schemes (5.3-6.0 r/min against 5.3 r/min at 2.5 N m).  What stays
``unstable``: every swing above the floor that does not decay -- a
speed-loop limit cycle (not locked to the position, and at 30-470 r/min
well above the 2 Delta n_forced = 10.6 r/min of 2.5 N m p-p cogging at 1500
r/min; with the Kpw, Kiw x 5-20 on that map it swings by 120-190 r/min) --
and the current test, unchanged (a current-loop limit cycle is held by the
voltage limit, which a forced ripple in the linear range is not).  A map
without theta dependence has W_pp = 0, and the test is that of ``plant=dq``.
The floor grows as 1/omega_ref: at low speed, where the speed loop rejects
the cogging, it is a loose bound, and a limit cycle smaller than it goes
unseen there.

The run oscillates when, for either signal, every window holds at least
:data:`OSC_MIN_REVERSALS` = 2 reversals (a full period per window: 40 Hz
and faster here, the speed loop's crossover is 95 Hz, its limit cycles met
run at 130-500 Hz, the current loop's at kHz), and its swing does not decay:

* speed: the mean swing of the second half (windows 2-3) is at least
  :data:`OSC_DECAY` = 0.7 times that of the first half (windows 0-1).  A ring
  that keeps 70 % of its swing over 50 ms decays slower than exp(-7.1 t):
  sustained over this run.  Means over half the observation smooth the
  irregular swings of a large speed-loop limit cycle (their mean varies by up
  to 30 % from one 25 ms window to the next).
* current: the smallest swing of the last window is at least 0.7 times the
  smallest of the window before, *and* the voltage limit acts on at least half
  of the current samples of the last window.  The smallest swing, because the
  speed loop steps i_q* every Tsw and that step lengthens the swing it falls
  in; the last two windows, because a decaying speed transient can still
  lengthen swings in the first half.  The voltage limit, because a current
  loop whose linear part is unstable grows until the limit holds it (97-100 %
  of the samples in every case met), while a stable but ringing current loop
  (Kpi x 3 puts its pole at z = -0.5) rings after each step of i_q* without
  the limit: that is the speed loop moving it, not an oscillation of its own.

Checked on 270 random scenarios (speed and current gain scales 0.05-50,
J x 0.5-3) against the same scenarios run to 2 s, where a transient has
died out and "still reversing in every window, with at least 5 % of the
swing it had at 0.6 s" is unambiguous: the test agrees on all but two
slowly decaying speed rings (decay rates near 7 /s, which it calls
sustained).  The thresholds
are the constants below; ``osc_speed_pp_rpm`` and ``osc_iq_pp_A`` report the
measured swings (second-half mean, last-window smallest; 0 when there is no
reversal, NaN after a divergence).
"""

from __future__ import annotations

import math

from spmsm.model.jit import compiled

OSC_WINDOWS = 4
OSC_MIN_REVERSALS = 2
OSC_DECAY = 0.7
OSC_FLOOR_OF_BAND = 1e-4
OSC_IQ_FLOOR_OF_MAX = 2.5e-4
OSC_FLOOR_SWITCHING_OF_BAND = 0.05
OSC_ENCODER_STEPS = 2.0
OSC_FORCED_MARGIN = 1.5


@compiled(inline=True)
def osc_start(x):
    """A fresh swing tracker at the sample ``x`` (module text, *Oscillation
    test*).  Its state is a tuple of 13 floats:

    0-2   direction (+1 rising, -1 falling, 0 before the first move), last
          extreme, last turning point;
    3-5   the open window's reversals, sum and smallest of its swing heights;
    6     the fewest reversals of a closed window;
    7-10  sum and number of swings of the first half (windows 0-1) and of
          the second half (windows 2-3);
    11-12 smallest swing of the window before the last and of the last.
    """
    return (0.0, x, x, 0.0, 0.0, math.inf, math.inf, 0.0, 0.0, 0.0, 0.0, math.inf, math.inf)


@compiled(inline=True)
def osc_sample(st, x, delta):
    """Follow ``x`` with the hysteresis ``delta``: a reversal is counted when
    ``x`` has come back by more than ``delta`` from its last extreme, with
    the swing from the previous turning point to that extreme."""
    d, ext, turn, n_rev, total, smallest = st[0], st[1], st[2], st[3], st[4], st[5]
    swing = 0.0
    if d > 0.0:
        if x > ext:
            ext = x
        elif x < ext - delta:
            swing = ext - turn
            d = -1.0
    elif d < 0.0:
        if x < ext:
            ext = x
        elif x > ext + delta:
            swing = turn - ext
            d = 1.0
    elif x > ext + delta:                      # the first move of delta sets the direction
        d = 1.0
        ext = x
    elif x < ext - delta:
        d = -1.0
        ext = x
    if swing > 0.0:
        turn = ext
        ext = x
        n_rev += 1.0
        total += swing
        smallest = min(smallest, swing)
    return (d, ext, turn, n_rev, total, smallest) + st[6:]


@compiled(inline=True)
def osc_close_window(st, j):
    """End window ``j`` (0 to OSC_WINDOWS-1) and open the next; the tracker
    itself runs on across the boundary."""
    n_rev, total, smallest = st[3], st[4], st[5]
    s1, n1, s2, n2 = st[7], st[8], st[9], st[10]
    if 2 * j < OSC_WINDOWS:
        s1 += total
        n1 += n_rev
    else:
        s2 += total
        n2 += n_rev
    return (st[0], st[1], st[2], 0.0, 0.0, math.inf, min(st[6], n_rev),
            s1, n1, s2, n2, st[12], smallest)


@compiled(inline=True)
def osc_verdict(st):
    """After the last window is closed.  Returns ``(repeated, by_halves,
    mean_swing, by_last, last_smallest)``: every window reversed at least
    OSC_MIN_REVERSALS times; the mean swing of the second half is at least
    OSC_DECAY times that of the first (and that mean swing); the smallest
    swing of the last window is at least OSC_DECAY times the one of the
    window before (and that smallest swing, 0 without a reversal)."""
    repeated = st[6] >= OSC_MIN_REVERSALS
    mean1 = st[7] / st[8] if st[8] > 0.0 else 0.0
    mean2 = st[9] / st[10] if st[10] > 0.0 else 0.0
    last = st[12] if st[12] < math.inf else 0.0
    return (repeated, mean2 >= OSC_DECAY * mean1, mean2,
            last >= OSC_DECAY * st[11], last)
