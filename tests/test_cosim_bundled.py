"""The bundled systems (heart -> tree -> Windkessels [-> venous return]) as FMUs under the master.

Facts asserted (tolerances stated at each test):

* co-simulation equals the monolithic run (same heart, tree and Windkessels coupled at every
  25 us solver step in one process): within 1 mmHg RMS in aortic pressure and 2 % in stroke
  volume at a 1 ms macro step, and halving the macro step halves the difference (ratio >= 1.9;
  first order gives 2);
* volume is conserved across units to round-off;
* libcosim (Open Simulation Platform, via libcosimpy) runs the same .ssd and matches;
* iteration with rollback at 5 ms matches plain Jacobi at 1 ms within 1 mmHg RMS;
* the closed loop keeps its total blood volume to round-off;
* a failing real FMU stops the run naming the component, the time and the FMU's message.

The FMUs are built from scratch into a temporary folder; their first instances compile the
kernel of the code copy they carry (once per version of the code, about a minute), and the
50-beat closed loop takes about 25-40 s: the module is marked slow.
"""
from __future__ import annotations

import json
import math
import re
import shutil
import zipfile

import numpy as np
import pytest

from hemo_fmu.cosim import (FMUFailure, Parameter, ParameterBinding, load_system, read_ssd,
                            run_cosim, write_ssd)
from hemo_fmu.systems.bundled import (BUNDLED_SYSTEMS, build_fmus, bundled_system, fmu_files,
                                    make_system, scenarios_dir, windkessel_values, write_ssp)
from hemo_fmu.systems.monolithic import rms, run_bundled_monolithic, stroke_volume
from hemo_fmu.scenario import load_scenario
from hemo_fmu.simulation import Simulation

pytestmark = pytest.mark.slow

from hemo_fmu.units import MMHG  # noqa: E402  (Pa per mmHg: one constant for the package and its tests)
T = 0.8  # heart period of the bundled systems
CYCLES = 2  # the comparisons use the second beat


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bundled_fmus")
    for name in BUNDLED_SYSTEMS:
        build_fmus(bundled_system(name), folder)
    return folder


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("bundled_systems")


def _ssd(fmu_dir, work, name, tag="", **kw):
    return write_ssp(name, work / f"{name}{tag}.ssd", fmu_dir=fmu_dir, **kw)


@pytest.fixture(scope="module")
def gs_1ms(fmu_dir, work):
    return run_cosim(_ssd(fmu_dir, work, "heart_aortic_bifurcation", cycles=CYCLES), None, progress=False)


@pytest.fixture(scope="module")
def mono():
    return run_bundled_monolithic("heart_aortic_bifurcation", CYCLES * T)


def _beat(t):
    return t > (CYCLES - 1) * T + 1e-9


# --------------------------------------------------------------------------- files
def test_bundled_ssd_files_are_current(fmu_dir, tmp_path):
    """scenarios/<system>.ssd is what write_ssp writes (FMUs in ../fmus/; the start values of the
    connected inputs are read from FMUs built from this code)."""
    (tmp_path / "fmus").mkdir()
    for fmu in fmu_dir.glob("*.fmu"):
        shutil.copyfile(fmu, tmp_path / "fmus" / fmu.name)
    for name in BUNDLED_SYSTEMS:
        fresh = write_ssp(name, tmp_path / "scenarios" / f"{name}.ssd", fmu_dir=tmp_path / "fmus")
        repo = scenarios_dir() / f"{name}.ssd"
        assert repo.is_file(), f"{repo} is missing: run `hemo-fmu ssp --all`"
        assert fresh.read_text() == repo.read_text(), f"{repo} is stale: run `hemo-fmu ssp --all`"


@pytest.mark.parametrize("variant,base", [("fmu_aortic_bifurcation", "aortic_bifurcation"),
                                          ("fmu_circle_of_willis", "circle_of_willis")])
