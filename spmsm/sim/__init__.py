"""Simulation of the closed loop: the compiled kernel and what runs it.

* :mod:`~spmsm.sim.kernel` -- the compiled, batched closed loop (plant,
  controller, inverter, metrics, status); :mod:`~spmsm.sim.layout` -- its
  inputs and outputs by name; :mod:`~spmsm.sim.inverter` -- the switching
  inverter (SVPWM, dead time); :mod:`~spmsm.sim.metrics` -- the indicators of
  Section 4 and Eq. 14-15; :mod:`~spmsm.sim.oscillation` -- the swing tracker of
  the status; :mod:`~spmsm.sim.status` -- the five statuses;
* :mod:`~spmsm.sim.run` -- one run with its time series; :mod:`~spmsm.sim.batch`
  -- many; :mod:`~spmsm.sim.scaleout` -- chunks on every core or a Dask
  cluster; :mod:`~spmsm.sim.bench` -- the kernel's speed.
"""
