"""Stability map, constrained optimum and Pareto front."""

from __future__ import annotations

import functools
import json
import math
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import run_cli

from spmsm.paper import inputs
from spmsm.control import loops
from spmsm.control import margins
from spmsm.studies import gain_space, pareto, seed_study
from spmsm.studies import optimize as opt
from spmsm.studies import stability_map as sm
from spmsm.studies import tables
from spmsm.control import tuning
from spmsm.model.parameters import PAPER

ROOT = Path(__file__).resolve().parents[1]

# a grid across the speed-loop stability boundary (a ~ 3.2-4 at these b)
SPEED = np.round(np.linspace(0.2, 4.0, 12), 12)
CURRENT = (0.4, 1.0, 2.0, 3.0)


def spmsm(*args):
    """``python -m spmsm *args``, in this process (:func:`conftest.run_cli`)."""
    return run_cli(*args, cwd=ROOT)


@functools.lru_cache(maxsize=None)
def small_map() -> pd.DataFrame:
    return sm.stability_map(PAPER, SPEED, CURRENT)


@functools.lru_cache(maxsize=None)
def small_optimum(objective: str, constraints: opt.Constraints = opt.IDEAL) -> opt.Result:
    return opt.optimize(PAPER, objective, popsize=5, maxiter=6, polish_evals=60, coarse=(8, 6),
                        constraints=constraints)


# -- fast margins --------------------------------------------------------------
@pytest.mark.parametrize("a,b", [(0.3, 0.5), (1.0, 1.0), (1.4, 1.2), (2.6, 2.2), (3.3, 2.0)])
def test_fast_margins_agree_with_loops(a, b):
    mm = sm.margin_map(PAPER, (a,), (b,)).iloc[0]
    g = tuning.matched(PAPER).scaled(a, b)
    wi, pmi, _, gmi = margins.stability_margins(loops.current_open_loop(PAPER, g))
    ww, pmw, _, gmw = margins.stability_margins(loops.speed_open_loop(PAPER, g))
    assert mm["pm_current_deg"] == pytest.approx(pmi, abs=0.5)
    assert mm["pm_speed_deg"] == pytest.approx(pmw, abs=0.5)
    assert mm["gm_current_dB"] == pytest.approx(gmi, abs=0.05)
    assert mm["gm_speed_dB"] == pytest.approx(gmw, abs=0.05)
    assert mm["wc_current_rad_s"] == pytest.approx(wi, rel=1e-3)
    assert mm["wc_speed_rad_s"] == pytest.approx(ww, rel=1e-3)


def test_fast_margins_of_unscaled_ratios_agree():
    """The optimiser's margins for gains off the scaled family (other Ki/Kp)."""
    g = tuning.Gains(Kpi=55.0, Kii=76000.0, Kpw=1.26, Kiw=590.0)
    m = sm.gain_margins(PAPER, g)
    _, pmi, _, _ = margins.stability_margins(loops.current_open_loop(PAPER, g))
    _, pmw, _, _ = margins.stability_margins(loops.speed_open_loop(PAPER, g))
    assert m["pm_current_deg"] == pytest.approx(pmi, abs=0.5)
    assert m["pm_speed_deg"] == pytest.approx(pmw, abs=0.5)


def test_margin_scaling_of_the_current_loop():
    """L_b = b L_1: the gain margin falls by exactly 20 log10 b."""
    mm = sm.margin_map(PAPER, (1.0,), (1.0, 2.0))
    assert mm["gm_current_dB"][0] - mm["gm_current_dB"][1] == pytest.approx(
        20 * math.log10(2.0), abs=1e-9)


# -- the map -------------------------------------------------------------------
def test_map_carries_the_sweep_unchanged():
    df = small_map()
    sw = tables.sweep(PAPER, SPEED, CURRENT)
    pd.testing.assert_frame_equal(df[sw.columns], sw)
    for col in ("pm_current_deg", "pm_speed_deg", "gm_speed_dB", "linear_stable"):
        assert col in df


def test_map_covers_both_sides_of_the_boundary():
    df = small_map()
    assert df["stable"].any() and (~df["stable"]).any()


