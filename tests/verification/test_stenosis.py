"""The Young-Tsai stenosis: steady drop, a severity study of the carotid, mass.

Young & Tsai (1973), with the unobstructed vessel's A0, r0 = sqrt(A0/pi), D0 = 2 r0,
throat area A_s and length L_s, written out here again:

    dP = Kv mu / (2 pi r0^3) Q + Kt rho / (2 A0^2) (A0/A_s - 1)^2 |Q| Q,
    Kv = 32 (L_s / D0) (A0 / A_s)^2,  Kt = 1.52,

taken between the total pressures P + rho u^2 / 2 of the upstream and downstream ends.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from hemo_fmu import Simulation
from hemo_fmu.model import (DISTAL, PROXIMAL, Blood, Model, Port, Probe, RunControls,
                            Stenosis, Waveform)
from hemo_fmu.physics import MMHG

from .conftest import load, uniform_vessel, use_integrator

RHO, MU = 1060.0, 4.0e-3
A0, BETA = 2.2e-5, 4.0e7  # m^2, Pa/m (c0 = 5.0 m/s)
LS = 0.006  # m
Q_STEADY = 6.5e-6  # m^3/s


def young_tsai(Q, A0, A_s, L_s, mu=MU, rho=RHO, Kt=1.52):
    r0 = math.sqrt(A0 / math.pi)
    Kv = 32.0 * L_s / (2.0 * r0) * (A0 / A_s) ** 2
    return (Kv * mu / (2.0 * math.pi * r0 ** 3) * Q
            + Kt * rho / (2.0 * A0 ** 2) * (A0 / A_s - 1.0) ** 2 * abs(Q) * Q)


def _total_pressure(A, Q):
    return BETA * (math.sqrt(A) - math.sqrt(A0)) + 0.5 * RHO * (Q / A) ** 2


def _two_vessels(area_ratio, inlet, n_cells=60, Ku=0.0):
    """Two vessels joined by a stenosis; Ku = 0 (quasi-steady) unless the test is of its
    inertance: the steady tests compare with the quasi-steady law, exactly."""
    vessels = [uniform_vessel("up", 0.06, n_cells, A0, BETA), uniform_vessel("down", 0.06, n_cells, A0, BETA)]
    st = Stenosis("s", [("up", DISTAL), ("down", PROXIMAL)], LS, A0, area_ratio * A0, Ku=Ku)
    outlet = Port(name="out", vessel="down", end=DISTAL, kind="reflective", Rt=0.0)
    model = Model(name="stenosis", blood=Blood(RHO, MU), vessels=vessels, ports=[inlet, outlet],
                  stenoses=[st], probes=[Probe("up", "up", 0.06), Probe("down", "down", 0.0)],
                  run=RunControls(end_time=1.5))
    return use_integrator(model)


def _ramped_flow(Q):
    t = np.linspace(0.0, 0.1, 201)
    q = Q * np.sin(0.5 * math.pi * t / 0.1) ** 2
    return Waveform("table", times=np.append(t, 100.0), values=np.append(q, Q), period=0.0)


@pytest.mark.parametrize("area_ratio", [0.5, 0.25, 0.1])
def test_steady_flow_gives_the_young_tsai_drop(area_ratio):
    inlet = Port(name="in", vessel="up", end=PROXIMAL, kind="flow", waveform=_ramped_flow(Q_STEADY))
    sim = Simulation(_two_vessels(area_ratio, inlet))
    sim.advance(1.5)
    e_up, e_down = sim.layout.end_index("up", DISTAL), sim.layout.end_index("down", PROXIMAL)
    Q_up, Q_down = sim.UbQ[e_up], sim.UbQ[e_down]
    assert Q_up == pytest.approx(Q_STEADY, rel=1e-6) and Q_down == pytest.approx(Q_up, rel=1e-12)
    drop = _total_pressure(sim.UbA[e_up], Q_up) - _total_pressure(sim.UbA[e_down], Q_down)
    expected = young_tsai(Q_up, A0, area_ratio * A0, LS)
    print(f"A_s/A0 = {area_ratio}: drop {drop:.3f} Pa vs Young-Tsai {expected:.3f} Pa")
    assert drop == pytest.approx(expected, rel=1e-9)
    # the static pressures of the probes at both sides differ by the same (equal areas
    # to within dA/A ~ 1e-2, so the kinetic terms nearly cancel)
    P = sim.probe_values()[:2, 0]
    assert P[0] - P[1] == pytest.approx(expected, rel=2e-3)


def _carotid_pressure_inlet():
    """The inlet pressure of the bundled CCA (flow-driven) over its last cycle."""
    model = load("cca")
    res = Simulation(model).run(max_cycles=8)
    t = res.times - res.times[0]
    return Waveform("table", times=t, values=res.probe("inlet"), period=model.run.period)


def test_carotid_severity_study_is_monotone():
    """cca_stenosis driven by the healthy CCA's inlet pressure: 50/75/90 % area reduction."""
    p_in = _carotid_pressure_inlet()
    drops, flows = [], []
    for reduction in (0.0, 0.5, 0.75, 0.9):
        model = load("cca_stenosis")
        model.ports[0] = Port(name="inlet", vessel="cca_proximal", end=PROXIMAL,
                              kind="pressure", waveform=p_in)
        model.stenoses[0].A_s = (1.0 - reduction) * model.stenoses[0].A0
        res = Simulation(model).run(max_cycles=10)
        drops.append(float(np.mean(res.probe("upstream") - res.probe("downstream"))) / MMHG)
        flows.append(float(np.mean(res.probe("outlet", "Q"))))
    print("mean drop [mmHg]", drops, "mean flow [m^3/s]", flows)
    assert all(b > a for a, b in zip(drops, drops[1:])), drops
    assert all(b < a for a, b in zip(flows, flows[1:])), flows
    assert drops[-1] > 10.0 and flows[-1] < 0.9 * flows[0]


