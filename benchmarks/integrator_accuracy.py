"""Error against wall time for both time integrators: which one reaches an accuracy soonest.

    python benchmarks/integrator_accuracy.py [cca] [aortic_bifurcation]

For each scenario, a reference periodic state is computed once (MUSCL-Hancock, cells of
0.125 mm, CFL 0.45: finer in space and time than every case below).  Then each integrator
runs at its default CFL on cells of 2, 1, 0.5 and 0.25 mm; printed per run: the RMS error
of the last cycle's pressure over every probe against the reference [mmHg], the wall time
of one cycle (the last one, compile excluded) and the CPU time of that cycle.  The
integrator whose error-vs-time curve lies lower is the better default.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path


import numpy as np  # noqa: E402

from hemo_fmu import Simulation, load_scenario  # noqa: E402
from hemo_fmu.integrators import INTEGRATORS  # noqa: E402
from hemo_fmu.physics import MMHG  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
CELL_SIZES = (2e-3, 1e-3, 0.5e-3, 0.25e-3)
REFERENCE = ("hancock", 0.125e-3, 0.45)


def periodic(name, integrator, cell_size, cfl=None):
    """The last cycle's probe pressures [mmHg] and the wall/CPU time of that cycle."""
    model = load_scenario(SCENARIOS / f"{name}.toml")
    model.run.integrator = integrator
    model.run.cfl = cfl or INTEGRATORS[integrator].default_cfl
    model.run.tolerance_mmHg = min(model.run.tolerance_mmHg, 0.01)
    model.run.max_cycles = 40
    for v in model.vessels:
        v.n_cells = max(2, int(round(v.length / cell_size)))
    sim = Simulation(model)
    sim.advance(1e-4)  # compile (or load the cache)
    laps = []

    def lap(done, total, diff):
        laps.append((time.perf_counter(), time.process_time()))

    laps.append((time.perf_counter(), time.process_time()))
    result = sim.run(progress=lap)
    wall = laps[-1][0] - laps[-2][0]
    cpu = laps[-1][1] - laps[-2][1]
    p = result.samples[:, :, 0] / MMHG
    return p, wall, cpu, sim.layout.n_cells, result.steps_last_window


def main(names):
    print("error = RMS over probes and the last cycle of P - P_reference [mmHg]; one core")
    for name in names:
        ref, *_ = periodic(name, *REFERENCE)
        print(f"{name}: reference {REFERENCE[0]} at {REFERENCE[1] * 1e3} mm, CFL {REFERENCE[2]}")
        for integrator in INTEGRATORS:
            for dz in CELL_SIZES:
                p, wall, cpu, cells, steps = periodic(name, integrator, dz)
                err = float(np.sqrt(np.mean((p - ref) ** 2)))
                print(f"  {integrator:8s} dz {dz * 1e3:5.2f} mm  cells {cells:5d}  steps/cycle "
                      f"{steps:7d}  error {err:9.4f} mmHg  wall/cycle {wall:7.3f} s  "
                      f"cpu/cycle {cpu:7.3f} s", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or ["cca", "aortic_bifurcation"])