def test_map_margins_consistent_with_simulation():
    """What holds on the 2,000-point map too: the discrete speed loop loses
    stability with its crossover reaching Nyquist, so the phase margin goes to
    0 and then is undefined (|L| >= 1 up to Nyquist) with a negative gain
    margin -- it never goes negative.  Every run that diverges has a speed
    phase margin below 1 deg or none; every point with both margins >= 1 deg
    and linearly stable settles; every gain margin below -0.1 dB diverges."""
    df = small_map()
    pm = df[["pm_current_deg", "pm_speed_deg"]]
    assert not (pm < 0).any().any()
    unstable = df[df["status"] == "unstable"]
    assert len(unstable) > 0
    assert ((unstable["pm_speed_deg"] < 1.0) | unstable["pm_speed_deg"].isna()).all()
    good = df[df["linear_stable"] & (pm >= 1.0).all(axis=1)]
    assert len(good) > 0 and good["status"].isin(["ok", "limited"]).all()
    assert (df.loc[df["gm_speed_dB"] < -0.1, "status"] == "unstable").all()
    assert ((df["gm_speed_dB"] < 0) == df["pm_speed_deg"].isna()).all()
    assert (df["pm_current_deg"] > 40).all()       # the current loop stays robust here


# -- the optimum -----------------------------------------------------------------
@pytest.mark.parametrize("objective", ["F", "itae"])
def test_optimum_beats_the_paper_grid_and_meets_constraints(objective):
    res = small_optimum(objective)
    col = gain_space.OBJECTIVES[objective]
    sw = sm.simulated_grid(PAPER, inputs.SWEEP_SPEED_SCALES,
                           inputs.SWEEP_CURRENT_SCALES)
    grid_value = sw.loc[sw["status"].isin(["ok", "limited"]), col].min()
    assert res.grid_best[col] == pytest.approx(grid_value, rel=1e-12)
    best = res.best
    assert best[col] < grid_value
    assert best["status"] in ("ok", "limited")
    assert best["pm_current_deg"] >= opt.MIN_PM_DEG
    assert best["pm_speed_deg"] >= opt.MIN_PM_DEG
    assert best["iq_peak_A"] <= PAPER.motor.iq_max
    assert best["linear_stable"]
    # the reported margins are those of margins.stability_margins
    g = tuning.Gains(best["Kpi"], best["Kii"], best["Kpw"], best["Kiw"])
    _, pmw, _, _ = margins.stability_margins(loops.speed_open_loop(PAPER, g))
    assert best["pm_speed_deg"] == pytest.approx(pmw, abs=0.5)
    # and its metrics are those of a fresh simulation of its gains
    from spmsm.sim.run import simulate
    assert gain_space.search_value(simulate(PAPER, g).metrics[col]) == best[col]   # as the search saw it
    # never worse than the coarse start
    assert best[col] <= res.start[col]


def test_optimum_is_deterministic():
    a = small_optimum("F").best
    b = opt.optimize(PAPER, "F", popsize=5, maxiter=6, polish_evals=60, coarse=(8, 6),
                     constraints=opt.IDEAL).best
    assert (a[["Kpi", "Kii", "Kpw", "Kiw", "F"]] == b[["Kpi", "Kii", "Kpw", "Kiw", "F"]]).all()


def test_violation_rules():
    row = {"status": "ok", "pm_current_deg": 40.0, "pm_speed_deg": 30.0, "iq_peak_A": 20.0,
           "linear_stable": True}
    assert opt.violation(row, 20.0) == 0.0
    assert opt.violation({**row, "pm_speed_deg": 15.0}, 20.0) == pytest.approx(0.5)
    assert opt.violation({**row, "iq_peak_A": 22.0}, 20.0) == pytest.approx(0.1)
    assert opt.violation({**row, "pm_speed_deg": math.nan}, 20.0) > 1.0
    assert opt.violation({**row, "status": "not_settled"}, 20.0) == math.inf
    with pytest.raises(ValueError, match="--objective"):
        gain_space.check_objective("ise")


