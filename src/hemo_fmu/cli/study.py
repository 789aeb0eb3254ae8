"""The ``hemo-fmu study`` command: a thin shell over ``run_study``.

Wiring into hemo_fmu.cli.commands::

    from .study import add_study_arguments, study_main
    p = subparsers.add_parser("study", help="run a parameter study on Dask")
    add_study_arguments(p)
    p.set_defaults(func=study_main)        # study_main(args) -> exit code

``python -m hemo_fmu.study STUDY.toml --out DIR`` runs the same command.
"""
from __future__ import annotations

import argparse
import sys

from ..errors import HemoError, ScenarioError
from .console import EXIT_DONE, EXIT_FAILED, EXIT_INTERRUPTED, error_line, exit_code, sigterm_as_interrupt


def add_study_arguments(parser):
    parser.add_argument("study", help="study file (TOML), or the name of a bundled one")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="results directory: new, empty, or this study's earlier results "
                             "(rerunning with the same DIR resumes the study); anything else is refused")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N", default=None,
                       help="start a local Dask cluster of N worker processes (default and at most: "
                            "one per usable core; 0 = no Dask, run in this process)")
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="use the running Dask scheduler at ADDRESS: tls://host:port with the "
                            "--tls-* certificates, or tcp://127.0.0.1:port on this machine.  The "
                            "cluster runs code in this process: it must be trusted")
    tls = parser.add_argument_group("TLS for --scheduler tls://... (PEM files)")
    tls.add_argument("--tls-ca-file", metavar="PEM", default=None,
                     help="the CA certificate that signed the scheduler's certificate")
    tls.add_argument("--tls-cert", metavar="PEM", default=None, help="this client's certificate")
    tls.add_argument("--tls-key", metavar="PEM", default=None,
                     help="this client's private key (if not inside --tls-cert)")
    parser.add_argument("--insecure", action="store_true",
                        help="allow a plain tcp:// scheduler on another machine (unencrypted, "
                             "unauthenticated: only on a network where every machine is trusted)")
    parser.add_argument("--plot", action="store_true", help="write feature histograms and Sobol' bar charts (PNG)")
    parser.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    parser.add_argument("--max-samples", type=int, metavar="K", default=None,
                        help="run at most K of the missing samples, then stop (the rest on the next run)")
    return parser


def study_main(args) -> int:
    """Run the study of parsed ``args``; returns the exit code: 0 when every sample has a
    result (also when some failed), 1 when samples remain to run (--max-samples, lost
    workers) or the cluster failed, 2 on bad input (study file, options, --out), 130 when
    interrupted.  Every error is one line on stderr."""
    from ..filetypes import require_kind
    from ..paths import resolve_input
    from ..study.execute import run_study
    try:
        if args.workers is not None and args.workers < 0:
            raise ScenarioError("hemo-fmu study", "--workers", f"{args.workers} is negative",
                                "give 0 (no Dask) or a number of worker processes")
        study = resolve_input(args.study)
        require_kind(study, "hemo-fmu study", ("study",), "a study file (a TOML file with a [study] table)")
        tls = {"tls_ca_file": args.tls_ca_file, "tls_cert": args.tls_cert, "tls_key": args.tls_key}
        if args.scheduler is None and (any(tls.values()) or args.insecure):
            raise ScenarioError("hemo-fmu study", "--tls-*/--insecure", "they apply to --scheduler only",
                                "give --scheduler ADDRESS, or leave them out for a local cluster")
        from ..outputs import check_output_dir, writing
        # one writer per output: a second study (or run, cosim) into --out refuses at once,
        # naming this one's pid, before it writes anything
        with writing(args.out, "hemo-fmu study", lambda: check_output_dir(args.out, "study")):
            table = run_study(study, args.out, workers=args.workers, scheduler=args.scheduler,
                              plot=args.plot, progress=args.progress, max_samples=args.max_samples,
                              tls=tls, insecure=args.insecure)
    except KeyboardInterrupt:
        print(f"\nhemo-fmu: interrupted; finished samples are kept in {args.out}: "
              "run the same command again to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    except HemoError as exc:
        print(error_line(exc), file=sys.stderr)
        return exit_code(exc)
    return EXIT_DONE if table.complete else EXIT_FAILED


def main(argv=None) -> int:
    """``python -m hemo_fmu.study``: the ``study`` command without the rest of the CLI."""
    parser = argparse.ArgumentParser(prog="hemo-fmu study", description="Run a parameter study on Dask.")
    add_study_arguments(parser)
    args = parser.parse_args(argv)
    with sigterm_as_interrupt():
        return study_main(args)
