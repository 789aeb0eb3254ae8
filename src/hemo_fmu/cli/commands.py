"""hemo-fmu: pulse waves in arterial networks (1D blood flow), FMI 2.0 FMUs and co-simulation.

Every error is one line on stderr, "hemo-fmu: error: <where>: <what>. Fix: <how>";
the exit code says how it ended (the same for every subcommand):

  0    done
  1    a run that failed (the solver, an FMU, a study's samples left undone), or one that
       did not converge where --require-converged asked it to
  2    bad input (a scenario, system, study file, option or output path); nothing was run
  130  interrupted (Ctrl-C or SIGTERM); what was complete is on disk
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..errors import ScenarioError, SimulationError
from ..progress import count
from .console import EXIT_DONE, EXIT_FAILED, EXIT_INTERRUPTED, ProgressBar, run_command
from .console import console_main as _console_main

EXAMPLES = {
    "run": """examples:
  hemo-fmu run cca --out results/cca --plot          # a bundled scenario, by name
  hemo-fmu run my_tree.toml --out results/tree --cycles 20
  hemo-fmu run scenarios/data/boileau2015_cca/cca.yaml --out results/cca_openbf""",
    "build": """examples:
  hemo-fmu build --all                               # every bundled FMU into ./fmus
  hemo-fmu build --all -o my_fmus
  hemo-fmu build fmu_aortic_bifurcation -o fmus/ibif_tree.fmu""",
    "cosim": """examples:
  hemo-fmu cosim heart_aortic_bifurcation --out results/ibif --plot   # a bundled system, by name
  hemo-fmu cosim my_system.ssd --out results/mine   # your own .ssd (FMU paths relative to it)""",
    "ssp": """examples:
  hemo-fmu ssp heart_aortic_bifurcation -o my_system.ssd --step 5e-4
  hemo-fmu ssp --all -o systems/ --build""",
    "study": """examples:
  hemo-fmu study study_cca --out results/study_cca --plot   # a bundled study, by name
  hemo-fmu study my_study.toml --out results/s --workers 2 --max-samples 10""",
    "scenarios": """examples:
  hemo-fmu scenarios                                 # every bundled input by kind, name and file
  hemo-fmu scenarios --copy cca my_cca               # my_cca/cca.toml + its waveform, to edit""",
}


def model_of(path, command="run"):
    """The Model of a ``run`` (a TOML scenario or an openBF YAML model) or of a ``build``
    (a TOML scenario only: a tree FMU carries its TOML); a file of another kind is named."""
    from ..filetypes import require_kind
    from ..load import load_model as load
    if command != "run":
        require_kind(path, f"hemo-fmu {command}", ("scenario",), "a TOML scenario")
    return load(path, f"hemo-fmu {command}")


def one_blas_thread():
    """Have numpy and scipy load OpenBLAS with one thread, when this process has not loaded
    numpy yet (it is the command line's own) and the user has not chosen a thread count.

    ``run`` does no large linear algebra: the solver is the C core (its own threads,
    --threads), the steady start solves systems of a few unknowns per vessel.  OpenBLAS's
    default pool of a thread per core costs a run's start-up about 0.1 s wall and 0.2 s CPU
    (benchmarks/startup.py) and is never used."""
    if "numpy" not in sys.modules:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def cmd_run(args):
    one_blas_thread()  # before the imports below load numpy
    from ..outputs import check_output_dir, writing
    # one writer per output, from the first check to the last file: a second run into the
    # same --out refuses at once (exit 2, naming this one's pid) instead of racing this one
    with writing(args.out, "hemo-fmu run", lambda: check_output_dir(args.out, "run")):
        return _run(args)


