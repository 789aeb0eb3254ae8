"""hemo-fmu: 1D pulse-wave blood flow in arterial networks, as FMI 2.0 co-simulation units.

Python API (the CLI is a thin shell over it)::

    from hemo_fmu import load_scenario, Simulation
    model = load_scenario("scenarios/cca.toml")
    result = Simulation(model).run()          # to a periodic state
    result.probe("mid", "P")                  # pressure [Pa] over the last cycle

The names of the API are loaded on first use (``__getattr__`` below): importing the package
does not import numpy, so a command that never runs the solver (``hemo-fmu --help``,
``scenarios``, ``cosim``) does not pay for it, and the command line can set up the process
(cli.console) before the solver's libraries are imported.
"""
from .errors import HemoError, ScenarioError, SimulationError

__version__ = "0.1.0"
__all__ = ["HemoError", "ScenarioError", "SimulationError", "load_model", "load_scenario", "RunResult",
           "Simulation", "__version__"]


def __getattr__(name):
    # each branch imports its module once; the name is then cached in the package's namespace
    if name == "load_model":
        from .load import load_model as value
    elif name == "load_scenario":
        from .scenario import load_scenario as value
    elif name == "RunResult":
        from .controller import RunResult as value
    elif name == "Simulation":
        from .simulation import Simulation as value
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
