"""Sub-commands ``map`` and ``optimize`` (registered by :mod:`spmsm.cli`).

``python -m spmsm map [--speed-scales A:B:N] [--current-scales A:B:N]
[--pareto front.csv] --out map.csv``
    The sweep of the gain scales on a large grid (default 50 x 40 = 2,000
    points over speed 0.2-4, current 0.4-3) with the simulated metrics and the
    discrete phase and gain margins of both loops
    (:func:`spmsm.studies.stability_map.stability_map`).  ``--pareto`` also writes the
    non-dominated settled points in (load drop, overshoot, peak current).

``python -m spmsm optimize [--objective F|itae] [--method penalty|feasibility]
[--seeds 1,2,3,4,5] [--ideal] [--min-pm DEG] [--min-gm DB] [--max-ms MS]
[--readings paper,practice] --out best.json``
    The constrained continuous optimum (:func:`spmsm.studies.optimize.optimize`) with
    the paper grid's best for comparison, as JSON.  By default the
    delay-robust one (:data:`spmsm.studies.optimize.ROBUST`: 45 deg, 6 dB,
    M_s <= 2 in both loops under the paper and the practice readings);
    ``--ideal`` gives the optimum of the delay-free model
    (:data:`~spmsm.studies.optimize.IDEAL`) as a contrast.  ``--method
    feasibility``: feasibility rules and SLSQP instead of the penalty (the
    default, the book's numbers so far).  ``--seeds``: the search from each
    seed (:func:`spmsm.studies.seed_study.optimize_seeds`); the JSON's
    ``seeds`` gives each seed's optimum and their spread, ``optimum`` is the
    best of them.  The objective is simulated under the parameters' reading
    (``--set reading=practice`` to score the gains under the practice one).
    The JSON carries the gains under ``optimum.gains``, the margins of both
    loops under each reading under ``optimum.readings`` and the binding
    constraints and bounds.

Bad input: one line naming the option on stderr, exit status 2, no file.
"""

from __future__ import annotations

import time

from spmsm.cli.common import (UsageError, add_params_args, add_scale_args, csv_writer,
                              json_writer, mark_undefined, output_path, params_from_args,
                              scale_from_args, scales, to_json, whole_number, write_all)

# the study layers (numba, python-control, scipy, pandas) are imported inside
# the commands, so that the command line starts without them

DEFAULT_SPEED_SCALES = "0.2:4:50"
DEFAULT_CURRENT_SCALES = "0.4:3:40"

OBJECTIVE_NAMES = ("F", "itae")
"""The objectives of :data:`spmsm.studies.optimize.OBJECTIVES` (a test
checks they agree), so that a bad name is reported before the optimiser
loads."""
METHOD_NAMES = ("penalty", "feasibility")
"""The methods of :data:`spmsm.studies.optimize.METHODS` (likewise)."""