def test_robust_violation_rules():
    """Gain margin (per 6 dB) and sensitivity peak (per M_s limit) count,
    under every reading, and a run that does not settle under one reading
    is infeasible whatever the other says."""
    loop = {"pm_current_deg": 60.0, "gm_current_dB": 10.0, "ms_current": 1.5,
            "pm_speed_deg": 50.0, "gm_speed_dB": 8.0, "ms_speed": 1.8,
            "iq_peak_A": 10.0, "status": "ok", "linear_stable": True}
    row = {f"{k}@{r}": v for r in ("paper", "practice") for k, v in loop.items()}
    assert opt.violation(row, 20.0, opt.ROBUST) == 0.0
    assert opt.violation({**row, "gm_speed_dB@practice": 3.0}, 20.0, opt.ROBUST) \
        == pytest.approx(0.5)
    assert opt.violation({**row, "ms_current@paper": 2.5}, 20.0, opt.ROBUST) \
        == pytest.approx(0.25)
    assert opt.violation({**row, "pm_speed_deg@practice": 30.0}, 20.0, opt.ROBUST) \
        == pytest.approx(0.5)
    assert opt.violation({**row, "status@practice": "unstable"}, 20.0, opt.ROBUST) == math.inf
    assert opt.binding_constraints({**row, "ms_speed@practice": 1.99}, 20.0, opt.ROBUST) \
        == ["ms_speed@practice <= 2"]


def test_robust_optimum_meets_its_constraints_under_both_readings():
    """The default optimum holds 45 deg, 6 dB and M_s <= 2 in both loops under
    the paper and the practice readings, and its gains settle in both
    simulations; the paper grid's best does not (it is unstable with one
    sample of delay), so the robust optimum pays for its margins in F."""
    res = small_optimum("F", opt.ROBUST)
    best = res.best
    assert best["feasible"]
    g = tuning.Gains(best["Kpi"], best["Kii"], best["Kpw"], best["Kiw"])
    from spmsm.sim.run import simulate
    for reading in ("paper", "practice"):
        p = PAPER.updated({"reading": reading})
        assert simulate(p, g).status in ("ok", "limited")
        for loop in ("current", "speed"):
            assert best[f"pm_{loop}_deg@{reading}"] >= 45.0
            assert best[f"gm_{loop}_dB@{reading}"] >= 6.0
            assert best[f"ms_{loop}@{reading}"] <= 2.0
        # the reported margins are those of margins.stability_margins
        open_loop = (loops.current_open_loop(p, g), loops.speed_open_loop(p, g))
        _, pmi, _, gmi = margins.stability_margins(open_loop[0])
        assert best[f"pm_current_deg@{reading}"] == pytest.approx(pmi, abs=0.5)
        assert best[f"gm_current_dB@{reading}"] == pytest.approx(gmi, abs=0.05)
    grid = res.grid_best
    assert not grid["feasible"] and grid["status@practice"] == "unstable"
    assert best["F"] > grid["F"]


