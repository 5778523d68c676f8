"""Command line: ``python -m spmsm tables | simulate | sweep | bench | book``.

Bad input ends the command with one line on stderr naming what is wrong,
exit status 2, and no output file written.  Output files are written only
after everything has been computed, each through a temporary file renamed
into place, so an interrupted or failed command leaves no half-written file.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import pandas as pd

from spmsm.paper import inputs
from spmsm.paper import printed as reference
from spmsm.studies import tables as studies
from spmsm.control import tuning
from spmsm.model.parameters import ParameterError, Parameters, load, parse_assignment
from spmsm.sim.run import STATUS_OK, TABLE5_METRICS, check_perturbation, simulate

TRACE_COLUMNS = ("t_s", "n_rpm", "n_ref_rpm", "id_A", "iq_A", "iq_ref_A",
                 "Te_Nm", "ud_V", "uq_V")


EXTRA_COMMANDS = ("spmsm.cli.robustness", "spmsm.cli.optimize")
"""Modules adding sub-commands; each has ``register(subparsers)`` and may use
the helpers of this module (``add_params_args``, ``params_from_args``,
``add_scale_args``, ``scale_from_args``, ``write_all``, ``csv_writer``,
``check_out_file``, ``mark_undefined``, ``UsageError``)."""


SWEEP_MARGINS = ("pm_current_deg", "pm_speed_deg", "gm_current_dB", "gm_speed_dB")
"""Discrete-time margins of both loops that ``sweep`` adds to each point."""


class UsageError(Exception):
    """Bad command-line input: reported in one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage block
        raise UsageError(message)


# -- argument helpers ---------------------------------------------------------
def add_params_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("-f", "--params", metavar="PARAMS.yaml",
                   help="YAML file of parameter names and values (the rest keep the paper's)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE",
                   help="change one parameter (motor: plant and controller alike); repeatable")


def params_from_args(args) -> Parameters:
    overrides = dict(parse_assignment(s) for s in args.sets)
    return load(args.params, overrides)


def add_scale_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="kernel threads on this machine (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the chunks on this dask.distributed scheduler instead")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: when stderr is a terminal)")


def scale_from_args(args) -> dict:
    """The options of :func:`spmsm.sim.scaleout.run_rows_chunked` given on the line."""
    from spmsm.sim.scaleout import check_workers
    if args.workers is not None and args.scheduler:
        raise UsageError("options '--workers' and '--scheduler' exclude each other")
    try:
        check_workers(args.workers)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    return {"workers": args.workers, "scheduler": args.scheduler, "progress": args.progress}


def _scales(text: str, option: str) -> np.ndarray:
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        start, stop, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise UsageError(f"option '{option}' must be START:STOP:N with numbers and a "
                         f"whole N (got '{text}')") from None
    if not (math.isfinite(start) and math.isfinite(stop)) or start <= 0 or stop <= 0:
        raise UsageError(f"option '{option}' needs positive finite scales (got '{text}')")
    if n < 1 or (n == 1 and start != stop):
        raise UsageError(f"option '{option}' needs N >= 1, and N = 1 only when "
                         f"START equals STOP (got '{text}')")
    return np.round(np.linspace(start, stop, n), 12)


def _gains(args, params: Parameters) -> tuning.Gains:
    if args.gains is not None:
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
        return tuning.Gains(*values)
    return tuning.scheme(args.scheme, params)


# -- output helpers -----------------------------------------------------------
def mark_undefined(df: pd.DataFrame, columns: Sequence[str], status: pd.Series) -> pd.DataFrame:
    """Metric cells that are undefined (NaN) carry the run's status instead
    (``unstable`` or ``not_settled``), so that no table holds a bare NaN."""
    out = df.copy()
    for col in columns:
        mask = out[col].isna()
        if mask.any():
            out[col] = out[col].astype(object)
            out.loc[mask, col] = status[mask].where(status[mask] != STATUS_OK, "undefined")
    return out


def write_all(files: dict[Path, Callable[[Path], None]]) -> None:
    """Write every file through a temporary neighbour, then rename them all."""
    temps: list[tuple[Path, Path]] = []
    try:
        for path, writer in files.items():
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
            os.close(fd)
            temps.append((Path(tmp), path))
            writer(Path(tmp))
        for tmp, path in temps:
            os.replace(tmp, path)
    finally:
        for tmp, _ in temps:
            if tmp.exists():
                tmp.unlink()


def csv_writer(df: pd.DataFrame, **kw) -> Callable[[Path], None]:
    return lambda path: df.to_csv(path, float_format="%.10g", **kw)


def check_out_dir(path: Path) -> None:
    if path.exists() and not path.is_dir():
        raise UsageError(f"option '--out' must be a folder (a file '{path}' is in the way)")


def check_out_file(path: Path) -> None:
    if path.exists() and path.is_dir():
        raise UsageError(f"option '--out' must be a file name ('{path}' is a folder)")


def _metrics_json(metrics: dict) -> str:
    keys = ("status", *TABLE5_METRICS, "F")
    out = {}
    for k in keys:
        v = metrics[k]
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        out[k] = v
    out["stable"] = metrics["status"] != "unstable"
    return json.dumps(out)


