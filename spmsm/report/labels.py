"""The report's names for things: the display name of each scheme, its colour
in every figure, and the one table of display headers with their units."""

from __future__ import annotations

SCHEME_LABELS = {
    "manual": "Manual PI",
    "matched": "Parameter-matched PI",
    "optimized": "Matched + local optimisation",
    "designed": "Designed (modulus + symmetric optimum)",
}
SCHEME_COLORS = {"manual": "#d62728", "matched": "#1f77b4", "optimized": "#2ca02c",
                 "designed": "#9467bd"}

LABELS = {
    "start_time_s": "Start time (s)",
    "overshoot_pct": "Overshoot (%)",
    "load_drop_rpm": "Load drop (r/min)",
    "recovery_time_s": "Recovery time (s)",
    "iq_error_A": "i_q error (A)",
    "manual_drop_rpm": "Manual PI drop (r/min)",
    "matched_drop_rpm": "Matched PI drop (r/min)",
    "manual_recovery_s": "Manual PI recovery (s)",
    "matched_recovery_s": "Matched PI recovery (s)",
    "Kpi": "Kpi (V/A)",
    "Kii": "Kii (V/(A s))",
    "Kpw": "Kpw (A s/rad)",
    "Kiw": "Kiw (A/rad)",
    "F": "F (Eq. 14)",
    "speed_scale": "Speed-loop scale (x matched)",
    "current_scale": "Current-loop scale (x matched)",
    # beyond the paper's metrics
    "iq_peak_A": "Peak |i_q| (A)",
    "u_peak_V": "Peak voltage |u| (V)",
    "itae_load": "ITAE, load window (r/min s^2)",
    "current_ratio": "Current-loop Ki/Kp ratio (x matched)",
    "speed_ratio": "Speed-loop Ki/Kp ratio (x matched)",
    "pm_current_deg": "Phase margin, current loop (deg)",
    "pm_speed_deg": "Phase margin, speed loop (deg)",
    "gm_current_dB": "Gain margin, current loop (dB)",
    "gm_speed_dB": "Gain margin, speed loop (dB)",
    "ms_current": "Sensitivity peak Ms, current loop",
    "ms_speed": "Sensitivity peak Ms, speed loop",
    "wc_current_rad_s": "Crossover, current loop (rad/s)",
    "wc_speed_rad_s": "Crossover, speed loop (rad/s)",
    "linear_stable": "Linearly stable",
    "feasible": "Meets the constraints",
    "status": "Status",
    "Rs": "Rs factor", "Ldq": "Ldq factor", "psi_f": "psi_f factor", "J": "J factor",
    # loop figures (fields of spmsm.control.loops.LoopMargins)
    "design_crossover_rad_s": "design crossover (rad/s)",
    "crossover_rad_s": "crossover (rad/s)",
    "phase_margin_deg": "phase margin (deg)",
    "gain_margin_dB": "gain margin (dB)",
    "phase_crossover_rad_s": "phase crossover (rad/s)",
    "bandwidth_rad_s": "-3 dB bandwidth (rad/s)",
    "bandwidth_Hz": "-3 dB bandwidth (Hz)",
    "resonance_peak_dB": "closed-loop peak (dB)",
    "nyquist_rad_s": "Nyquist (rad/s)",
    "stable": "stable",
}
"""Display header (with unit) of each column name used by the package: the
one label table of the report."""


def label(name: str) -> str:
    """Display header of a column name (the name itself if unknown)."""
    return LABELS.get(name, name)
