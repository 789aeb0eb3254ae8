"""Errors a user can act on: each names where the problem is, what is wrong and the fix."""
from __future__ import annotations


class HemoError(Exception):
    """Base of the toolkit's errors; the CLI prints the message and exits non-zero."""


class ScenarioError(HemoError):
    """A scenario (or openBF model, waveform file) that cannot be run as written."""

    def __init__(self, source, field, problem, fix):
        self.source, self.field, self.problem, self.fix = str(source), field, problem, fix
        super().__init__(f"{source}: {field}: {problem}. Fix: {fix}")


class SimulationError(HemoError):
    """A run that failed: NaN, supersonic flow, a port or junction without a solution."""

    def __init__(self, message, time=None):
        self.time = time
        super().__init__(message)


class StepTooLongError(SimulationError, ValueError):
    """A step that a shorter one could complete: a flow held over the step drained a
    compartment (the volume moved is flow x step, so a shorter step moves less).  A unit's
    state is left unchanged.  Over FMI this is fmi2Discard, every other failure fmi2Error."""


class OutputError(HemoError):
    """An output path hemo-fmu must not write to (it would destroy what it did not write),
    or one it could not write (disk full, read-only)."""

    def __init__(self, path, problem, fix, option="--out"):
        self.path = str(path)
        where = f"{option} {path}" if option else str(path)
        super().__init__(f"{where}: {problem}. Fix: {fix}")


class WriteError(OutputError):
    """A result that could not be written while running (disk full, file too large, a
    read-only file system): not bad input, so the command exits 1 (hemo_fmu.cli.console)."""
