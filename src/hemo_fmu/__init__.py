"""hemo-fmu: 1D pulse-wave blood flow in arterial networks, as FMI 2.0 co-simulation units.

Python API (the CLI is a thin shell over it)::

    from hemo_fmu import load_scenario, Simulation
    model = load_scenario("scenarios/cca.toml")
    result = Simulation(model).run()          # to a periodic state
    result.probe("mid", "P")                  # pressure [Pa] over the last cycle
"""
if __name__ != "hemo_fmu":
    # an FMU's private copy of the package: cache its compiled kernels in a stable folder
    # (before any numba function is defined; see hemo_fmu.numba_cache)
    from .numba_cache import cache_privately

    cache_privately(__name__, __path__[0])
from .errors import HemoError, ScenarioError, SimulationError  # noqa: E402
from .load import load_model  # noqa: E402
from .scenario import load_scenario  # noqa: E402
from .simulation import RunResult, Simulation  # noqa: E402

__version__ = "0.1.0"
__all__ = ["HemoError", "ScenarioError", "SimulationError", "load_model", "load_scenario", "RunResult",
           "Simulation", "__version__"]
