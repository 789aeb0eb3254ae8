"""Grid convergence on a smooth problem: MUSCL + Rusanov is second order with either integrator.

A uniform vessel (the review's A0 = 3.22 cm^2, beta = 1.87e6 Pa/m, c0 = 3.98 m/s),
L = 0.75 m, inviscid, non-reflecting outlet (R_t = 0), driven by the smooth (C^1)
inflow pulse Q(t) = Q_a sin^2(pi t / T_p) for t < T_p, T_p = 0.1 s, Q_a = 2e-5 m^3/s
(peak dA/A0 = 1.5 %: moderately nonlinear, far from shock formation).  At t = 0.15 s
the pulse (0.4 m long) lies wholly inside the vessel.  The pulse is given as a table
of 20001 points (5 us apart, finer than every time step) so the inflow is smooth to
round-off in the scheme's eyes.

Richardson self-convergence on nested grids N, 2N, 4N, 8N (N = 300: 160..1280 cells
per pulse length): e_h = ||A_h - R(A_h/2)||_1 (R: average of the two fine cells in each
coarse cell), observed order p = log2(e_h / e_h/2).  Required: p >= 1.8 for every pair.

It runs for each integrator (conftest) at its default CFL (hancock 0.9, ab2 0.25, the
limits of hemo_fmu.integrators) and at CFL 0.2.  Why ab2 stops at 0.25: at CFL 0.4 (no
longer accepted) AB2 gave 1.55, 1.78 (1.77 for 1200/2400/4800), being unstable for the
grid-scale mode wherever minmod picks the upwind one-sided slope (see test_stability.py
for the diagnosis); the noise it grows from round-off is clipped by the limiter at
~ A'' dz^2, the size of the truncation error, and spoils the convergence.  At CFL 0.2
(inside AB2's stability interval) the same grids give 1.85, 1.90 (1.92 with 4800): the
reconstruction, fluxes, ports and time stepping are second order.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from hemo_fmu import Simulation
from hemo_fmu.model import Waveform

from .conftest import (DISTAL, PROXIMAL, Port, cell_average_restrict, reflective_port,
                       single_vessel_model)

A0, BETA, RHO = 3.22e-4, 1.87e6, 1060.0
L = 0.75
T_PULSE, Q_AMP = 0.1, 2.0e-5
T_EVAL = 0.15
ORDER_MIN = 1.8


def _inflow():
    t = np.linspace(0.0, T_PULSE, 20001)
    q = Q_AMP * np.sin(math.pi * t / T_PULSE) ** 2
    return Waveform("table", times=np.append(t, 100.0), values=np.append(q, 0.0), period=0.0)


def _area_at(n_cells, cfl=None):
    inlet = Port(name="in", vessel="v", end=PROXIMAL, kind="flow", waveform=_inflow())
    model = single_vessel_model(inlet, reflective_port("out", "v", DISTAL, 0.0), length=L,
                                n_cells=n_cells, A0=A0, beta=BETA, rho=RHO, mu=0.0,
                                end_time=T_EVAL)
    if cfl is not None:
        model.run.cfl = cfl
    sim = Simulation(model)
    sim.advance(T_EVAL)
    assert sim.t == T_EVAL
    return sim.A.copy()


def _orders(grids, cfl=None):
    areas = [_area_at(n, cfl) for n in grids]
    errors = []
    for k in range(len(grids) - 1):
        dz = L / grids[k]
        errors.append(float(np.sum(np.abs(areas[k] - cell_average_restrict(areas[k + 1], 2))) * dz))
    orders = [math.log2(errors[k] / errors[k + 1]) for k in range(len(errors) - 1)]
    peak = (areas[-1].max() - A0) / A0
    return errors, orders, peak


def _report(grids, errors, orders, peak):
    return (f"grids {grids} cells; L1 self-differences of A {['%.3e' % e for e in errors]} m^3; "
            f"observed orders {['%.3f' % p for p in orders]} (required >= {ORDER_MIN}); "
            f"peak dA/A0 = {peak:.4f}")


@pytest.mark.parametrize("cfl", [None, 0.2], ids=["default_cfl", "cfl_0.2"])
def test_observed_order(cfl):
    grids = [300, 600, 1200, 2400]
    errors, orders, peak = _orders(grids, cfl)
    msg = f"cfl = {cfl or 'default'}: " + _report(grids, errors, orders, peak)
    print(msg)
    assert peak > 0.01, "the pulse is not in the vessel at the evaluation time"
    assert min(orders) >= ORDER_MIN, msg
