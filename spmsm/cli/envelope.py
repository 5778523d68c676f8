"""Command ``envelope``: the steady-state operating envelope, the largest
torque against speed under the voltage and current limits
(:mod:`spmsm.model.envelope`), for the dq constants or the FE flux map.

Only the parser is built at import; numpy, scipy and pandas are imported by
the command when it runs.
"""

from __future__ import annotations

import argparse

from spmsm.cli.common import (UsageError, add_params_args, csv_writer, json_writer,
                              output_path, params_from_args, write_all)

PLANTS = ("dq", "fe")
"""Values of ``--plant``: the parameter ``plant`` for this command."""


def cmd_envelope(args) -> int:
    out = output_path(args.out, kind="dir")
    if args.plant is not None:
        given = [s for s in args.sets if s.split("=", 1)[0].strip() == "plant"]
        if any(s.split("=", 1)[-1].strip() != args.plant for s in given):
            raise UsageError(f"option '--plant {args.plant}' contradicts '--set {given[0]}'")
        args.sets = [*args.sets, f"plant={args.plant}"]
    params = params_from_args(args)
    import pandas as pd

    from spmsm.model.envelope import COLUMNS
    from spmsm.studies.envelope import envelope
    env = envelope(params)          # plant=fe: the fe_maps folder params_from_args resolved
    table = pd.DataFrame(env.columns(), columns=list(COLUMNS))
    write_all({out / "envelope.csv": csv_writer(table, index=False),
               out / "envelope.json": json_writer(env.summary())})
    print(f"wrote envelope.csv, envelope.json to {out} (plant {env.plant}, {env.method}: "
          f"base {env.n_base_rpm:.6g} r/min, maximum {env.n_max_rpm:.6g} r/min)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``envelope``."""
    p = sub.add_parser("envelope", help="the torque-speed envelope under the voltage and "
                                        "current limits: envelope.csv, envelope.json")
    add_params_args(p)
    p.add_argument("--plant", choices=PLANTS, default=None,
                   help="dq: the motor's constants (the closed form for Ld = Lq); fe: the "
                        "flux map (fe_maps, or the FE model's own, cached)")
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(func=cmd_envelope)