def test_tree_fmu_scenarios_keep_the_base_geometry(variant, base):
    a, b = load_scenario(scenarios_dir() / f"{variant}.toml"), load_scenario(scenarios_dir() / f"{base}.toml")
    z = np.linspace(0.0, 1.0, 7)
    assert [v.name for v in a.vessels] == [v.name for v in b.vessels]
    for va, vb in zip(a.vessels, b.vessels):
        assert (va.length, va.n_cells, va.gamma, va.p0) == (vb.length, vb.n_cells, vb.gamma, vb.p0)
        assert np.array_equal(va.A0_at(z * va.length), vb.A0_at(z * vb.length))
        assert np.array_equal(va.beta_at(z * va.length), vb.beta_at(z * vb.length))
    assert [j.ends for j in a.junctions] == [j.ends for j in b.junctions]
    assert (a.blood.rho, a.blood.mu) == (b.blood.rho, b.blood.mu)
    ext = [p for p in a.ports if p.external]
    assert ext and len(ext) == len(a.ports) and ext[0].kind == "thevenin" and ext[0].valve
    assert [p.name for p in a.ports if p.kind == "windkessel"] == [p.name for p in b.ports if p.kind == "windkessel"]


def test_every_bundled_system_validates_against_its_fmus(fmu_dir, work):
    units = {"heart_aortic_bifurcation": 4, "heart_circle_of_willis": 13, "closed_loop": 5}
    for name in BUNDLED_SYSTEMS:
        vs = load_system(_ssd(fmu_dir, work, name))
        assert len(vs.order) == units[name] and vs.order[:2] == ["tree", "heart"]
        # every FMU input is connected or bound, except the tree outlets' valve switches (start true)
        loose = [f"{c}.{v.name}" for c, md in vs.descriptions.items() for v in md.modelVariables
                 if v.causality == "input" and f"{c}.{v.name}" not in vs.inputs]
        assert all(x.endswith(".open") and x.startswith("tree.") or x == "heart.P_la" or x.endswith(".P_out")
                   for x in loose), loose


def test_circle_of_willis_system_runs(fmu_dir, work):
    """13 units (heart, 33-vessel tree, 11 Windkessels) for 20 steps."""
    vs = load_system(_ssd(fmu_dir, work, "heart_circle_of_willis", tag="_short"))
    vs.system.stop_time = 0.02
    r = run_cosim(None, None, progress=False, system=vs)
    assert r.complete and r.data.shape[0] == 21 and np.all(np.isfinite(r.data))
    assert len([c for c in r.columns if c.startswith("wk_") and c.endswith(".P_C")]) == 11
    assert r["tree.inlet.Q"].max() > 0.0  # the heart ejects


def test_the_tree_fmu_on_two_threads_reproduces_one_thread_bit_for_bit(fmu_dir, work):
    """The circle of Willis tree (3,312 cells: two vessel groups) with its ``threads``
    parameter at 2: the team of threads runs inside the FMU's own copy of the solver, in
    the master's process, and every column of 40 steps of the heart-driven system equals
    the one-thread run's exactly."""
    bs = bundled_system("heart_circle_of_willis")
    sources = {role: str(fmu_dir / f) for role, f in fmu_files(bs).items()}
    tree_scenario = load_scenario(scenarios_dir() / bs.tree_scenario)
    tree_scenario.run.threads = 2
    assert Simulation(tree_scenario).threads_used == 2

    def run(threads):
        system = make_system(bs, sources, cycles=1)
        system.stop_time = 0.04
        system.component("tree").bindings.append(
            ParameterBinding([Parameter("threads", "Integer", threads)]))
        return run_cosim(write_ssd(system, work / f"cow_threads_{threads}.ssd"), None,
                         progress=False)

    with pytest.raises(FMUFailure, match="threads"):  # the binding reaches the tree
        run(0)
    data = {threads: run(threads) for threads in (1, 2)}
    assert all(r.complete and r.data.shape[0] == 41 for r in data.values())
    assert data[1].columns == data[2].columns
    assert data[1]["tree.inlet.Q"].max() > 0.0  # the heart ejects
    assert np.array_equal(data[1].data, data[2].data)


