"""How a long computation reports its progress, below every user interface.

``Simulation.run`` and ``run_cosim`` take ``progress``: None (report nothing) or a
``Progress``, a callable ``progress(done, total, detail)`` called after each unit of work
(a cardiac cycle, a macro step): ``done`` of ``total`` units, ``detail`` a number worth
showing beside them (the cycle-to-cycle difference in mmHg) or None.  A progress object
may also have ``close()``, which the computation calls when it ends early (interrupted,
failed) so that a display can finish its line.

The command line's bar (``hemo_fmu.cli.console.ProgressBar``) is one such object; a test
passes a list's ``append`` wrapped in a lambda.  Nothing here draws or prints: the packages
that compute never decide what the user's terminal shows.
"""
from __future__ import annotations

from typing import Protocol


class Progress(Protocol):
    def __call__(self, done: int, total: int, detail: float | None) -> None:
        """``done`` of ``total`` units of work are complete."""


def close(progress) -> None:
    """Tell ``progress`` (if it wants to know) that the computation ended before the end."""
    finish = getattr(progress, "close", None)
    if callable(finish):
        finish()


def checked(progress, where: str):
    """``progress`` if it is None or callable, else a TypeError naming ``where``."""
    if progress is None or progress is False:
        return None
    if not callable(progress):
        raise TypeError(f"{where}: progress={progress!r} is not a callable progress(done, total, "
                        "detail). Fix: pass None, or e.g. hemo_fmu.cli.console.ProgressBar(name)")
    return progress


def count(n, noun: str, plural: str | None = None) -> str:
    """``n`` and ``noun`` as a line says them: "1 cycle", "2 cycles", "0 vessels" (``plural``
    for a noun whose plural is not noun + "s").  Every count hemo-fmu prints goes through it."""
    return f"{n} {noun if n == 1 else (plural or noun + 's')}"
