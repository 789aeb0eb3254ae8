"""A Windkessel stays right for any time step: R2 C from a tenth of a step to a hundred.

The capacitor obeys C dP_C/dt = q - (P_C - P_out)/R2 with q the flow into the port.  Its
response to any inflow history is the convolution

    P_C(t) = P_out + (P_C(0) - P_out) e^(-t/tau) + (1/C) int_0^t q(s) e^(-(t-s)/tau) ds,

tau = R2 C.  The CCA (scenarios/cca.toml) is run with its C replaced so that tau is
dt/10 (stiffer than explicit Euler can take: it oscillated and the outlet lost its
subsonic solution) and 100 dt, and:

* P_C at every sample equals the convolution of the outlet flow the run sampled
  (trapezoid quadrature on the samples of 1e-5 s, well below tau = 100 dt; the
  stiff case is checked against its quasi-static limit P_out + R2 q, which the
  convolution tends to when tau << the flow's time scale), 0.1 % of the pressure scale;
* tree + Windkessel conserve volume: the port's volume is what left through R2 plus
  what the capacitor stored, to round-off (1e-12 of the volume moved).
"""
from __future__ import annotations

import numpy as np
import pytest

from hemo_fmu import Simulation
from hemo_fmu.rows import CLK_DT_PREV

from .conftest import REPO, load, use_integrator

SAMPLE_DT = 1.0e-5
T_END = 0.12


def _time_step(model) -> float:
    sim = Simulation(model)
    sim.advance(2.0e-3)
    return float(sim.clock[CLK_DT_PREV])


@pytest.mark.parametrize("tau_steps", [0.1, 100.0])
def test_capacitor_follows_the_rc_response_for_any_time_step(tau_steps):
    model = load("cca")
    port = next(p for p in model.ports if p.kind == "windkessel")
    dt = _time_step(model)
    port.C = tau_steps * dt / port.R2
    tau = port.R2 * port.C
    sim = Simulation(model)
    n = int(round(T_END / SAMPLE_DT)) + 1
    P_C = np.empty(n)
    V_port = np.empty(n)
    V_out = np.empty(n)
    t = np.arange(n) * SAMPLE_DT
    for k in range(n):
        sim.advance(t[k])
        P_C[k] = sim.capacitor_pressure(port.name)
        V_port[k] = sim.port_volume(port.name)
        V_out[k] = sim.venous_volume(port.name)
    q = np.gradient(V_port, t)  # the port's inflow, from the exact volume it passed
    scale = port.R2 * np.max(np.abs(q))
    if tau_steps < 1.0:
        expected = port.P_out + port.R2 * q
        skip = 5  # the first samples: the inflow starts from rest within a step
    else:
        decay = np.exp(-SAMPLE_DT / tau)
        expected = np.empty(n)
        expected[0] = P_C[0]
        for k in range(1, n):  # the convolution, advanced sample by sample (trapezoid)
            expected[k] = (port.P_out + (expected[k - 1] - port.P_out) * decay
                           + SAMPLE_DT / (2.0 * port.C) * (q[k - 1] * decay + q[k]))
        skip = 1
    err = np.max(np.abs(P_C[skip:-1] - expected[skip:-1])) / scale
    print(f"tau = {tau_steps} dt ({tau:.3e} s, dt {dt:.3e} s): max |P_C - RC response| "
          f"{err:.2e} of R2 max|q| = {scale:.4g} Pa")
    assert err < 1e-3
    stored = port.C * (P_C - P_C[0])
    moved = np.max(np.abs(V_port))
    imbalance = np.max(np.abs(V_port - V_out - stored)) / moved
    assert imbalance < 1e-12, f"tree + Windkessel volume off by {imbalance:.2e} of the volume moved"


def test_openbf_outlet_with_a_tiny_compliance_runs_at_cfl_09(tmp_path, integrator):
    """openBF's two-element outlet (R1 only: the total peripheral resistance) with
    Cc = 1e-13 m^3/Pa (R2 C about three time steps) at openBF's Ccfl 0.9: it stopped at
    t = 1 ms.  Now it runs, its mean outlet pressure obeys Ohm's law over the last 0.2 s
    within 1 %, and tree + Windkessel conserve volume."""
    import shutil

    from hemo_fmu import load_model

    src = REPO / "scenarios" / "data" / "boileau2015_cca"
    text = (src / "cca.yaml").read_text()
    text = (text.replace("    R2: 1.8697e9\n", "").replace("R1: 2.4875e8", "R1: 2.1172e9")
            .replace("Cc: 1.7529e-10", "Cc: 1.0e-13"))  # R1 = the total R1 + R2
    (tmp_path / "cca.yaml").write_text(text)
    shutil.copy(src / "cca_inlet.dat", tmp_path)
    model = load_model(tmp_path / "cca.yaml")
    use_integrator(model, 0.9 if integrator == "hancock" else None)
    port = next(p for p in model.ports if p.kind == "windkessel")
    sim = Simulation(model)
    p_c0 = sim.capacitor_pressure(port.name)  # the steady start's, not P_C0
    sim.advance(0.9)
    V0, Vout0, t0 = sim.port_volume(port.name), sim.venous_volume(port.name), sim.t
    P = []
    for k in range(200):
        sim.advance(t0 + (k + 0.5) * 1e-3)
        P.append(sim.port_pressure(port.name))
    sim.advance(t0 + 0.2)
    Q_m = (sim.port_volume(port.name) - V0) / 0.2
    expected = Q_m * (port.R + port.R2) + port.P_out
    err = np.mean(P) / expected - 1.0
    print(f"{integrator}: R2 C = {port.R2 * port.C:.3e} s; mean P {np.mean(P):.2f} Pa vs "
          f"Q (R1 + R2) {expected:.2f} Pa ({100 * err:+.3f} %)")
    assert abs(err) < 0.01
    stored = port.C * (sim.capacitor_pressure(port.name) - p_c0)
    balance = sim.port_volume(port.name) - sim.venous_volume(port.name) - stored
    assert abs(balance) < 1e-12 * sim.port_volume(port.name)
    assert np.isfinite(Vout0)
