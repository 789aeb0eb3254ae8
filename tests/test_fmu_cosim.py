"""FMUs driven through fmpy reproduce the in-process models.

* heart FMU + tree FMU + Windkessel FMU at a 1 ms macro step equal the same
  system run in-process (TreeUnit/Simulation + LeftHeart + Windkessel3, same
  Gauss-Seidel order): asserted to 1e-12 relative (measured: bit-identical);
* the same co-simulation against a tighter reference (the tree's own
  Windkessel port integrated at every internal step, the heart coupled at
  0.25 ms): within 0.5 mmHg RMS in root pressure and 0.5 % in stroke volume
  over the second beat (measured 0.16 mmHg RMS at 1 ms over a settled beat);
* a tree FMU driven by fmpy's simulate_fmu with constant inputs equals a plain
  Simulation with the same port laws advanced to the same communication points;
* the Windkessel FMU driven by simulate_fmu follows its analytic step response.
"""
from __future__ import annotations

import numpy as np

from hemo_fmu.units import MMHG, ML
from test_fmu_support import WK, fmus, run_fmu_system, run_in_process, write_scenario  # noqa: F401


def test_cosim_equals_in_process_at_1ms(fmus):
    a = run_fmu_system(fmus, T=1.6, h=1.0e-3)
    b = run_in_process(fmus["scenario"], T=1.6, h=1.0e-3)
    assert a.shape == b.shape == (1600, 4)
    assert np.all(np.isfinite(a))
    scale = np.abs(b).max(axis=0)
    assert np.max(np.abs(a - b) / scale) <= 1e-12
    # the system pumps: the valve opened and the root pressure rose above 80 mmHg
    assert a[:, 1].max() > 1e-4 and a[:, 0].max() > 80 * MMHG


def test_cosim_close_to_tighter_reference(fmus, tmp_path):
    cosim = run_in_process(fmus["scenario"], T=1.6, h=1.0e-3)
    internal = write_scenario(tmp_path, name="aorta_internal", outlet_external=False)
    ref = run_in_process(internal, T=1.6, h=2.5e-4, external_outlet=False, sample_every=4)
    beat = slice(800, 1600)
    d = (cosim[beat, 0] - ref[beat, 0]) / MMHG
    rms = float(np.sqrt(np.mean(d ** 2)))
    sv_cosim = cosim[beat, 1].sum() * 1e-3
    sv_ref = ref[beat, 1].sum() * 1e-3
    assert rms < 0.5, rms
    assert abs(sv_cosim / sv_ref - 1.0) < 5e-3
    assert 40 * ML < sv_ref < 100 * ML


def test_tree_fmu_matches_simulation_with_same_port_laws(tmp_path):
    """Flow-driven inlet and Thevenin outlet with constant values: FMU == Simulation to round-off."""
    from fmpy import simulate_fmu

    import hemo_fmu
    from hemo_fmu.fmu import build_fmu

    base = """
[scenario]
name = "{name}"
[run]
period = 0.2
[[vessels]]
name = "cca"
length = 0.126
A0 = 2.20e-5
E = 700.0e3
h = 0.30e-3
cell_size = 2.0e-3
[[ports]]
name = "inlet"
at = "cca:proximal"
type = "flow"
{inlet}
[[ports]]
name = "outlet"
at = "cca:distal"
type = "thevenin"
R = 3.38e8
P_src = 10000.0
{outlet}
[[probes]]
name = "mid"
vessel = "cca"
position = 0.063
"""
    fmu_toml = tmp_path / "cca_fmu.toml"
    fmu_toml.write_text(base.format(name="cca_fmu", inlet="external = true",
                                    outlet="external = true"))
    run_toml = tmp_path / "cca_run.toml"
    run_toml.write_text(base.format(name="cca_run", inlet="waveform = { constant = 5.0e-6 }",
                                    outlet=""))
    path = build_fmu(fmu_toml, tmp_path / "cca_fmu.fmu")
    # one row: fmpy holds it exactly (two rows are interpolated with ulp noise, which can flip a
    # sub-step decision of the CFL stepping and make the runs differ by ~1e-5 relative)
    signals = np.array([(0.0, 5.0e-6, 10000.0, 3.38e8)],
                       dtype=[("time", float), ("inlet.Q_set", float), ("outlet.P_src", float),
                              ("outlet.R", float)])
    res = simulate_fmu(path, start_time=0.0, stop_time=0.2, output_interval=1.0e-3, input=signals,
                       output=["mid.P", "mid.Q", "inlet.P", "outlet.Q"])
    run_model = hemo_fmu.load_scenario(run_toml)
    run_model.run.initial = "rest"  # as the tree FMU starts
    sim = hemo_fmu.Simulation(run_model)
    rows = []
    t = 0.0
    for k in range(200):
        nxt = (k + 1) * 1.0e-3
        v0 = sim.port_volume("outlet")
        s = sim.advance(t + (nxt - t), t + (nxt - t), 1.0, 1)
        rows.append((s[0, 0, 0], s[0, 0, 1], sim.port_pressure("inlet"),
                     (sim.port_volume("outlet") - v0) / (nxt - t)))
        t = nxt
    ref = np.array(rows)
    got = np.column_stack([res["mid.P"][1:], res["mid.Q"][1:], res["inlet.P"][1:],
                           res["outlet.Q"][1:]])
    assert got.shape == ref.shape
    assert np.allclose(got, ref, rtol=1e-12, atol=1e-18)
    assert ref[-1, 0] > 10000.0  # flow into the vessel raised its pressure above P_src


def test_windkessel_fmu_step_response(fmus):
    from fmpy import simulate_fmu

    Q = 8.0e-5
    signals = np.array([(0.0, Q)], dtype=[("time", float), ("inlet.Q", float)])
    res = simulate_fmu(fmus["windkessel"], start_time=0.0, stop_time=2.0, output_interval=1.0e-3,
                       input=signals, start_values=dict(WK), output=["P_C", "V_ven", "V_in"])
    t = res["time"]
    tau = WK["R2"] * WK["C"]
    p_inf = WK["R2"] * Q
    exact = p_inf + (WK["P_C0"] - p_inf) * np.exp(-t / tau)
    assert np.max(np.abs(res["P_C"] - exact)) <= 1e-9 * p_inf
    # volume balance: received = stored + passed on
    stored = WK["C"] * (res["P_C"] - res["P_C"][0])
    assert np.max(np.abs(res["V_in"] - stored - res["V_ven"])) <= 1e-12 * res["V_in"][-1]


def test_cosim_step_overhead_is_recorded(fmus, capsys):
    """Not a speed assertion (shared machine): the per-macro-step cost is printed for the report."""
    import time

    t0 = time.perf_counter()
    run_fmu_system(fmus, T=0.4, h=1.0e-3)
    t_fmu = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_in_process(fmus["scenario"], T=0.4, h=1.0e-3)
    t_in = time.perf_counter() - t0
    print(f"\n[per macro step] 3 FMUs via fmpy: {t_fmu / 400 * 1e6:.0f} us, in-process: "
          f"{t_in / 400 * 1e6:.0f} us")  # shown with pytest -s; the suite prints nothing stray
    assert t_fmu > 0 and t_in > 0
