"""The key findings of the book's first page, in words.

Nothing here is typed in or computed: every number comes from
:mod:`spmsm.studies.key_findings` (which shares the cached studies of the
chapters) and :mod:`spmsm.paper.printed` at the time the intro notebook
runs; this module words them, formats them and draws the figure.  The
functions return Markdown, frames and a figure; they print nothing.

* :func:`printed_audit` -- every number of Tables 4-6 beside ours;
* :func:`reproduction_summary` -- the same, one row per group of numbers;
* :func:`key_findings` -- what reproduces and how closely, what does not
  and why, and what lies beyond the paper (Markdown);
* :func:`deviation_figure` -- |deviation| of every printed number;
* :func:`budget_note`, :func:`fe_budget_note` -- what a page computed at a reduced
  study budget says.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from spmsm.model.parameters import PAPER, Parameters
from spmsm.paper import printed as reference
from spmsm.report import figures
from spmsm.report.format import deviation_text
from spmsm.report.labels import SCHEME_LABELS, label
from spmsm.studies import cache
from spmsm.studies import key_findings as numbers
from spmsm.studies.budget import FULL, StudyBudget

THRESHOLD_PCT = 3.0
"""A printed number is reproduced when ours is within this many % of it
(the threshold of the Reproduction audit chapter)."""

_SCHEME_SHORT = {"manual": "manual", "matched": "matched", "optimized": "optimised"}


def printed_audit(params: Parameters = PAPER, threshold_pct: float = THRESHOLD_PCT
                  ) -> pd.DataFrame:
    """Every number the paper prints in Tables 4, 5 and 6 beside ours
    (:func:`spmsm.report.figures.audit_table`), with a column ``group``:
    "Table 4", "Table 5: <quantity>" or "Table 6"."""
    from spmsm.studies import tables

    ours = numbers.paper_tables(params)
    printed = {"Table 4": reference.TABLE4, "Table 5": reference.TABLE5,
               "Table 6": reference.TABLE6}
    audit = figures.audit_table(ours, printed, tables.compare, threshold_pct)
    audit["group"] = [f"Table 5: {label(q).split(' (')[0].lower()}" if t == "Table 5" else t
                      for t, q in zip(audit["table"], audit["quantity"])]
    audit.loc[audit["table"] == "Table 4", "group"] = "Table 4: gains"
    audit.loc[audit["table"] == "Table 6", "group"] = "Table 6: drop and recovery"
    return audit


def reproduction_summary(audit: pd.DataFrame, threshold_pct: float = THRESHOLD_PCT
                         ) -> pd.DataFrame:
    """One row per group of :func:`printed_audit`: how many numbers the paper
    prints, how many we reproduce within ``threshold_pct``, and the least and
    the greatest |deviation| as text (:func:`spmsm.report.format.deviation_text`)."""
    rows = {}
    for group, g in audit.groupby("group", sort=False):
        dev = g["deviation_pct"].astype(float)
        rows[group] = {
            "printed numbers": len(g),
            f"within ±{threshold_pct:g} %": int((dev.abs() <= threshold_pct).sum()),
            "least |deviation|": deviation_text(float(dev.abs().min())).lstrip("+"),
            "greatest |deviation|": deviation_text(float(dev.abs().max())).lstrip("+"),
        }
    out = pd.DataFrame.from_dict(rows, orient="index")
    out.index.name = "printed values"
    return out


def _largest(g: pd.DataFrame) -> pd.Series:
    return g.loc[g["deviation_pct"].abs().idxmax()]


def _pct(x: float) -> str:
    return f"{abs(x):.2f} %"


def _what_reproduces(params: Parameters, audit: pd.DataFrame, threshold_pct: float) -> list[str]:
    lines = []
    ok = audit[~audit["outside"]]
    lines.append(f"**{len(ok)} of the {len(audit)} numbers** the paper prints in Tables 4–6 are "
                 f"reproduced within ±{threshold_pct:g} %.")
    t4 = audit[audit["table"] == "Table 4"]
    top4 = t4["deviation_pct"].abs().max()
    lines.append(f"**Table 4** (the gains of the three schemes): {len(t4)} of {len(t4)} "
                 + ("identical to the printed values." if top4 < 1e-9 else
                    f"within {_pct(top4)} of the printed values."))
    close = audit[(audit["table"] == "Table 5")
                  & audit["quantity"].isin(["overshoot_pct", "load_drop_rpm", "recovery_time_s"])]
    big = _largest(close)
    lines.append(f"**Table 5** (nominal test): overshoot, load drop and recovery time of all three "
                 f"schemes within {_pct(big['deviation_pct'])} of the paper (the largest "
                 f"deviation: {label(big['quantity']).split(' (')[0].lower()} of the "
                 f"{_SCHEME_SHORT.get(big['row'], big['row'])} scheme).")
    t6 = audit[audit["table"] == "Table 6"]
    big6 = _largest(t6)
    within6 = int((~t6["outside"]).sum())
    lines.append(f"**Table 6** (perturbed plants): {within6} of {len(t6)} values within "
                 f"±{threshold_pct:g} %, the largest deviation {_pct(big6['deviation_pct'])} "
                 f"({label(big6['quantity']).split(' (')[0]}, case {big6['row']}).")
    # the paper's comparative conclusions
    c = numbers.conclusions(params)
    red, red_o = c.matched_vs_manual_pct, c.optimized_vs_matched_pct
    lines.append(
        ("The paper's conclusion holds: " if c.holds else "The paper's conclusion does not hold: ")
        + f"the parameter-matched PI has a {red['load_drop_rpm']:.1f} % smaller load drop and a "
        f"{red['recovery_time_s']:.1f} % shorter recovery than the manual PI, and the locally "
        f"optimised gains take off a further {red_o['load_drop_rpm']:.1f} % and "
        f"{red_o['recovery_time_s']:.1f} %.")
    sw = numbers.sweep_findings(params)
    at = (float(sw.grid_best["speed_scale"]), float(sw.grid_best["current_scale"]))
    paper_at = (reference.SWEEP_BEST["speed_scale"], reference.SWEEP_BEST["current_scale"])
    same = np.allclose(at, paper_at)
    lines.append(f"**The local sweep** (Eq. 14, Figure 11): the lowest score F on the paper's "
                 f"{sw.grid_shape[0]} × {sw.grid_shape[1]} grid is at "
                 f"speed-loop scale {at[0]:g} and current-loop scale {at[1]:g}, "
                 + ("the paper's choice." if same else
                    f"not the paper's choice ({paper_at[0]:g}, {paper_at[1]:g})."))
    return lines


def _what_does_not(params: Parameters, audit: pd.DataFrame) -> list[str]:
    lines = []
    st_rows = audit[(audit["table"] == "Table 5") & (audit["quantity"] == "start_time_s")]
    st = numbers.start_time_fit(params)
    lines.append(
        f"**Start time** (Table 5): ours is {st_rows['deviation_pct'].min():.1f} % to "
        f"{st_rows['deviation_pct'].max():.1f} % later than the paper's, for the definition the "
        f"paper states (within the ±2 % speed band to stay). Of the readings tried, `{st.best}` "
        f"matches all three printed values within {st.best_max_abs_pct:.3f} %"
        + (": the paper evidently measured from t = 0.02 s, which its text does not say."
           if st.best == "sustained_band_minus_20ms" else ".")
        + " See {doc}`audit`.")
    iq_rows = audit[(audit["table"] == "Table 5") & (audit["quantity"] == "iq_error_A")]
    iq = numbers.iq_error_fit(params)
    lines.append(
        f"**$i_q$ tracking error** (Table 5, Eq. 15): ours is "
        f"{deviation_text(iq_rows['deviation_pct'].min()).lstrip('×')} to "
        f"{deviation_text(iq_rows['deviation_pct'].max()).lstrip('×')} times the paper's. "
        f"Eq. 15 gives no time "
        f"window, and none of the {len(iq.readings)} windows tried matches (the closest, "
        f"`{iq.best}`, is up to {deviation_text(iq.best_max_abs_pct)} off)"
        + ("; the paper's values lie between the steady state before the load and the whole "
           "run." if iq.between else ".")
        + f" It enters F with weight 2, so it moves F by at most {iq.max_F_shift:.2f}.")
    others = audit[audit["outside"] & ~audit["quantity"].isin(["start_time_s", "iq_error_A"])]
    lines.append("No other printed number is outside the threshold." if others.empty else
                 f"{len(others)} other printed numbers are outside the threshold: "
                 + ", ".join(f"{label(q)} of {r}" for q, r in zip(others["quantity"], others["row"]))
                 + ".")
    return lines


def wide_best_warning(sw: numbers.SweepFindings) -> str:
    """One sentence on the current-loop margins of the wider grid's least F:
    F (Eq. 14) holds no stability margin, so its least value can sit at the
    edge of stability."""
    m = sw.wide_current_margins
    unstable = [r for r, lm in m.items() if not lm.stable]
    stable = {r: lm for r, lm in m.items() if lm.stable}
    text = (f"F holds no stability margin: at that point $K_{{pi}} T_{{si}}/L_q$ = "
            f"{sw.wide_kpi_tsi_per_L:.2f} (the modulus optimum's is 1/3)")
    if stable:
        text += ", and the current loop keeps " + ", ".join(
            f"{lm.gain_margin_dB:.1f} dB gain and {lm.phase_margin_deg:.0f}° phase margin "
            f"under the {r} reading" for r, lm in stable.items())
    if unstable:
        text += ((" but is" if stable else ", and it is") + " unstable under the "
                 + " and ".join(unstable) + " reading" + ("s" if len(unstable) > 1 else ""))
    return text + ": a corner of the score, not gains to ship."


def _beyond(params: Parameters, budget: StudyBudget, paper: bool) -> list[str]:
    lines = []
    sw = numbers.sweep_findings(params)
    gbest, wbest = sw.grid_best, sw.wide_best
    lines.append(
        ("The best point of the paper's grid is its corner (the largest scales of both loops): "
         if sw.at_corner else "The best point of the paper's grid is inside it; ")
        + f"on a wider grid the lowest F is {wbest['F']:.3f} at scales "
        f"({wbest['speed_scale']:g}, {wbest['current_scale']:g}), "
        f"{sw.wide_below_grid_pct:.1f} % below the grid's {gbest['F']:.3f} "
        "({doc}`06_sweep`). " + wide_best_warning(sw))
    fe = numbers.fe_findings(params)
    change = fe.load_drop_change_pct
    failed = [k for k, v in fe.claims.items() if not v]
    lines.append(
        ("**Finite-element inductances** (Table 3: " if paper else
         "**Finite-element inductances** (the paper's Maxwell-to-Table-1 ratios applied to "
         "this motor: ")
        + f"$L_d$ = {fe.Ld * 1e3:.2f} mH, $L_q$ = {fe.Lq * 1e3:.2f} mH instead of "
        f"{params.motor.Lq * 1e3:g} mH): "
        + (f"all {len(fe.claims)} ordering claims of Tables 5 and 6 still hold"
           if not failed else f"{len(failed)} of {len(fe.claims)} ordering claims fail")
        + f"; the load drops move by {min(change):+.1f} % to {max(change):+.1f} %.")
    mc = numbers.montecarlo_findings(params, budget)
    share = mc.matched_better_pct
    p95, p5_manual = mc.matched_p95_drop_rpm, mc.manual_p5_drop_rpm
    lines.append(
        f"**Monte Carlo** ({mc.samples} random plants of the paper's perturbation box, seed "
        f"{mc.seed}): the matched PI has the smaller load drop on {share['load_drop_rpm']:.1f} % "
        f"of the plants and the shorter recovery on {share['recovery_time_s']:.1f} %; its 95th "
        f"percentile load drop, {p95:.1f} r/min, is "
        + ("below" if p95 < p5_manual else "not below")
        + f" the manual PI's 5th percentile, {p5_manual:.1f} r/min.")
    lines.append("The stability and performance map is in {doc}`07_beyond`, the optimum of F "
                 "and ITAE with its Pareto front in {doc}`07b_optimum`, the worst plant of the "
                 "perturbation box and the Monte Carlo in {doc}`07c_robustness`.")
    return lines


def _what_to_ship(params: Parameters, paper: bool) -> list[str]:
    """Chapter 09's answer, and the open FE's and the inverter chapter's
    headline numbers (the last two for the paper's motor only)."""
    lines = []
    sh = numbers.ship_findings(params)
    unstable = {r: [s for s in sh.status.index if sh.status.loc[s, r] == "unstable"]
                for r in sh.status.columns}
    bound = sh.boundary["simulated_up_to_ms"]
    lines.append(
        "**Whether the paper's gains are stable depends on the implementation.** With the speed "
        "loop's current reference used one current sample late (`firmware`) "
        + (("the " + " and ".join(_SCHEME_SHORT.get(s, s) for s in unstable["firmware"])
            + " scheme is unstable") if unstable["firmware"] else "all three are stable")
        + "; used a whole speed sample late (`practice`) "
        + (("the " + " and ".join(_SCHEME_SHORT.get(s, s) for s in unstable["practice"])
            + " schemes are unstable") if unstable["practice"] else "all three are stable")
        + ". The longest delay each stands in the simulated test: " + ", ".join(
            f"{_SCHEME_SHORT.get(s, s)} {bound[s]:g} ms" for s in bound.index)
        + " ({doc}`09_gains_to_ship`).")
    fw, pr = sh.ship.loc["for firmware"], sh.ship.loc["for practice"]
    lines.append(
        "**Gains to ship** (the modulus optimum for the current loop, the symmetric optimum "
        "for the speed loop, each from the stated delays, with the factor a that keeps 45° of "
        f"phase margin): for a speed PI inside the current interrupt Kpi = {fw['Kpi']:.1f} V/A, "
        f"Kii = {fw['Kii']:.0f} V/(A s), Kpw = {fw['Kpw']:.3f} A s/rad, Kiw = {fw['Kiw']:.1f} A/rad "
        f"({fw['load_drop_rpm']:.0f} r/min load drop); for one whose output is used a speed "
        f"sample later Kpw = {pr['Kpw']:.3f} A s/rad, Kiw = {pr['Kiw']:.1f} A/rad "
        f"({pr['load_drop_rpm']:.0f} r/min)"
        + (". The latter keep 45°, 6 dB and $M_s$ ≤ 2 under all three readings."
           if "practice" in sh.safe else "."))
    o = sh.options
    lines.append(
        f"A load-torque observer takes the first design's load drop from "
        f"{o.loc['ship design', 'load_drop_rpm']:.0f} to {o.loc['+ load observer', 'load_drop_rpm']:.0f} "
        f"r/min with the margins kept; a {o.loc['faster speed loop', 'Tsw_ms']:g} ms speed loop to "
        f"{o.loc['faster speed loop', 'load_drop_rpm']:.0f} r/min, at "
        f"{o.loc['faster speed loop', 'iq_ref_noise_A']:.2f} A rms of encoder noise on $i_q^*$. "
        f"At the current limit anti-windup matters: after a speed step without ramp the matched "
        f"gains overshoot by {sh.windup['none']:.0f} % without it, "
        f"{sh.windup['clamp']:.1f} % with clamping and {sh.windup['backcalc']:.1f} % with "
        "back-calculation.")
    if paper:
        fe = numbers.open_fe_findings(params)
        lines.append(
            f"**The open finite-element model** ({{doc}}`fe_check`) predicts $L_d$ = "
            f"{fe.Ld * 1e3:.2f} mH and $L_q$ = {fe.Lq * 1e3:.2f} mH (the control model's 8.2 mH and "
            f"Maxwell's 13.0 / 14.1 mH both lie above), a cogging torque of {fe.cogging_pct:.0f} % "
            f"of the rated torque peak to peak, and a winding resistance of "
            f"{fe.Rs_estimate:.2f} Ω against Table 1's {params.motor.Rs:g} Ω.")
        lines.append(_fe_in_loop_line(params))
        dt = numbers.dead_time_findings(params)
        speed = ["start_time_s", "overshoot_pct", "load_drop_rpm", "recovery_time_s"]
        clean, dead = dt.loc["switching, no dead time"], dt.loc["switching, dead time"]
        worst = dead[speed].idxmax()
        lines.append(
            f"**Dead time** ({{doc}}`08_inverter`): a switching inverter without dead time moves "
            f"the start time, overshoot, load drop and recovery by at most {clean[speed].max():.2f} % "
            f"from the paper's average model; with "
            f"{params.inverter.t_dead * 1e6:g} µs of dead time by up to {dead[worst]:.1f} % "
            f"({label(worst).split(' (')[0].lower()}), and the $i_q$ error of Eq. 15, which then "
            f"includes the carrier ripple, by {dead['iq_error_A']:.0f} %. The boundary of "
            "average-value simulation is the dead time, not the switching.")
    return lines


def _fe_in_loop_line(params: Parameters) -> str:
    """One finding of chapter 08b (the FE flux-map plant in the loop), from
    the chapter's own cached study."""
    from spmsm.fe.parameters import FEParams

    st = cache.fe_in_loop_study(params, FEParams())
    t5, rk = st["table5"], st["ranking"]
    claims = [c for c in rk.columns if c != "all valid"]
    holds = bool(rk.loc["fe", "all valid"] and rk.loc["fe", claims].all())
    drop = t5.xs("fe", level="plant")["load_drop_rpm_vs_dq_pct"]
    rip = st["ripple"]
    flat = rip[(rip["skew_deg"] == 0) & (rip["inverter"] == "average")]
    skw = rip[(rip["skew_deg"] > 0) & (rip["inverter"] == "average")]
    cut = flat["pp_rpm"].to_numpy() / skw["pp_rpm"].to_numpy()
    from spmsm.studies import fe_in_loop
    hot_w, hot_m = fe_in_loop.HOT_WINDING_C, fe_in_loop.HOT_MAGNET_C
    hot = (cache.hot_motor(params, FEParams()).xs("fe", level="plant").xs("hot", level="motor")
           ["load_drop_rpm_vs_cold_pct"])
    t6 = fe_in_loop.table6_as_temperatures()
    return (f"**The finite-element motor in the loop** ({{doc}}`08b_fe_in_loop`): on the FE "
            f"flux-map plant the paper's ranking of the three schemes "
            + ("holds" if holds else "does not hold")
            + f" and the load drops move by {drop.min():+.1f} % to {drop.max():+.1f} %; the "
            f"cogging makes the speed ripple by {flat['pp_rpm'].min():.0f}-"
            f"{flat['pp_rpm'].max():.0f} r/min peak to peak at no load and "
            f"{flat['n_rpm'].min():g}-{flat['n_rpm'].max():g} r/min, where the dq model predicts "
            f"none, and one slot pitch of skew cuts that {cut.min():.0f}-{cut.max():.0f} times. "
            f"Hot ({hot_w:g} °C winding, {hot_m:g} °C magnets), the load drops rise by "
            f"{hot.min():.1f}-{hot.max():.1f} % on the FE plant; Table 6's $R_s$ +20 % is the "
            f"winding at {t6['Rs +20 %']:.0f} °C, its $\\psi_f$ −10 % the SmCo5 magnets at "
            f"{t6['psi_f -10 %, SmCo5']:.0f} °C.")


def key_findings(params: Parameters = PAPER, paper: bool = True,
                 threshold_pct: float = THRESHOLD_PCT, budget: StudyBudget = FULL
                 ) -> dict[str, Any]:
    """The key findings as Markdown bullet lists: ``reproduces``,
    ``does_not`` (both empty when ``paper`` is false: the printed tables
    describe the paper's motor only), ``beyond`` (its Monte Carlo at
    ``budget``, chapter 07's), ``ship`` (what to put in a drive, and the FE
    and dead-time findings); and ``audit`` and ``summary`` (frames of
    :func:`printed_audit` and :func:`reproduction_summary`, ``None`` when
    ``paper`` is false)."""
    out: dict[str, Any] = {"reproduces": "", "does_not": "", "audit": None, "summary": None}
    if paper:
        audit = printed_audit(params, threshold_pct)
        out["audit"] = audit
        out["summary"] = reproduction_summary(audit, threshold_pct)
        out["reproduces"] = _bullets(_what_reproduces(params, audit, threshold_pct))
        out["does_not"] = _bullets(_what_does_not(params, audit))
    out["beyond"] = _bullets(_beyond(params, budget, paper))
    out["ship"] = _bullets(_what_to_ship(params, paper))
    return out


def budget_note(budget: StudyBudget) -> str:
    """The note a page computed at a reduced study budget shows (Markdown):
    its sizes beside the book's (:mod:`spmsm.studies.budget`)."""
    return (f"> **Reduced study budget** (`study_budget = \"{budget.name}\"`): this page was "
            f"computed with {budget.describe()}, where the book has {FULL.describe()}. "
            "It is a quick look: the numbers of its searches are those of smaller searches, "
            "not the book's.")


def fe_budget_note(budget: StudyBudget) -> str:
    """The note a finite-element page computed at a reduced study budget
    shows (Markdown): what it leaves out."""
    return (f"> **Reduced study budget** (`study_budget = \"{budget.name}\"`): this page was "
            f"computed {budget.describe_fe()}; the book computes them.")


def motor_summary(params: Parameters) -> str:
    """For a motor that is not the paper's: what the nominal test gives
    (Markdown), from :func:`spmsm.studies.tables.table5`."""
    t5 = cache.table5(params)
    parts = []
    for s in ("manual", "matched", "optimized"):
        r = t5.loc[s]
        parts.append(f"{SCHEME_LABELS[s]}: load drop {r['load_drop_rpm']:.1f} r/min, "
                     f"recovery {r['recovery_time_s'] * 1e3:.2f} ms, status `{r['status']}`")
    return _bullets(parts)


def _bullets(lines: list[str]) -> str:
    return "\n".join(f"- {ln}" for ln in lines)


def deviation_figure(audit: pd.DataFrame, threshold_pct: float = THRESHOLD_PCT) -> Figure:
    """|deviation| (%, log scale) of every number the paper prints, one row
    per group of :func:`printed_audit`, with the threshold as a dashed line;
    deviations below 0.001 % (exact ones included) sit at the left edge."""
    groups = list(dict.fromkeys(audit["group"]))
    fig = plt.figure(figsize=(figures.FIGURE_WIDTH_IN, 0.55 * len(groups) + 1.4),
                     layout="constrained")
    ax = fig.subplots()
    floor = 1e-3
    for k, g in enumerate(groups):
        d = audit.loc[audit["group"] == g, "deviation_pct"].abs().astype(float)
        d = np.maximum(d.to_numpy(), floor)
        colour = np.where(d <= threshold_pct, "#1f77b4", "#d62728")
        jitter = (np.arange(len(d)) % 5 - 2) * 0.07
        ax.scatter(d, k + jitter, s=26, c=colour, alpha=0.85, edgecolors="none")
    ax.axvline(threshold_pct, color="k", ls="--", lw=1,
               label=f"±{threshold_pct:g} % (reproduced within)")
    ax.set_xscale("log")
    ax.set_yticks(range(len(groups)), groups)
    ax.invert_yaxis()
    ax.set_xlabel("|deviation| from the printed value (%)")
    ax.set_xlim(floor * 0.7, None)
    ax.grid(axis="x", alpha=0.3, which="both")
    ax.legend(loc="lower right")
    ax.set_title(f"Tables 4–6: blue within ±{threshold_pct:g} %, red outside", loc="left")
    return fig
