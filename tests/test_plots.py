"""Figures and tables of spmsm.report.figures: labelled axes with units, the zoom
window around the load step, the marked best point of the sweep heat map."""

import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
from helpers import assert_all_book_style, assert_book_style  # noqa: E402

from spmsm.paper import inputs
from spmsm.report import figures
from spmsm.paper import printed as reference
from spmsm.studies import tables
from spmsm.control import tuning  # noqa: E402
from spmsm.studies import schemes  # noqa: E402
from spmsm.model.parameters import PAPER  # noqa: E402
from spmsm.sim.run import simulate  # noqa: E402

UNIT = re.compile(r"\([^()]*\S[^()]*\)\s*$")  # label ends with "(unit)"


@pytest.fixture(scope="module")
def runs():
    return {n: simulate(PAPER, schemes.scheme(n, PAPER)) for n in schemes.SCHEMES}


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _assert_axes_labelled(fig):
    axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert axes
    for ax in axes:
        for text in (ax.get_xlabel(), ax.get_ylabel()):
            assert UNIT.search(text), f"axis label without a unit: {text!r}"


def test_time_figures_have_units_and_legend(runs):
    figs = [figures.speed_figure(runs, reference.TABLE5["load_drop_rpm"]),
            figures.torque_figure(runs), figures.currents_figure(runs["matched"])]
    for fig in figs:
        _assert_axes_labelled(fig)
        assert fig.legends or any(ax.get_legend() is not None for ax in fig.axes)


def test_zoom_window_contains_load_step(runs):
    t0, t1 = figures.zoom_window(runs)
    s = PAPER.scenario
    assert t0 < s.t_load_on < t1 <= s.t_load_off
    # the slowest recovery of the three schemes ends inside the window
    slowest = max(r.metrics["recovery_time_s"] for r in runs.values())
    assert s.t_load_on + slowest < t1
    fig = figures.speed_figure(runs, window=(t0, t1))
    zoom = fig.axes[1]
    assert zoom.get_xlim() == pytest.approx((t0, t1))
    # the zoomed curves contain each scheme's minimum speed (the load drop)
    drawn_min = min(np.min(l.get_ydata()) for l in zoom.get_lines()
                    if len(l.get_xdata()) > 2)
    assert drawn_min == pytest.approx(PAPER.scenario.n_ref
                                      - runs["manual"].metrics["load_drop_rpm"], abs=1e-9)


def test_paper_drop_lines_on_zoom(runs):
    fig = figures.speed_figure(runs, reference.TABLE5["load_drop_rpm"])
    zoom = fig.axes[1]
    levels = sorted(l.get_ydata()[0] for l in zoom.get_lines()
                    if len(l.get_xdata()) == 2 and l.get_xdata()[0] == 0
                    and np.ptp(l.get_ydata()) == 0)
    expected = sorted(PAPER.scenario.n_ref - reference.TABLE5["load_drop_rpm"])
    assert levels == pytest.approx(expected)


def test_heatmap_marks_the_sweep_minimum():
    sw = tables.sweep(PAPER)
    best = tables.sweep_best(sw)
    fig = figures.sweep_heatmap(sw, best=best, paper_best=reference.SWEEP_BEST)
    _assert_axes_labelled(fig)  # scales are relative: "(x matched ...)"
    ax = fig.axes[0]
    marks = [l for l in ax.get_lines() if l.get_label() == "lowest F (reproduced)"]
    assert len(marks) == 1
    x, y = marks[0].get_xdata()[0], marks[0].get_ydata()[0]
    ok = sw[sw["status"].isin(["ok", "limited"])]
    at = ok[np.isclose(ok["speed_scale"], x) & np.isclose(ok["current_scale"], y)]
    assert len(at) == 1 and at["F"].iloc[0] == ok["F"].min()
    assert "scale" in ax.get_xlabel() and "scale" in ax.get_ylabel()


