"""The command line, on top of everything: ``hemo-fmu run | build | cosim | ssp | study |
doctor | scenarios``.

* ``commands``: the parser and the ``run``, ``build``, ``doctor`` and ``scenarios`` commands;
* ``cosim``: the ``cosim`` and ``ssp`` commands (also ``python -m hemo_fmu.cosim``);
* ``study``: the ``study`` command (also ``python -m hemo_fmu.study``);
* ``console``: what every command shares: exit codes, the error line, signals, the progress
  bar, how the process ends.

The package imports the subsystems (scenario, simulation, fmu, cosim, systems, study);
none of them imports it (tests/test_layers.py checks this on the import graph).
"""
from .commands import build_parser, console_main, main
from .console import (EXIT_BAD_INPUT, EXIT_DONE, EXIT_FAILED, EXIT_INTERRUPTED, ProgressBar,
                      error_line, exit_code)

__all__ = ["main", "console_main", "build_parser", "ProgressBar", "error_line", "exit_code",
           "EXIT_DONE", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_INTERRUPTED"]
