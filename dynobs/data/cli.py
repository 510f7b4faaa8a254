"""The open-format commands of ``python -m dynobs.data``: ``import`` and ``check``.

``import FILE --to DATASET.zarr [--map roles.yaml] [--format F] [role options]``
    import a file (:mod:`dynobs.data.importers`); a bad file gives one line naming the file,
    the variable and the problem, exit status 1, and nothing at ``--to``.
``check DATASET [--velocity V]``
    one line per problem (:mod:`dynobs.data.check`); exit status 1 if any.

The README's example datasets are written by ``python -m dynobs.solver.example --to DIR``
(a simulated flow: a source, above this package).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .check import check_dataset
from .importers import ImportFailure, import_file
from .importers.roles import Roles, parse_probe_arg, parse_sensor_arg


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Add ``import`` and ``check`` to the ``python -m dynobs.data`` parser."""
    im = sub.add_parser("import", help="import a file (netCDF, HDF5, .mat, Nek5000, OpenFOAM, PIV) into DATASET.zarr")
    im.add_argument("file", type=Path)
    im.add_argument("--to", type=Path, required=True, help="the open-format dataset to write (NAME.zarr)")
    im.add_argument("--map", type=Path, help="YAML mapping of the file's names to roles (options below win)")
    im.add_argument("--format", help="netcdf | hdf5 | mat | store | nek5000 | openfoam | piv (default: from the file)")
    im.add_argument("--time", help="the time variable")
    im.add_argument("--dt", type=float, help="the sampling interval (if the file has no time variable)")
    im.add_argument("--components", help="velocity component variables, comma-separated (u,v)")
    im.add_argument("--grid", help="coordinate variables of the grid axes, comma-separated (y,x)")
    im.add_argument("--weights", help="the quadrature-weight variable (default: trapezoid on the grid)")
    im.add_argument("--sensor", action="append", default=[], help="NAME=VAR[@X]: a sensor signal of the file")
    im.add_argument("--probe", action="append", default=[],
                    help="NAME=COMP@x=X,y=Y (nearest point) or NAME=COMP@x=X,y=LO:HI (line average)")
    im.add_argument("--input-sensor", help="which sensor is the input s")
    im.add_argument("--downstream-sensor", help="which sensor is the downstream cp")
    im.add_argument("--actuator", help="the actuator signal variable")
    im.add_argument("--time-axis", type=int, help="axis of time in the component arrays")
    im.add_argument("--overwrite", action="store_true", help="replace an existing dataset at --to")
    ch = sub.add_parser("check", help="list what would make a run on DATASET fail or lie, one line each")
    ch.add_argument("path", type=Path)
    ch.add_argument("--velocity", type=float, help="convective velocity, for the record-length check")


def _roles(args: argparse.Namespace) -> Roles:
    roles = Roles.from_yaml(args.map) if args.map else Roles()
    sensors = dict(parse_sensor_arg(s) for s in args.sensor)
    sensors.update(dict(parse_probe_arg(p) for p in args.probe))
    split = (lambda v: [x.strip() for x in v.split(",") if x.strip()] if v else None)
    return roles.merge({"time": args.time, "dt": args.dt, "components": split(args.components),
                        "grid": split(args.grid), "weights": args.weights, "sensors": sensors,
                        "input_sensor": args.input_sensor, "downstream_sensor": args.downstream_sensor,
                        "actuator": args.actuator, "time_axis": args.time_axis})


def run_command(args: argparse.Namespace) -> int:
    """Run ``import`` or ``check``; returns the exit status."""
    if args.command == "import":
        try:
            rec = import_file(args.file, args.to, _roles(args), fmt=args.format, overwrite=args.overwrite,
                              report=lambda line: print(line, file=sys.stderr))
        except ImportFailure as exc:
            print(exc, file=sys.stderr)
            return 1
        except (ValueError, FileExistsError) as exc:
            print(f"{args.file}: -: {exc}", file=sys.stderr)
            return 1
        print(f"{args.to}: imported from {args.file} (content id {rec.content_id})")
        return 0
    if args.command == "check":
        problems = check_dataset(args.path, velocity=args.velocity)
        for line in problems:
            print(line)
        if not problems:
            print(f"{args.path}: ok")
        return 1 if problems else 0
    raise ValueError(f"unknown command {args.command!r}")


__all__ = ["add_commands", "run_command"]