def test_slacks_are_the_constraints_one_by_one():
    """Every slack >= 0 exactly when the violation is 0; each named, in the
    units of the violation (30 deg, 6 dB, M_s,max, iq_max), and the two flags
    (linear stability, a settled run) are steps."""
    from spmsm.studies import constraints as cons
    loop = {"pm_current_deg": 60.0, "gm_current_dB": 10.0, "ms_current": 1.5,
            "pm_speed_deg": 50.0, "gm_speed_dB": math.inf, "ms_speed": 1.8,
            "iq_peak_A": 10.0, "status": "ok", "linear_stable": True}
    row = {f"{k}@{r}": v for r in ("paper", "practice") for k, v in loop.items()}
    names = cons.slack_names(opt.ROBUST)
    s = cons.slacks(row, 20.0, opt.ROBUST)
    assert len(names) == len(s) == 18 and (s >= 0).all()
    at = dict(zip(names, s))
    assert at["pm_speed_deg@practice >= 45"] == pytest.approx(5.0 / 30.0)
    assert at["gm_current_dB@paper >= 6"] == pytest.approx(4.0 / 6.0)
    assert at["gm_speed_dB@paper >= 6"] == cons.SLACK_CAP        # no phase crossover
    assert at["ms_speed@practice <= 2"] == pytest.approx(0.1)
    assert at["iq_peak_A@paper <= iq_max"] == pytest.approx(0.5)
    assert at["valid@practice"] == 1.0 and at["linear_stable@paper"] == 1.0
    for change in ({"gm_speed_dB@practice": 3.0}, {"ms_current@paper": 2.5},
                   {"pm_speed_deg@practice": math.nan}, {"iq_peak_A@paper": 22.0},
                   {"linear_stable@practice": False}, {"status@practice": "unstable"}):
        bad = {**row, **change}
        assert opt.violation(bad, 20.0, opt.ROBUST) > 0
        assert (cons.slacks(bad, 20.0, opt.ROBUST) < 0).sum() == 1
    assert cons.slacks({**row, "status@paper": "not_settled"}, 20.0, opt.ROBUST)[
        names.index("valid@paper")] == cons.INVALID_SLACK
    # the delay-free constraints: phase margins, the current and the flags
    ideal_row = {k.split("@")[0]: v for k, v in row.items() if k.endswith("@paper")}
    assert cons.slack_names(opt.IDEAL) == ("pm_current_deg >= 30", "pm_speed_deg >= 30",
                                           "iq_peak_A <= iq_max", "linear_stable", "valid")
    assert (cons.slacks(ideal_row, 20.0, opt.IDEAL) >= 0).all()


def test_methods_and_their_boxes():
    with pytest.raises(ValueError, match="--method"):
        opt.optimize(PAPER, "F", method="sqp")
    assert opt.METHODS == ("penalty", "feasibility")
    assert gain_space.WIDE_BOUNDS["current_ratio"] == (0.25, 16.0)
    assert {k: v for k, v in gain_space.WIDE_BOUNDS.items() if k != "current_ratio"} == \
        {k: v for k, v in gain_space.BOUNDS.items() if k != "current_ratio"}
    # the widened box keeps the current loop below its delay-free discrete limit
    b_max = gain_space.WIDE_BOUNDS["current_scale"][1]
    m, t = PAPER.motor, PAPER.timing
    assert b_max * tuning.matched(PAPER).Kpi * t.Tsi / m.Lq < 2.0
    assert opt.bounds_hit({"speed_scale": 1.0, "current_scale": 1.0, "current_ratio": 4.0,
                           "speed_ratio": 1.0}) == ["current_ratio = 4 (upper)"]
    assert opt.bounds_hit({"speed_scale": 1.0, "current_scale": 1.0, "current_ratio": 4.0,
                           "speed_ratio": 1.0}, bounds=gain_space.WIDE_BOUNDS) == []
    assert seed_study.relative_spread([1.0, 1.02, 0.99]) == pytest.approx(0.03)


def test_each_seed_of_optimize_seeds_is_the_result_of_optimize():
    """optimize_seeds shares the grid's best and the coarse start between the
    seeds; each seed's optimum is still the one optimize gives with it."""
    tiny = dict(method="feasibility", popsize=2, maxiter=1, polish_evals=20, local_starts=1,
                coarse=(4, 3))
    study = seed_study.optimize_seeds(PAPER, "F", seeds=(3, 4), **tiny)
    one = opt.optimize(PAPER, "F", seed=4, **tiny)
    gains = ["Kpi", "Kii", "Kpw", "Kiw"]
    assert (one.best[gains] == study.results[1].best[gains]).all()
    assert len(one.evaluations) == len(study.results[1].evaluations)
    assert list(study.table["seed"]) == [3, 4]
    assert study.spread["F"] == seed_study.relative_spread(study.table["F"])


