"""`hemo-fmu run | build | cosim | ssp | study`: a thin shell over the Python API.

Every user error (HemoError) is printed as one clear line on stderr with exit
code 2; nothing is left in the output directory.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import HemoError, ScenarioError


def load_model(path):
    """A Model from a TOML scenario or an openBF YAML model, chosen by the file suffix."""
    path = Path(path)
    if path.suffix.lower() in (".yaml", ".yml"):
        from .openbf import load_openbf
        return load_openbf(path)
    if path.suffix.lower() != ".toml":
        raise ScenarioError(path, "file", f"unknown scenario type {path.suffix!r}",
                            "give a .toml scenario or an openBF .yaml model")
    from .scenario import load_scenario
    return load_scenario(path)


class ProgressBar:
    """A one-line progress bar on stderr (a plain line per update when not a terminal)."""

    def __init__(self, label, stream=sys.stderr, width=30):
        self.label, self.stream, self.width = label, stream, width
        self.tty = stream.isatty()

    def __call__(self, done, total, diff):
        filled = int(self.width * done / total)
        bar = "#" * filled + "." * (self.width - filled)
        extra = "" if diff is None else f"  cycle-to-cycle {diff:.3g} mmHg"
        line = f"{self.label} [{bar}] {done}/{total}{extra}"
        if self.tty:
            self.stream.write("\r" + line + ("\n" if done == total else ""))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def close(self):
        if self.tty:
            self.stream.write("\n")


def cmd_run(args):
    from .results import write_results
    from .simulation import Simulation
    model = load_model(args.scenario)
    if args.cycles is not None:
        if args.cycles < 1:
            raise ScenarioError(args.scenario, "--cycles", f"{args.cycles} is not >= 1", "give a positive number of cycles")
        model.run.max_cycles = args.cycles
    if args.threads is not None:
        if not 1 <= args.threads <= 256:
            raise ScenarioError(args.scenario, "--threads", f"{args.threads} is not in 1..256",
                                "give the number of threads that advance the vessels, e.g. 2")
        model.run.threads = args.threads
    sim = Simulation(model, record_vessel=model.plot_vessel if args.plot else None)
    progress = None if args.quiet else ProgressBar(model.name)
    result = sim.run(progress=progress)
    if progress and progress.tty:
        progress.close()
    out = write_results(result, model, args.scenario, args.out, plot=args.plot)
    if result.periodic:
        state = "converged" if result.converged else "NOT converged"
        diff = result.cycle_difference_mmHg
        print(f"{model.name}: {result.cycles} cycles, {state} "
              f"(cycle-to-cycle {diff if diff is not None else float('nan'):.3g} mmHg), "
              f"{result.wall_time:.2f} s wall; results in {out}")
    else:
        print(f"{model.name}: {result.window:.3g} s simulated in {result.wall_time:.2f} s wall; results in {out}")
    return 0


def cmd_build(args):
    from .fmu.build import build_all, build_fmu
    if args.all:
        for path in build_all(args.output or "fmus"):
            print(path)
        return 0
    if not args.scenario:
        raise ScenarioError("hemo-fmu build", "SCENARIO", "missing", "give a scenario file or --all")
    out = args.output or str(Path("fmus") / (Path(args.scenario).stem + ".fmu"))
    print(build_fmu(args.scenario, out))
    return 0


def cmd_doctor(args):
    """Say whether a Python can host the FMU (what it lacks, and the pip command)."""
    from .fmu.doctor import diagnose
    ok, line = diagnose(args.fmu, args.python)
    print(line, file=sys.stdout if ok else sys.stderr)
    return 0 if ok else 1


def build_parser():
    parser = argparse.ArgumentParser(prog="hemo-fmu", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scenario (TOML or openBF YAML) to a periodic state")
    run.add_argument("scenario")
    run.add_argument("--out", required=True, help="output directory (replaced when the run succeeds)")
    run.add_argument("--cycles", type=int, help="maximum number of cardiac cycles")
    run.add_argument("--plot", action="store_true", help="also write PNG figures")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--threads", type=int, metavar="N",
                     help="advance the vessels on N threads (default: the scenario's [run] "
                          "threads, 1); results are bit-identical for any N")
    run.set_defaults(func=cmd_run)
    build = sub.add_parser("build", help="package a scenario (or all bundled models) as FMI 2.0 co-simulation FMUs")
    build.add_argument("scenario", nargs="?")
    build.add_argument("-o", "--output", help="FMU path (or directory with --all)")
    build.add_argument("--all", action="store_true", help="build the heart, Windkessel and bundled tree FMUs")
    build.set_defaults(func=cmd_build)
    doctor = sub.add_parser("doctor", help="check that a Python (default this one) can host an FMU")
    doctor.add_argument("fmu")
    doctor.add_argument("--python", help="the host's Python executable")
    doctor.set_defaults(func=cmd_doctor)
    from .cosim.cli import add_subcommands
    add_subcommands(sub)  # hemo-fmu cosim SYSTEM.ssd, hemo-fmu ssp NAME|--all
    from .study.cli import add_study_arguments, study_main
    study = sub.add_parser("study", help="run a parameter study (sweep, cohort, Sobol) on Dask")
    add_study_arguments(study)
    study.set_defaults(func=study_main)
    return parser


def console_main():
    """Entry point of the ``hemo-fmu`` script and of ``python -m hemo_fmu``."""
    return main()


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except HemoError as exc:
        print(f"hemo-fmu: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hemo-fmu: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(console_main())
