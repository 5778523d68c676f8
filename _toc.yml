# Table of contents of the spmsm report (Jupyter Book 1).
# The chapters are the papermill-executed notebooks in book/.
format: jb-book
root: book/intro
chapters:
  - file: book/01_rated_point
  - file: book/fe_check
  - file: book/02_dq_model
  - file: book/03_tuning
  - file: book/04_nominal
  - file: book/05_perturbation
  - file: book/06_sweep
  - file: book/07_beyond
  - file: book/07b_optimum
  - file: book/07c_robustness
  - file: book/07d_fe_inductance
  - file: book/08_inverter
  - file: book/08b_fe_in_loop
  - file: book/08c_envelope
  - file: book/09_gains_to_ship
  - file: book/audit
  - file: book/api
  - file: book/references