def test_command_line_writes_and_runs_a_system(fmu_dir, work, capsys):
    """`python -m hemo_fmu.cosim ssp|cosim` (the subcommands `hemo-fmu ssp|cosim` wire in)."""
    from hemo_fmu.cosim.__main__ import main

    ssd = work / "cli.ssd"
    assert main(["ssp", "heart_aortic_bifurcation", "-o", str(ssd), "--fmu-dir", str(fmu_dir), "--cycles", "1",
                 "--step", "5e-3"]) == 0
    archive = fmu_dir / "heart_aortic_bifurcation.ssp"
    assert capsys.readouterr().out.split() == [str(ssd), str(archive)]
    with zipfile.ZipFile(archive) as zf:  # the SSP archive beside the FMUs: system, values, and
        # one FMU per component (its own start values are the component's bound values)
        assert {"SystemStructure.ssd", "resources/heart_aortic_bifurcation.ssv", "resources/heart.fmu",
                "resources/wk_1.fmu", "resources/wk_2.fmu", "resources/tree.fmu"} == set(zf.namelist())
        sources = re.findall(r'source="([^"]+\.fmu)"', zf.read("SystemStructure.ssd").decode())
        assert sorted(sources) == ["resources/heart.fmu", "resources/tree.fmu", "resources/wk_1.fmu",
                                   "resources/wk_2.fmu"]
    text = ssd.read_text()
    assert 'stepSize="0.005"' in text and 'stopTime="0.8"' in text
    out = work / "cli_out"
    assert main(["cosim", str(ssd), "--out", str(out), "--quiet"]) == 0
    assert "complete" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] and summary["steps"] == 160
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t" and "tree.inlet.P" in header and "heart.aorta.P_src" in header
    # a bad system: a named error on stderr, exit code 2, nothing written
    bad = work / "bad.ssd"
    bad.write_text(text.replace('source="../', 'source="../missing/'))
    assert main(["cosim", str(bad), "--out", str(work / "bad_out")]) == 2
    err = capsys.readouterr().err
    assert "does not exist" in err and "component" in err and not (work / "bad_out").exists()


# --------------------------------------------------------------------------- physiology
def test_cosim_equals_monolithic_and_halving_the_step_halves_the_difference(fmu_dir, work, gs_1ms, mono):
    """RMS of the aortic-root pressure difference over the 2nd beat < 1 mmHg and stroke volume
    within 2 % at 1 ms; each halving of the step divides the RMS by >= 1.9 (first order: 2)."""
    rows = []
    for h in (1.0e-3, 5.0e-4, 2.5e-4):
        r = gs_1ms if h == 1.0e-3 else run_cosim(
            _ssd(fmu_dir, work, "heart_aortic_bifurcation", tag=f"_{h:g}", cycles=CYCLES, step_size=h,
                 output_interval=1.0e-3), None, progress=False)
        assert np.allclose(r.t, mono.t, rtol=0, atol=1e-9)
        w = _beat(r.t)
        d = rms(r["tree.inlet.P"][w] / MMHG, mono["tree.inlet.P"][w] / MMHG)
        sv, sv_m = stroke_volume(r.t, r["heart.V_ao"], T), stroke_volume(mono.t, mono["heart.V_ao"], T)
        rows.append((h, d, sv, sv_m, r.summary["wall_time_s"]["loop"]))
    print("\nmacro step   RMS(P_cosim - P_mono) [mmHg]   ratio   SV cosim / mono [mL]   SV diff   loop wall")
    for k, (h, d, sv, sv_m, wall) in enumerate(rows):
        ratio = "" if k == 0 else f"{rows[k - 1][1] / d:5.2f}"
        print(f"  {h * 1e3:5.2f} ms   {d:10.4f}                     {ratio:>5}   {sv * 1e6:7.3f} / {sv_m * 1e6:7.3f}"
              f"       {100 * (sv / sv_m - 1):+.3f} %   {wall:5.2f} s")
    print(f"  monolithic: dt = {mono.dt * 1e6:.0f} us, {mono.steps} solver steps, {mono.wall_time:.2f} s wall")
    h, d, sv, sv_m, _ = rows[0]
    assert d < 1.0, f"1 ms: RMS {d:.3f} mmHg"
    assert abs(sv / sv_m - 1.0) < 0.02
    for k in (1, 2):
        assert rows[k - 1][1] / rows[k][1] >= 1.9, rows
    # and it is a heart: 40-100 mL stroke volume, a systemic pressure
    P = gs_1ms["tree.inlet.P"][_beat(gs_1ms.t)] / MMHG
    assert 40e-6 < sv_m < 100e-6 and 110 < P.max() < 160 and 60 < P.min() < 100


