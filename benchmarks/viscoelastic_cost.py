"""CPU cost of the Kelvin-Voigt wall's implicit viscous term per cell-update.

Runs the single vessel (2500 cells) elastic and viscoelastic (single_vessel_visco.toml)
for the same simulated time with each integrator and reports the CPU time per
cell-update of both and of their difference (the viscous term: Hancock two
Crank-Nicolson half steps, AB2 one CNAB explicit/implicit pair).  Each run is done
once after a warm-up; CPU time (time.process_time), not wall.

    python benchmarks/viscoelastic_cost.py [--sim-time 0.5]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import os


from hemo_fmu import Simulation, load_scenario  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _cost(name, integrator, sim_time):
    model = load_scenario(SCENARIOS / f"{name}.toml")
    model.run.integrator = integrator
    model.run.cfl = 0.9 if integrator == "hancock" else 0.25
    sim = Simulation(model)
    sim.advance(1e-3)  # compile / warm up
    steps0 = sim.steps
    t0 = time.process_time()
    sim.advance(1e-3 + sim_time)
    cpu = time.process_time() - t0
    return cpu / ((sim.steps - steps0) * sim.layout.n_cells), sim.steps - steps0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-time", type=float, default=0.5, help="simulated seconds per run")
    args = parser.parse_args()
    for integrator in ("hancock", "ab2"):
        elastic, n = _cost("single_vessel", integrator, args.sim_time)
        visco, _ = _cost("single_vessel_visco", integrator, args.sim_time)
        print(f"{integrator:8s} {n} steps: elastic {elastic * 1e9:.1f} ns, viscoelastic "
              f"{visco * 1e9:.1f} ns per cell-update; viscous term {(visco - elastic) * 1e9:.1f} ns")


if __name__ == "__main__":
    main()
