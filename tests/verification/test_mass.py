"""Mass (volume) conservation: what enters through the ports is in the vessels or has left.

Finite volumes conserve mass exactly when the volume through each port is integrated
with the same time weights as the boundary face fluxes of the update: then

    V_vessels(t) - V_vessels(0) = sum over ports of (volume in) - (volume out)

to round-off at every time.  sim.port_volume is in the vessel's direction (into the
tree at a proximal end, out of it at a distal end).  With Windkessel outlets the
volume that left the tree is in the capacitor, C (P_C - P_C0), or has gone through R2
(sim.venous_volume), so tree + capacitors + venous volume = volume in.

Tolerance: 1e-10 of the volume that passed the inlet (conservation to round-off: far above
the sum of a few thousand steps' rounding, far below any real leak), checked at 20
instants of each run.  The round-off floor is ~ eps x V_vessels x sqrt(steps):
1e-19 m^3 for the single vessel (1e-12 of its small throughput).
"""
from __future__ import annotations

import numpy as np
import pytest

from hemo_fmu import Simulation

from .conftest import (DISTAL, PROXIMAL, load, pressure_port, single_vessel_model,
                       thevenin_port, impedance)

REL_TOL = 1e-10


def _port_balance(sim, model):
    """(vessel volume change - net volume in through the ports, |volume through the inlet|)."""
    net_in, inlet = 0.0, 0.0
    for port in model.ports:
        v = sim.port_volume(port.name)
        net_in += v if port.end == PROXIMAL else -v
        if port.kind in ("flow", "pressure", "thevenin") and port.end == PROXIMAL:
            inlet = max(inlet, abs(v))
    return net_in, inlet


def _check_run(sim, model, t_end, with_windkessel=False):
    V0 = sim.vessel_volume()
    P_C0 = {p.name: sim.capacitor_pressure(p.name) for p in model.ports if p.kind == "windkessel"}
    worst, worst_wk, throughput = 0.0, 0.0, 0.0
    for t in np.linspace(0.0, t_end, 21)[1:]:
        sim.advance(t)
        dV = sim.vessel_volume() - V0
        net_in, inlet = _port_balance(sim, model)
        throughput = max(throughput, inlet)
        worst = max(worst, abs(dV - net_in))
        if with_windkessel:
            stored = 0.0
            vin = 0.0
            for port in model.ports:
                if port.kind == "windkessel":
                    stored += port.C * (sim.capacitor_pressure(port.name) - P_C0[port.name])
                    stored += sim.venous_volume(port.name)
                elif port.end == PROXIMAL:
                    vin += sim.port_volume(port.name)
            worst_wk = max(worst_wk, abs(dV + stored - vin))
    return worst, worst_wk, throughput


@pytest.mark.parametrize("name", ["single_vessel", "single_vessel_rt05", "single_vessel_rt1"])
def test_single_vessel_volume_balance(name):
    model = load(name)
    model.vessels[0].n_cells = 1250
    sim = Simulation(model)
    worst, _, throughput = _check_run(sim, model, 1.5)
    msg = (f"{name}: max |dV - (in - out)| = {worst:.3e} m^3, inlet volume {throughput:.3e} m^3 "
           f"(relative {worst / throughput:.2e}, allowed {REL_TOL:.0e})")
    print(msg)
    assert throughput > 0
    assert worst <= REL_TOL * throughput, msg


@pytest.mark.parametrize("name", ["cca", "aortic_bifurcation"])
def test_windkessel_tree_volume_balance(name):
    """Tree (with a junction for the bifurcation) + capacitors + venous volume = inflow."""
    model = load(name)
    sim = Simulation(model)
    worst, worst_wk, throughput = _check_run(sim, model, 2.0 * model.run.period,
                                             with_windkessel=True)
    msg = (f"{name}: ports {worst:.3e} m^3, tree+capacitor+venous {worst_wk:.3e} m^3, "
           f"inflow {throughput:.3e} m^3 (relative {worst / throughput:.2e}, "
           f"{worst_wk / throughput:.2e}; allowed {REL_TOL:.0e})")
    print(msg)
    assert worst <= REL_TOL * throughput, msg
    assert worst_wk <= REL_TOL * throughput, msg


def test_valve_and_thevenin_volume_balance():
    """Volume stays balanced while a valve opens and closes (water hammer, inviscid)."""
    A0, beta, rho = 2.0e-5, 2.0e7, 1060.0
    R = 2.0 * impedance(A0, beta, rho)
    model = single_vessel_model(thevenin_port("in", "v", PROXIMAL, R, 5000.0, valve=True),
                                pressure_port("out", "v", DISTAL, 10000.0), A0=A0, beta=beta,
                                rho=rho, mu=0.0)
    sim = Simulation(model)
    worst, _, throughput = _check_run(sim, model, 1.0)
    # the volume that went in through the valve, and the outlet's (both directions)
    scale = abs(sim.port_volume("in")) + abs(sim.port_volume("out"))
    msg = f"valve: max |dV - (in - out)| = {worst:.3e} m^3, port volumes {scale:.3e} m^3"
    print(msg)
    assert worst <= REL_TOL * scale, msg