def test_feasibility_method_scores_the_objective_under_the_given_reading():
    """With the practice reading's parameters the objective is the practice
    simulation's F (the grid's best too), the constraints still hold under
    both readings, and the optimum is feasible (a small budget)."""
    practice = PAPER.updated({"reading": "practice"})
    res = opt.optimize(practice, "F", method="feasibility", popsize=3, maxiter=3,
                       polish_evals=60, local_starts=1, coarse=(8, 6))
    best = res.best
    assert res.method == "feasibility" and best["feasible"]
    g = tuning.Gains(*(float(best[k]) for k in ("Kpi", "Kii", "Kpw", "Kiw")))
    from spmsm.sim.run import simulate
    assert gain_space.search_value(simulate(practice, g).metrics["F"]) == best["F"]
    assert best["F"] != pytest.approx(simulate(PAPER, g).metrics["F"], rel=1e-3)
    gg = res.grid_best
    g0 = tuning.Gains(*(float(gg[k]) for k in ("Kpi", "Kii", "Kpw", "Kiw")))
    assert simulate(practice, g0).metrics["F"] == pytest.approx(gg["F"], rel=1e-12)
    for reading in ("paper", "practice"):
        assert best[f"status@{reading}"] in ("ok", "limited")
        assert best[f"pm_speed_deg@{reading}"] >= 45.0
    # the unsuffixed margins are the practice reading's own
    assert best["pm_speed_deg"] == best["pm_speed_deg@practice"]
    rep = opt.report(res, practice)
    assert rep["method"] == "feasibility" and rep["optimum"]["feasible"]
    assert rep["bounds"]["current_ratio"] == [0.25, 16.0]
    assert len(rep["local_searches"]) == 1


# -- Pareto ----------------------------------------------------------------------
def _check_front(df: pd.DataFrame, front: pd.DataFrame, cols) -> None:
    v = df[cols].to_numpy(float)
    f = front[cols].to_numpy(float)
    for i in range(len(f)):                               # non-dominated
        assert not any(pareto.dominates(v[j], f[i]) for j in range(len(v)))
    members = set(front.index)
    for idx, row in df.iterrows():                        # the rest dominated by a member
        if idx in members:
            continue
        p = row[cols].to_numpy(float)
        assert any(pareto.dominates(q, p) for q in f), idx


def test_pareto_front_synthetic():
    rng = np.random.default_rng(3)
    df = pd.DataFrame(rng.integers(0, 6, size=(300, 3)).astype(float), columns=list("xyz"))
    front = pareto.pareto_front(df, list("xyz"))
    assert 0 < len(front) < len(df)
    _check_front(df, front, list("xyz"))
    # an exact duplicate of a member is kept, not dropped
    dup = pd.concat([df, df.loc[[front.index[0]]]], ignore_index=True)
    assert len(pareto.pareto_front(dup, list("xyz"))) == len(front) + 1


def test_pareto_front_of_the_map():
    ok = small_map()[small_map()["status"].isin(["ok", "limited"])]
    cols = list(pareto.PARETO_COLUMNS)
    front = pareto.pareto_front(ok, cols)
    assert 0 < len(front) < len(ok)
    _check_front(ok, front, cols)


# -- command line ------------------------------------------------------------------
def test_cli_map(tmp_path):
    out, front = tmp_path / "map.csv", tmp_path / "front.csv"
    r = spmsm("map", "--speed-scales", "0.5:4:8", "--current-scales", "0.5:3:3",
              "--out", str(out), "--pareto", str(front), "--workers", "1")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    df = pd.read_csv(out)
    assert len(df) == info["points"] == 24
    for col in ("stable", "pm_current_deg", "pm_speed_deg", "F", "speed_scale", "status"):
        assert col in df.columns
    assert list(df.columns[:11]) == list(tables.SWEEP_COLUMNS)
    assert info["stable_share"] == pytest.approx(df["stable"].mean())
    assert 0 < info["stable_share"] < 1
    assert len(pd.read_csv(front)) == info["pareto_points"] > 0
    assert not (df == "").any().any() and not df.drop(columns=["gm_current_dB",
                                                              "gm_speed_dB"]).isna().any().any()


