"""The paper's printed results (Tables 2, 4, 5, 6 and the sweep's choice),
for comparison only.

Nothing in the package computes a result from these numbers: they are what
the reproduced values are shown beside, with their deviation.
"""

from __future__ import annotations

import pandas as pd

TABLE4 = pd.DataFrame(
    [("manual", 20.0, 6000.0, 0.35, 60.0),
     ("matched", 41.0, 14250.0, 0.75, 150.0),
     ("optimized", 49.2, 17100.0, 1.05, 210.0)],
    columns=["scheme", "Kpi", "Kii", "Kpw", "Kiw"]).set_index("scheme")

TABLE5 = pd.DataFrame(
    [("manual", 0.10584, 2.092, 191.40, 0.01354, 0.00695),
     ("matched", 0.09760, 1.176, 111.11, 0.00766, 0.00020),
     ("optimized", 0.09760, 0.92955, 95.145, 0.00568, 0.00016)],
    columns=["scheme", "start_time_s", "overshoot_pct", "load_drop_rpm",
             "recovery_time_s", "iq_error_A"]).set_index("scheme")

TABLE6 = pd.DataFrame(
    [("nominal", 191.40, 111.11, 0.01354, 0.00766),
     ("Rs+20%", 193.43, 111.69, 0.01346, 0.00764),
     ("Rs-20%", 189.35, 109.70, 0.01362, 0.00774),
     ("Ldq+20%", 193.54, 113.37, 0.01342, 0.00758),
     ("Ldq-20%", 189.42, 108.33, 0.01364, 0.00778),
     ("psi_f-10%", 205.39, 115.90, 0.01436, 0.00830),
     ("J+50%", 167.33, 93.02, 0.01616, 0.00906),
     ("combined", 181.12, 98.42, 0.02900, 0.00988)],
    columns=["case", "manual_drop_rpm", "matched_drop_rpm",
             "manual_recovery_s", "matched_recovery_s"]).set_index("case")

SWEEP_BEST = {"speed_scale": 1.4, "current_scale": 1.2}

RATED_POINT = {
    "output_power_kW": 1.501, "speed_rpm": 1500.0, "torque_Nm": 9.557,
    "phase_current_rms_A": 6.74, "efficiency_pct": 87.02,
    "copper_loss_W": 213.6, "iron_loss_W": 10.4,
}
"""Table 2 (RMxprt rated point)."""
