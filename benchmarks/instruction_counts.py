"""Instructions per cell-stage update, counted by valgrind (callgrind), not timed.

Wall-clock figures need a quiet machine; instruction counts do not: the same code, inputs
and environment give the same count whatever else the machine runs.  This prints, for each
scenario, the instructions the kernel executes per time step and per cell-stage update,
from two runs of different length (the difference cancels the import, the cache load and
the set-up).  Use it to compare two versions of the code (e.g. before/after a refactoring):

    PYTHONPATH=<tree>/src python benchmarks/instruction_counts.py [scenario ...]

Needs valgrind; takes about a minute per scenario (the JIT code runs ~50x slower under it).
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ["cca", "aortic_bifurcation", "circle_of_willis"]
STEPS = (200, 1200)  # the two run lengths, in time steps

_RUN = """
import sys
from hemo_fmu import Simulation, load_scenario
m = load_scenario(sys.argv[1]); m.run.end_time = 100.0; m.run.integrator = sys.argv[3]
m.run.cfl = {"hancock": 0.9, "ab2": 0.25}[sys.argv[3]]
sim = Simulation(m)
sim.advance(2e-3)  # the first call: cache load, first steps
s0, dt = sim.steps, float(sim.clock[1])
sim.advance(sim.t + (int(sys.argv[2]) - 0.5) * dt)  # one call: no Python in the count
print(sim.steps - s0, sim.layout.n_cells)
"""


def _count(scenario: Path, steps: int, integrator: str) -> tuple[int, int, int]:
    """(instructions, steps taken, cells) of one run under callgrind."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        proc = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                               sys.executable, "-c", _RUN, str(scenario), str(steps), integrator],
                              capture_output=True, text=True, check=True,
                              env={**os.environ, "NUMBA_NUM_THREADS": "1"})
        taken, cells = (int(x) for x in proc.stdout.split())
        total = int(re.search(r"^summary:\s+(\d+)", out.read_text(), re.M).group(1))
    return total, taken, cells


def main(names):
    print(f"{'scenario':24s} {'integrator':10s} {'Ir/step':>12s} {'Ir/cell-stage':>14s}")
    for name in names or DEFAULT:
        scenario = ROOT / "scenarios" / f"{name}.toml"
        subprocess.run([sys.executable, "-c", _RUN, str(scenario), "10", "hancock"], check=True,
                       capture_output=True)  # warm the numba cache outside valgrind
        for integrator in ("hancock", "ab2"):
            (i1, s1, cells), (i2, s2, _) = (_count(scenario, n, integrator) for n in STEPS)
            per_step = (i2 - i1) / (s2 - s1)
            print(f"{name:24s} {integrator:10s} {per_step:12.0f} {per_step / cells:14.1f}",
                  flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
