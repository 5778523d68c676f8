"""The motor and everything the study is given: the layer above the paper.

* :mod:`~spmsm.model.parameters` -- every input of the study (motor, timing,
  scenario, reading, manual gains, inverter), validated;
  :mod:`~spmsm.model.parameter_files` YAML files and ``NAME=VALUE``;
* :mod:`~spmsm.model.plant` -- the dq model (Eq. 5-8) and its RK4 step;
  :mod:`~spmsm.model.torque` -- the torque of Eq. 7;
  :mod:`~spmsm.model.rated` -- Eq. 1, 2 and 11;
* :mod:`~spmsm.model.flux_map` and :mod:`~spmsm.model.fe_plant` -- the motor
  as finite-element flux maps;
* :mod:`~spmsm.model.steady_state` and :mod:`~spmsm.model.envelope` -- the
  steady operating points and the field-weakening envelope.
"""
