"""Cycles to the periodic state from rest and from the steady mean state, for every bundled model.

Not a timing benchmark: it counts the cycles that ``Simulation.run`` needs to pass each
model's own periodicity test (max RMSE of pressure between successive cycles, at every probe
and vessel midpoint, below the model's tolerance), once per initial state, and prints a
table.  The runs are whole periodic runs, so it takes minutes of CPU; name models on the
command line to run only those (a path, or a scenario/openBF file name such as ``cca.toml``).

    python benchmarks/cycles_to_periodic.py [--reference] [MODEL ...]

``--reference`` also runs each model to a tight periodic state (tolerance / 100) and prints
how far each start's result lies from it (the periodicity test bounds the change between
cycles, not the distance to the periodic state).
"""
from __future__ import annotations

import copy
import sys
from pathlib import Path

import numpy as np

from hemo_fmu import Simulation, load_scenario
from hemo_fmu.load import load_model
from hemo_fmu.physics import MMHG

REPO = Path(__file__).resolve().parents[1]
INITIAL_STATES = ("rest", "mean")


def periodic_models():
    """Every bundled TOML scenario with a periodic run, then every openBF YAML."""
    tomls = [p for p in sorted((REPO / "scenarios").glob("*.toml"))
             if not p.name.startswith("study_") and load_scenario(p).run.end_time is None]
    return tomls + sorted((REPO / "scenarios" / "data").glob("*/*.yaml"))


def run_from(model, initial, tolerance_factor=1.0, max_cycles=None):
    m = copy.deepcopy(model)
    m.run.initial = initial
    m.run.tolerance_mmHg *= tolerance_factor
    return Simulation(m).run(max_cycles=max_cycles)


def max_difference_mmHg(a, b):
    """Largest RMSE [mmHg] over the probes between two runs' last-cycle pressures."""
    pa, pb = a.samples[:-1, :, 0] / MMHG, b.samples[:-1, :, 0] / MMHG
    return float(np.max(np.sqrt(np.mean((pa - pb) ** 2, axis=0)))) if pa.size else float("nan")


def main(argv):
    reference = "--reference" in argv
    argv = [a for a in argv if a != "--reference"]
    models = periodic_models()
    if argv:
        models = [m for m in models if m.name in argv or str(m) in argv or m.stem in argv]
    header = (f"{'model':<32} {'tol mmHg':>8} {'rest':>6} {'mean':>6} "
              f"{'rest vs mean [mmHg]':>20}" + (f" {'rest vs ref':>12} {'mean vs ref':>12}"
                                                 if reference else ""))
    print(header)
    print("-" * len(header))
    for path in models:
        model = load_model(path)
        results = {k: run_from(model, k) for k in INITIAL_STATES}
        cells = [f"{r.cycles}{'' if r.converged else '*'}" for r in results.values()]
        line = (f"{str(path.relative_to(REPO / 'scenarios')):<32} {model.run.tolerance_mmHg:>8.3g} "
                f"{cells[0]:>6} {cells[1]:>6} "
                f"{max_difference_mmHg(results['rest'], results['mean']):>20.3g}")
        if reference:
            ref = run_from(model, "mean", tolerance_factor=0.01, max_cycles=100)
            line += "".join(f" {max_difference_mmHg(results[k], ref):>12.3g}" for k in INITIAL_STATES)
            line += "" if ref.converged else " (reference not converged)"
        print(line, flush=True)
    print("cycles: to pass the model's own periodicity test; * = not periodic within max_cycles;")
    print("differences: max over the probes of the RMSE between last-cycle pressures")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