def test_side_by_side_deviation():
    ours = reference.TABLE5 * 1.1
    df = fmt.side_by_side(ours, reference.TABLE5, rounded=False)
    dev = df.xs("deviation (%)", axis=1, level=1)
    assert np.allclose(dev.to_numpy(), 10.0)
    assert df.shape == (3, 3 * len(reference.TABLE5.columns))


def test_save_table_writes_csv_and_link(tmp_path):
    df = pd.DataFrame({"a (s)": [0.1234567891]}, index=["x"])
    link = figures.save_table(df, "t.csv", folder=tmp_path / "tables")
    assert (tmp_path / "tables" / "t.csv").read_text().splitlines()[1] == "x,0.123457"
    assert "[t.csv](" in link and link.endswith("t.csv)")


def test_reading_changes_zero_for_identical_reading():
    readings = tables.readings(PAPER)
    changes = figures.reading_changes(readings)
    assert "default" not in changes.index.get_level_values("detail")
    # d_priority and vector limiting coincide when the voltage limit is not reached
    vl = changes.xs(("voltage_limit", "d_priority"), level=("detail", "value"))
    assert vl["overshoot_pct"].abs().max() < 0.01


# -- the book's one figure style ---------------------------------------------------
def test_every_figure_has_the_book_style(runs):
    from spmsm.report import findings
    from spmsm.studies import loop_tables

    with matplotlib.rc_context(figures.BOOK_STYLE):
        sw = tables.sweep(PAPER)
        figs = [figures.speed_figure(runs, reference.TABLE5["load_drop_rpm"]),
                figures.torque_figure(runs), figures.currents_figure(runs["matched"]),
                figures.perturbation_bars(tables.table6(PAPER), reference.TABLE6),
                figures.sweep_heatmap(sw, best=tables.sweep_best(sw),
                                    paper_best=reference.SWEEP_BEST),
                figures.reading_heatmap(figures.reading_changes(tables.readings(PAPER))),
                findings.deviation_figure(findings.printed_audit(PAPER))]
        _, axes = plt.subplots(2, 1)
        figures.plot_bode(loop_tables.bode_frames(PAPER, "current", "open"), "current", axes=axes)
        figs.append(axes[0].figure)
        assert_all_book_style(figs)


def test_the_style_check_fails_on_small_text():
    with matplotlib.rc_context(figures.BOOK_STYLE):
        fig, ax = plt.subplots()
        ax.text(0.5, 0.5, "tiny", fontsize=7)
        with pytest.raises(AssertionError, match="below"):
            assert_book_style(fig)
        wide, _ = plt.subplots(figsize=(11, 4))
        with pytest.raises(AssertionError, match="wide"):
            assert_book_style(wide)
        hidden, ax = plt.subplots(figsize=(figures.FIGURE_WIDTH_IN, 3))
        x = np.linspace(0, 1, 200)
        ax.plot(x, np.ones_like(x), label="flat line under the legend")
        ax.legend(loc="center")
        with pytest.raises(AssertionError, match="legends cover"):
            assert_book_style(hidden)


# -- what a reader sees in the tables -----------------------------------------------
from spmsm.report import format as fmt  # noqa: E402
from spmsm.report.parameter_table import parameters_table  # noqa: E402


@pytest.mark.parametrize("pct, text", [
    (124465.92, "×1,246"), (2161.75, "×22.6"), (100.0, "×2"), (20.5, "+20.5 %"),
    (-1.37, "-1.37 %"), (0.05, "+0.05 %"), (0.0, "0 %"), (-0.001, "0 %"),
    (-150.0, "-150 %"), (float("nan"), "–")])
def test_deviation_text(pct, text):
    assert fmt.deviation_text(pct) == text


