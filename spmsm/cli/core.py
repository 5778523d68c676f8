"""Commands ``tables``, ``simulate``, ``sweep`` and ``bench``."""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING

from spmsm.cli.common import (UsageError, add_params_args, add_scale_args, csv_writer,
                              mark_undefined, output_path, params_from_args, scale_from_args,
                              scales, to_json, whole_number, write_all)
from spmsm.model.parameter_files import parse_assignment
from spmsm.paper.inputs import ALL_SCHEMES

if TYPE_CHECKING:
    import pandas as pd

    from spmsm.control.tuning import Gains
    from spmsm.model.parameters import Parameters

# the simulation and study layers (numba, pandas, scipy) are imported inside
# the commands, so that the command line starts without them

SWEEP_MARGINS = ("pm_current_deg", "pm_speed_deg", "gm_current_dB", "gm_speed_dB")
"""Discrete-time margins of both loops that ``sweep`` adds to each point."""


def _gains(args, params: Parameters) -> Gains:
    from spmsm.control.tuning import Gains
    from spmsm.studies import schemes
    if args.gains is None:
        return schemes.scheme(args.scheme, params)
    parts = args.gains.split(",")
    if len(parts) != 4:
        raise UsageError("option '--gains' must be four numbers Kpi,Kii,Kpw,Kiw "
                         f"(got '{args.gains}')")
    values = []
    for name, text in zip(("Kpi", "Kii", "Kpw", "Kiw"), parts):
        try:
            v = float(text)
        except ValueError:
            raise UsageError(f"gain '{name}' in '--gains' must be a number "
                             f"(got '{text}')") from None
        if not math.isfinite(v) or v < 0:
            raise UsageError(f"gain '{name}' in '--gains' must be a finite "
                             f"number >= 0 (got '{text}')")
        values.append(v)
    return Gains(*values)


def metrics_json(metrics: dict) -> str:
    """The JSON line of ``simulate``: :data:`spmsm.sim.run.JSON_METRICS` and ``stable``."""
    from spmsm.sim import status
    from spmsm.sim.run import JSON_METRICS
    out = {k: metrics[k] for k in JSON_METRICS}
    out["stable"] = metrics["status"] != status.UNSTABLE
    return to_json(out)


def sweep_csv(sw: pd.DataFrame, extra=()) -> pd.DataFrame:
    from spmsm.studies import tables
    metric_cols = ["overshoot_pct", "load_drop_rpm", "recovery_time_s", "iq_error_A", "F"]
    out = mark_undefined(sw, metric_cols, sw["status"])[[*tables.SWEEP_COLUMNS, "stable",
                                                         "status", *extra]]
    for col in extra:              # a margin is undefined where its crossing does not exist
        if out[col].isna().any():
            out[col] = [f"{v:.10g}" if v == v else "no_crossing" for v in out[col]]
    return out


def cmd_tables(args) -> int:
    out = output_path(args.out, kind="dir")
    params = params_from_args(args)
    from spmsm.sim.run import TABLE5_METRICS
    from spmsm.studies import tables
    t4 = tables.table4(params)
    t5 = tables.table5(params)
    t5_csv = mark_undefined(t5, TABLE5_METRICS, t5["status"])[list(TABLE5_METRICS)]
    t6 = tables.table6(params)
    t6_csv = t6[list(tables.TABLE6_COLUMNS)].copy()
    for who in ("manual", "matched"):
        cols = [f"{who}_drop_rpm", f"{who}_recovery_s"]
        t6_csv[cols] = mark_undefined(t6, cols, t6[f"{who}_status"])[cols]
    sw = tables.sweep(params)
    write_all({out / "table4.csv": csv_writer(t4), out / "table5.csv": csv_writer(t5_csv),
               out / "table6.csv": csv_writer(t6_csv),
               out / "sweep.csv": csv_writer(sweep_csv(sw), index=False)})
    skipped = tables.table6_skipped(params)
    if skipped:                               # plant=fe: the cases the map replaces
        print(f"table6: skipped {', '.join(skipped)}: {tables.FE_SKIP_REASON}")
    print(f"wrote table4.csv, table5.csv, table6.csv, sweep.csv to {out}")
    return 0


