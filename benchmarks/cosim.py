"""Co-simulation figures: co-sim vs monolithic, the macro-step study, iteration with rollback,
libcosim as witness, the master's share, the circle of Willis' wall times, the closed loop.

    python benchmarks/cosim.py [table] [iterate] [libcosim] [share] [cow] [closed] [settle]
                               [--fmu-dir DIR] [--cycles N]

Without arguments everything but ``settle`` runs (about 4 minutes on one core).  The FMUs are
built into a temporary folder unless --fmu-dir names a folder that has them.  ``settle`` runs
the closed loop 60 beats from the model defaults and prints the periodic state used as the
bundled closed loop's initial state (hemo_fmu.systems.bundled.CLOSED_LOOP_*).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from hemo_fmu.cosim import run_cosim
from hemo_fmu.systems.bundled import (BUNDLED_SYSTEMS, BundledSystem, build_fmus, bundled_system,
                                    scenarios_dir, windkessel_values, write_ssp)
from hemo_fmu.systems.monolithic import rms, run_bundled_monolithic, stroke_volume
from hemo_fmu.scenario import load_scenario

MMHG = 133.322387415
T = 0.8


def _beat(t, c):
    return (t > c * T + 1e-9) & (t <= (c + 1) * T + 1e-9)


def table(fmu_dir, work, cycles):
    print(f"\n## Co-simulation vs monolithic (heart -> aortic bifurcation -> 2 Windkessels, beat {cycles})\n")
    mono = run_bundled_monolithic("heart_aortic_bifurcation", cycles * T)
    w = _beat(mono.t, cycles - 1)
    sv_m = stroke_volume(mono.t, mono["heart.V_ao"], T)
    print(f"monolithic: dt = {mono.dt * 1e6:.0f} us, {mono.steps} solver steps, {mono.wall_time:.1f} s wall; "
          f"beat {cycles}: {mono['tree.inlet.P'][w].max() / MMHG:.1f}/{mono['tree.inlet.P'][w].min() / MMHG:.1f} mmHg, "
          f"SV {sv_m * 1e6:.2f} mL\n")
    print("| algorithm | macro step | RMS dP_ao [mmHg] | ratio | SV [mL] | SV diff | max |dP_ao| [mmHg] | loop wall [s] |")
    print("|---|---|---|---|---|---|---|---|")
    for alg in ("gauss-seidel", "jacobi"):
        prev = None
        for h in (1e-3, 5e-4, 2.5e-4, 1.25e-4):
            p = write_ssp("heart_aortic_bifurcation", work / f"tab_{alg}_{h:g}.ssd", fmu_dir=fmu_dir, cycles=cycles,
                          step_size=h, algorithm=alg, output_interval=1e-3)
            r = run_cosim(p, None, progress=False)
            d = rms(r["tree.inlet.P"][w] / MMHG, mono["tree.inlet.P"][w] / MMHG)
            dmax = float(np.max(np.abs(r["tree.inlet.P"][w] - mono["tree.inlet.P"][w])) / MMHG)
            sv = stroke_volume(r.t, r["heart.V_ao"], T)
            ratio = "" if prev is None else f"{prev / d:.2f}"
            print(f"| {alg} | {h * 1e3:g} ms | {d:.4f} | {ratio} | {sv * 1e6:.3f} | {100 * (sv / sv_m - 1):+.3f} % | "
                  f"{dmax:.3f} | {r.summary['wall_time_s']['loop']:.2f} |")
            prev = d


def iterate(fmu_dir, work, cycles):
    print(f"\n## Iteration with rollback at 5 ms vs plain Jacobi at 1 ms (beat {cycles})\n")
    j1 = run_cosim(write_ssp("heart_aortic_bifurcation", work / "it_j1.ssd", fmu_dir=fmu_dir, cycles=cycles,
                             algorithm="jacobi"), None, progress=False)
    print("| run | RMS dP_ao vs Jacobi 1 ms [mmHg] | passes/step | steps at pass limit | loop wall [s] |")
    print("|---|---|---|---|---|")
    print(f"| Jacobi 1 ms (reference) | 0 | 1 | 0 | {j1.summary['wall_time_s']['loop']:.2f} |")
    cases = [("Jacobi 5 ms, no iteration", dict(algorithm="jacobi")),
             ("Gauss-Seidel 5 ms, no iteration", dict(algorithm="gauss-seidel")),
             ("Jacobi 5 ms, iterated (hold mean, tol 1e-4)", dict(algorithm="jacobi", iterate=True)),
             ("Jacobi 5 ms, iterated + extrapolation", dict(algorithm="jacobi", iterate=True, extrapolation="linear")),
             ("Jacobi 5 ms, iterated (hold end)", dict(algorithm="jacobi", iterate=True, hold="end")),
             ("Gauss-Seidel 5 ms, iterated", dict(algorithm="gauss-seidel", iterate=True))]
    for label, m in cases:
        r = run_cosim(write_ssp("heart_aortic_bifurcation", work / "it.ssd", fmu_dir=fmu_dir, cycles=cycles,
                                step_size=5e-3, **m), None, progress=False)
        idx = np.searchsorted(j1.t, r.t - 1e-9)
        w = _beat(r.t, cycles - 1)
        d = rms(r["tree.inlet.P"][w] / MMHG, j1["tree.inlet.P"][idx][w] / MMHG)
        it = r.summary["iterations"]
        print(f"| {label} | {d:.3f} | {it['mean_passes_per_step']:.2f} | {it['unconverged_steps']} | "
              f"{r.summary['wall_time_s']['loop']:.2f} |")


def libcosim(fmu_dir, work, cycles):
    print("\n## libcosim (libcosimpy) on the same .ssd\n")
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except ImportError as exc:
        print(f"libcosimpy cannot be imported: {exc}")
        return
    log_output_level(CosimLogLevel.ERROR)
    p = write_ssp("heart_aortic_bifurcation", work / "lc.ssd", fmu_dir=fmu_dir, cycles=cycles, algorithm="jacobi")
    ours = run_cosim(p, None, progress=False)
    gs = run_cosim(write_ssp("heart_aortic_bifurcation", work / "lc_gs.ssd", fmu_dir=fmu_dir, cycles=cycles),
                   None, progress=False)
    w0 = time.perf_counter()
    ex = CosimExecution.from_ssp_file(str(p))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    i = ex.slave_index_from_instance_name("tree")
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(i)}["inlet.P"]
    P = np.zeros(len(ours.t) - 1)
    for k in range(len(P)):
        ex.step()
        P[k] = obs.last_real_values(i, [vr])[0]
    wall = time.perf_counter() - w0
    a = ours["tree.inlet.P"][1:]
    w = _beat(ours.t[1:], cycles - 1)
    print(f"libcosim: {wall:.2f} s wall (with one observer read a step); ours (Jacobi): "
          f"{ours.summary['wall_time_s']['loop']:.2f} s loop")
    print(f"max |P_libcosim - P_ours(Jacobi)| / max P = {np.max(np.abs(P - a)) / np.max(a):.2e}")
    print(f"RMS(P_libcosim - P_ours(Gauss-Seidel)) / mean P over beat {cycles} = "
          f"{100 * rms(P[w], gs['tree.inlet.P'][1:][w]) / np.mean(gs['tree.inlet.P'][1:][w]):.3f} %")


def share(fmu_dir, work):
    print("\n## Where the loop's wall time goes (1 ms, Gauss-Seidel)\n")
    print("| system | units | simulated | loop wall | in fmi2DoStep | in fmi2Get/Set | master's own code | outside fmi2DoStep |")
    print("|---|---|---|---|---|---|---|---|")
    for name, cycles in (("heart_aortic_bifurcation", 2), ("heart_circle_of_willis", 1), ("closed_loop", 2)):
        r = run_cosim(write_ssp(name, work / f"share_{name}.ssd", fmu_dir=fmu_dir, cycles=cycles), None, progress=False)
        s, wt = r.summary, r.summary["wall_time_s"]
        print(f"| {name} | {len(s['components'])} | {cycles * T:.1f} s | {wt['loop']:.2f} s | {wt['inside_fmi2DoStep']:.2f} s | "
              f"{wt['inside_fmi2Get_fmi2Set']:.2f} s | {wt['master_own']:.3f} s ({100 * s['master_own_share']:.1f} %) | "
              f"{100 * s['master_share']:.1f} % |")


def cow(fmu_dir, work, cycles=1):
    print(f"\n## Circle of Willis: co-simulation vs monolithic ({cycles} beat)\n")
    r = run_cosim(write_ssp("heart_circle_of_willis", work / "cow.ssd", fmu_dir=fmu_dir, cycles=cycles), None,
                  progress=False)
    mono = run_bundled_monolithic("heart_circle_of_willis", cycles * T)
    w = _beat(r.t, cycles - 1)
    d = rms(r["tree.inlet.P"][w] / MMHG, mono["tree.inlet.P"][w] / MMHG)
    sv, sv_m = stroke_volume(r.t, r["heart.V_ao"], T), stroke_volume(mono.t, mono["heart.V_ao"], T)
    wt = r.summary["wall_time_s"]
    print(f"co-simulation (13 FMUs, 1 ms, Gauss-Seidel): loop {wt['loop']:.1f} s + initialization "
          f"{wt['initialization']:.1f} s; outside fmi2DoStep {100 * r.summary['master_share']:.1f} %, master's own "
          f"code {100 * r.summary['master_own_share']:.1f} %")
    print(f"monolithic (in-process, coupled every {mono.dt * 1e6:.0f} us): {mono.wall_time:.1f} s, "
          f"{mono.steps} solver steps ({mono.extra['n_cells']} cells)")
    inproc = run_bundled_monolithic("heart_circle_of_willis", cycles * T, dt=1e-3)
    print(f"in-process, coupled every 1 ms like the co-simulation but without FMI: {inproc.wall_time:.1f} s "
          f"(RMS dP vs the co-simulation {rms(inproc['tree.inlet.P'][w] / MMHG, r['tree.inlet.P'][w] / MMHG):.2e} mmHg)")
    P = r["tree.inlet.P"][w] / MMHG
    print(f"beat {cycles}: co-sim {P.max():.1f}/{P.min():.1f} mmHg, SV {sv * 1e6:.2f} mL; RMS dP vs monolithic "
          f"{d:.3f} mmHg, SV diff {100 * (sv / sv_m - 1):+.3f} %")


def _loop_volume(r, bs):
    model = load_scenario(scenarios_dir() / bs.tree_scenario)
    C = {p.name: windkessel_values(p, bs)["C"] for p in model.ports if p.kind == "windkessel"}
    stored = sum(C[f"outlet_{k}"] * r[f"wk_{k}.P_C"] for k in (1, 2))
    return r["heart.V_lv"] + r["tree.V_vessels"] + stored + r["venous.V_total"]


def closed(fmu_dir, work, system="closed_loop", beats=None):
    bs = bundled_system(system) if isinstance(system, str) else system
    beats = beats or bs.cycles
    print(f"\n## Closed loop, {beats} beats\n")
    w0 = time.perf_counter()
    r = run_cosim(write_ssp("closed_loop", work / "closed.ssd", fmu_dir=fmu_dir, cycles=beats), None, progress=False)
    wall = time.perf_counter() - w0
    V = _loop_volume(r, bs)
    print(f"wall {wall:.1f} s (loop {r.summary['wall_time_s']['loop']:.1f} s); total volume {V[0] * 1e6:.3f} mL, "
          f"max |V - V0| = {np.max(np.abs(V - V[0])):.2e} m^3 ({np.max(np.abs(V - V[0])) / V[0]:.1e} relative)")
    print("\n| beat | P_ao max/min (mean) [mmHg] | SV [mL] | CO [L/min] | P_la [mmHg] | P_sv [mmHg] | P_pa [mmHg] | beat-to-beat RMS [mmHg] |")
    print("|---|---|---|---|---|---|---|---|")
    prev = None
    for c in range(beats):
        w = _beat(r.t, c)
        P = r["tree.inlet.P"][w] / MMHG
        d = "" if prev is None or len(prev) != len(P) else f"{rms(P, prev):.4f}"
        prev = P
        if c in (0, 1, 2, 4, 9, 19, 29, 39, 48, beats - 1) or c == beats - 1:
            sv = stroke_volume(r.t, r["heart.V_ao"], T, t_end=(c + 1) * T)
            print(f"| {c + 1} | {P.max():.2f}/{P.min():.2f} ({P.mean():.2f}) | {sv * 1e6:.2f} | {sv / T * 6e4:.2f} | "
                  f"{np.mean(r['venous.P_la'][w]) / MMHG:.3f} | {np.mean(r['venous.P_sv'][w]) / MMHG:.3f} | "
                  f"{np.mean(r['venous.P_pa'][w]) / MMHG:.2f} | {d} |")
    return r


def settle(fmu_dir, work, beats=60):
    """The closed loop from the model defaults, run to its periodic state: the initial state
    for CLOSED_LOOP_* (the venous pressures at a beat start, the heart's volume, P_C)."""
    base = BundledSystem("closed_loop", "fmu_aortic_bifurcation.toml", "settling run", cycles=beats, venous=True)
    from hemo_fmu.systems.bundled import make_system
    from hemo_fmu.cosim import write_ssd
    from hemo_fmu.systems.bundled import fmu_files
    system = make_system(base, {role: str(Path(fmu_dir) / f) for role, f in fmu_files(base).items()})
    r = run_cosim(write_ssd(system, work / "settle.ssd"), None, progress=False)
    V = _loop_volume(r, base)
    E_sv = 0.0059 * MMHG / 1e-6
    tree_stressed = r["tree.V_vessels"][-1] - r["tree.V_vessels"][0]
    print(f"\n## Settled closed loop after {beats} beats (from the defaults)\n")
    print(f"P_sv0 = {r['venous.P_sv'][-1]:.2f} Pa (+ tree's stressed volume {tree_stressed * 1e6:.3f} mL x E_sv = "
          f"{r['venous.P_sv'][-1] + tree_stressed * E_sv:.2f} Pa)")
    print(f"P_rv0 = {r['venous.P_rv'][-1]:.2f} Pa, P_pa0 = {r['venous.P_pa'][-1]:.2f} Pa, P_pu0 = {r['venous.P_la'][-1]:.2f} Pa")
    print(f"V_lv0 = {r['heart.V_lv'][-1]:.5e} m^3, P_C0 = {r['wk_1.P_C'][-1]:.2f} Pa; total {V[-1] * 1e6:.3f} mL")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", nargs="*", default=["table", "iterate", "libcosim", "share", "cow", "closed"])
    parser.add_argument("--fmu-dir")
    parser.add_argument("--cycles", type=int, default=3, help="beats of the comparisons (the last is compared)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="hemo_cosim_bench_") as tmp:
        work = Path(tmp)
        fmu_dir = Path(args.fmu_dir) if args.fmu_dir else work / "fmus"
        for name in BUNDLED_SYSTEMS:
            build_fmus(bundled_system(name), fmu_dir)
        for what in args.what:
            w0 = time.perf_counter()
            if what in ("table", "iterate", "libcosim"):
                globals()[what](fmu_dir, work, args.cycles)
            elif what == "share":
                share(fmu_dir, work)
            elif what == "cow":
                cow(fmu_dir, work)
            elif what == "closed":
                closed(fmu_dir, work)
            elif what == "settle":
                settle(fmu_dir, work)
            else:
                parser.error(f"unknown part {what!r}")
            print(f"\n({what}: {time.perf_counter() - w0:.0f} s)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
