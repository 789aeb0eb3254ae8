"""The time integrators of the MUSCL-minmod + Rusanov scheme and their CFL limits.

This is the one place that knows each integrator's stability limit; the scenario
reader, the openBF import, the tree FMU and the simulation all ask here.

* ``hancock`` (default): MUSCL-Hancock, a one-step predictor-corrector. Each cell's
  reconstructed edge states are advanced half a step with the cell's own flux
  difference and source, the Rusanov fluxes of those time-centred states update the
  cells. Second order in space and time with one flux evaluation per step; for
  linear advection with minmod slopes it is TVD up to Courant number 1. Measured on
  the full scheme (benchmarks/cfl_limit.py): a 1e-15 perturbation stays at round-off
  up to CFL 1.0 and grows at 1.05, a smooth pulse blows up at 1.1; 0.9 keeps a margin.
* ``ab2``: the method reference's second-order Adams-Bashforth on the semi-discrete
  rates (started by one Heun step). Where minmod picks the upwind slope the scheme is
  locally semi-discrete Beam-Warming, whose grid-scale eigenvalue is -4 c/dz, and AB2
  is stable on the negative real axis only for lambda dt >= -1: CFL <= 0.25. Above
  it round-off grows into a limiter-clipped sawtooth and the observed order drops;
  the run itself blows up only above CFL 0.52.
"""
from __future__ import annotations

from dataclasses import dataclass

from .rows import INT_AB2, INT_HANCOCK


@dataclass(frozen=True)
class Integrator:
    name: str
    code: int  # the kernel's integrator code (kernel.INT_*)
    cfl_limit: float  # largest accepted Courant number (measured)
    default_cfl: float
    summary: str


# The core's codes come from rows.py, which imports nothing (reading a scenario does not
# compile anything).
INTEGRATORS = {
    "hancock": Integrator("hancock", INT_HANCOCK, 0.9, 0.9, "MUSCL-Hancock predictor-corrector"),
    "ab2": Integrator("ab2", INT_AB2, 0.25, 0.25, "Adams-Bashforth 2 (Heun start)"),
}
DEFAULT_INTEGRATOR = "hancock"


def integrator(name: str) -> Integrator:
    """The integrator called ``name``; KeyError names the choices."""
    try:
        return INTEGRATORS[name]
    except KeyError:
        raise KeyError(f"unknown integrator {name!r}; choose one of {sorted(INTEGRATORS)}") from None


def cfl_problem(name: str, cfl) -> str | None:
    """Why ``cfl`` is not acceptable for integrator ``name`` (None when it is)."""
    lim = integrator(name).cfl_limit
    if not (isinstance(cfl, (int, float)) and 0.0 < cfl <= lim):
        return (f"cfl = {cfl!r} is outside (0, {lim}], the measured stability range of "
                f"integrator {name!r}")
    return None


def cfl_fix(name: str) -> str:
    """How to fix a refused cfl of integrator ``name`` (the 'Fix:' of every CFL error)."""
    method = integrator(name)
    fix = f"set cfl <= {method.cfl_limit} (default {method.default_cfl})"
    best = max(INTEGRATORS.values(), key=lambda m: m.cfl_limit)
    if best.name != name:
        fix += f', or use integrator = "{best.name}" (limit {best.cfl_limit})'
    return fix