def test_volume_is_conserved_across_units(gs_1ms):
    """V_lv + V_vessels + sum C P_C changes only by the mitral inflow and the venous outflow:
    |drift| < 1e-12 of the system's volume (round-off; measured ~1e-15)."""
    r = gs_1ms
    bs = bundled_system("heart_aortic_bifurcation")
    model = load_scenario(scenarios_dir() / bs.tree_scenario)
    C = {p.name: windkessel_values(p, bs)["C"] for p in model.ports if p.kind == "windkessel"}
    stored = sum(C[f"outlet_{k}"] * r[f"wk_{k}.P_C"] for k in (1, 2))
    balance = r["heart.V_lv"] + r["tree.V_vessels"] + stored - r["heart.V_mv"] + r["wk_1.V_ven"] + r["wk_2.V_ven"]
    scale = float(np.max(r["heart.V_lv"] + r["tree.V_vessels"] + stored))
    drift = float(np.max(np.abs(balance - balance[0])))
    print(f"\nvolume balance drift over {r.t[-1]:.1f} s: {drift:.3e} m^3 ({drift / scale:.2e} of {scale * 1e6:.1f} mL)")
    assert drift < 1e-12 * scale
    # the tree passed what the 0D units received, step by step
    assert np.allclose(np.diff(r["heart.V_ao"]), r["tree.inlet.Q"][1:] * 1e-3, rtol=1e-12, atol=1e-20)
    assert np.allclose(np.diff(r["wk_1.V_in"]), r["tree.outlet_1.Q"][1:] * 1e-3, rtol=1e-12, atol=1e-20)


def test_libcosim_runs_the_same_system_and_matches(fmu_dir, work, gs_1ms):
    """libcosim's fixed-step master (Jacobi) on the same .ssd: equal to our Jacobi run to 1e-9
    relative (the same algorithm), and within 1 % of our default Gauss-Seidel run (RMS of the
    aortic-pressure difference / mean pressure, and stroke volume)."""
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except ImportError as exc:
        pytest.skip(f"libcosimpy cannot be imported ({exc}); install it with `pip install libcosimpy`")
    log_output_level(CosimLogLevel.ERROR)
    path = _ssd(fmu_dir, work, "heart_aortic_bifurcation", tag="_jacobi", cycles=CYCLES, algorithm="jacobi")
    ours = run_cosim(path, None, progress=False)
    ex = CosimExecution.from_ssp_file(str(path))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    signals = ["tree.inlet.P", "tree.inlet.Q", "heart.V_ao", "heart.P_lv", "wk_1.P_C", "tree.outlet_2.Q"]
    refs = {}
    for s in signals:
        comp, var = s.split(".", 1)
        i = ex.slave_index_from_instance_name(comp)
        refs[s] = (i, {v.name.decode(): v.reference for v in ex.slave_variables(i)}[var])
    n = len(ours.t) - 1
    theirs = {s: np.zeros(n) for s in signals}
    for k in range(n):
        assert ex.step(), f"libcosim failed at step {k}"
        for s, (i, vr) in refs.items():
            theirs[s][k] = obs.last_real_values(i, [vr])[0]
    for s in signals:
        a = ours[s][1:]
        err = float(np.max(np.abs(a - theirs[s])) / np.max(np.abs(a)))
        assert err < 1e-9, f"{s}: libcosim vs our Jacobi {err:.2e}"
    w = _beat(ours.t[1:])
    P_lc, P_gs = theirs["tree.inlet.P"][w], gs_1ms["tree.inlet.P"][1:][w]
    rel = rms(P_lc, P_gs) / float(np.mean(P_gs))
    sv_lc = theirs["heart.V_ao"][-1] - theirs["heart.V_ao"][-1 - int(round(T / 1e-3))]
    sv_gs = stroke_volume(gs_1ms.t, gs_1ms["heart.V_ao"], T)
    print(f"\nlibcosim (Jacobi) vs ours (Gauss-Seidel): RMS dP / mean P = {100 * rel:.3f} %, "
          f"SV {sv_lc * 1e6:.3f} vs {sv_gs * 1e6:.3f} mL")
    assert rel < 0.01 and abs(sv_lc / sv_gs - 1) < 0.01


