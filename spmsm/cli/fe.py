"""Command ``fe``: the open finite-element check of the motor (Sections
2.2-2.3 of the paper), and its timing with ``--bench``.

Only the parser is built at import (``python -m spmsm --help`` stays fast):
the FE model, numpy and pandas are imported by the command when it runs.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import TYPE_CHECKING

from spmsm.cli.common import UsageError, add_params_args

if TYPE_CHECKING:
    from spmsm.fe.parameters import FEParams
    from spmsm.fe.study import FEResult
    from spmsm.model.parameters import Parameters


def fe_inputs(args: argparse.Namespace) -> tuple[Parameters, FEParams]:
    """(motor Parameters, FEParams) from ``-f`` and ``--set``, both checked
    (including the FE rules between fields) before anything is meshed."""
    from spmsm.fe.parameters import read_inputs
    from spmsm.model.parameter_files import parse_assignment
    return read_inputs(args.params, dict(parse_assignment(s) for s in args.sets))


def fe_params_yaml(result: FEResult) -> str:
    """The motor parameters the check gives, in the project's flat names
    (``python -m spmsm tables -f`` reads the file as it is)."""
    s = result.scalars
    return (f"# from the open finite-element check (python -m spmsm fe)\n"
            f"psi_f: {s['psi_f_Wb']:.6g}\nLd: {s['Ld_H']:.6g}\nLq: {s['Lq_H']:.6g}\n")


def cmd_fe(args: argparse.Namespace) -> int:
    """Run the check and write its five files to ``--out`` (all or none)."""
    if args.bench:
        return bench(args)
    if not args.out:
        raise UsageError("option '--out' is required (or --bench)")
    from spmsm.cli.common import csv_writer, json_writer, output_path, write_all
    out = output_path(args.out, kind="dir")
    params, fe = fe_inputs(args)
    import pandas as pd                           # after the checks: bad input fails fast

    from spmsm.fe.study import run_fe
    progress = (lambda m: print(m, file=sys.stderr, flush=True)) if args.progress else None
    r = run_fe(params, fe, progress)
    results = {"scalars": r.scalars, "inputs": r.inputs, "timing_s": r.timing,
               "virtual_work": r.vw, "energy_split_pct": r.energy,
               "mesh": {"nodes": r.scalars["nodes"], "triangles": r.scalars["triangles"],
                        "dofs": r.scalars["dofs"]}}
    results.update({k: r.scalars[k] for k in (
        "psi_f_Wb", "Ld_H", "Lq_H", "emf_thd_pct", "cogging_pp_Nm", "cogging_pct_rated",
        "torque_rated_Nm", "ripple_rated_pct", "B_tooth_T", "B_yoke_T")})
    cog = pd.DataFrame({"angle_mech_deg": r.cog["angle_mech_deg"],
                        "torque_Nm": r.cog["torque_Nm"]})
    emf = pd.DataFrame({"angle_elec_deg": r.emf["angle_elec_deg"], "e_a_V": r.emf["e_a"],
                        "e_b_V": r.emf["e_b"], "e_c_V": r.emf["e_c"]})
    ind = pd.DataFrame(r.inductance["rows"])[["axis", "i_A", "Ld_H", "Lq_H", "psi_d_Wb",
                                              "psi_q_Wb"]]
    yaml_text = fe_params_yaml(r)
    write_all({out / "fe_params.yaml": lambda p: p.write_text(yaml_text, encoding="utf-8"),
               out / "fe_results.json": json_writer(results),
               out / "cogging.csv": csv_writer(cog, index=False),
               out / "back_emf.csv": csv_writer(emf, index=False),
               out / "inductance.csv": csv_writer(ind, index=False)})
    print(f"wrote fe_params.yaml, fe_results.json, cogging.csv, back_emf.csv, "
          f"inductance.csv to {out}")
    return 0


def bench(args: argparse.Namespace) -> int:
    """Times of meshing, the no-load sweep and the Ld/Lq map, as JSON."""
    from spmsm.cli.common import to_json
    params, fe = fe_inputs(args)
    from spmsm.fe.study import run_fe
    t = time.perf_counter()
    r = run_fe(params, fe)
    out = {**{k: round(v, 2) for k, v in r.timing.items()},
           "sweep_positions": r.scalars["sweep_positions"], "nodes": r.scalars["nodes"],
           "wall_s": round(time.perf_counter() - t, 2)}
    print(to_json(out))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``fe``."""
    p = sub.add_parser("fe", help="open finite-element check: psi_f, Ld, Lq, back-EMF, cogging")
    add_params_args(p, help="YAML file of motor and FE parameter names and values "
                            "(the rest keep the paper's and the model's defaults)")
    p.add_argument("--out", metavar="DIR", help="folder for the result files")
    p.add_argument("--progress", action="store_true", help="progress lines on stderr")
    p.add_argument("--bench", action="store_true", help="print the times of the steps as JSON")
    p.set_defaults(func=cmd_fe)