def test_cli_optimize(tmp_path):
    out = tmp_path / "best.json"
    r = spmsm("optimize", "--objective", "itae", "--maxiter", "2", "--popsize", "3",
              "--polish-evals", "10", "--ideal", "--out", str(out))
    assert r.returncode == 0, r.stderr
    rep = json.loads(out.read_text())
    assert rep["objective"] == "itae"
    best, grid = rep["optimum"], rep["grid_best"]
    assert set(best["gains"]) == {"Kpi", "Kii", "Kpw", "Kiw"}
    assert {"speed_scale", "current_scale", "current_ratio", "speed_ratio"} <= set(best["scales"])
    assert best["margins"]["pm_speed_deg"] >= 30 and best["margins"]["pm_current_deg"] >= 30
    assert best["metrics"]["itae_load"] < grid["metrics"]["itae_load"]
    assert grid["scales"] == {"speed_scale": pytest.approx(grid["gains"]["Kpw"] / 0.75),
                              "current_scale": pytest.approx(grid["gains"]["Kpi"] / 41.0)}
    assert rep["pareto_front_size"] >= 1
    assert rep["constraints"]["readings"] == ["as given"]


def test_cli_optimize_robust_by_default(tmp_path):
    out = tmp_path / "best.json"
    r = spmsm("optimize", "--maxiter", "2", "--popsize", "3", "--polish-evals", "10",
              "--out", str(out))
    assert r.returncode == 0, r.stderr
    rep = json.loads(out.read_text())
    assert rep["constraints"]["readings"] == ["paper", "practice"]
    assert rep["constraints"]["min_gain_margin_dB"] == 6.0
    best = rep["optimum"]
    assert set(best["gains"]) == {"Kpi", "Kii", "Kpw", "Kiw"}
    assert best["feasible"]
    for reading in ("paper", "practice"):
        m = best["readings"][reading]["margins"]
        assert m["gm_speed_dB"] >= 6.0 and m["ms_current"] <= 2.0
    assert isinstance(best["binding_constraints"], list)
    assert isinstance(best["bounds_hit"], list)


def test_cli_optimize_seeds_with_feasibility_rules(tmp_path):
    out = tmp_path / "best.json"
    r = spmsm("optimize", "--method", "feasibility", "--seeds", "1,2", "--maxiter", "1",
              "--popsize", "2", "--polish-evals", "20", "--local-starts", "1",
              "--out", str(out))
    assert r.returncode == 0, r.stderr
    rep = json.loads(out.read_text())
    assert rep["method"] == "feasibility"
    seeds = rep["seeds"]
    assert seeds["seeds"] == [1, 2] and len(seeds["optima"]) == 2
    assert set(seeds["spread"]) == {"F", "Kpi", "Kii", "Kpw", "Kiw"}
    assert isinstance(seeds["agree"], bool)
    assert rep["optimum"]["metrics"]["F"] == min(o["F"] for o in seeds["optima"]
                                                 if o["feasible"])
    summary = json.loads(r.stdout)
    assert summary["method"] == "feasibility" and "seed_spread" in summary


def test_cli_names_agree_with_the_optimiser():
    """The command checks the objective and the method before it loads the
    optimiser, against its own lists: the same as the optimiser's."""
    from spmsm.cli import optimize as cli_opt
    assert cli_opt.OBJECTIVE_NAMES == tuple(gain_space.OBJECTIVES)
    assert cli_opt.METHOD_NAMES == opt.METHODS


@pytest.mark.parametrize("args,option", [
    (["optimize", "--objective", "ise"], "--objective"),
    (["optimize", "--method", "sqp"], "--method"),
    (["optimize", "--seeds", "1"], "--seeds"),
    (["optimize", "--seeds", "1,x"], "--seeds"),
    (["optimize", "--seeds", "2,2"], "--seeds"),
    (["optimize", "--seed", "1", "--seeds", "1,2"], "--seeds"),
    (["optimize", "--local-starts", "0"], "--local-starts"),
    (["optimize", "--workers", "0"], "--workers"),
    (["optimize", "--maxiter", "x"], "--maxiter"),
    (["optimize", "--max-ms", "0.5"], "--max-ms"),
    (["optimize", "--readings", "paper,lab"], "--readings"),
    (["optimize", "--min-gm", "six"], "--min-gm"),
    (["map", "--speed-scales", "1:2"], "--speed-scales"),
    (["map", "--current-scales", "-1:3:4"], "--current-scales"),
    (["map", "--workers", "0"], "--workers"),
])
def test_cli_bad_input(tmp_path, args, option):
    out = tmp_path / ("x.json" if args[0] == "optimize" else "x.csv")
    r = spmsm(*args, "--out", str(out))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and option in lines[0]
    assert not out.exists() and list(tmp_path.iterdir()) == []


