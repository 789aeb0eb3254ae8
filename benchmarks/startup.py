"""Start-up time of `hemo-fmu run scenarios/cca.toml --out DIR` (no --plot).

Prints, each the best of N fresh processes (after one warm-up run, which writes Python's
bytecode caches):
* the whole command, from process start to exit (wall, and the CPU time of that process),
  beside the 1.0 s target;
* its parts, each in a process of its own: the interpreter alone, the imports of the
  `run` command, and those imports plus the first call of the solver core (loading its
  library, a steady start and a few steps);
* `hemo-fmu --help` (a command that never runs the solver).

    python benchmarks/startup.py [N]         # N = 5
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CCA = Path(__file__).resolve().parent.parent / "scenarios" / "cca.toml"
TARGET_S = 1.0

# the modules `hemo-fmu run` imports before it runs (hemo_fmu.cli.commands.cmd_run)
IMPORTS = ("import hemo_fmu.cli\n"
           "from hemo_fmu.cost import check_run_cost\n"
           "from hemo_fmu.outputs import check_output_dir, clean_leftovers\n"
           "from hemo_fmu.paths import resolve_input\n"
           "from hemo_fmu.results import write_results\n"
           "from hemo_fmu.simulation import Simulation\n")
FIRST_DISPATCH = IMPORTS + (f"from hemo_fmu.load import load_model\n"
                            f"Simulation(load_model({str(CCA)!r}, 'startup')).advance(1e-4)\n")


def as_command(body):
    """A script that runs ``body`` as ``run`` runs its code (hemo_fmu.cli: the command line's
    garbage-collector settings, OpenBLAS's thread count), so that the parts add up to the whole."""
    indented = "".join(f"    {line}\n" for line in body.splitlines())
    return ("import sys\nfrom hemo_fmu.cli.commands import one_blas_thread\n"
            "from hemo_fmu.cli.console import console_main\n"
            f"def main():\n    one_blas_thread()\n{indented}    return 0\nsys.exit(console_main(main))\n")


def timed(argv, cwd):
    """(wall, CPU user+sys) of one process from start to exit."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed:\n{proc.stderr.read().decode()}")
    proc.stderr.close()
    return wall, usage.ru_utime + usage.ru_stime


def best(argv, cwd, n):
    """The fastest of n runs (by wall time): (wall, its CPU time)."""
    return min(timed(argv, cwd) for _ in range(n))


def main(n=5):
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        run = [py, "-m", "hemo_fmu", "run", str(CCA), "--out", str(Path(tmp) / "cca"), "--quiet"]
        t0 = time.perf_counter()
        subprocess.run(run, cwd=tmp, check=True, stdout=subprocess.DEVNULL)  # bytecode caches
        warm = time.perf_counter() - t0
        print(f"warm-up run: {warm:.2f} s")
        parts = [("interpreter alone (python -c pass)", [py, "-c", "pass"]),
                 ("imports of the run command", [py, "-c", as_command(IMPORTS)]),
                 ("imports + the core's first call", [py, "-c", as_command(FIRST_DISPATCH)]),
                 ("hemo-fmu --help", [py, "-m", "hemo_fmu", "--help"])]
        print(f"best of {n} processes, wall (CPU user+sys of that process):")
        for label, argv in parts:
            wall, cpu = best(argv, tmp, n)
            print(f"  {label:<38} {wall:6.3f} s  ({cpu:.3f} s CPU)")
        wall, cpu = best(run, tmp, n)
        verdict = "meets" if wall <= TARGET_S else "MISSES"
        print(f"  {'hemo-fmu run scenarios/cca.toml':<38} {wall:6.3f} s  ({cpu:.3f} s CPU)  "
              f"target {TARGET_S:.1f} s: {verdict}")
        if os.environ.get("PYTHONDONTWRITEBYTECODE"):
            print("(PYTHONDONTWRITEBYTECODE is set: a package without .pyc files is compiled to "
                  "bytecode in every process)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
