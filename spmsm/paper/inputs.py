"""What the paper gives as *inputs* to its study (not what it prints as
results, which is in :mod:`spmsm.paper.printed`).

The motor's values (Table 1) are the defaults of
:class:`spmsm.model.parameters.Motor`; this module holds the rest: the manual
gain set, the sweep grid, the perturbation cases and the Maxwell inductances.
Plain numbers only: the layers above turn them into their own types.
"""

from __future__ import annotations

SCHEMES: tuple[str, ...] = ("manual", "matched", "optimized")
"""The three PI schemes of Table 4: the manual baseline, parameter matching
(Eq. 13 and the speed rule), and matching with the local optimisation."""

ALL_SCHEMES: tuple[str, ...] = (*SCHEMES, "designed")
"""Every scheme the package computes: the paper's three and ``designed``,
which is not the paper's (closed-form, delay-aware tuning:
:mod:`spmsm.control.design`).  Named here, beside the paper's, so that the
command line reads its choices without importing the control layer."""

MANUAL_GAINS: dict[str, float] = {"Kpi": 20.0, "Kii": 6000.0, "Kpw": 0.35, "Kiw": 60.0}
"""Table 4's manual baseline for the paper's motor, "empirical gains for
stable operation": Kpi V/A, Kii V/(A s), Kpw A s/rad, Kiw A/rad."""

SWEEP_SPEED_SCALES: tuple[float, ...] = (0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4)
SWEEP_CURRENT_SCALES: tuple[float, ...] = (0.8, 0.9, 1.0, 1.1, 1.2)
"""The paper's grid: "speed-loop gains by 0.6-1.4 and current-loop gains by
0.8-1.2" (Section 3.2), the 45 points of Figure 11, in steps of 0.1."""

COMBINED: dict[str, float] = {"Rs": 1.2, "Ldq": 0.8, "psi_f": 0.9, "J": 1.5}
"""The combined perturbation of Table 6.  The paper does not say which
combination it used.  We take a hot, heavily loaded machine: winding
resistance +20 % (copper at about +50 K), magnet flux -10 % (magnets at about
+80 K), inductances -20 % (saturation under load) and inertia +50 % (coupled
load).  Of the 36 corner combinations of the paper's single perturbations
this one is also the closest to the paper's printed combined row
(:func:`spmsm.studies.tables.combined_cases` lists them all): the choice is
calibrated, not given."""

PERTURBATION_CASES: dict[str, dict[str, float]] = {
    "nominal": {},
    "Rs+20%": {"Rs": 1.2},
    "Rs-20%": {"Rs": 0.8},
    "Ldq+20%": {"Ldq": 1.2},
    "Ldq-20%": {"Ldq": 0.8},
    "psi_f-10%": {"psi_f": 0.9},
    "J+50%": {"J": 1.5},
    "combined": COMBINED,
}
"""Table 6's cases as factors on the plant's values (the controller keeps the
nominal ones); ``Ldq`` scales both inductances."""

PERTURBATION_RANGES: dict[str, tuple[float, float]] = {
    "Rs": (0.8, 1.2), "Ldq": (0.8, 1.2), "psi_f": (0.9, 1.0), "J": (1.0, 1.5)}
"""The span of Table 6's single perturbations: R_s +-20 %, L_d and L_q
together +-20 %, psi_f -10 %, J +50 % (the combined case is one corner)."""

CONTROL_INDUCTANCE = 8.2e-3
"""The inductance the paper's controller uses for both axes, H (Table 3)."""

MAXWELL_INDUCTANCE: dict[str, float] = {"Ld": 13.0e-3, "Lq": 14.1e-3}
"""Table 3: the approximate Maxwell check values of the inductances, H.  For
another motor they enter as their ratios to :data:`CONTROL_INDUCTANCE`
(:data:`MAXWELL_RATIO`)."""

MAXWELL_RATIO: dict[str, float] = {axis: L / CONTROL_INDUCTANCE
                                   for axis, L in MAXWELL_INDUCTANCE.items()}
"""Maxwell check value over the control value, per axis: 1.585 (d), 1.720 (q)."""