# -- commands -------------------------------------------------------------------
def cmd_tables(args) -> int:
    out = Path(args.out)
    check_out_dir(out)
    params = params_from_args(args)
    t4 = studies.table4(params)
    t5 = studies.table5(params)
    t5_csv = mark_undefined(t5, TABLE5_METRICS, t5["status"])[list(TABLE5_METRICS)]
    t6 = studies.table6(params)
    t6_csv = t6[list(studies.TABLE6_COLUMNS)].copy()
    for who in ("manual", "matched"):
        cols = [f"{who}_drop_rpm", f"{who}_recovery_s"]
        t6_csv[cols] = mark_undefined(t6, cols, t6[f"{who}_status"])[cols]
    sw = studies.sweep(params)
    sw_csv = _sweep_csv(sw)
    write_all({out / "table4.csv": csv_writer(t4), out / "table5.csv": csv_writer(t5_csv),
                out / "table6.csv": csv_writer(t6_csv), out / "sweep.csv": csv_writer(sw_csv, index=False)})
    print(f"wrote table4.csv, table5.csv, table6.csv, sweep.csv to {out}")
    return 0


def _sweep_csv(sw: pd.DataFrame, extra: Sequence[str] = ()) -> pd.DataFrame:
    metric_cols = ["overshoot_pct", "load_drop_rpm", "recovery_time_s", "iq_error_A", "F"]
    out = mark_undefined(sw, metric_cols, sw["status"])[[*studies.SWEEP_COLUMNS, "stable",
                                                         *extra]]
    for col in extra:              # a margin is undefined where its crossing does not exist
        if out[col].isna().any():
            out[col] = [f"{v:.10g}" if v == v else "no_crossing" for v in out[col]]
    return out


def cmd_sweep(args) -> int:
    out = Path(args.out)
    check_out_file(out)
    params = params_from_args(args)
    speed = _scales(args.speed_scales, "--speed-scales") if args.speed_scales else \
        inputs.SWEEP_SPEED_SCALES
    current = _scales(args.current_scales, "--current-scales") if args.current_scales else \
        inputs.SWEEP_CURRENT_SCALES
    sw = studies.sweep(params, speed, current, **scale_from_args(args))
    from spmsm.studies.stability_map import margin_map
    margins = margin_map(params, speed, current)      # discrete-time loop margins
    sw = pd.concat([sw, margins[list(SWEEP_MARGINS)]], axis=1)
    write_all({out: csv_writer(_sweep_csv(sw, SWEEP_MARGINS), index=False)})
    ok = sw[sw["status"] == "ok"]
    summary = {"points": len(sw), "stable": int(sw["stable"].sum()),
               "settled": len(ok)}
    if len(ok):
        best = studies.sweep_best(sw)
        summary.update({"best_speed_scale": float(best["speed_scale"]),
                        "best_current_scale": float(best["current_scale"]),
                        "best_F": float(best["F"])})
    print(json.dumps(summary))
    return 0


def cmd_simulate(args) -> int:
    out = Path(args.out)
    check_out_file(out)
    params = params_from_args(args)
    gains = _gains(args, params)
    perturb = check_perturbation(dict(parse_assignment(s) for s in args.perturb))
    run = simulate(params, gains, perturb)
    write_all({out: csv_writer(run.trace[list(TRACE_COLUMNS)], index=False)})
    print(_metrics_json(run.metrics))
    return 0


def cmd_bench(args) -> int:
    from spmsm.sim.bench import run_benchmark
    print(json.dumps(run_benchmark(n_batch=args.batch, repeats=args.repeats)))
    return 0


CORE_COMMANDS = ("tables", "simulate", "sweep", "bench", "book")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; with ``command`` one of :data:`CORE_COMMANDS`, the modules
    of :data:`EXTRA_COMMANDS` (which load python-control and scipy) are not
    imported, so that those commands start quickly."""
    parser = _Parser(prog="python -m spmsm",
                     description="Reproduce and extend the SPMSM parameter-matched PI study.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("tables", help="Tables 4, 5, 6 and the sweep as CSV files")
    add_params_args(p)
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(func=cmd_tables)

    p = sub.add_parser("simulate", help="one run: time series CSV, metrics as JSON")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--scheme", choices=tuning.SCHEMES)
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
    p.add_argument("--batch", type=int, default=1000, help="scenarios in the batch (1000)")
    p.add_argument("--repeats", type=int, default=20, help="timed single runs (20)")
    p.set_defaults(func=cmd_bench)

    for name in EXTRA_COMMANDS if command not in CORE_COMMANDS else ():
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            continue
        module.register(sub)

    try:
        from spmsm.report import book
    except ImportError:
        book = None
    if book is not None:
        p = sub.add_parser("book", help="execute the notebooks and build the HTML book")
        book.add_arguments(p)
        p.set_defaults(func=book.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(next((a for a in argv if not a.startswith("-")), None))
    try:
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except (UsageError, ParameterError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:   # e.g. an unknown scheme passed through the API
        print(f"error: {exc}", file=sys.stderr)
        return 2
