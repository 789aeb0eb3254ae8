"""The cost of one macro step of the three-FMU system the FMU tests use (heart FMU -> one-vessel
tree FMU -> Windkessel FMU through fmpy, Gauss-Seidel, tree first), against the same three
units coupled in process without FMI.

    python benchmarks/fmu_step_overhead.py [--seconds T] [--step H]

Builds the FMUs into a temporary folder from tests/support/fmus.py's scenario, runs each
coupling once to load the compiled solver, then T seconds (default 0.4) at macro step H
(default 1 ms) and prints the wall time per macro step of each and their ratio.  A figure
for the report, measured on a quiet machine; nothing here asserts a speed.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from support.fmus import run_fmu_system, run_in_process, write_scenario  # noqa: E402


def per_step(run, seconds, step) -> float:
    """Wall seconds per macro step of ``run(T=seconds, h=step)``."""
    t0 = time.perf_counter()
    run(T=seconds, h=step)
    return (time.perf_counter() - t0) / round(seconds / step)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=0.4, help="simulated time [s] (default 0.4)")
    parser.add_argument("--step", type=float, default=1.0e-3, help="macro step [s] (default 1e-3)")
    args = parser.parse_args(argv)
    from hemo_fmu.fmu import build_all

    with tempfile.TemporaryDirectory(prefix="hemo_fmu_overhead_") as tmp:
        folder = Path(tmp)
        scenario = write_scenario(folder)
        fmus = {p.stem: p for p in build_all(folder, scenarios=[scenario])} | {"scenario": scenario}
        fmi = lambda T, h: run_fmu_system(fmus, T=T, h=h)  # noqa: E731
        direct = lambda T, h: run_in_process(scenario, T=T, h=h)  # noqa: E731
        for run in (fmi, direct):  # the first run of each loads the compiled solver
            run(T=10 * args.step, h=args.step)
        t_fmi = per_step(fmi, args.seconds, args.step)
        t_direct = per_step(direct, args.seconds, args.step)
    print(f"per macro step of {args.step:g} s over {args.seconds:g} s: 3 FMUs via fmpy "
          f"{t_fmi * 1e6:.0f} us, the same units in process {t_direct * 1e6:.0f} us "
          f"(ratio {t_fmi / t_direct:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
