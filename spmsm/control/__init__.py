"""The controller: the discrete PI and how its gains are chosen and judged.

* :mod:`~spmsm.control.pi` -- the discrete PI, anti-windup and the voltage
  limit (compiled, inlined into the kernel);
* :mod:`~spmsm.control.tuning` -- the gain sets: Eq. 13, the speed rule, the
  manual baseline; :mod:`~spmsm.control.design` -- closed-form, delay-aware
  tuning (modulus and symmetric optimum); :mod:`~spmsm.control.observer` --
  the load-torque observer of the speed loop;
* :mod:`~spmsm.control.loops` -- the sampled loops as python-control models;
  :mod:`~spmsm.control.margins` -- their phase and gain margins and sensitivity
  peak; :mod:`~spmsm.control.loop_analysis` -- sensitivity, dynamic stiffness,
  the current step.
"""
