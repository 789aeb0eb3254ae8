"""The console: what a hemo-fmu process shows and how it ends, in one place.

Every command of the CLI (``hemo-fmu ...``, ``python -m hemo_fmu``, ``python -m
hemo_fmu.cosim``, ``python -m hemo_fmu.study``) runs through ``run_command`` and
``console_main``, so all of them share

* the exit-code policy (``EXIT_*``, ``exit_code``): 0 done, 1 a run that failed while
  running, 2 bad input found before anything ran, 130 interrupted;
* the error line, ``hemo-fmu: error: <where>: <what>. Fix: <how>`` (``error_line``);
* signals: SIGTERM ends a command as Ctrl-C does (a KeyboardInterrupt), so that what is
  complete is written; the co-simulation master and the study driver narrow this further
  while FMUs or workers run (hemo_fmu.cosim.run, hemo_fmu.study.execute);
* the progress bar (``ProgressBar``, a ``hemo_fmu.progress.Progress``);
* how the process ends: always a normal interpreter exit with the exit code.  A process
  that hosted FMUs has freed them before (``Master.free`` in the co-simulation's
  ``finally``), so nothing is left for the interpreter's shutdown to trip over, and no
  code path cuts the shutdown short;
* the garbage collector's pace for a command (``GC_THRESHOLDS``, ``console_main``).

This module imports the subsystems; nothing below the CLI imports it.
"""
from __future__ import annotations

import gc
import math
import os
import signal
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

from ..errors import HemoError, SimulationError, WriteError

EXIT_DONE, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


def error_line(exc) -> str:
    return f"hemo-fmu: error: {exc}"


def exit_code(exc: HemoError) -> int:
    """1 for a run that failed while running (a result the disk refused included), 2 for
    bad input found before it."""
    from ..cosim.errors import CosimError
    from ..study.execute import StudyRunError
    if isinstance(exc, (SimulationError, CosimError, StudyRunError, WriteError)) and not getattr(exc, "bad_input", False):
        return EXIT_FAILED
    return EXIT_BAD_INPUT


def _sigterm_as_interrupt(signum, frame):
    raise KeyboardInterrupt


@contextmanager
def sigterm_as_interrupt():
    """Inside the block SIGTERM raises KeyboardInterrupt, as Ctrl-C does (main thread only,
    and only when nobody else handles SIGTERM already, e.g. a host that embeds us)."""
    previous = signal.getsignal(signal.SIGTERM)
    mine = previous in (signal.SIG_DFL, None) and threading.current_thread() is threading.main_thread()
    if mine:
        signal.signal(signal.SIGTERM, _sigterm_as_interrupt)
    try:
        yield
    finally:
        if mine:
            signal.signal(signal.SIGTERM, previous or signal.SIG_DFL)


def run_command(func, args, interrupted="hemo-fmu: interrupted; nothing complete to keep") -> int:
    """Run one parsed command ``func(args) -> exit code`` under the console's policy: a
    HemoError is one line on stderr and its exit code, Ctrl-C or SIGTERM the line
    ``interrupted`` and 130."""
    with sigterm_as_interrupt():
        try:
            return func(args)
        except HemoError as exc:
            print(error_line(exc), file=sys.stderr)
            return exit_code(exc)
        except RecursionError:
            # only a parser recurses this deep (5000 nested arrays in a TOML or YAML file;
            # the readers name it themselves, this covers every other reader of the input)
            print(f"hemo-fmu: error: {_input_of(args)}: file: is nested too deeply to read. Fix: "
                  "flatten its nested arrays or tables (a few levels are all hemo-fmu reads)",
                  file=sys.stderr)
            return EXIT_BAD_INPUT
        except KeyboardInterrupt:
            print(interrupted, file=sys.stderr)
            return EXIT_INTERRUPTED


def _input_of(args):
    """The input file a command was given (for a line about it), or the command."""
    for name in ("scenario", "system", "study"):
        if getattr(args, name, None):
            return getattr(args, name)
    return f"hemo-fmu {getattr(args, 'command', '')}".strip()


# A command first builds a large heap that lives until the process ends (the imported
# libraries: most of the objects it ever makes).  At the default pace
# (700, 10, 10) the collector walks that heap again and again while it is built, and once
# more at exit; together about a third of a short `hemo-fmu run` (benchmarks/startup.py).
# Young collections every 100k allocations instead still free a long run's cycles.
GC_THRESHOLDS = (100_000, 50, 100)


def console_main(main) -> int:
    """The exit code of ``main()`` for a console entry point (the process then ends with a
    normal interpreter exit).  A reader that leaves early (`hemo-fmu scenarios | head`) is
    not an error: the rest of stdout goes to the null device."""
    gc.set_threshold(*GC_THRESHOLDS)
    try:
        return main()
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_DONE
    finally:
        # The process ends next.  Freezing what is alive spares the interpreter's last full
        # collection of it at exit; atexit handlers, flushing and module teardown still run
        # (objects alive at exit were never promised a finalizer run: the command has closed
        # its files and freed its FMUs by now).
        gc.freeze()


def _clock(seconds):
    if not math.isfinite(seconds):
        return "?"
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class ProgressBar:
    """A one-line progress bar on stderr (a plain line per update when not a terminal), with
    the elapsed time and an estimate of the rest.  For a periodic run the estimate is an upper
    bound (the run stops as soon as it converges).  A ``hemo_fmu.progress.Progress``."""

    def __init__(self, label, stream=None, width=30, bound=False):
        stream = stream or sys.stderr
        self.label, self.stream, self.width, self.bound = label, stream, width, bound
        self.tty = stream.isatty()
        self.t0 = time.perf_counter()
        self._last_plain = -math.inf
        self._open = False  # a terminal line is drawn and not yet ended
        self._first = None  # (done, elapsed) at the first update: the first cycle includes
        # loading (or compiling) the solver, so the rate is measured from there on

    def __call__(self, done, total, diff):
        elapsed = time.perf_counter() - self.t0
        if self._first is None:
            self._first = (done, elapsed)
        d0, e0 = self._first
        # no estimate from the first update alone: it includes loading the solver
        left = (elapsed - e0) / (done - d0) * (total - done) if done > d0 else math.nan
        filled = int(self.width * done / total)
        bar = "#" * filled + "." * (self.width - filled)
        extra = "" if diff is None else f"  cycle-to-cycle {diff:.3g} mmHg"
        estimate = "" if done >= total or not math.isfinite(left) else \
            f", {'at most ' if self.bound else ''}{_clock(left)} left"
        line = f"{self.label} [{bar}] {done}/{total}{extra}  {_clock(elapsed)} elapsed{estimate}"
        if self.tty:
            self.stream.write("\r" + line + " " * 4 + ("\n" if done == total else ""))
            self._open = done != total
        elif done == total or elapsed - self._last_plain >= 5.0 or done == 1:
            # not a terminal (a log file): one line every 5 s at most
            self._last_plain = elapsed
            self.stream.write(line + "\n")
        self.stream.flush()

    def close(self):
        """End the terminal line of a bar that stopped before its total (converged early,
        interrupted, failed); nothing otherwise."""
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False

