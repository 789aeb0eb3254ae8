"""Steady flow through a long stiff tube with friction obeys Poiseuille's law.

A uniform tube, r = 2 mm (A0 = 12.6 mm^2), L = 0.2 m, constant inflow Q = 1 mL/s,
blood mu = 4 mPa s, parabolic profile gamma = 2 (K_R = 8 pi mu / rho).  The steady
momentum balance is  (A/rho) dP/dz = -K_R Q/A + (Q^2/A^2) dA/dz; the tube is stiff
(beta sqrt(A0) = 1.3e6 Pa >> the pressures), so A is uniform to 1e-4 and the convective
term is 1e-8 of the friction term:

    dP = 8 pi mu L Q / A^2     (A: the area in the tube, read from a probe)

Outlets: a prescribed pressure P = 0 (reflecting: the transient decays through
friction only, e-fold ~0.25 s, so 3.5 s are run) and a Windkessel with R1 = rho c0/A0
(absorbing: steady after a few transits).

Tolerance: 1 % (the verification suite's bound for an analytic value) on the drop between the end probes and between the
interior probes at L/4 and 3L/4.  Also checked: the flow is uniform along the tube
(steady state reached) to 1e-4.

For any velocity profile the friction is K_R = 2 pi (gamma + 2) mu / rho; the same
steady drop with gamma = 9 is (gamma + 2)/4 = 11/4 times the Poiseuille one.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from hemo_fmu import Simulation

from .conftest import (DISTAL, PROXIMAL, Probe, flow_port, impedance, pressure_port,
                       single_vessel_model, windkessel_port)

R0 = 2.0e-3
A0 = math.pi * R0 ** 2
L = 0.2
Q = 1.0e-6
MU = 4.0e-3
RHO = 1060.0
BETA = 3.6e8  # Pa/m: beta sqrt(A0) = 1.28e6 Pa
TOL = 0.01
PROBES = [Probe("p0", "v", 0.0), Probe("p1", "v", 0.25 * L), Probe("pm", "v", 0.5 * L),
          Probe("p3", "v", 0.75 * L), Probe("pL", "v", L)]


def _steady(outlet_kind, gamma=2.0, n_cells=100):
    if outlet_kind == "pressure":
        outlet = pressure_port("out", "v", DISTAL, 0.0)
        t_end = 3.5
    else:
        outlet = windkessel_port("out", "v", DISTAL, R1=impedance(A0, BETA, RHO), R2=1.0e8,
                                 C=1.0e-12)
        t_end = 0.5
    model = single_vessel_model(flow_port("in", "v", PROXIMAL, Q), outlet, length=L,
                                n_cells=n_cells, A0=A0, beta=BETA, gamma=gamma, rho=RHO, mu=MU,
                                probes=PROBES, end_time=t_end)
    sim = Simulation(model)
    s = sim.advance(t_end, t_end, 1.0, 1)[0]  # one sample at t_end: (probe, [P, Q, A, u])
    return {p.name: s[k] for k, p in enumerate(PROBES)}


@pytest.mark.parametrize("outlet_kind", ["pressure", "windkessel"])
def test_poiseuille_pressure_drop(outlet_kind):
    s = _steady(outlet_kind)
    flows = np.array([s[n][1] for n in s])
    assert np.max(np.abs(flows / Q - 1.0)) < 1e-4, f"not steady: Q along the tube = {flows}"
    A = s["pm"][2]
    dP_theory = 8.0 * math.pi * MU * L * Q / A ** 2
    dP_ends = s["p0"][0] - s["pL"][0]
    dP_inner = (s["p1"][0] - s["p3"][0]) * 2.0  # over L/2, scaled to L
    err_ends = dP_ends / dP_theory - 1.0
    err_inner = dP_inner / dP_theory - 1.0
    msg = (f"{outlet_kind} outlet: dP theory {dP_theory:.4f} Pa (A = {A:.6e} m^2); "
           f"ends {dP_ends:.4f} Pa ({100 * err_ends:+.4f} %), "
           f"L/4..3L/4 x2 {dP_inner:.4f} Pa ({100 * err_inner:+.4f} %); tolerance {100 * TOL} %")
    print(msg)
    assert abs(err_ends) < TOL, msg
    assert abs(err_inner) < TOL, msg


def test_friction_scales_with_profile_coefficient():
    """K_R = 2 pi (gamma + 2) mu / rho (profile gamma): gamma = 9 gives 11/4 of the gamma = 2 drop."""
    s = _steady("windkessel", gamma=9.0)
    A = s["pm"][2]
    dP_theory = 2.0 * math.pi * (9.0 + 2.0) * MU * L * Q / A ** 2
    dP = s["p0"][0] - s["pL"][0]
    err = dP / dP_theory - 1.0
    msg = f"gamma = 9: dP {dP:.4f} Pa, theory {dP_theory:.4f} Pa ({100 * err:+.4f} %)"
    print(msg)
    assert abs(err) < TOL, msg