def cmd_sweep(args) -> int:
    from spmsm.paper import inputs
    out = output_path(args.out)
    speed = scales(args.speed_scales, "--speed-scales") if args.speed_scales else \
        inputs.SWEEP_SPEED_SCALES
    current = scales(args.current_scales, "--current-scales") if args.current_scales else \
        inputs.SWEEP_CURRENT_SCALES
    scale = scale_from_args(args)
    params = params_from_args(args)
    import pandas as pd

    from spmsm.sim import status
    from spmsm.studies import tables
    sw = tables.sweep(params, speed, current, **scale)
    from spmsm.studies.stability_map import margin_map
    margins = margin_map(params, speed, current)      # discrete-time loop margins
    sw = pd.concat([sw, margins[list(SWEEP_MARGINS)]], axis=1)
    write_all({out: csv_writer(sweep_csv(sw, SWEEP_MARGINS), index=False)})
    valid = sw[status.is_valid(sw["status"])]
    summary = {"points": len(sw), "stable": int(sw["stable"].sum()), "valid": len(valid)}
    if len(valid):
        best = tables.sweep_best(sw)
        summary.update({"best_speed_scale": float(best["speed_scale"]),
                        "best_current_scale": float(best["current_scale"]),
                        "best_F": float(best["F"])})
    print(to_json(summary))
    return 0


def cmd_simulate(args) -> int:
    out = output_path(args.out)
    params = params_from_args(args)
    from spmsm.sim.run import TRACE_COLUMNS, check_perturbation, simulate
    gains = _gains(args, params)
    perturb = check_perturbation(dict(parse_assignment(s) for s in args.perturb))
    run = simulate(params, gains, perturb)
    write_all({out: csv_writer(run.trace[list(TRACE_COLUMNS)], index=False)})
    print(metrics_json(run.metrics))
    return 0


def cmd_bench(args) -> int:
    from spmsm.sim.bench import run_benchmark
    batch = whole_number(args.batch, "--batch", 1)
    repeats = whole_number(args.repeats, "--repeats", 1)
    print(to_json(run_benchmark(n_batch=batch, repeats=repeats, compile=args.compile_times)))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``tables``, ``simulate``, ``sweep`` and ``bench``."""
    p = sub.add_parser("tables", help="Tables 4, 5, 6 and the sweep as CSV files")
    add_params_args(p)
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(func=cmd_tables)

    p = sub.add_parser("simulate", help="one run: time series CSV, metrics as JSON")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--scheme", choices=ALL_SCHEMES)
    g.add_argument("--gains", metavar="Kpi,Kii,Kpw,Kiw")
    add_params_args(p)
    p.add_argument("--perturb", action="append", default=[], metavar="NAME=FACTOR",
                   help="multiply a plant value only (Rs, Ld, Lq, Ldq, psi_f, J, B); repeatable")
    p.add_argument("--out", required=True, metavar="run.csv")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("sweep", help="the local gain sweep, ranked by F (Eq. 14)")
    add_params_args(p)
    p.add_argument("--speed-scales", metavar="START:STOP:N",
                   help="speed-loop gain scales (default 0.6:1.4:9, the paper's)")
    p.add_argument("--current-scales", metavar="START:STOP:N",
                   help="current-loop gain scales (default 0.8:1.2:5, the paper's)")
    p.add_argument("--out", required=True, metavar="sweep.csv")
    add_scale_args(p)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("bench", help="speed of one run and of a batch, as JSON")
    p.add_argument("--batch", default="1000", metavar="N", help="scenarios in the batch (1000)")
    p.add_argument("--repeats", default="20", metavar="N", help="timed single runs (20)")
    p.add_argument("--compile-times", action=argparse.BooleanOptionalAction, default=True,
                   help="also time the kernel's cold compile of each path and its warm "
                        "load in fresh processes (about 2 min; default: yes)")
    p.set_defaults(func=cmd_bench)
