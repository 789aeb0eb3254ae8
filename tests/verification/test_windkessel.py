"""3-element Windkessel outlet at the periodic state: the mean pressure obeys Ohm's law.

At a periodic state the capacitor's pressure returns to its value every cycle, so the
mean flow through R2 equals the mean flow Q_m into the port, and with
P_port - P_C = R1 Q and P_C - P_out = R2 Q_out:

    mean(P_port) = Q_m (R1 + R2) + P_out,    mean(P_C) = Q_m R2 + P_out.

The CCA (scenarios/cca.toml: openBF inflow, R1 = 3.38e8, R2 = 1.78e9, C = 1.75e-10 SI)
is run to its periodic state (cycle-to-cycle 0.1 mmHg), then one more cycle is stepped
in 1 ms pieces: Q_m is the exact volume through the port over the cycle / T (port
volume), the pressures are means of 1 ms samples.  Also with P_out = 10 mmHg, so the
offset is checked too.  Tolerance 1 % (the verification suite's bound for an analytic solution on a coarse grid).
"""
from __future__ import annotations

import numpy as np
import pytest

from hemo_fmu import Simulation

from .conftest import load

TOL = 0.01
from hemo_fmu.units import MMHG  # noqa: E402  (Pa per mmHg: one constant for the package and its tests)


@pytest.mark.parametrize("P_out_mmHg", [0.0, 10.0])
def test_mean_pressure_is_mean_flow_times_total_resistance(P_out_mmHg):
    model = load("cca")
    port = next(p for p in model.ports if p.kind == "windkessel")
    port.P_out = P_out_mmHg * MMHG
    port.P_C0 = port.P_out
    sim = Simulation(model)
    res = sim.run()
    assert res.converged, f"CCA did not reach its periodic state in {res.cycles} cycles"
    T = model.run.period
    n = int(round(T / 1.0e-3))
    t0 = sim.t
    V0 = sim.port_volume(port.name)
    P_port, P_C = np.empty(n), np.empty(n)
    for k in range(n):  # midpoint samples of each 1 ms piece
        sim.advance(t0 + (k + 0.5) * T / n)
        P_port[k] = sim.port_pressure(port.name)
        P_C[k] = sim.capacitor_pressure(port.name)
    sim.advance(t0 + T)
    Q_m = (sim.port_volume(port.name) - V0) / T
    expected_port = Q_m * (port.R + port.R2) + port.P_out
    expected_C = Q_m * port.R2 + port.P_out
    err_port = P_port.mean() / expected_port - 1.0
    err_C = P_C.mean() / expected_C - 1.0
    msg = (f"P_out = {P_out_mmHg} mmHg: mean Q {Q_m:.6e} m^3/s; mean port P "
           f"{P_port.mean() / MMHG:.4f} mmHg vs Q(R1+R2)+P_out {expected_port / MMHG:.4f} mmHg "
           f"({100 * err_port:+.4f} %); mean P_C {P_C.mean() / MMHG:.4f} vs QR2+P_out "
           f"{expected_C / MMHG:.4f} mmHg ({100 * err_C:+.4f} %); tolerance {100 * TOL} %")
    print(msg)
    assert abs(err_port) < TOL, msg
    assert abs(err_C) < TOL, msg
    # the probe at the outlet reports the same port pressure the law was solved for
    outlet_probe = next(p.name for p in model.probes if p.position == model.vessels[0].length)
    P_probe = res.probe(outlet_probe, "P")[:-1].mean()
    Q_probe = res.probe(outlet_probe, "Q")[:-1].mean()
    err_probe = P_probe / (Q_probe * (port.R + port.R2) + port.P_out) - 1.0
    assert abs(err_probe) < TOL, f"from RunResult probes: {100 * err_probe:+.4f} %"
