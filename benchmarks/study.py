"""Throughput of a study on Dask: 16 samples with 1 and with 2 local workers.

    python benchmarks/study.py [--samples 16] [--workers 1,2] [--scenario PATH]

The base is scenarios/aortic_bifurcation.toml when it exists and runs, else
scenarios/cca.toml.  The study is a Latin hypercube of the stiffness (E) and
the peripheral resistance (R2 of every Windkessel), +-20 %, full resolution,
run to the scenario's periodic-state tolerance.

For each worker count a LocalCluster is started and warmed up (every worker
loads the solver core) before the clock starts, so the
figures are the study's throughput, not the cluster's start-up (printed
apart).  Prints samples per minute, the speed-up over one worker, how busy
the workers were (sum of sample wall times / (workers x elapsed)) and the
samples' CPU/wall ratio, which drops below 1 when the cores are shared with
other work (then the speed-up is bounded by the CPU the study actually got).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def pick_scenario():
    from hemo_fmu.scenario import load_scenario
    from hemo_fmu.simulation import Simulation
    candidate = ROOT / "scenarios" / "aortic_bifurcation.toml"
    if candidate.is_file():
        try:
            model = load_scenario(candidate)
            model.run.max_cycles = 1
            Simulation(model).run()
            return candidate
        except Exception as exc:  # noqa: BLE001 - fall back, but say why
            print(f"aortic_bifurcation.toml does not run ({exc}); using cca.toml", file=sys.stderr)
    return ROOT / "scenarios" / "cca.toml"


def write_study(folder, base, samples, seed=1):
    path = Path(folder) / "bench_study.toml"
    path.write_text(f"""[study]
name = "bench"
base = "{base}"
design = "lhs"
samples = {samples}
seed = {seed}

[[parameters]]
name = "stiffness"
type = "E"
distribution = {{ kind = "uniform", low = 0.8, high = 1.2 }}

[[parameters]]
name = "R2_scale"
type = "R2"
distribution = {{ kind = "uniform", low = 0.8, high = 1.2 }}
""")
    return path


def _warm(runner):
    """Load the solver in a worker with a tiny run, so that the
    figures below measure the samples, not each worker's first load of the solver."""
    import copy

    from hemo_fmu import HemoError, Simulation
    model = copy.deepcopy(runner.model) if hasattr(runner, "model") else None
    if model is None:
        return 0.0
    t0 = time.perf_counter()
    for v in model.vessels:
        v.n_cells = 2
    model.run.max_cycles = 1
    model.run.period = min(model.run.period, 0.01)
    try:
        Simulation(model).run()
    except HemoError:
        pass
    return time.perf_counter() - t0


def bench(path, n_workers, out):
    from hemo_fmu.study import load_study, make_runner, run_study
    from hemo_fmu.study.execute import open_client
    t0 = time.perf_counter()
    client, cluster = open_client(workers=n_workers)
    try:
        client.run(_warm, make_runner(load_study(path)))
        startup = time.perf_counter() - t0
        t1, c1 = time.perf_counter(), time.process_time()
        table = run_study(path, out, client=client, progress=False)
        elapsed = time.perf_counter() - t1
        driver_cpu = time.process_time() - c1  # scheduler + client + writing results
    finally:
        client.close()
        cluster.close()
    busy = sum(r["wall_time_s"] for r in table)
    cpu = sum(r["cpu_time_s"] for r in table)
    return {"workers": n_workers, "startup": startup, "elapsed": elapsed, "n": len(table),
            "per_min": 60.0 * len(table) / elapsed, "efficiency": busy / (n_workers * elapsed),
            "sample_mean": busy / len(table), "cpu_share": cpu / busy, "driver_cpu": driver_cpu, "table": table,
            "ok": sum(r["status"] == "ok" for r in table)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts (default 1,2)")
    ap.add_argument("--scenario", type=Path, default=None)
    args = ap.parse_args(argv)
    base = args.scenario.resolve() if args.scenario else pick_scenario()
    counts = [int(w) for w in args.workers.split(",")]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"study benchmark: {args.samples} samples of {base.name}, cores usable: "
          f"{len(os.sched_getaffinity(0))}, load average before: {load:.2f}")
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        path = write_study(tmp, base, args.samples)
        for n in counts:
            r = bench(path, n, Path(tmp) / f"out_{n}")
            results.append(r)
            print(f"  {n} worker(s): {r['elapsed']:8.3f} s for {r['n']} samples ({r['ok']} ok) = "
                  f"{r['per_min']:6.1f} samples/min; mean sample {r['sample_mean']:.2f} s; "
                  f"CPU/wall of the samples {r['cpu_share']:.2f}; busy {r['efficiency']:.2f}; "
                  f"driver CPU {r['driver_cpu']:.1f} s; cluster start + warm-up {r['startup']:.1f} s")
    strip = lambda t: [{k: v for k, v in row.items() if k not in ("wall_time_s", "cpu_time_s")} for row in t]
    same = all(strip(r["table"]) == strip(results[0]["table"]) for r in results)
    print(f"  identical results for every worker count: {same}")
    if not same:  # say how far apart (e.g. the core's source changed between the runs)
        worst = 0.0
        for r in results[1:]:
            for a, b in zip(r["table"], results[0]["table"]):
                for k, v in a.items():
                    if isinstance(v, float) and isinstance(b.get(k), float) and not k.endswith("time_s"):
                        worst = max(worst, abs(v - b[k]) / max(abs(b[k]), 1e-300))
        print(f"  largest relative difference of a feature: {worst:.3g}")
    if len(results) > 1:
        one = results[0]
        for r in results[1:]:
            print(f"  speed-up {r['workers']} vs {one['workers']} worker(s): "
                  f"{one['elapsed'] / r['elapsed']:.2f} (target >= 1.7 for 2 vs 1)")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"  load average after: {load:.2f} (others' work on the machine lowers the speed-up)")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