def test_iteration_with_rollback_at_5ms_matches_jacobi_at_1ms(fmu_dir, work):
    """RMS of the aortic-pressure difference over the 2nd beat, at the 5 ms points, < 1 mmHg
    (plain Jacobi at 5 ms is 1.8 mmHg off)."""
    j1 = run_cosim(_ssd(fmu_dir, work, "heart_aortic_bifurcation", tag="_j1", cycles=CYCLES,
                        algorithm="jacobi"), None, progress=False)
    it5 = run_cosim(_ssd(fmu_dir, work, "heart_aortic_bifurcation", tag="_it5", cycles=CYCLES, algorithm="jacobi",
                         step_size=5e-3, iterate=True, hold="mean", tolerance=1e-4), None, progress=False)
    idx = np.searchsorted(j1.t, it5.t - 1e-9)
    assert np.allclose(j1.t[idx], it5.t, atol=1e-9)
    w = _beat(it5.t)
    d = rms(it5["tree.inlet.P"][w] / MMHG, j1["tree.inlet.P"][idx][w] / MMHG)
    it = it5.summary["iterations"]
    print(f"\niterated 5 ms vs Jacobi 1 ms: RMS {d:.3f} mmHg; wall {it5.summary['wall_time_s']['loop']:.2f} s "
          f"({it['mean_passes_per_step']:.2f} passes/step, {it['unconverged_steps']} steps at the pass limit) vs "
          f"{j1.summary['wall_time_s']['loop']:.2f} s")
    assert d < 1.0
    assert it["mean_passes_per_step"] > 1.5  # it did iterate


def _closed_loop_volume(r):
    bs = bundled_system("closed_loop")
    model = load_scenario(scenarios_dir() / bs.tree_scenario)
    C = {p.name: windkessel_values(p, bs)["C"] for p in model.ports if p.kind == "windkessel"}
    stored = sum(C[f"outlet_{k}"] * r[f"wk_{k}.P_C"] for k in (1, 2))
    return r["heart.V_lv"] + r["tree.V_vessels"] + stored + r["venous.V_total"]


def _cycle_stats(r, c):
    w = (r.t > c * T + 1e-9) & (r.t <= (c + 1) * T + 1e-9)
    P = r["tree.inlet.P"][w] / MMHG
    sv = stroke_volume(r.t, r["heart.V_ao"], T, t_end=(c + 1) * T)
    return P, sv


