"""Measure the CFL stability limits of MUSCL-minmod + Rusanov with each time integrator.

Two limits per integrator (hemo_fmu.integrators holds the accepted ones):
* linear: a 1e-15 relative change of a smooth inflow pulse must stay at round-off in A
  (a growing grid-scale mode shows as a difference far above it);
* blow-up: the bundled single vessel and CCA run without NaN/supersonic/collapse.
The accepted limit is lifted while measuring.

    python benchmarks/cfl_limit.py [hancock] [ab2]
"""
from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

from hemo_fmu import HemoError, integrators, load_scenario
from hemo_fmu.profiles import Linear
from hemo_fmu.model import (DISTAL, PROXIMAL, Blood, Model, Port, RunControls, Vessel,
                            Waveform)
from hemo_fmu.simulation import Simulation

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
CFLS = {"ab2": (0.20, 0.25, 0.26, 0.28, 0.30, 0.40, 0.50, 0.52, 0.54, 0.60),
        "hancock": (0.5, 0.8, 0.9, 0.95, 1.0, 1.05, 1.1, 1.2, 1.5)}
A0, BETA = 3.22e-4, 1.87e6


def _lift_limits():
    for name, method in list(integrators.INTEGRATORS.items()):
        integrators.INTEGRATORS[name] = dataclasses.replace(method, cfl_limit=10.0)


def perturbation_growth(integrator, cfl, n_cells=1200):
    """max |A(scale=1) - A(scale=1+1e-15)| after a smooth pulse, in units of eps A0."""
    def area(scale):
        t = np.linspace(0.0, 0.1, 20001)
        q = scale * 2e-5 * np.sin(math.pi * t / 0.1) ** 2
        wf = Waveform("table", times=np.append(t, 100.0), values=np.append(q, 0.0))
        vessel = Vessel("v", 0.75, n_cells, Linear.uniform(A0), Linear.uniform(BETA), gamma=2.0)
        model = Model("pulse", Blood(1060.0, 0.0), [vessel],
                      [Port("in", "v", PROXIMAL, "flow", waveform=wf),
                       Port("out", "v", DISTAL, "reflective", Rt=0.0)],
                      run=RunControls(cfl=cfl, integrator=integrator, end_time=0.15))
        sim = Simulation(model)
        sim.advance(0.15)
        return sim.A.copy()
    return float(np.abs(area(1.0) - area(1.0 + 1e-15)).max() / (np.finfo(float).eps * A0))


def runs_through(name, integrator, cfl):
    model = load_scenario(SCENARIOS / f"{name}.toml")
    model.run.integrator = integrator
    model.run.cfl = cfl
    try:
        sim = Simulation(model)
        sim.run(max_cycles=4) if model.run.end_time is None else sim.run()
    except HemoError as exc:
        return False, str(exc).split(" at ")[0]
    return True, "ok"


def measure(integrator):
    linear = blowup = None
    for cfl in CFLS[integrator]:
        try:
            growth = perturbation_growth(integrator, cfl)
        except HemoError as exc:  # the smooth pulse itself blew up
            print(f"{integrator:8s} CFL {cfl:.2f}: the smooth pulse fails ({str(exc).split(' at ')[0]})")
            break
        cases = [(name, *runs_through(name, integrator, cfl)) for name in ("single_vessel", "cca")]
        stable = all(ok for _, ok, _ in cases)
        print(f"{integrator:8s} CFL {cfl:.2f}: 1e-15 perturbation -> {growth:10.3g} eps*A0 "
              f"({'round-off' if growth < 1000 else 'GROWS'}); runs: "
              + ", ".join(f"{n} {'ok' if ok else 'FAILS (' + why + ')'}" for n, ok, why in cases),
              flush=True)
        if growth < 1000 and linear == (CFLS[integrator][CFLS[integrator].index(cfl) - 1]
                                        if cfl != CFLS[integrator][0] else None):
            linear = cfl
        if stable:
            blowup = cfl
        else:
            break
    return linear, blowup


if __name__ == "__main__":
    accepted = {n: m.cfl_limit for n, m in integrators.INTEGRATORS.items()}
    _lift_limits()
    for name in sys.argv[1:] or ("hancock", "ab2"):
        linear, blowup = measure(name)
        print(f"{name}: largest linearly stable CFL {linear}; largest CFL that runs through "
              f"{blowup}; accepted limit {accepted[name]}")
