"""The studies: the paper's tables and sweep, and what goes beyond them.

* the paper: :mod:`~spmsm.studies.schemes` (the three gain sets),
  :mod:`~spmsm.studies.tables` (Tables 4-6 and the readings),
  :mod:`~spmsm.studies.sweep` (the local sweep, Eq. 14),
  :mod:`~spmsm.studies.rated_audit`, :mod:`~spmsm.studies.dq_checks`,
  :mod:`~spmsm.studies.loop_tables`, :mod:`~spmsm.studies.metric_anatomy`,
  :mod:`~spmsm.studies.operating_limits`;
* beyond it: :mod:`~spmsm.studies.stability_map`, :mod:`~spmsm.studies.optimize`
  (with :mod:`~spmsm.studies.constraints`), the robustness studies
  (:mod:`~spmsm.studies.perturbation_box`, :mod:`~spmsm.studies.worst_case`,
  :mod:`~spmsm.studies.montecarlo`, :mod:`~spmsm.studies.fe_inductance`,
  gathered by :mod:`~spmsm.studies.robustness`),
  :mod:`~spmsm.studies.inverter_check`, :mod:`~spmsm.studies.gains_to_ship`
  (every candidate under every reading, the gains to ship),
  :mod:`~spmsm.studies.anti_windup` (the runs at the current limit);
* for the book: :mod:`~spmsm.studies.key_findings` (the numbers of the first
  page), :mod:`~spmsm.studies.cache` (results cached by content) and
  :mod:`~spmsm.studies.budget` (the studies' sizes).
"""
