"""The infrastructure every layer stands on, below the paper and the motor.

* :mod:`~spmsm.base.jit` and :mod:`~spmsm.base.caching` -- how compiled code
  is declared and cached (keyed on the content of what it compiles from);
* :mod:`~spmsm.base.values` -- the one check of a raw value (a number, a
  word, a flag), shared by the motor's and the FE model's parameters;
* :mod:`~spmsm.base.options` -- the code table of each named option, read by
  the parameters and by the compiled kernel alike;
* :mod:`~spmsm.base.frames` -- Clarke, Park, r/min and Vdc/sqrt(3), once for
  the package;
* :mod:`~spmsm.base.processes` -- worker processes that end with their parent.
"""
