"""Robustness beyond Table 6: worst case in the perturbation box, Monte Carlo
over it, and the finite-element inductances.

The paper perturbs one plant value at a time (Table 6) plus one "combined"
case, and says itself that the combination "is treated as a parameter
combination rather than a strict worst case" (Section 5.2).  This module asks
the questions that sentence leaves open:

* :func:`worst_case` — which plant inside the paper's box of perturbations
  gives the largest load drop (Eq. 15) and which the longest recovery, and
  how much worse than the combined case are they;
* :func:`montecarlo` — how the Table 5 metrics are distributed when the plant
  is drawn at random from that box;
* :func:`fe_inductance_study` — what happens with the inductances the paper's
  own Maxwell check gives (Table 3: L_d = 13.0 mH, L_q = 14.1 mH), first with
  the controllers tuned for 8.2 mH, then with controllers re-tuned for them.

One module per question: :mod:`~spmsm.studies.worst_case`,
:mod:`~spmsm.studies.montecarlo`, :mod:`~spmsm.studies.fe_inductance`, over the
box of :mod:`~spmsm.studies.perturbation_box`.  This module gathers their names
for the book and the command line.
"""

from spmsm.studies.fe_inductance import (FE_VARIANTS, FEStudy, fe_findings,  # noqa: F401
                                         fe_inductance_study)
from spmsm.studies.montecarlo import (MC_DISTRIBUTION, SUMMARY_STATS, MonteCarlo,  # noqa: F401
                                      check_samples, check_seed, distribution, draw_plants,
                                      montecarlo, summarise)
from spmsm.studies.perturbation_box import METRIC_COLUMNS, PAPER_BOX, Box  # noqa: F401
from spmsm.studies.worst_case import (OBJECTIVES, WORST_CASE_METHOD, WorstCase,  # noqa: F401
                                      badness, worst_case, worst_cases)