def _run(args):
    from ..cost import check_run_cost
    from ..outputs import check_output_dir, clean_leftovers
    from ..paths import resolve_input
    from ..results import PlotsInterrupted, write_results
    from ..simulation import Simulation
    out = check_output_dir(args.out, "run")
    scenario = resolve_input(args.scenario, (".toml", ".yaml", ".yml"))
    model = model_of(scenario)
    if args.cycles is not None:
        if args.cycles < 1:
            raise ScenarioError(scenario, "--cycles", f"{args.cycles} is not >= 1", "give a positive number of cycles")
        model.run.max_cycles = args.cycles
    if args.threads is not None:
        if not 1 <= args.threads <= 256:
            raise ScenarioError(args.scenario, "--threads", f"{args.threads} is not in 1..256",
                                "give the number of threads that advance the vessels, e.g. 2")
        model.run.threads = args.threads
    estimate = check_run_cost(model, scenario)
    try:
        sim = Simulation(model, record_vessel=model.plot_vessel if args.plot else None)
    except SimulationError as exc:
        exc.bad_input = True  # a setting the scenario gives (e.g. run.cfl), found before the run
        raise
    # what a killed run left beside DIR (its manifest says so, its owner is dead): cleaned
    # now, said in one line
    clean_leftovers(out, "run", report=lambda line: print(f"hemo-fmu: {line}", file=sys.stderr))
    if not args.quiet:
        if sim.threads_used < model.run.threads:
            print(f"{model.name}: {count(model.run.threads, 'thread')} asked, {sim.threads_used} used "
                  f"({count(sim.layout.n_cells, 'cell')} in {count(len(model.vessels), 'vessel')}: more threads "
                  "would cost more than they save)", file=sys.stderr)
        print(f"{model.name}: {estimate}", file=sys.stderr, flush=True)
        if sim.initial_note:
            print(f"{model.name}: {sim.initial_note}", file=sys.stderr, flush=True)
    progress = None if args.quiet else ProgressBar(model.name, bound=model.run.end_time is None)
    try:
        result = sim.run(progress=progress)
    except SimulationError as exc:  # the line names the scenario, as every error does
        raise SimulationError(f"{scenario}: {exc}", exc.time) from None
    if progress is not None:
        progress.close()  # ends the bar's line when the run converged before max_cycles
    try:
        out = write_results(result, model, scenario, out, plot=args.plot, title=model.name)
    except PlotsInterrupted as exc:  # the run is kept, only figures are missing
        print(f"hemo-fmu: interrupted while drawing: {', '.join(exc.left_out)} left out; the run's "
              f"probes.csv and summary.json are in {exc.out_dir} (rerun with --plot for the figures)",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    _warn_implausible(result, out)
    if result.interrupted:
        what = (f"{count(result.cycles, 'cycle')} done, the last complete one written" if result.periodic
                else f"{result.window:.3g} s of {model.run.end_time:g} s written")
        print(f"hemo-fmu: interrupted: {what} to {out} (summary.json status \"interrupted\")",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    if result.periodic:
        state = "converged" if result.converged else "NOT converged"
        diff = result.cycle_difference_mmHg
        change = (f"cycle-to-cycle {diff:.3g} mmHg" if diff is not None and diff == diff
                  else "1 cycle: no cycle-to-cycle difference yet")
        print(f"{model.name}: {count(result.cycles, 'cycle')}, {state} ({change}), "
              f"{result.wall_time:.2f} s wall; results in {out}")
        if not result.converged and args.require_converged:
            print(f"hemo-fmu: error: {scenario}: run.max_cycles: not periodic after "
                  f"{count(result.cycles, 'cycle')}. Fix: raise run.max_cycles (or --cycles) or run.tolerance", file=sys.stderr)
            return EXIT_FAILED
    else:
        print(f"{model.name}: {result.window:.3g} s simulated in {result.wall_time:.2f} s wall; results in {out}")
    return EXIT_DONE


def _warn_implausible(result, out):
    """One line when the run's pressures are far outside physiology (summary.json says so too)."""
    from ..checks import pressure_warning
    from ..results import peak_pressures_mmHg
    warning = pressure_warning(peak_pressures_mmHg(result))
    if warning:
        print(f'hemo-fmu: warning: {out}: {warning} (summary.json "plausible": false)', file=sys.stderr)


def cmd_build(args):
    from ..fmu.build import build_all, build_fmu
    from ..outputs import check_output_file
    from ..paths import resolve_input
    if args.all:
        if args.scenario:
            raise ScenarioError("hemo-fmu build", "--all", f"given together with {args.scenario!r}",
                                "give a scenario or --all, not both")
        from ..outputs import check_collection_dir, writing
        folder = args.output or "fmus"
        # one writer per folder of FMUs: a second build --all (or ssp --build) into it is
        # refused, naming this one's pid, before it builds anything
        with writing(folder, "hemo-fmu build --all", lambda: check_collection_dir(folder), option="-o"):
            _say_building_all(folder, args)
            for path in build_all(folder, portable=args.portable, python=args.python, fmi=args.fmi):
                print(path)
        return EXIT_DONE
    if not args.scenario:
        raise ScenarioError("hemo-fmu build", "SCENARIO", "missing", "give a scenario file or --all")
    scenario = resolve_input(args.scenario)
    from ..cost import check_model_size
    # the wrong kind of file, or a network too big to allocate, is named before anything is built
    check_model_size(model_of(scenario, "build"), scenario)
    out = args.output or str(Path("fmus") / (Path(scenario).stem + ".fmu"))
    check_output_file(out, ".fmu")
    print(f"hemo-fmu: building {out} from {scenario} ({_flavour(args)})", file=sys.stderr, flush=True)
    print(build_fmu(scenario, out, portable=args.portable, python=args.python, fmi=args.fmi))
    return EXIT_DONE


def _flavour(args) -> str:
    return "pythonfmu, FMI 2.0" if args.python else f"native, FMI {args.fmi}.0"


def _say_building_all(folder, args):
    """The line before ``build --all`` starts (it takes seconds: every FMU is packaged),
    after the names it will write are checked (a refusal is then the only line)."""
    from ..fmu.build import bundled_tree_scenarios
    from ..outputs import check_output_file
    trees = [Path(p).stem for p in bundled_tree_scenarios()]
    for name in ["heart", "windkessel", "venous_return"] + trees:
        check_output_file(Path(folder) / f"{name}.fmu", ".fmu")  # build_all checks them again
    n = 3 + len(trees)
    print(f"hemo-fmu: building {count(n, 'FMU')} into {folder} ({_flavour(args)}): heart, windkessel, "
          f"venous_return, {', '.join(trees)}", file=sys.stderr, flush=True)


def cmd_scenarios(args):
    if args.copy:
        return _copy_scenario(*args.copy)
    from ..catalog import KIND_COMMANDS, KIND_TITLES, KINDS, bundled_items
    from ..paths import bundled_scenarios_dir, cache_dir
    folder = bundled_scenarios_dir()
    items = bundled_items()
    print(f"bundled inputs (files in {folder}); each runs by name from any directory, a file "
          "of that name in the working directory wins:")
    files = {"scenario": "NAME.toml", "openbf": "data/NAME/*.yaml", "study": "NAME.toml",
             "system": f"FMUs and .ssd built once into the cache {cache_dir()}"}
    for kind in KINDS:
        print(f"{KIND_TITLES[kind]} ({KIND_COMMANDS[kind]}; {files[kind]}):")
        for i in (i for i in items if i.kind == kind):
            text = i.description if len(i.description) <= 90 else i.description[:87].rstrip() + "..."
            print(f"  {i.name:<31}{text}".rstrip())
    print("hemo-fmu scenarios --copy NAME DIR copies one out with the data files it reads, to edit it")
    return EXIT_DONE


def _copy_scenario(name, dest):
    """``hemo-fmu scenarios --copy NAME DIR``: the bundled input and every file it reads."""
    from ..catalog import copy_bundled, find_item
    item = find_item(name)
    written = copy_bundled(name, dest)
    main = written[0]
    command = {"scenario": "run", "openbf": "run", "study": "study", "system": "cosim"}[item.kind]
    print(f"{name}: copied {len(written)} file{'s' if len(written) != 1 else ''} into {dest} "
          f"({', '.join(str(Path(w).relative_to(Path(dest).expanduser())) for w in written)}); run it: "
          f"hemo-fmu {command} {main} --out DIR")
    return EXIT_DONE


def _add(sub, name, help, **kw):
    return sub.add_parser(name, help=help, description=help, epilog=EXAMPLES.get(name),
                          formatter_class=argparse.RawDescriptionHelpFormatter, **kw)


def cmd_doctor(args):
    """Say whether a Python can host the FMU (what it lacks, and the pip command)."""
    from ..fmu.doctor import diagnose
    ok, line = diagnose(args.fmu, args.python)
    print(line, file=sys.stdout if ok else sys.stderr)
    return 0 if ok else 1


def build_parser():
    from .. import __version__
    top_examples = "examples:\n" + "\n".join(
        line for k in ("run", "build", "cosim", "study") for line in EXAMPLES[k].splitlines()[1:2])
    parser = argparse.ArgumentParser(
        prog="hemo-fmu", description=__doc__, epilog=top_examples + "\n\n`hemo-fmu COMMAND --help` "
        "shows each command's options and examples.", formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"hemo-fmu {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    run = _add(sub, "run", "run a scenario (TOML or openBF YAML, a path or a bundled name) to a "
               "periodic state, or for a fixed time")
    run.add_argument("scenario", help="scenario file, or the name of a bundled one (hemo-fmu scenarios)")
    run.add_argument("--out", required=True, metavar="DIR",
                     help="output directory: new, empty, or a previous `run` result (replaced when "
                          "the new one is complete); anything else is refused")
    run.add_argument("--cycles", type=int, help="maximum number of cardiac cycles")
    run.add_argument("--plot", action="store_true", help="also write PNG figures")
    run.add_argument("--quiet", action="store_true", help="no progress lines")
    run.add_argument("--require-converged", action="store_true",
                     help="exit 1 when the run ends without reaching a periodic state")
    run.add_argument("--threads", type=int, metavar="N",
                     help="advance the vessels on N threads (default: the scenario's [run] "
                          "threads, 1); results are bit-identical for any N")
    run.set_defaults(func=cmd_run)
    build = _add(sub, "build", "package a scenario (or all bundled models) as FMI co-simulation "
                 "FMUs (native: nothing needed on the host)")
    build.add_argument("scenario", nargs="?", help="scenario file or bundled name")
    build.add_argument("-o", "--output", help="FMU path (or directory with --all, default ./fmus)")
    build.add_argument("--all", action="store_true", help="build the heart, Windkessel, venous "
                       "return and bundled tree FMUs (all of them or none)")
    build.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                       help="FMI version of the native FMUs (default 2)")
    build.add_argument("--python", action="store_true",
                       help="pythonfmu FMUs instead (FMI 2.0; the slave runs this package's code "
                            "in the host's Python, which needs numpy and scipy)")
    build.add_argument("--portable", action="store_true",
                       help="with --python: leave out the record of this machine's Python (no "
                            "path of this machine inside the FMU; hosts without Python then "
                            "need HEMO_FMU_LIBPYTHON and PYTHONPATH)")
    build.set_defaults(func=cmd_build)
    doctor = sub.add_parser("doctor", help="check that a Python (default this one) can host an FMU")
    doctor.add_argument("fmu")
    doctor.add_argument("--python", help="the host's Python executable")
    doctor.set_defaults(func=cmd_doctor)
    from .cosim import add_subcommands
    add_subcommands(sub, _add)  # hemo-fmu cosim SYSTEM.ssd, hemo-fmu ssp NAME|--all
    from .study import add_study_arguments, study_main
    study = _add(sub, "study", "run a parameter study (sweep, cohort, Sobol) on Dask")
    add_study_arguments(study)
    study.set_defaults(func=study_main)
    scen = _add(sub, "scenarios", "list the bundled scenarios, openBF models, systems and studies "
                "(each runs by name), or copy one out with its data files")
    scen.add_argument("--copy", nargs=2, metavar=("NAME", "DIR"),
                      help="copy the bundled NAME into the folder DIR with the files it reads "
                           "(waveform tables, a study's base), keeping their layout; refuses to "
                           "overwrite a file hemo-fmu did not write")
    scen.set_defaults(func=cmd_scenarios)
    return parser


def console_main():
    """Entry point of the ``hemo-fmu`` script and of ``python -m hemo_fmu``."""
    return _console_main(main)


def main(argv=None):
    args = build_parser().parse_args(argv)
    return run_command(args.func, args)