def map_columns() -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Columns of map.csv (those of sweep.csv, ``stable`` and ``status``, the
    extra metrics and the margins) and those of them that may be undefined.
    (The study modules load python-control and scipy: imported on use, so
    that the other commands start quickly.)"""
    from spmsm.studies.stability_map import EXTRA_METRICS, MARGIN_COLUMNS
    from spmsm.studies.sweep import SWEEP_COLUMNS
    columns = (*SWEEP_COLUMNS, "stable", "status", *EXTRA_METRICS, *MARGIN_COLUMNS)
    undefined = ("overshoot_pct", "load_drop_rpm", "recovery_time_s", "iq_error_A", "F",
                 *EXTRA_METRICS, "pm_current_deg", "wc_current_rad_s", "pm_speed_deg",
                 "wc_speed_rad_s")
    return columns, undefined


def cmd_map(args) -> int:
    out = output_path(args.out)
    pareto_out = output_path(args.pareto, "--pareto") if args.pareto else None
    speed = scales(args.speed_scales, "--speed-scales")
    current = scales(args.current_scales, "--current-scales")
    scale = scale_from_args(args)
    params = params_from_args(args)
    from spmsm.sim import status
    from spmsm.studies import pareto
    from spmsm.studies.stability_map import stability_map, summary
    columns, undefined = map_columns()
    t0 = time.perf_counter()
    df = stability_map(params, speed, current, **scale)
    seconds = time.perf_counter() - t0
    table = mark_undefined(df, undefined, df["status"])[list(columns)]
    files = {out: csv_writer(table, index=False)}
    info = summary(df)
    if pareto_out is not None:
        ok = df[status.is_valid(df["status"])]
        front = pareto.pareto_front(ok, pareto.PARETO_COLUMNS)
        front_table = mark_undefined(front, undefined, front["status"])[list(columns)]
        files[pareto_out] = csv_writer(front_table, index=False)
        info["pareto_points"] = int(len(front))
    write_all(files)
    info["seconds"] = round(seconds, 2)
    print(to_json(info))
    return 0


def _choice(text: str, option: str, names: tuple[str, ...]) -> str:
    if text not in names:
        raise UsageError(f"option '{option}' must be one of {', '.join(names)} (got '{text}')")
    return text


def _seed_list(text: str) -> tuple[int, ...]:
    """``--seeds 1,2,3``: distinct whole numbers >= 0, at least two."""
    parts = [t.strip() for t in str(text).split(",")]
    try:
        seeds = tuple(int(t) for t in parts)
    except ValueError:
        seeds = ()
    if len(seeds) < 2 or min(seeds) < 0 or len(set(seeds)) != len(seeds):
        raise UsageError(f"option '--seeds' must list at least two distinct whole numbers "
                         f">= 0, separated by commas (got '{text}')")
    return seeds


def cmd_optimize(args) -> int:
    out = output_path(args.out)
    objective = _choice(args.objective, "--objective", OBJECTIVE_NAMES)
    method = _choice(args.method, "--method", METHOD_NAMES)
    maxiter = whole_number(args.maxiter, "--maxiter", 1)
    popsize = whole_number(args.popsize, "--popsize", 1)
    polish = whole_number(args.polish_evals, "--polish-evals", 0)
    starts = whole_number(args.local_starts, "--local-starts", 1)
    if args.seeds is not None and args.seed is not None:
        raise UsageError("options '--seed' and '--seeds' exclude each other")
    seed = whole_number(args.seed, "--seed", 0) if args.seed is not None else 1
    seeds = _seed_list(args.seeds) if args.seeds is not None else None
    changes = constraint_changes(args)
    scale = scale_from_args(args)
    params = params_from_args(args)
    import pandas as pd

    from spmsm.studies import gain_space, pareto, seed_study
    from spmsm.studies import optimize as opt
    constraints = constraints_from_changes(args.ideal, changes)
    budget = dict(popsize=popsize, maxiter=maxiter, polish_evals=polish,
                  constraints=constraints, method=method, local_starts=starts)
    study = None
    if seeds is None:
        result = opt.optimize(params, objective, seed=seed, **budget, **scale)
    else:
        study = seed_study.optimize_seeds(params, objective, seeds=seeds, **budget, **scale)
        col = gain_space.OBJECTIVES[objective]
        feasible = [r for r in study.results if bool(r.best["feasible"])] or study.results
        result = min(feasible, key=lambda r: float(r.best[col]))
    rep = opt.report(result, params)
    if study is not None:
        rep["seeds"] = {"seeds": list(study.seeds),
                        "optima": study.table.to_dict(orient="records"),
                        "spread": study.spread,
                        "agree": study.agrees(),
                        "agreement_target": {"objective": 0.01, "gains": 0.05},
                        "seconds": round(study.seconds, 2)}
    pool = [result.evaluations[result.evaluations["feasible"]]]
    cm = result.coarse_map
    pool.append(cm[cm["feasible"].to_numpy(dtype=bool)])
    front = pareto.pareto_front(pd.concat(pool, ignore_index=True), pareto.PARETO_COLUMNS)
    rep["pareto_front_size"] = int(len(front))
    write_all({out: json_writer(rep)})
    best, grid = rep["optimum"], rep["grid_best"]
    col = rep["objective_column"]
    summary = {"objective": rep["objective"], "method": rep["method"],
               "optimum": best["metrics"][col], "grid_best": grid["metrics"][col],
               "improvement_over_grid_pct": rep["improvement_over_grid_pct"],
               "seconds": rep["seconds"]}
    if study is not None:
        summary.update({"seed_spread": study.spread, "seeds_agree": study.agrees(),
                        "seconds": round(study.seconds, 2)})
    print(to_json(summary))
    return 0


def _number(text: str, option: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise UsageError(f"option '{option}' must be a number (got '{text}')") from None


def constraint_changes(args) -> dict:
    """The changes the options make to the default constraints (checked,
    without loading the study layers)."""
    from spmsm.model.parameters import READINGS
    changes = {}
    if args.min_pm is not None:
        changes["min_pm_deg"] = _number(args.min_pm, "--min-pm")
    if args.min_gm is not None:
        changes["min_gm_dB"] = _number(args.min_gm, "--min-gm")
    if args.max_ms is not None:
        ms = _number(args.max_ms, "--max-ms")
        if not ms > 1.0:
            raise UsageError(f"option '--max-ms' must exceed 1 (got '{args.max_ms}')")
        changes["max_ms"] = ms
    if args.readings is not None:
        names = tuple(r.strip() for r in args.readings.split(",") if r.strip())
        bad = [r for r in names if r not in READINGS]
        if bad or not names:
            raise UsageError(f"option '--readings' must list readings of "
                             f"{', '.join(READINGS)} (got '{args.readings}')")
        changes["readings"] = names
    return changes


def constraints_from_changes(ideal: bool, changes: dict):
    """:data:`~spmsm.studies.optimize.IDEAL` (``--ideal``) or
    :data:`~spmsm.studies.optimize.ROBUST` with ``changes``."""
    from dataclasses import replace

    from spmsm.studies import optimize as opt
    return replace(opt.IDEAL if ideal else opt.ROBUST, **changes)


def constraints_from_args(args):
    """The :class:`~spmsm.studies.optimize.Constraints` of the options."""
    return constraints_from_changes(args.ideal, constraint_changes(args))


def register(subparsers) -> None:
    """Add ``map`` and ``optimize`` to the parser of :mod:`spmsm.cli`."""
    p = subparsers.add_parser("map", help="stability and performance map: sweep metrics "
                                          "with the phase margins of both loops")
    add_params_args(p)
    p.add_argument("--speed-scales", default=DEFAULT_SPEED_SCALES, metavar="START:STOP:N",
                   help=f"speed-loop gain scales (default {DEFAULT_SPEED_SCALES})")
    p.add_argument("--current-scales", default=DEFAULT_CURRENT_SCALES, metavar="START:STOP:N",
                   help=f"current-loop gain scales (default {DEFAULT_CURRENT_SCALES})")
    p.add_argument("--pareto", default=None, metavar="front.csv",
                   help="also write the non-dominated settled points in "
                        "(load_drop_rpm, overshoot_pct, iq_peak_A)")
    p.add_argument("--out", required=True, metavar="map.csv")
    add_scale_args(p)
    p.set_defaults(func=cmd_map)

    p = subparsers.add_parser("optimize", help="constrained continuous optimum of the gains "
                                               "against the paper grid's best, as JSON")
    add_params_args(p)
    p.add_argument("--objective", default="F", metavar="F|itae",
                   help="F (Eq. 14, default) or itae (ITAE of the speed error under the load); "
                        "simulated under the parameters' reading (--set reading=practice "
                        "to score the gains under the practice one)")
    p.add_argument("--method", default="penalty", metavar="penalty|feasibility",
                   help="constraint handling: penalty (default: differential evolution on a "
                        "penalised objective, then Nelder-Mead) or feasibility (differential "
                        "evolution with feasibility rules, then SLSQP on the margins: "
                        "converges)")
    p.add_argument("--maxiter", default="30", metavar="N",
                   help="differential-evolution generations (30)")
    p.add_argument("--popsize", default="10", metavar="N",
                   help="population per decision variable (10, i.e. 40 per generation)")
    p.add_argument("--polish-evals", default="250", metavar="N",
                   help="simulations of the local search after the evolution (250; 0 for "
                        "none): Nelder-Mead, or SLSQP with --method feasibility")
    p.add_argument("--local-starts", default="3", metavar="N",
                   help="SLSQP starts from the best distinct points (3; --method "
                        "feasibility only)")
    p.add_argument("--seed", default=None, metavar="N", help="random seed (1)")
    p.add_argument("--seeds", default=None, metavar="1,2,3,4,5",
                   help="run from each of these seeds and report their spread (the "
                        "convergence check; the optimum is the best of them)")
    p.add_argument("--ideal", action="store_true",
                   help="the optimum of the delay-free model (phase margins >= 30 deg "
                        "under the parameters' reading only), as a contrast")
    p.add_argument("--min-pm", default=None, metavar="DEG",
                   help="phase-margin floor of both loops (45; 30 with --ideal)")
    p.add_argument("--min-gm", default=None, metavar="DB",
                   help="gain-margin floor of both loops (6; none with --ideal)")
    p.add_argument("--max-ms", default=None, metavar="MS",
                   help="sensitivity-peak limit of both loops (2; none with --ideal)")
    p.add_argument("--readings", default=None, metavar="paper,practice",
                   help="readings under which the constraints hold (paper,practice; "
                        "the parameters' own with --ideal)")
    p.add_argument("--out", required=True, metavar="best.json")
    add_scale_args(p)
    p.set_defaults(func=cmd_optimize)