def test_the_sensitivity_of_an_unstable_loop_is_shown_as_unstable():
    """M_s is NaN for an unstable loop (the peak of |S| of an unstable loop
    is no robustness figure); the book says so instead of a number."""
    from spmsm.control import loop_analysis
    from spmsm.studies import gains_to_ship
    practice = PAPER.updated({"reading": "practice"})
    g = schemes.scheme("matched", PAPER)
    assert np.isnan(loop_analysis.sensitivity(practice, g, "speed").attrs["Ms"])
    table = gains_to_ship.preset_margins(PAPER, {"matched": g})
    shown = fmt.shown(fmt.verdict_frame(table[["pm_speed_deg", "ms_speed"]]))
    assert shown.loc[("matched", "practice"), "ms_speed"] == fmt.UNSTABLE_MS
    assert shown.loc[("matched", "paper"), "ms_speed"] == "1.49"
    assert shown.loc[("matched", "practice"), "pm_speed_deg"] == "-6.52"


def test_value_text_integers_as_integers():
    assert fmt.value_text(2.0) == "2"
    assert fmt.value_text(1500.0) == "1500"
    assert fmt.value_text(np.int64(4)) == "4"
    assert fmt.value_text(0.123456789) == "0.123457"
    assert fmt.value_text(0.12345, 2) == "0.12"
    assert fmt.value_text(0.35, 4) == "0.35" and fmt.value_text(6000.0, 1) == "6000"
    assert fmt.value_text(float("nan")) == "–"
    assert fmt.value_text(True) == "yes"


def test_supported_digits_keep_the_last_place_at_or_above_the_spread():
    """A result printed to the digits its spread supports moves its last
    digit by at most one when it moves by the spread, for every leading
    digit; one digit more would not (the place would be below the spread
    for some values)."""
    import math
    rng = np.random.default_rng(7)
    for spread in (0.004, 0.0006, 2.5e-5, 0.03):
        d = fmt.supported_digits(spread)
        finer_fails = False
        for v in 10 ** rng.uniform(-3, 5, 400):
            place = 10 ** (math.floor(math.log10(v)) - d + 1)     # the last digit's place
            assert place >= spread * v * (1 - 1e-12), (spread, v)
            a, b = fmt.rounded(v, d), fmt.rounded(v * (1 + spread), d)
            assert abs(b - a) <= place * (1 + 1e-9), (spread, v, a, b)
            finer_fails |= 10 ** (math.floor(math.log10(v)) - d) < spread * v
        assert finer_fails, spread
    assert [fmt.supported_digits(s) for s in (0.004, 2.5e-5, 0.3, 0.0, math.nan)] == [2, 4, 1, 5, 5]


def test_table5_shown_in_ms_and_long():
    t5 = tables.table5(PAPER)
    long = fmt.comparison_long(fmt.side_by_side(t5, reference.TABLE5))
    assert long.shape == (15, 3)
    assert list(long.columns) == ["reproduced", "paper", fmt.DEVIATION_HEADER]
    rec = long.loc["Recovery time (ms)"]
    assert rec.loc["manual", "reproduced"] == fmt.value_text(
        t5.loc["manual", "recovery_time_s"] * 1e3, 2)
    assert rec.loc["manual", "paper"] == f"{reference.TABLE5.loc['manual', 'recovery_time_s'] * 1e3:g}"
    assert long.loc[("i_q error (A)", "optimized"), fmt.DEVIATION_HEADER].startswith("×")
    assert fmt.table_width_px(long) <= fmt.TABLE_WIDTH_PX


def test_split_wide_keeps_groups_and_fits():
    table6 = fmt.shown(fmt.side_by_side(tables.table6(PAPER), reference.TABLE6))
    assert fmt.table_width_px(table6) > fmt.TABLE_WIDTH_PX     # the test needs a wide one
    parts = fmt.split_wide(table6)
    assert len(parts) > 1
    assert [c for p in parts for c in p.columns] == list(table6.columns)
    for p in parts:
        assert fmt.table_width_px(p) <= fmt.TABLE_WIDTH_PX
        groups = set(p.columns.get_level_values(0))
        assert all(len([c for c in table6.columns if c[0] == g]) ==
                   len([c for c in p.columns if c[0] == g]) for g in groups)
    narrow = pd.DataFrame({"a": [1.0]})
    assert len(fmt.split_wide(narrow)) == 1


