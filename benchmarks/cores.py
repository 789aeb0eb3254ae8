"""The C core against the numba kernel it replaced, in one run: cell-stage rate on one
thread, two threads with the cores free, and two threads beside a CPU-bound process.

    python benchmarks/cores.py            (needs numba installed: the numba-era reference)

For each case the two cores advance the same model in turns (``ROUNDS`` times ``SPAN``
seconds of flow each, the fastest round counts: robust to the drift of a shared machine)
and their results are compared bit for bit.  Cell-stage updates per second = cells x
steps / wall.  Then the C core on sherwin55 and the circle of Willis: one thread against
two, alone and with one busy process (a Python loop) on the machine.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "2")

from hemo_fmu import Simulation, load_model  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
CASES = ("single_vessel", "cca", "sherwin55", "circle_of_willis",
         "scenarios/data/boileau2015_adan56/adan56.yaml")
ROUNDS, SPAN = 5, 0.1


def _model(name, threads=1):
    path = REPO / name if "/" in name else REPO / "scenarios" / f"{name}.toml"
    model = load_model(path)
    model.run.threads = threads
    return model


def _fastest(sims, span=SPAN, rounds=ROUNDS):
    """{key: fastest wall time per step}: the Simulations (each with its core) take turns."""
    best = {}
    for _ in range(rounds):
        for key, (sim, core) in sims.items():
            os.environ["HEMO_FMU_CORE"] = core
            t0, s0 = sim.t, sim.steps
            wall = time.perf_counter()
            sim.advance(t0 + span)
            per_step = (time.perf_counter() - wall) / (sim.steps - s0)
            best[key] = min(best.get(key, float("inf")), per_step)
    return best


def _started(name, core, threads=1):
    os.environ["HEMO_FMU_CORE"] = core
    sim = Simulation(_model(name, threads))
    sim.advance(0.01)  # numba: compile or load its cache; both: leave the first steps
    return sim


def compare_cores(name):
    sims = {core: (_started(name, core), core) for core in ("numba", "c")}
    best = _fastest(sims)
    a, b = sims["numba"][0], sims["c"][0]
    same = a.steps == b.steps and all((a.get_state()[k] == b.get_state()[k]).all()
                                      for k in ("A", "Q", "UbA", "UbQ", "pstate"))
    cells = a.layout.n_cells
    rate = {core: cells / best[core] for core in best}
    print(f"{Path(name).stem:18s} cells {cells:6d}  numba {rate['numba']:.3e}  C {rate['c']:.3e} "
          f"cell-stage updates/s  C/numba {rate['c'] / rate['numba']:.2f}x  "
          f"({1e6 * best['numba']:.1f} against {1e6 * best['c']:.1f} us/step; after "
          f"{a.t:.2f} s of flow the states are {'bit-identical' if same else 'DIFFERENT'})",
          flush=True)


def threads_speedup(name):
    sims = {n: (_started(name, "c", n), "c") for n in (1, 2)}
    used = sims[2][0].threads_used
    best = _fastest(sims)
    return best[1] / best[2], used


def main():
    print(f"cores: {os.cpu_count()}; each figure the fastest of {ROUNDS} alternating runs of "
          f"{SPAN} s of flow", flush=True)
    for name in CASES:
        compare_cores(name)
    for name in ("sherwin55", "circle_of_willis"):
        speedup, used = threads_speedup(name)
        print(f"{name}: C core, 2 threads ({used} used) against 1, cores free: {speedup:.2f}x",
              flush=True)
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.5)
        for name in ("sherwin55", "circle_of_willis"):
            speedup, _ = threads_speedup(name)
            print(f"{name}: C core, 2 threads against 1 beside a CPU-bound process: "
                  f"{speedup:.2f}x ({100 * (1 / speedup - 1):+.0f} % time)", flush=True)
    finally:
        busy.kill()


if __name__ == "__main__":
    main()
