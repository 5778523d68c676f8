"""Sub-commands ``map`` and ``optimize`` (registered by :mod:`spmsm.cli`).

``python -m spmsm map [--speed-scales A:B:N] [--current-scales A:B:N]
[--pareto front.csv] --out map.csv``
    The sweep of the gain scales on a large grid (default 50 x 40 = 2,000
    points over speed 0.2-4, current 0.4-3) with the simulated metrics and the
    discrete phase and gain margins of both loops
    (:func:`spmsm.studies.stability_map.stability_map`).  ``--pareto`` also writes the
    non-dominated settled points in (load drop, overshoot, peak current).

``python -m spmsm optimize [--objective F|itae] [--ideal] [--min-pm DEG]
[--min-gm DB] [--max-ms MS] [--readings paper,practice] --out best.json``
    The constrained continuous optimum (:func:`spmsm.studies.optimize.optimize`) with
    the paper grid's best for comparison, as JSON.  By default the
    delay-robust one (:data:`spmsm.studies.optimize.ROBUST`: 45 deg, 6 dB,
    M_s <= 2 in both loops under the paper and the practice readings);
    ``--ideal`` gives the optimum of the delay-free model
    (:data:`~spmsm.studies.optimize.IDEAL`) as a contrast.  The JSON carries
    the gains under ``optimum.gains``, the margins of both loops under each
    reading under ``optimum.readings`` and the binding constraints and
    bounds.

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
    from spmsm.studies import optimize as opt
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
        front = opt.pareto_front(ok, opt.PARETO_COLUMNS)
        front_table = mark_undefined(front, undefined, front["status"])[list(columns)]
        files[pareto_out] = csv_writer(front_table, index=False)
        info["pareto_points"] = int(len(front))
    write_all(files)
    info["seconds"] = round(seconds, 2)
    print(to_json(info))
    return 0


def cmd_optimize(args) -> int:
    out = output_path(args.out)
    params = params_from_args(args)
    import pandas as pd

    from spmsm.studies import optimize as opt
    try:
        opt.check_objective(args.objective)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    maxiter = whole_number(args.maxiter, "--maxiter", 1)
    popsize = whole_number(args.popsize, "--popsize", 1)
    polish = whole_number(args.polish_evals, "--polish-evals", 0)
    seed = whole_number(args.seed, "--seed", 0)
    constraints = constraints_from_args(args)
    scale = scale_from_args(args)
    result = opt.optimize(params, args.objective, seed=seed, popsize=popsize, maxiter=maxiter,
                          polish_evals=polish, constraints=constraints, **scale)
    rep = opt.report(result, params)
    pool = [result.evaluations[result.evaluations["feasible"]]]
    cm = result.coarse_map
    pool.append(cm[cm["feasible"].to_numpy(dtype=bool)])
    front = opt.pareto_front(pd.concat(pool, ignore_index=True), opt.PARETO_COLUMNS)
    rep["pareto_front_size"] = int(len(front))
    write_all({out: json_writer(rep)})
    best, grid = rep["optimum"], rep["grid_best"]
    col = rep["objective_column"]
    print(to_json({"objective": rep["objective"], "optimum": best["metrics"][col],
                      "grid_best": grid["metrics"][col],
                      "improvement_over_grid_pct": rep["improvement_over_grid_pct"],
                      "seconds": rep["seconds"]}))
    return 0


def _number(text: str, option: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise UsageError(f"option '{option}' must be a number (got '{text}')") from None


def constraints_from_args(args):
    """The :class:`~spmsm.studies.optimize.Constraints` of the options."""
    from dataclasses import replace

    from spmsm.model.parameters import READINGS
    from spmsm.studies import optimize as opt
    base = opt.IDEAL if args.ideal else opt.ROBUST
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
    return replace(base, **changes)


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
                   help="F (Eq. 14, default) or itae (ITAE of the speed error under the load)")
    p.add_argument("--maxiter", default="30", metavar="N",
                   help="differential-evolution generations (30)")
    p.add_argument("--popsize", default="10", metavar="N",
                   help="population per decision variable (10, i.e. 40 per generation)")
    p.add_argument("--polish-evals", default="250", metavar="N",
                   help="Nelder-Mead evaluations after the evolution (250; 0 for none)")
    p.add_argument("--seed", default="1", metavar="N", help="random seed (1)")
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
