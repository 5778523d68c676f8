"""Sub-commands ``worst-case``, ``montecarlo`` and ``fe-inductance``.

As for every command: bad input gives one line on stderr naming the option,
exit status 2, and no output file; all arguments are checked before anything
is computed; files are written all at once at the end
(:func:`spmsm.cli.common.write_all`).
"""

from __future__ import annotations

import argparse
import time

from spmsm.cli.common import (add_params_args, add_scale_args, csv_writer, json_writer,
                              mark_undefined, output_path, params_from_args, scale_from_args,
                              to_json, whole_number, write_all)
from spmsm.paper.inputs import ALL_SCHEMES

# the study layers are imported inside the commands, so that the command line
# starts without numba, scipy and pandas


# -- commands ------------------------------------------------------------------------
def cmd_worst_case(args) -> int:
    out = output_path(args.out)
    scale = scale_from_args(args)
    params = params_from_args(args)
    from spmsm.studies import robustness, schemes
    found = robustness.worst_cases(params, args.scheme, robustness.OBJECTIVES, **scale)
    first = next(iter(found.values()))
    doc = {
        "scheme": args.scheme,
        "gains": schemes.scheme(args.scheme, params).as_dict(),
        "box": robustness.PAPER_BOX.for_plant(params).as_dict(),
        "method": first.method,
        "nominal": first.nominal,
        "combined": first.combined,
        "objectives": {obj: wc.as_dict() for obj, wc in found.items()},
    }
    if params.plant.fe:                       # the box's axes the map replaces
        doc["skipped"] = _skipped_axes(params)
    write_all({out: json_writer(doc)})
    if params.plant.fe:
        print(doc["skipped"])
    print(to_json(({obj: {"factors": wc.factors, "status": wc.metrics["status"],
                                   "value": wc.value,
                                   "combined": wc.combined["metrics"][obj]}
                             for obj, wc in found.items()})))
    return 0


def _skipped_axes(params) -> str:
    """The one line naming the box's axes left out under ``plant=fe``."""
    from spmsm.sim.run import FE_SKIP_REASON
    from spmsm.studies import robustness
    kept = robustness.PAPER_BOX.for_plant(params).names
    gone = [n for n in robustness.PAPER_BOX.names if n not in kept]
    return f"box: skipped {', '.join(gone)} (kept {', '.join(kept)}): {FE_SKIP_REASON}"


def mc_columns(params=None) -> tuple[str, ...]:
    """The columns of the Monte Carlo CSV (the box's axes for the plant of
    ``params``; the paper's box without)."""
    from spmsm.studies import robustness
    box = robustness.PAPER_BOX if params is None else robustness.PAPER_BOX.for_plant(params)
    return ("sample", "scheme", *box.names, "status", *robustness.METRIC_COLUMNS)


def cmd_montecarlo(args) -> int:
    out = output_path(args.out)
    samples = whole_number(args.samples, "--samples", 1)
    seed = whole_number(args.seed, "--seed", 0)
    scale = scale_from_args(args)
    params = params_from_args(args)
    from spmsm.studies import robustness
    t0 = time.perf_counter()
    mc = robustness.montecarlo(params, samples, seed, **scale)
    wall = time.perf_counter() - t0
    frame = mark_undefined(mc.frame, robustness.METRIC_COLUMNS, mc.frame["status"])
    write_all({out: csv_writer(frame[list(mc_columns(params))], index=False)})
    summary = dict(mc.summary)
    if params.plant.fe:
        summary["skipped"] = _skipped_axes(params)
    summary["wall_time_s"] = round(wall, 3)
    print(to_json(summary))
    return 0


def cmd_fe_inductance(args) -> int:
    out = output_path(args.out, kind="dir")
    params = params_from_args(args)
    from spmsm.sim.run import TABLE5_METRICS
    from spmsm.studies import robustness
    study = robustness.fe_inductance_study(params)
    files = {}
    for variant in robustness.FE_VARIANTS:
        t5 = study.table5.loc[variant]
        t5_csv = mark_undefined(t5, TABLE5_METRICS, t5["status"])[["status", *TABLE5_METRICS]]
        t6 = study.table6.loc[variant]
        t6_csv = t6.copy()
        for who in ("manual", "matched"):
            cols = [f"{who}_drop_rpm", f"{who}_recovery_s"]
            t6_csv[cols] = mark_undefined(t6, cols, t6[f"{who}_status"])[cols]
        files[out / f"table5_{variant}.csv"] = csv_writer(t5_csv)
        files[out / f"table6_{variant}.csv"] = csv_writer(t6_csv)
        files[out / f"table4_{variant}.csv"] = csv_writer(study.gains.loc[variant])
    write_all(files)
    findings = robustness.fe_findings(study)
    print(to_json({"wrote": sorted(p.name for p in files), "out": str(out),
                      "Ld_H": study.Ld, "Lq_H": study.Lq,
                      "all_findings_hold": all(findings.values()),
                      "findings": findings}))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the three commands to ``python -m spmsm``."""
    p = subparsers.add_parser(
        "worst-case", help="worst plant in the paper's perturbation box, for one scheme (JSON)")
    p.add_argument("--scheme", required=True, choices=ALL_SCHEMES)
    add_params_args(p)
    add_scale_args(p)
    p.add_argument("--out", required=True, metavar="worst.json")
    p.set_defaults(func=cmd_worst_case)

    p = subparsers.add_parser(
        "montecarlo", help="random plants from the perturbation box under every scheme (CSV)")
    p.add_argument("--samples", required=True, metavar="N", help="plants per scheme (>= 1)")
    p.add_argument("--seed", required=True, metavar="S", help="seed of the draw (>= 0)")
    add_params_args(p)
    add_scale_args(p)
    p.add_argument("--out", required=True, metavar="mc.csv")
    p.set_defaults(func=cmd_montecarlo)

    p = subparsers.add_parser(
        "fe-inductance", help="Tables 5 and 6 with the Maxwell inductances (CSV per variant)")
    add_params_args(p)
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(func=cmd_fe_inductance)
