"""The motor and everything the study is given: the layer above the paper.

* :mod:`~spmsm.model.parameters` -- every input of the study (motor, timing,
  scenario, reading, manual gains, inverter), validated; :mod:`~spmsm.model.values`
  the one check of a raw value; :mod:`~spmsm.model.parameter_files` YAML files
  and ``NAME=VALUE``; :mod:`~spmsm.model.options` the code table of each named
  option;
* :mod:`~spmsm.model.plant` -- the dq model (Eq. 5-8) and its RK4 step;
  :mod:`~spmsm.model.rated` -- Eq. 1, 2 and 11; :mod:`~spmsm.model.frames` --
  Clarke, Park, r/min and Vdc/sqrt(3), once for the package;
* :mod:`~spmsm.model.jit` and :mod:`~spmsm.model.caching` -- how compiled code
  is declared and cached (keyed on the content of what it compiles from).
"""
