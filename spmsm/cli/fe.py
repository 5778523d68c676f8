"""Commands ``fe``: the open finite-element check of the motor (Sections
2.2-2.3 of the paper), and its timing with ``--bench``; ``fe-maps``: the
flux maps psi_d, psi_q, T over i_d x i_q x rotor position
(:mod:`spmsm.fe.maps`), and their timing with ``--bench``; ``fe-data``: the
state of the shipped FE results of the paper's motor
(:mod:`spmsm.studies.fe_data`), and their refresh.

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


def _dask_client(address: str):
    """A client of the Dask scheduler at ``address``, connected before
    anything is meshed; a one-line UsageError when nobody answers."""
    from distributed import Client

    from spmsm.base.processes import CONNECT_TIMEOUT_S
    try:
        return Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise UsageError(f"option 'scheduler': cannot reach '{address}' "
                         f"({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})"
                         ) from None


def cmd_fe_maps(args: argparse.Namespace) -> int:
    """Compute the flux maps and write ``flux_map.csv`` and ``fe_maps.json``
    to ``--out`` (both or neither); with ``--bench`` print the step times as
    JSON (and write the files too when ``--out`` is given)."""
    from spmsm.cli.common import output_path, to_json, whole_number
    if not args.out and not args.bench:
        raise UsageError("option '--out' is required (or --bench)")
    out = output_path(args.out, kind="dir") if args.out else None
    workers = whole_number(args.workers, "--workers", 1) if args.workers is not None else None
    params, fe = fe_inputs(args)
    fe.check_maps(params.motor.p)                 # the grid's rules, before anything is meshed
    if fe.skew_deg > 0:
        from spmsm.studies.fe_in_loop import ripple_positions
        need = ripple_positions(fe, params.motor.p, fe.skew_deg, fe.skew_slices)
        if need != fe.map_n_theta:
            print(f"note: skew_deg={fe.skew_deg:g} in {fe.skew_slices} slices leaves cogging "
                  f"harmonics that map_n_theta={fe.map_n_theta} aliases; for the low-speed "
                  f"ripple use map_n_theta={need} (spmsm.studies.fe_in_loop.ripple_positions)",
                  file=sys.stderr)
    from spmsm.fe.maps import flux_maps, write_maps
    progress = (lambda m: print(m, file=sys.stderr, flush=True)) if args.progress else None
    client = _dask_client(args.scheduler) if args.scheduler else None
    t = time.perf_counter()
    try:
        data = flux_maps(params, fe, workers=workers, progress=progress, scheduler=client)
    finally:
        if client is not None:
            client.close()
    if out is not None:
        try:
            write_maps(data, out)
        except OSError as exc:
            raise UsageError(f"cannot write '{out}' ({exc.strerror or exc})") from None
    if args.bench:
        print(to_json({**{k: round(v, 2) for k, v in data.timing.items()},
                       "grid": list(data.grid.shape), "solves": data.solver["solves"],
                       "newton_iterations_mean": round(data.solver["newton_iterations_mean"], 2),
                       "workers": data.solver["workers"], "nodes": data.solver["nodes"],
                       "slices": data.skew["slices_solved"],
                       "wall_s": round(time.perf_counter() - t, 2)}))
    if out is not None:
        print(f"wrote flux_map.csv, fe_maps.json to {out}", file=sys.stderr if args.bench
              else sys.stdout)
    return 0


def cmd_fe_data(args: argparse.Namespace) -> int:
    """List the shipped FE results and their state (exit 1 when one is
    stale); with ``--refresh`` recompute the stale ones (``--all``: every
    one) and say which were stale."""
    from pathlib import Path

    from spmsm.studies import fe_data_refresh as fe_data
    folder = Path(args.dir) if args.dir else None
    if args.refresh:
        def note(line: str) -> None:
            print(line, file=sys.stderr, flush=True)
        found = fe_data.refresh(folder, every=args.all, progress=note)
    else:
        found = fe_data.states(folder)
    for st in found:
        why = f" ({st.why})" if st.why else ""
        done = " -> recomputed" if args.refresh and (args.all or st.state != fe_data.CURRENT) \
            else ""
        print(f"{st.state:8s} {st.path.name}  {st.study}{why}{done}")
    stale = sum(st.state != fe_data.CURRENT for st in found)
    print(f"{len(found)} shipped FE result(s), {stale} stale"
          + (", recomputed" if args.refresh and stale else ""))
    return 1 if stale and not args.refresh else 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``fe``, ``fe-maps`` and ``fe-data``."""
    p = sub.add_parser("fe", help="open finite-element check: psi_f, Ld, Lq, back-EMF, cogging")
    add_params_args(p, help="YAML file of motor and FE parameter names and values "
                            "(the rest keep the paper's and the model's defaults)")
    p.add_argument("--out", metavar="DIR", help="folder for the result files")
    p.add_argument("--progress", action="store_true", help="progress lines on stderr")
    p.add_argument("--bench", action="store_true", help="print the times of the steps as JSON")
    p.set_defaults(func=cmd_fe)

    m = sub.add_parser(
        "fe-maps",
        help="finite-element flux maps psi_d, psi_q, T over i_d x i_q x rotor position",
        description="Flux maps of the FE motor (the model of 'fe': same mesh, band, Newton "
                    "solver and turns calibration) on the grid of the FE names map_n_id "
                    "(default 7 values, i_d from map_id_min=-1 to map_id_max=0.5 x iq_max), "
                    "map_n_iq (9, i_q from -1.2 to 1.2 x iq_max, map_iq_max) and "
                    "map_n_theta (24 rotor positions over 60 deg electrical); skew by "
                    "skew_deg and skew_slices.  Writes flux_map.csv (id_A, iq_A, "
                    "theta_e_deg, psi_d_Wb, psi_q_Wb, T_Nm; id-major, then iq, then theta) "
                    "and fe_maps.json (grid, turns, skew, inputs, times).  The default grid "
                    "(1512 solves) takes about 80 s on two idle cores; skew multiplies "
                    "that by the slices solved.")
    add_params_args(m, help="YAML file of motor and FE parameter names and values "
                            "(the rest keep the paper's and the model's defaults)")
    m.add_argument("--out", metavar="DIR", help="folder for flux_map.csv and fe_maps.json")
    m.add_argument("--workers", default=None, metavar="N",
                   help="processes for the i_d rows (default: all cores; the result does "
                        "not depend on it)")
    m.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="solve the i_d rows on a running Dask distributed cluster "
                        "(tcp://HOST:8786) instead of local processes; the result is the same")
    m.add_argument("--progress", action="store_true", help="progress lines on stderr")
    m.add_argument("--bench", action="store_true", help="print the times of the steps as JSON")
    m.set_defaults(func=cmd_fe_maps)

    d = sub.add_parser(
        "fe-data",
        help="state of the shipped FE results of the paper's motor; --refresh recomputes",
        description="The FE results shipped with the package (spmsm/studies/shipped): each "
                    "file's state against the FE code and inputs (current or stale; exit 1 "
                    "if one is stale).  --refresh recomputes the stale files in place and "
                    "says which they were.  A corrupt file is an error of one line "
                    "(exit 2).")
    d.add_argument("--refresh", action="store_true",
                   help="recompute the stale files (minutes: the FE studies themselves)")
    d.add_argument("--all", action="store_true", help="with --refresh: recompute every file")
    d.add_argument("--dir", metavar="DIR", default=None,
                   help="a folder of such files instead of the package's")
    d.set_defaults(func=cmd_fe_data)
