"""The oscillation test of the run status: a swing tracker with
hysteresis, compiled with numba and called by the kernel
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
:data:`OSC_FORCED_MARGIN` = 1.5 times the bound of the speed ripple the map
forces at the end of the run, locked to the rotor position
(:func:`spmsm.control.forced_ripple.forced_speed_ripple`, computed before the
run for each row's gains and plant values and passed in its row as
``fe_forced_pp_rpm``):
at n_ref, no load, i_d = 0 and the friction's i_q, the map's theta harmonics
give the position torque (cogging and the current-dependent ripple) and the
back-EMF harmonics omega_e d psi/d theta; the current loop's disturbance
response (PI, delay, Tsi) turns the latter into current and torque; the
inertia and the closed speed loop (PI, delay, measurement, Tsw, with the
images of its held i_q*) turn the torque into speed; the p-p bound is the sum
over the harmonics of twice their amplitudes.  A forced ripple neither grows
nor decays and is locked to the position (its lines at the map's period
times the rotation frequency, 300 Hz and up at 1500 r/min); it is a forced
response, not an oscillation of the loop, exactly as the carrier ripple
above.  Measured p-p over the window, against the bound: 0.87-0.99 on
synthetic maps with one harmonic (2.5 N m p-p cogging at 24x; a 6th flux
harmonic of 4 mWb) or both (the co-energy map of tests/test_fe_plant.py),
for the manual, matched, optimised and designed gains at 1500 and 300
r/min; on the FE map 0.64-0.66 at 1500 r/min (2.6-4.7 r/min against
4.1-7.3) and 0.70-0.74 at 300, on the skewed FE map 0.53-0.61 (0.15-0.19
r/min against 0.29-0.32) and 0.62-0.67, where several harmonics of
different phases add to less than their amplitudes; on both FE maps with
the averaged speed measurement, the load observer, or a current-loop and a
speed-loop delay of one Tsi, 0.46-0.65 (with the encoder its quantiser's
dither, above, is larger and its own floor applies).  The
margin 1.5 leaves 50 % above the largest ratio met (0.99), for what the
bound leaves out (the decoupling's error, the current loop between its
samples: the images add up to the lifted loop model's samples to 1.4-9.5 %).
The former floor, 2 W_pp/(J omega_ref) (the inertia alone against the
zero-current torque's work, :func:`spmsm.model.flux_map.ripple_work`),
missed the current the EMF harmonics drive and the speed loop's answer
(up to 2.4x at 600 Hz through its 400 Hz alias), and called the skewed FE
plant's ripple (0.16 r/min against 0.087) and the designed gains' on the FE
plant (4.65 against 4.29) unstable.  What stays ``unstable``: every swing
above the floor that does not decay.  On the FE and the skewed FE plant,
speed gains x 5, 10, 20 of the four gain sets are unstable in 11 of 12 cases
each, swinging by 43-195 r/min against floors of 5.1-31.5 r/min (FE) and
0.2-2.0 r/min (skewed; a linearly unstable speed loop gets the open loop's
bound, without the speed loop's answer; the 31.5 is the manual gains x 10,
linearly stable but close to the limit, so amplifying); the twelfth, the
manual gains x 5, is stable on the dq plant too (1e-6 r/min p-p) and
``limited``.  Matched x 4, stable on the dq plant but linearly unstable with
the map's incremental Lq (6.2 mH against 8.2), keeps a 29 r/min p-p limit
cycle (mean swing 18 r/min), and x 3 with a speed sample of delay swings by
375 r/min: both ``unstable``; the current
test is unchanged (current gains x 10, x 20 unstable by it).  A map without
theta dependence gives a zero bound, and the test is that of ``plant=dq``.
At low speed the forced ripple itself is large (21-25 r/min p-p at 300 r/min
on the FE map, beyond the band: ``not_settled``) and so is the floor: a
limit cycle smaller than it goes unseen there.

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
  With ``plant=fe``, in a run whose speed ends below its band (a reference
  beyond the drive: the voltage limit holds the PIs because of the speed
  demand, not of a current loop), the back-EMF harmonics drive the current
  through the winding alone; such a run oscillates only if its smallest
  swing exceeds :data:`OSC_FORCED_MARGIN` times that ripple's bound with the
  current loop open (``fe_forced_iq_pp_A`` of the row,
  :func:`spmsm.control.forced_ripple.forced_speed_ripple`'s
  ``iq_open_pp_A``; 0.8-1.2 A on the FE maps met, against the 0.16-0.25 A
  such runs swing by).  A run that reaches its speed keeps the rule above,
  so the current-loop limit cycles at the voltage limit (7.5 mA on the
  synthetic cogging map: far below that bound, which is why the exception is
  confined to runs short of their speed) are still caught.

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

from spmsm.base.jit import compiled

OSC_WINDOWS = 4
OSC_MIN_REVERSALS = 2
OSC_DECAY = 0.7
OSC_FLOOR_OF_BAND = 1e-4
OSC_IQ_FLOOR_OF_MAX = 2.5e-4
OSC_FLOOR_SWITCHING_OF_BAND = 0.05
OSC_ENCODER_STEPS = 2.0
OSC_FORCED_MARGIN = 1.5


@compiled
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


@compiled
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


@compiled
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


@compiled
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