def test_parameter_table_lists_every_name_and_marks_changes():
    from spmsm.model.parameters import NAMES

    paper_table = parameters_table(PAPER)
    assert list(paper_table.rows["name"]) == list(NAMES)
    assert not paper_table.rows["changed"].any()
    html = paper_table._repr_html_()
    assert all(f"<code>{n}</code>" in html for n in NAMES)
    assert "<details>" in html and f"all {len(NAMES)} are the paper's" in html
    changed = parameters_table(PAPER.updated({"Rs": 3.0, "J": 0.002}))
    marked = changed.rows.loc[changed.rows["changed"], "name"].tolist()
    assert {"Rs", "J"} <= set(marked)
    assert "Rs = 3 ohm (paper: 2.85)" in repr(changed)
    assert f"of {len(NAMES)} differ" in changed.summary()


def test_the_later_chapters_figures_have_the_book_style(runs):
    """Chapters 03 (loop analysis), 04 (voltage, load instant) and 08
    (inverter) draw in the same style."""
    from spmsm.report import figures_inverter, figures_loops, figures_metrics
    from spmsm.studies import inverter_check, metric_anatomy, schemes

    with matplotlib.rc_context(figures.BOOK_STYLE):
        gains = schemes.schemes(PAPER)
        sw = PAPER.updated({"inverter": "switching"})
        ripple = inverter_check.rated_ripple(sw)
        inv_runs = {name: simulate(inverter_check.variant(PAPER, name),
                                   gains["matched"]) for name in inverter_check.INVERTER_VARIANTS}
        figs = [figures_loops.bode_with_margins(PAPER, gains, "speed"),
                figures_loops.loop_analysis_figure(PAPER, gains),
                figures_metrics.voltage_figure(runs, PAPER),
                figures_metrics.drop_instant_figure(
                    metric_anatomy.drop_against_load_instant(PAPER, n_points=5), PAPER.timing.Tsw),
                figures_inverter.waveforms_figure(inverter_check.fine(sw), ripple.run, 0.35,
                                                  ripple.window),
                figures_inverter.ripple_figure(ripple),
                figures_inverter.load_step_overlay(inv_runs, PAPER.scenario.t_load_on),
                figures_inverter.dead_time_figure(inverter_check.dead_time_distortion(PAPER))]
        assert_all_book_style(figs)


def test_the_shipping_and_perturbation_figures_have_the_book_style():
    """Chapter 05's combined-case scatter, 07d's FE-inductance bars and
    chapter 09's delay-margin and anti-windup figures in the book style, no
    legend over data (about 8 s)."""
    from spmsm.report import figures_beyond, figures_ship
    from spmsm.studies import anti_windup, fe_inductance, gains_to_ship
    from spmsm.model.parameters import READINGS

    with matplotlib.rc_context(figures.BOOK_STYLE):
        cases = tables.combined_cases(PAPER)
        cand = gains_to_ship.candidates(PAPER)
        shown = {name: cand[name] for name in (*schemes.SCHEMES, "designed for practice")}
        sweep = gains_to_ship.delay_sweep(PAPER, shown)
        delays = {r: PAPER.updated({"reading": r}).reading.speed_delay_s * 1e3 for r in READINGS}
        g = schemes.scheme("matched", PAPER)
        step = {s: simulate(PAPER.updated({"t_ramp": PAPER.timing.Tsw, "anti_windup": s}), g)
                for s in anti_windup.STRATEGIES}
        fe = fe_inductance.fe_inductance_study(PAPER)
        figs = [figures.combined_scatter(cases, reference.TABLE6.loc["combined"], cases.index[0]),
                figures_beyond.fe_variant_bars(fe.table5, {v: v for v in fe_inductance.FE_VARIANTS}),
                figures_ship.delay_margin_figure(sweep, delays),
                figures_ship.anti_windup_figure(step)]
        assert_all_book_style(figs)