def test_closed_loop_keeps_its_blood_volume(fmu_dir, work):
    """Total volume (heart + tree + Windkessels + venous return) constant to 1e-12 relative
    over 3 beats (round-off, measured ~1e-14), with a systemic pressure (beat 3 within
    100-160 / 60-100 mmHg)."""
    r = run_cosim(_ssd(fmu_dir, work, "closed_loop", tag="_3", cycles=3), None, progress=False)
    V = _closed_loop_volume(r)
    drift = float(np.max(np.abs(V - V[0])) / V[0])
    P1, _ = _cycle_stats(r, 1)
    P2, sv = _cycle_stats(r, 2)
    print(f"\nclosed loop, 3 beats: total volume {V[0] * 1e6:.3f} mL, drift {drift:.2e}; beat 3: "
          f"{P2.max():.1f}/{P2.min():.1f} mmHg, SV {sv * 1e6:.1f} mL, beat-to-beat {rms(P1, P2):.3f} mmHg")
    assert drift < 1e-12
    assert 100 < P2.max() < 160 and 60 < P2.min() < 100


def test_closed_loop_50_beats_constant_volume_and_periodic(fmu_dir, work):
    """Over the 50 beats of the bundled experiment: volume constant to 1e-12 relative, and the
    last beats periodic (beat-to-beat RMS of the aortic pressure < 0.05 mmHg, mean pressure
    drift over the last 10 beats < 0.5 mmHg)."""
    r = run_cosim(_ssd(fmu_dir, work, "closed_loop"), None, progress=False)
    V = _closed_loop_volume(r)
    drift = float(np.max(np.abs(V - V[0])) / V[0])
    P48, _ = _cycle_stats(r, 48)
    P49, sv = _cycle_stats(r, 49)
    P39, _ = _cycle_stats(r, 39)
    print(f"\nclosed loop, 50 beats: drift {drift:.2e}; beat 50 {P49.max():.2f}/{P49.min():.2f} mmHg "
          f"(mean {P49.mean():.2f}), SV {sv * 1e6:.2f} mL, CO {sv / T * 6e4:.2f} L/min, "
          f"P_la {np.mean(r['venous.P_la'][-800:]) / MMHG:.2f} mmHg, P_sv {np.mean(r['venous.P_sv'][-800:]) / MMHG:.2f} mmHg")
    assert drift < 1e-12
    assert rms(P48, P49) < 0.05
    assert abs(P49.mean() - P39.mean()) < 0.5


def test_a_failing_tree_stops_the_run_with_its_message(fmu_dir, work):
    """A heart 40x too stiff (V0 = 0) at a 5 ms step drives the aortic flow supersonic: the run
    stops with an FMUFailure naming the tree, the time and the solver's own message; results
    up to then are kept."""
    bs = bundled_system("heart_aortic_bifurcation")
    sources = {role: str(fmu_dir / f) for role, f in fmu_files(bs).items()}
    system = make_system(bs, sources, cycles=1, step_size=5e-3)
    heart = system.component("heart")
    heart.bindings[0].parameters += [Parameter("E_max", "Real", 40 * 2.6 * MMHG * 1e6),
                                     Parameter("V0", "Real", 0.0)]
    out = work / "failed_run"
    with pytest.raises(FMUFailure) as info:
        run_cosim(write_ssd(system, work / "stiff_heart.ssd"), out, progress=False)
    e = info.value
    assert e.component == "tree" and 0.0 < e.time < T and e.call == "fmi2DoStep"
    assert "supersonic" in str(e) or "no subsonic solution" in str(e), str(e)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and summary["error"]["component"] == "tree"
    rows = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)
    assert math.isclose(rows[-1, 0], e.time, abs_tol=1e-9) and rows.shape[0] == round(e.time / 5e-3) + 1
    # the tree's log holds the solver's reason, at error status
    log = (out / "fmu_logs" / "tree.log").read_text()
    assert "supersonic" in log or "no subsonic solution" in log, log
    # the .ssd of the bundled system reads back as it was written
    assert [p.name for p in read_ssd(work / "stiff_heart.ssd").component("heart").parameter_values()][-2:] == ["E_max", "V0"]
