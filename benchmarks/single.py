"""Speed of the solver core on one core: single_vessel and cca at about 1 mm cells.

Prints, per case and time integrator: cells, time steps per cardiac cycle, wall time per
cycle and cell-stage updates per second (cells x steps / wall: both integrators evaluate
the fluxes once per step).  A warm-up advance runs first.  The single vessel is a transient run with no cardiac cycle:
its "cycle" is one second of simulated time.

    python benchmarks/single.py
"""
from __future__ import annotations

import os
import time
from pathlib import Path

# numpy's OpenBLAS threads spin on the second core after each call (the periodic run's
# checks between cycles) and slow the core's threads: one thread, as hemo-fmu run sets
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from hemo_fmu import Simulation, load_scenario  # noqa: E402
from hemo_fmu.integrators import INTEGRATORS  # noqa: E402

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
TARGET_CCA_S_PER_CYCLE = 0.1


def measure(name, integrator="hancock", repeats=3):
    model = load_scenario(SCENARIOS / f"{name}.toml")
    model.run.integrator = integrator
    model.run.cfl = INTEGRATORS[integrator].default_cfl
    period = model.run.period if model.run.end_time is None else 1.0
    sim = Simulation(model)
    sim.advance(0.02)  # compile (or load the cache) and leave the start-up transient
    best = None
    for _ in range(repeats):
        t0, s0 = sim.t, sim.steps
        wall = time.perf_counter()
        sim.advance(t0 + period)
        wall = time.perf_counter() - wall
        steps = sim.steps - s0
        if best is None or wall < best[0]:
            best = (wall, steps)
    wall, steps = best
    cells = sim.layout.n_cells
    dz = model.vessels[0].length / model.vessels[0].n_cells
    print(f"{name:14s} {integrator:8s} CFL {model.run.cfl:4.2f} cells {cells:6d} "
          f"(dz = {dz * 1e3:.2f} mm)  steps/cycle {steps:7d}  wall/cycle {wall:.4f} s  cell-stage updates/s {cells * steps / wall:.3e}  "
          f"({1e6 * wall / steps:.2f} us/step)")
    return wall


if __name__ == "__main__":
    print(f"hemo-fmu solver core, one core, best of 3 (period: cca 1.1 s; single_vessel 1 s simulated)")
    walls = {}
    for integrator in INTEGRATORS:
        measure("single_vessel", integrator)
        walls[integrator] = measure("cca", integrator)
    wall = walls["hancock"]
    verdict = "meets" if wall <= TARGET_CCA_S_PER_CYCLE else "MISSES"
    print(f"target: cca <= {TARGET_CCA_S_PER_CYCLE} s per cycle -> {verdict} ({wall:.4f} s)")
