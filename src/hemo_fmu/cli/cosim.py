"""The ``cosim`` and ``ssp`` subcommands, for the hemo-fmu command line.

Wiring (commands.build_parser): ``from .cosim import add_subcommands; add_subcommands(sub)``;
``python -m hemo_fmu.cosim`` runs ``main`` (the two subcommands without the rest of the CLI).

* ``hemo-fmu cosim SYSTEM.ssd|NAME --out DIR [--plot] [--record PATTERNS] [--quiet]``: run an SSP
  system (a bundled one by name: its FMUs and .ssd from the user cache, hemo_fmu.systems.cache);
* ``hemo-fmu ssp NAME [-o OUT.ssd] [--fmu-dir DIR] [--build] [--cycles N] [--step H]
  [--algorithm jacobi|gauss-seidel] [--iterate] [--extrapolate]``: write the .ssd of a bundled
  system and its .ssp archive (the .ssd, the FMUs and one .ssv) beside the FMUs; ``--all``:
  every bundled system, the .ssd into scenarios/ and the archives beside the FMUs, or both
  into ``-o DIR``.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..progress import count as _count
from .console import EXIT_DONE, EXIT_INTERRUPTED, ProgressBar, run_command


def cmd_cosim(args):
    from ..outputs import check_output_dir, writing
    # one writer per output for the whole command: a second cosim (or run, study) into --out
    # refuses at once, naming this one's pid, before it writes anything
    with writing(args.out, "hemo-fmu cosim", lambda: check_output_dir(args.out, "cosim")):
        return _cosim(args)


def system_path(arg) -> str:
    """The .ssd to run: a file as given, or a bundled system by name, its FMUs and .ssd built
    (once, one line says so) or reused in the user cache (hemo_fmu.systems.cache)."""
    from ..systems.cache import resolve_system
    return str(resolve_system(arg))


def _cosim(args):
    from ..cosim.run import CosimInterrupted, check_experiment, print_report, run_cosim
    from ..cosim.validate import load_system
    from ..filetypes import require_kind
    args.system = system_path(args.system)
    require_kind(args.system, "hemo-fmu cosim", ("ssp",), "an SSP system (.ssd)")
    system = load_system(args.system)  # every named SSPError before anything runs
    bar = None
    if not args.quiet:
        print(f"{system.system.name}: {check_experiment(system, args.system)}", file=sys.stderr, flush=True)
        # unpacking and instantiating the FMUs comes first (seconds for pythonfmu ones, whose
        # slaves start an interpreter each): said before it starts
        print(f"{system.system.name}: loading {_count(len(system.system.components), 'FMU')} "
              "(unpack, instantiate, initialise)", file=sys.stderr, flush=True)
        bar = ProgressBar(system.system.name)
    try:
        from ..systems.probe_models import tree_models  # the probes named after their vessels
        result = run_cosim(args.system, args.out, plot=args.plot, progress=bar, system=system,
                           record=getattr(args, "record", None), tree_models=tree_models(system))
    except CosimInterrupted as exc:
        print(f"hemo-fmu: interrupted at t = {exc.end_time:.6g} s; the results so far are in "
              f"{exc.out_dir} (summary.json status \"interrupted\")", file=sys.stderr)
        return EXIT_INTERRUPTED
    print_report(result)
    if result.summary.get("plausibility_warning"):  # pressures far outside physiology
        print(f"hemo-fmu: warning: {result.out_dir}: {result.summary['plausibility_warning']} "
              '(summary.json "plausible": false)',
              file=sys.stderr)
    return EXIT_DONE


def _check_ssp_options(args):
    """--step a finite positive time, --cycles a positive count: named before any file is
    checked or written (cosim would refuse the .ssd they make)."""
    import math
    from ..errors import ScenarioError
    if args.step is not None and not (math.isfinite(args.step) and args.step > 0):
        raise ScenarioError("hemo-fmu ssp", "--step", f"{args.step!r} is not a positive number of seconds",
                            "give the macro step in s, e.g. --step 1e-3")
    if args.cycles is not None and args.cycles < 1:
        raise ScenarioError("hemo-fmu ssp", "--cycles", f"{args.cycles} is not >= 1",
                            "give the experiment's length in heart beats, e.g. --cycles 10")


def cmd_ssp(args):
    from ..errors import ScenarioError
    from ..systems.bundled import BUNDLED_SYSTEMS, default_fmu_dir

    _check_ssp_options(args)
    master = {}
    if args.step is not None:
        master["step_size"] = args.step
    if args.algorithm:
        master["algorithm"] = args.algorithm
    if args.iterate:
        master["iterate"] = True
    if args.extrapolate:
        master["extrapolation"] = "linear"
    from ..outputs import OutputError, check_collection_dir, check_output_file
    from ..paths import systems_dir

    def target(ssd, archive):  # an existing .ssd or .ssp is replaced only while it is still
        # what hemo-fmu recorded writing there: checked for every file before any is written
        check_output_file(archive, ".ssp", option="-o" if args.all and args.output else "--fmu-dir")
        return check_output_file(ssd, ".ssd", option="-o")

    if args.all:
        # -o DIR: every system's NAME.ssd and its archive NAME.ssp in DIR; without -o the
        # .ssd go to scenarios/ and the archives beside the FMUs
        out_dir = check_collection_dir(args.output) if args.output else systems_dir()
        if out_dir.exists() and not out_dir.is_dir():
            raise OutputError(out_dir, "is a file, not a directory", "give a directory for --all", "-o")
        archive_dir = out_dir if args.output else Path(args.fmu_dir or default_fmu_dir())
        outs = [(target(out_dir / f"{name}.ssd", archive_dir / f"{name}.ssp"), archive_dir / f"{name}.ssp")
                for name in BUNDLED_SYSTEMS]  # (ssd stem = name)
        with _building(args):
            for name, (out, archive) in zip(BUNDLED_SYSTEMS, outs):
                _write_system(args, name, out, archive, master)
        return EXIT_DONE
    if not args.name:
        raise ScenarioError("hemo-fmu ssp", "NAME", "missing",
                            f"give a bundled system ({', '.join(BUNDLED_SYSTEMS)}) or --all")
    if args.name not in BUNDLED_SYSTEMS:
        raise ScenarioError("hemo-fmu ssp", "NAME", f"{args.name!r} is not a bundled system",
                            f"use one of: {', '.join(BUNDLED_SYSTEMS)}")
    out = args.output if args.output else systems_dir() / f"{args.name}.ssd"
    archive = Path(args.fmu_dir or default_fmu_dir()) / f"{args.name}.ssp"
    check_output_file(archive, ".ssp", option="--fmu-dir")
    out = check_output_file(out, ".ssd", option="-o")
    with _building(args):
        _write_system(args, args.name, out, archive, master)
    return EXIT_DONE


def _building(args):
    """``--build`` builds FMUs into the FMU folder: it holds that folder's lock, as
    ``build --all`` does (a second builder there is refused, naming this one's pid)."""
    from contextlib import nullcontext
    if not args.build:
        return nullcontext()
    from ..outputs import check_collection_dir, writing
    from ..systems.bundled import default_fmu_dir
    folder = str(args.fmu_dir or default_fmu_dir())
    return writing(folder, "hemo-fmu ssp --build",
                   lambda: check_collection_dir(folder, "--fmu-dir"), option="--fmu-dir")


def _write_system(args, name, out, archive, master):
    """Write one system's .ssd and .ssp archive, each announced on stderr before it starts
    (the FMUs are instantiated for the start values, and packed into the archive: seconds)."""
    from ..systems.bundled import bundled_system, default_fmu_dir, fmu_files, write_ssp, write_ssp_archive
    bs = bundled_system(name)
    fmu_dir = Path(args.fmu_dir or default_fmu_dir())
    if args.build:
        missing = [f for f in fmu_files(bs).values() if not (fmu_dir / f).is_file()]
        if missing:
            print(f"hemo-fmu: {name}: building {_count(len(missing), 'FMU')} into {fmu_dir} "
                  f"({'pythonfmu' if args.python else 'native'}): {', '.join(missing)}",
                  file=sys.stderr, flush=True)
    print(f"hemo-fmu: {name}: writing {out} (start values from its FMUs)", file=sys.stderr, flush=True)
    print(write_ssp(name, out, fmu_dir=args.fmu_dir, build=args.build, cycles=args.cycles,
                    python=args.python, **master))
    print(f"hemo-fmu: {name}: writing the archive {archive} (the system, one FMU per component, "
          "an .ssv)", file=sys.stderr, flush=True)
    print(write_ssp_archive(name, archive, fmu_dir=args.fmu_dir, cycles=args.cycles, **master))


def add_subcommands(sub, add=None):
    """Add ``cosim`` and ``ssp`` to an argparse subparsers object (``add(sub, name, help)``
    makes each parser, with its examples; default ``sub.add_parser``)."""
    add = add or (lambda sub, name, help: sub.add_parser(name, help=help))
    co = add(sub, "cosim", "run an SSP 1.0 co-simulation system (.ssd) of FMUs")
    co.add_argument("system", help="the system's .ssd file, or the name of a bundled system "
                    "(hemo-fmu scenarios; its FMUs are built once into the user cache)")
    co.add_argument("--out", required=True, metavar="DIR",
                    help="output directory (results.csv, summary.json): new, empty, or a previous "
                         "`cosim` result (replaced); anything else is refused")
    co.add_argument("--plot", action="store_true",
                    help="also write results.png and, with the tree's probes recorded, probes.png")
    co.add_argument("--record", action="append", metavar="PATTERNS",
                    help="record only these <component>.<variable> glob patterns, comma-separated or "
                         "repeated (e.g. 'tree.*.Q,heart.P_lv'); default: the connected outputs, the "
                         ".ssd's Record extras and the tree's probes")
    co.add_argument("--quiet", action="store_true", help="no progress bar")
    co.set_defaults(func=cmd_cosim)
    ssp = add(sub, "ssp", "write the SSP .ssd and .ssp archive of a bundled co-simulation system")
    ssp.add_argument("name", nargs="?", help="heart_aortic_bifurcation | heart_circle_of_willis | closed_loop")
    ssp.add_argument("-o", "--output", help="the .ssd path (default scenarios/NAME.ssd; the .ssp goes beside "
                     "the FMUs); with --all a directory that receives every NAME.ssd and NAME.ssp")
    ssp.add_argument("--all", action="store_true", help="every bundled system")
    ssp.add_argument("--fmu-dir", help="folder of the FMUs (default: the repository's fmus/)")
    ssp.add_argument("--build", action="store_true", help="build the FMUs that are missing there")
    ssp.add_argument("--python", action="store_true",
                     help="with --build: pythonfmu FMUs instead of native ones")
    ssp.add_argument("--cycles", type=int, help="length of the default experiment in heart beats")
    ssp.add_argument("--step", type=float, help="macro step [s] (default 1e-3)")
    ssp.add_argument("--algorithm", choices=("jacobi", "gauss-seidel"))
    ssp.add_argument("--iterate", action="store_true", help="iterate each step with state rollback")
    ssp.add_argument("--extrapolate", action="store_true", help="linear extrapolation of stale inputs")
    ssp.set_defaults(func=cmd_ssp)
    return sub


def main(argv=None) -> int:
    """``python -m hemo_fmu.cosim cosim SYSTEM.ssd --out DIR`` / ``... ssp NAME``: the
    subcommands without the rest of the CLI (same arguments and exit codes as
    ``hemo-fmu cosim`` / ``hemo-fmu ssp``)."""
    parser = argparse.ArgumentParser(prog="python -m hemo_fmu.cosim")
    add_subcommands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return run_command(args.func, args)