def test_stenosis_conserves_mass():
    model = load("cca_stenosis")
    sim = Simulation(model)
    V0 = sim.vessel_volume()
    worst, throughput = 0.0, 0.0
    for t in np.linspace(0.0, 1.1, 12)[1:]:
        sim.advance(t)
        net_in = sim.port_volume("inlet") - sim.port_volume("outlet")
        throughput = max(throughput, abs(sim.port_volume("inlet")))
        worst = max(worst, abs(sim.vessel_volume() - V0 - net_in))
    assert throughput > 0.0 and worst <= 1e-10 * throughput, (worst, throughput)


@pytest.mark.parametrize("frequency", [1.0, 5.0, 10.0])
def test_the_drop_has_the_inertance_of_the_throat_under_sinusoidal_flow(frequency):
    """Q = Q_m + Q_a sin(2 pi f t) through a 75 % stenosis with Young and Tsai's inertance
    L = K_u rho L_s / A0 (K_u = 1.2): the drop of total pressure is
    R_v Q + R_t |Q| Q + L dQ/dt.  The flow's derivative is taken here from the run's own
    flow at the stenosis (central differences of 0.1 ms samples, the last of three cycles);
    the part of the drop that is not the quasi-steady law must be L dQ/dt within 2 % of its
    amplitude L 2 pi f Q_a (the core takes dQ/dt over its own steps)."""
    Q_m, Q_a, Ku = 6e-6, 4e-6, 1.2
    t = np.linspace(0.0, 1.0 / frequency, 401)
    wf = Waveform("table", times=t, values=Q_m + Q_a * np.sin(2 * math.pi * frequency * t),
                  period=1.0 / frequency)
    inlet = Port(name="in", vessel="up", end=PROXIMAL, kind="flow", waveform=wf)
    model = _two_vessels(0.25, inlet, Ku=Ku)
    model.probes = [Probe("up", "up", 0.06), Probe("down", "down", 0.0)]
    sim = Simulation(model)
    T = 1.0 / frequency
    sim.advance(2 * T)
    dt = 1e-4
    n = int(round(T / dt)) + 1
    s = sim.advance(3 * T, 2 * T, dt, n)
    A_up, Q_up = s[:, 0, 2], s[:, 0, 1]
    A_down, Q_down = s[:, 1, 2], s[:, 1, 1]
    drop = (BETA * (np.sqrt(A_up) - np.sqrt(A_down))
            + 0.5 * RHO * ((Q_up / A_up) ** 2 - (Q_down / A_down) ** 2))
    L = Ku * RHO * LS / A0
    inertial = drop - young_tsai(Q_up, A0, 0.25 * A0, LS)
    expected = L * np.gradient(Q_up, dt)
    amplitude = L * 2 * math.pi * frequency * Q_a
    err = np.max(np.abs(inertial[1:-1] - expected[1:-1])) / amplitude
    print(f"f = {frequency} Hz: inertial part {np.max(np.abs(inertial)):.2f} Pa, L 2 pi f Q_a "
          f"{amplitude:.2f} Pa, off by {100 * err:.2f} %")
    assert err < 0.02
    assert np.max(np.abs(inertial)) > 0.5 * amplitude  # the flow at the throat does oscillate
