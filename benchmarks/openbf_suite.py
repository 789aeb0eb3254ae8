"""openBF's own benchmark models, run the way openBF's harness runs them, beside its figures.

    python benchmarks/openbf_suite.py [--threads N] [--integrator NAME] [--repeats 3] [MODEL ...]

Each model (the openBF YAML files bundled in scenarios/data/) is run whole, in-process, to
its own convergence rule (``Simulation(load_openbf(path)).run()``), best of ``--repeats``
runs; compilation is excluded by a short warm-up run on a throwaway Simulation first.
Printed: our wall time beside openBF 2.8's published one (the minimum of 5 whole runs, one
thread, from openBF's benchmark/results/after_phase5_t1.json; its machine is not ours),
cells, cycles to the periodic state, time steps per cycle and wall time per cycle.
The circle of Willis has no published openBF figure.  adan56 is openBF's 77-segment body
network (ADAN56, Boileau et al. 2015), the largest model openBF's harness times.
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

DATA = Path(__file__).resolve().parents[1] / "scenarios" / "data"
MODELS = {
    "cca": (DATA / "boileau2015_cca" / "cca.yaml", 0.168),
    "ibif": (DATA / "boileau2015_ibif" / "ibif.yaml", 0.850),
    "circle_of_willis": (DATA / "alastruey2007_circle_of_willis" / "circle_of_willis.yaml", None),
    "adan56": (DATA / "boileau2015_adan56" / "adan56.yaml", 20.388),
}


def _load(path, threads, integrator):
    from hemo_fmu.integrators import INTEGRATORS
    from hemo_fmu.openbf import load_openbf
    model = load_openbf(path)
    model.run.threads = threads
    if integrator:
        model.run.integrator = integrator
        model.run.cfl = min(model.run.cfl, INTEGRATORS[integrator].cfl_limit)
    return model


def measure(name, threads=1, integrator=None, repeats=3):
    from hemo_fmu import Simulation
    path, openbf_s = MODELS[name]
    Simulation(_load(path, threads, integrator)).advance(1e-3)  # compile / load the cache
    best = None
    for _ in range(repeats):
        model = _load(path, threads, integrator)  # reading the model is part of the run
        wall = time.perf_counter()
        sim = Simulation(model)
        result = sim.run()
        wall = time.perf_counter() - wall
        if best is None or wall < best[0]:
            best = (wall, result, sim, model)
    wall, result, sim, model = best
    return dict(name=name, wall=wall, openbf=openbf_s, cells=sim.layout.n_cells,
                cycles=result.cycles, converged=result.converged,
                steps_per_cycle=result.steps / result.cycles, integrator=model.run.integrator,
                cfl=model.run.cfl, threads=threads)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", nargs="*", metavar="MODEL",
                        help=f"some of {', '.join(MODELS)} (default: all)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--integrator", default=None, help="default: the solver's default")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    # numpy's OpenBLAS threads spin on the second core after each call (the periodic run's
    # checks between cycles) and slow the core's threads: one thread, as hemo-fmu run sets
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    print(f"openBF benchmark models, {args.threads} thread(s), best of {args.repeats} whole runs")
    unknown = sorted(set(args.models) - set(MODELS))
    if unknown:
        parser.error(f"unknown model(s) {unknown}; choose from {list(MODELS)}")
    for name in args.models or list(MODELS):
        m = measure(name, args.threads, args.integrator, args.repeats)
        ref = f"{m['openbf']:.3f} s" if m["openbf"] else "  (none)"
        verdict = "" if not m["openbf"] else ("  faster" if m["wall"] <= m["openbf"] else "  SLOWER")
        print(f"{name:17s} hemo-fmu {m['wall']:7.3f} s   openBF {ref}{verdict}   "
              f"cells {m['cells']:5d}  cycles {m['cycles']:2d}"
              f"{'' if m['converged'] else ' (NOT converged)'}  steps/cycle "
              f"{m['steps_per_cycle']:8.0f}  per cycle {m['wall'] / m['cycles']:.3f} s  "
              f"({m['integrator']}, CFL {m['cfl']})", flush=True)


if __name__ == "__main__":
    main()
