"""Speed and periodic state of the bundled networks: both integrators, one and two threads.

    python benchmarks/networks.py [sherwin55] [circle_of_willis] [aortic_bifurcation]

Resolution: the scenario files' own, cells of 1 mm (cell_size = 1e-3; vessels shorter
than a few mm keep at least 3 cells), each integrator's default CFL (printed).  Each
network runs with each integrator on one thread, then with the default integrator on
two threads.  The 2-thread speed-up is printed twice: the ratio of those runs' median
wall times per cycle, and the ratio of the best cycles of a one-thread and a two-thread
run that take turns (paired_speedup: robust to the drift of a shared machine), beside
what two threads give two independent single-vessel runs just before and after
(two_core_ceiling: a shared virtual machine's two cores may be one physical core).

For sherwin55 and circle_of_willis it prints the number of cells, time steps per cardiac
cycle, wall time per cycle, cell-updates per second (cells x steps / wall, the median over
the cycles run, robust to a passing load spike on a shared machine), the cycles to the
scenario's periodic-state tolerance and the last cycle's systolic/diastolic pressure at v1
(ascending aorta midpoint), and, for each integrator, the network's cell-stage update rate
over the single vessel's, measured in alternating runs; for aortic_bifurcation the cycles
to its 0.05 mmHg tolerance.
Compile time is excluded: a warm-up run of a few steps on a throwaway Simulation comes first.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

# numpy's OpenBLAS threads spin on the second core after each call (the periodic run's
# checks between cycles) and slow the core's threads: one thread, as hemo-fmu run sets
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from hemo_fmu import Simulation, load_scenario  # noqa: E402
from hemo_fmu.integrators import DEFAULT_INTEGRATOR, INTEGRATORS  # noqa: E402
from hemo_fmu.physics import MMHG  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
NETWORKS = ("sherwin55", "circle_of_willis")


def _warm_up(model):
    sim = Simulation(model)
    sim.advance(20 * 1e-5)


def measure(name, integrator=DEFAULT_INTEGRATOR, threads=1, max_cycles=None):
    model = load_scenario(SCENARIOS / f"{name}.toml")
    model.run.integrator = integrator
    model.run.cfl = INTEGRATORS[integrator].default_cfl
    model.run.threads = threads
    _warm_up(model)
    sim = Simulation(model)
    stamps = [(time.perf_counter(), 0)]

    def lap(cycle, total, diff):  # called after every cycle
        stamps.append((time.perf_counter(), sim.steps))

    result = sim.run(max_cycles=max_cycles, progress=lap)
    walls = np.diff([t for t, _ in stamps])
    steps = np.diff([n for _, n in stamps])
    cells = sim.layout.n_cells
    p_v1 = result.probe(result.probe_names[0], "P") / MMHG
    return dict(name=name, integrator=integrator, threads=threads, cfl=model.run.cfl,
                cells=cells, steps_per_cycle=float(np.mean(steps)),
                wall_per_cycle=float(np.median(walls)), wall_min=float(np.min(walls)),
                updates_per_s=float(np.median(cells * steps / walls)),
                cycles=result.cycles, converged=result.converged, tolerance=model.run.tolerance_mmHg,
                difference=result.cycle_difference_mmHg, probe=result.probe_names[0],
                systolic=float(p_v1.max()), diastolic=float(p_v1.min()))


def _started(name, integrator, threads=1, t=0.02):
    """A Simulation of scenario ``name`` advanced to ``t`` (compiled or loaded from the
    cache, and past the first transient)."""
    model = load_scenario(SCENARIOS / f"{name}.toml")
    model.run.integrator = integrator
    model.run.cfl = INTEGRATORS[integrator].default_cfl
    model.run.threads = threads
    sim = Simulation(model)
    sim.advance(t)
    return sim


def _fastest_steps(sims, span, rounds=5):
    """Seconds per time step of each Simulation in ``sims`` (a dict): the Simulations take
    turns advancing ``span`` seconds, ``rounds`` times each, and the fastest turn counts."""
    best = {key: float("inf") for key in sims}
    for _ in range(rounds):
        for key, sim in sims.items():
            t0, steps0 = sim.t, sim.steps
            wall = time.perf_counter()
            sim.advance(t0 + span)
            wall = time.perf_counter() - wall
            best[key] = min(best[key], wall / (sim.steps - steps0))
    return best


def paired_speedup(name, threads=2, rounds=5):
    """2-thread speed-up from alternating one-cycle runs: a one-thread and a two-thread
    Simulation of the same model take turns advancing one period, ``rounds`` times each,
    and the fastest cycle of each counts.  On a shared virtual machine the second core's
    speed drifts from minute to minute (measured: the same threaded run took 29 or 41 us
    per step on the circle of Willis, from one process to the next), so runs measured
    minutes apart can disagree by 30 %; taking turns and the best of each filters that."""
    sims = {n: _started(name, DEFAULT_INTEGRATOR, n, t=0.01) for n in (1, threads)}
    best = _fastest_steps(sims, sims[1].model.run.period, rounds)
    return best[1] / best[threads], best


def two_core_ceiling(rounds=3, span=2.0):
    """What two threads can give here and now: two independent single-vessel simulations
    advanced one after the other against side by side on two Python threads (the core
    runs without the GIL), best of ``rounds`` each: the solver's own kind of work with
    nothing shared.  On this project's virtual machine it is 1.9-2x when its two virtual
    cores sit on two physical cores and 1.1-1.45x in the hours when they share one (their
    vector units), which caps every threaded run alike."""
    import threading
    sims = [_started("single_vessel", DEFAULT_INTEGRATOR, 1, t=0.01) for _ in range(2)]

    def advance(sim):
        sim.advance(sim.t + span)

    best = {}
    for _ in range(rounds):
        wall = time.perf_counter()
        for sim in sims:
            advance(sim)
        best[1] = min(best.get(1, float("inf")), time.perf_counter() - wall)
        workers = [threading.Thread(target=advance, args=(sim,)) for sim in sims]
        wall = time.perf_counter()
        for w in workers:
            w.start()
        for w in workers:
            w.join()
        best[2] = min(best.get(2, float("inf")), time.perf_counter() - wall)
    return best[1] / best[2]


def paired_rate_ratio(name, integrator, rounds=5, span=0.1):
    """The network's cell-stage update rate over the single vessel's (single_vessel.toml,
    2,500 cells), from alternating runs: the two Simulations take turns advancing ``span``
    seconds, ``rounds`` times each, and the fastest of each counts (see paired_speedup)."""
    sims = {key: _started(key, integrator) for key in (name, "single_vessel")}
    best = _fastest_steps(sims, span, rounds)
    rates = {key: sim.layout.n_cells / best[key] for key, sim in sims.items()}
    return rates[name] / rates["single_vessel"], rates


def _report(m):
    state = (f"periodic after {m['cycles']} cycles (max RMSE {m['difference']:.3g} mmHg < "
             f"{m['tolerance']} mmHg)" if m["converged"] else
             f"NOT periodic after {m['cycles']} cycles (max RMSE {m['difference']:.3g} mmHg, "
             f"tolerance {m['tolerance']} mmHg)")
    print(f"{m['name']} [{m['integrator']}, CFL {m['cfl']}, {m['threads']} thread(s)]: "
          f"cells {m['cells']}, time steps per cycle {m['steps_per_cycle']:.0f}, wall time per "
          f"cycle {m['wall_per_cycle']:.3f} s (median; fastest {m['wall_min']:.3f} s), "
          f"cell-stage updates per second {m['updates_per_s']:.3g} (median); {state}; "
          f"{m['probe']} pressure {m['systolic']:.1f}/{m['diastolic']:.1f} mmHg "
          "(systolic/diastolic, last cycle)", flush=True)


def main(argv):
    names = argv[1:] or [*NETWORKS, "aortic_bifurcation"]
    print(f"cores: {os.cpu_count()}, cells of 1 mm (cell_size = 1e-3)")
    for name in names:
        if name == "aortic_bifurcation":
            m = measure(name)
            print(f"{name}: periodic after {m['cycles']} cycles "
                  f"(converged: {m['converged']}, tolerance {m['tolerance']} mmHg)")
            continue
        one = {}
        for integrator in INTEGRATORS:
            one[integrator] = measure(name, integrator)
            _report(one[integrator])
        two = measure(name, DEFAULT_INTEGRATOR, threads=2)
        _report(two)
        ab2_ratio = one["ab2"]["wall_per_cycle"] / one[DEFAULT_INTEGRATOR]["wall_per_cycle"]
        ceiling_before = two_core_ceiling()
        paired, best = paired_speedup(name)
        ceiling_after = two_core_ceiling()
        print(f"{name}: 2-thread speed-up ({DEFAULT_INTEGRATOR}) "
              f"{one[DEFAULT_INTEGRATOR]['wall_per_cycle'] / two['wall_per_cycle']:.2f}x "
              f"(median cycles of the runs above), {paired:.2f}x (alternating one-cycle runs, "
              f"best of 5 each: {1e6 * best[1]:.1f} against {1e6 * best[2]:.1f} us per step); "
              f"the machine's ceiling just before and after, two independent single-vessel runs: "
              f"{ceiling_before:.2f}x, {ceiling_after:.2f}x; {DEFAULT_INTEGRATOR} vs ab2 on one "
              f"thread {ab2_ratio:.2f}x",
              flush=True)
        for integrator in INTEGRATORS:
            ratio, rates = paired_rate_ratio(name, integrator)
            print(f"{name}: {integrator} network rate {rates[name]:.3g} against the single "
                  f"vessel's {rates['single_vessel']:.3g} cell-stage updates/s = "
                  f"{100 * ratio:.0f} % (alternating runs, best of 5 each)", flush=True)


if __name__ == "__main__":
    main(sys.argv)
