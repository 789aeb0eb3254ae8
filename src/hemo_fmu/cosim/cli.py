"""The ``cosim`` and ``ssp`` subcommands, for the hemo-fmu command line.

Wiring (cli.build_parser): ``from .cosim.cli import add_subcommands; add_subcommands(sub)``.

* ``hemo-fmu cosim SYSTEM.ssd --out DIR [--plot] [--quiet]``: run an SSP system;
* ``hemo-fmu ssp NAME [-o OUT.ssd] [--fmu-dir DIR] [--build] [--cycles N] [--step H]
  [--algorithm jacobi|gauss-seidel] [--iterate] [--extrapolate]``: write the .ssd of a bundled
  system (``--all``: every bundled system into scenarios/ or ``-o DIR``) and its .ssp archive
  (the .ssd, the FMUs and one .ssv) beside the FMUs.
"""
from __future__ import annotations

from pathlib import Path


def cmd_cosim(args):
    from .run import print_report, run_cosim
    result = run_cosim(args.system, args.out, plot=args.plot, progress=not args.quiet)
    print_report(result)
    return 0


def cmd_ssp(args):
    from ..errors import ScenarioError
    from .bundled import BUNDLED_SYSTEMS, write_ssp, write_ssp_archive

    master = {}
    if args.step is not None:
        master["step_size"] = args.step
    if args.algorithm:
        master["algorithm"] = args.algorithm
    if args.iterate:
        master["iterate"] = True
    if args.extrapolate:
        master["extrapolation"] = "linear"
    if args.all:
        out_dir = Path(args.output) if args.output else None
        for name in BUNDLED_SYSTEMS:
            out = (out_dir / f"{name}.ssd") if out_dir else None
            print(write_ssp(name, out, fmu_dir=args.fmu_dir, build=args.build, cycles=args.cycles, **master))
            print(write_ssp_archive(name, fmu_dir=args.fmu_dir, cycles=args.cycles, **master))
        return 0
    if not args.name:
        raise ScenarioError("hemo-fmu ssp", "NAME", "missing",
                            f"give a bundled system ({', '.join(BUNDLED_SYSTEMS)}) or --all")
    if args.name not in BUNDLED_SYSTEMS:
        raise ScenarioError("hemo-fmu ssp", "NAME", f"{args.name!r} is not a bundled system",
                            f"use one of: {', '.join(BUNDLED_SYSTEMS)}")
    print(write_ssp(args.name, args.output, fmu_dir=args.fmu_dir, build=args.build, cycles=args.cycles,
                    **master))
    print(write_ssp_archive(args.name, fmu_dir=args.fmu_dir, cycles=args.cycles, **master))
    return 0


def add_subcommands(sub):
    """Add ``cosim`` and ``ssp`` to an argparse subparsers object."""
    co = sub.add_parser("cosim", help="run an SSP 1.0 co-simulation system (.ssd) of FMUs")
    co.add_argument("system", help="the system's .ssd file")
    co.add_argument("--out", required=True, help="output directory (results.csv, summary.json)")
    co.add_argument("--plot", action="store_true", help="also write results.png")
    co.add_argument("--quiet", action="store_true", help="no progress bar")
    co.set_defaults(func=cmd_cosim)
    ssp = sub.add_parser("ssp", help="write the SSP .ssd and .ssp archive of a bundled co-simulation system")
    ssp.add_argument("name", nargs="?", help="heart_aortic_bifurcation | heart_circle_of_willis | closed_loop")
    ssp.add_argument("-o", "--output", help="the .ssd path (a directory with --all); default scenarios/")
    ssp.add_argument("--all", action="store_true", help="every bundled system")
    ssp.add_argument("--fmu-dir", help="folder of the FMUs (default: the repository's fmus/)")
    ssp.add_argument("--build", action="store_true", help="build the FMUs that are missing there")
    ssp.add_argument("--cycles", type=int, help="length of the default experiment in heart beats")
    ssp.add_argument("--step", type=float, help="macro step [s] (default 1e-3)")
    ssp.add_argument("--algorithm", choices=("jacobi", "gauss-seidel"))
    ssp.add_argument("--iterate", action="store_true", help="iterate each step with state rollback")
    ssp.add_argument("--extrapolate", action="store_true", help="linear extrapolation of stale inputs")
    ssp.set_defaults(func=cmd_ssp)
    return sub