_PATH_OF_A_SEARCH = """
import hashlib
from spmsm.model.parameters import PAPER
from spmsm.studies import gain_space, optimize
r = optimize.optimize(PAPER, "F", seed=1, popsize=2, maxiter=1, polish_evals=40,
                      coarse=(3, 3), method="feasibility", local_starts=1)
x = r.evaluations[list(gain_space.VARIABLES)].to_numpy()
print(len(x), hashlib.sha256(x.tobytes()).hexdigest())
"""


def test_the_search_does_not_depend_on_the_blas_thread_count():
    """The same search under one and under two OpenBLAS threads visits the
    same points, bit for bit.  Without the search's own one-thread limit it
    does not: SLSQP's iterates amplify the thread-dependent last bits of its
    linear algebra (measured without the limit: these 58 points differ, the
    optimum's Kpi by 9e-10 relative; with 80 simulations the two end on
    35.25 against 37.85 V/A; the book's seed 1 on 31.671 against 31.599)."""
    import subprocess
    import sys
    paths = []
    for threads in ("1", "2"):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=threads, OMP_NUM_THREADS=threads)
        r = subprocess.run([sys.executable, "-c", _PATH_OF_A_SEARCH], env=env,
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
        paths.append(r.stdout.split())
    assert paths[0] == paths[1]


def _noisy(monkeypatch, rel: float = 1e-14) -> None:
    """Simulated metrics and margins with noise of ``rel`` (relative) in
    their last bits, as another CPU, libm or BLAS gives them."""
    rng = np.random.default_rng(3)
    simulate, margins_of = gain_space.simulate_batch, gain_space.gain_margins

    def noisy_simulate(*args, **kw):
        df = simulate(*args, **kw)
        for c in df.columns:
            if df[c].dtype.kind == "f":
                df[c] = df[c] * (1 + rel * rng.standard_normal(len(df)))
        return df

    def noisy_margins(*args, **kw):
        return {k: v * (1 + rel * rng.standard_normal()) if isinstance(v, float) else v
                for k, v in margins_of(*args, **kw).items()}

    monkeypatch.setattr(gain_space, "simulate_batch", noisy_simulate)
    monkeypatch.setattr(gain_space, "gain_margins", noisy_margins)


SMALL_SEARCH = dict(method="feasibility", popsize=3, maxiter=1, polish_evals=60, local_starts=1,
                    coarse=(4, 3))


def test_the_search_does_not_follow_the_last_bits_of_the_simulations(monkeypatch):
    """Noise of 1e-14 in every simulated metric and margin leaves the search's
    path bit for bit (the same optimum from the same number of simulations),
    because the search sees them at SEARCH_DIGITS; with all 17 digits the
    same noise moves it."""
    gains = ["Kpi", "Kii", "Kpw", "Kiw", "F"]
    clean = opt.optimize(PAPER, "F", seed=2, **SMALL_SEARCH)
    with monkeypatch.context() as m:
        _noisy(m)
        noisy = opt.optimize(PAPER, "F", seed=2, **SMALL_SEARCH)
    assert (noisy.best[gains] == clean.best[gains]).all()
    assert len(noisy.evaluations) == len(clean.evaluations)
    monkeypatch.setattr(gain_space, "SEARCH_DIGITS", 17)
    full = opt.optimize(PAPER, "F", seed=2, **SMALL_SEARCH)
    _noisy(monkeypatch)
    full_noisy = opt.optimize(PAPER, "F", seed=2, **SMALL_SEARCH)
    assert not (full_noisy.best[gains] == full.best[gains]).all()
