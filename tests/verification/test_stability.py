"""Round-off does not grow: a perturbation of 1e-15 in the input stays at round-off level.

Found while measuring grid convergence (test_convergence.py).  The run of that test
(smooth pulse, 1200 cells, inviscid) is repeated with the inflow amplitude multiplied
by (1 + 1e-15).  That change (5e-21 m^2 in the pulse) is below the round-off of the
stored area (eps A0 = 7e-20 m^2), so a stable scheme gives two runs that differ by
round-off only.  Allowed: 1000 eps A0 (accumulated round-off over ~2400 steps).

It runs for each integrator (conftest) at its default CFL, hancock 0.9 and ab2 0.25
(hemo_fmu.integrators, which holds the limits), and at CFL 0.2.  Why ab2's limit is 0.25:
in a smooth monotone stretch of the solution minmod returns the smaller one-sided
difference; where that is the upwind one the linearised scheme is the semi-discrete
Beam-Warming scheme, whose grid-scale mode (theta = pi) has the real eigenvalue -4 c/dz.
AB2 is stable on the negative real axis only for lambda dt >= -1, i.e. for CFL <= 0.25.
Above that the sawtooth grows from round-off until the limiter clips it at ~ A'' dz^2.
Measured with ab2 (1200 cells): growth of the 1e-15 perturbation to 1.8e-10 m^2 (3.5e-5 of
the pulse) at CFL 0.4 and 0.3, 8e-11 at 0.28, 4e-16 at 0.26, and ~2e-18 (round-off) at
CFL <= 0.25.  MUSCL-Hancock, one predictor-corrector step, keeps the perturbation at
round-off up to CFL 1.0 (benchmarks/cfl_limit.py); 0.9 keeps a margin.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from hemo_fmu import Simulation
from hemo_fmu.model import Waveform

from .conftest import DISTAL, PROXIMAL, Port, reflective_port, single_vessel_model

A0, BETA, RHO = 3.22e-4, 1.87e6, 1060.0
L, T_PULSE, Q_AMP, T_EVAL = 0.75, 0.1, 2.0e-5, 0.15
ROUND_OFF = 1000 * np.finfo(float).eps * A0  # m^2: allowed difference of the two runs


def _area(cfl, scale, n_cells=1200):
    t = np.linspace(0.0, T_PULSE, 20001)
    q = scale * Q_AMP * np.sin(math.pi * t / T_PULSE) ** 2
    inlet = Port(name="in", vessel="v", end=PROXIMAL, kind="flow",
                 waveform=Waveform("table", times=np.append(t, 100.0), values=np.append(q, 0.0)))
    model = single_vessel_model(inlet, reflective_port("out", "v", DISTAL, 0.0), length=L,
                                n_cells=n_cells, A0=A0, beta=BETA, rho=RHO, mu=0.0,
                                end_time=T_EVAL, cfl=cfl)
    sim = Simulation(model)
    sim.advance(T_EVAL)
    return sim.A.copy()


@pytest.mark.parametrize("cfl", [None, 0.2], ids=["default_cfl", "cfl_0.2"])
def test_round_off_perturbation_does_not_grow(cfl):
    a = _area(cfl, 1.0)
    b = _area(cfl, 1.0 + 1e-15)
    amplitude = a.max() - A0
    diff = np.abs(a - b).max()
    msg = (f"cfl = {cfl or 'default'}: a 1e-15 relative change of the inflow changes A by "
           f"{diff:.3e} m^2 = {diff / amplitude:.2e} of the pulse amplitude {amplitude:.3e} m^2 "
           f"(allowed: round-off, {ROUND_OFF:.1e} m^2)")
    print(msg)
    assert diff < ROUND_OFF, msg
