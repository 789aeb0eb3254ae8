"""The reflective outlet reflects the fraction R_t of an incident pressure wave.

Linear regime (the review's 1 mL/s pulse: dP ~ 13 Pa against beta sqrt(A0) ~ 3.4e4 Pa).
With the linear characteristic impedance Z0 = rho c0 / A0 a probe signal splits into
a forward and a backward pressure wave, P_f = (P + Z0 Q)/2 and P_b = (P - Z0 Q)/2, and
the pressure-wave reflection coefficient is P_b / P_f (same sign for R_t > 0).

1. At the outlet probe z250 (the boundary state itself), with the scenarios as written
   (friction included): max|P_b| / max|P_f| = R_t.
2. Back inside the vessel at z150, inviscid (mu = 0, so that friction does not damp the
   wave over the extra 2 m it travels): the reflected wave that comes back carries
   R_t times the incident one.  This checks what the outlet sends into the vessel,
   including what the boundary face flux and the interior scheme do with it.

Tolerances (the verification suite's bounds): R_t = 0 reflects < 1 % of the incident amplitude; R_t = 0.5 and
1 reflect 50 % and 100 % within 2 % (absolute 0.01 and 0.02 of the incident amplitude).
"""
from __future__ import annotations

import numpy as np
import pytest

from hemo_fmu import Simulation

from .conftest import load, signed_extreme, split_waves, vessel_constants

CASES = [("single_vessel", 0.0), ("single_vessel_rt05", 0.5), ("single_vessel_rt1", 1.0)]


def _tolerance(Rt):
    # < 1 % of the incident amplitude without reflection; 2 % of R_t otherwise
    return 0.01 if Rt == 0.0 else 0.02 * Rt


def _run(name, mu=None, dz=2.0e-3, end_time=1.3):
    model = load(name)
    v = model.vessels[0]
    v.n_cells = int(round(v.length / dz))  # 2 mm: coefficients change < 1e-4 from 1 mm
    if mu is not None:
        model.blood.mu = mu
    model.run.end_time = end_time
    model.run.output_dt = 5.0e-4
    port = next(p for p in model.ports if p.kind == "reflective")
    return model, port.Rt, Simulation(model).run()


@pytest.mark.parametrize("name, Rt_expected", CASES)
def test_outlet_reflection_coefficient(name, Rt_expected):
    model, Rt, res = _run(name)
    assert Rt == Rt_expected, f"{name}.toml has R_t = {Rt}, expected {Rt_expected}"
    k = vessel_constants(model)
    Pf, Pb = split_waves(res.probe("z250", "P"), res.probe("z250", "Q"), k.Z0)
    ratio = signed_extreme(Pb) / signed_extreme(Pf)
    msg = (f"{name}: at z250, P_b/P_f = {ratio:.5f} (max|P_f| = {np.abs(Pf).max():.3f} Pa), "
           f"R_t = {Rt}, tolerance {_tolerance(Rt):.3g}")
    print(msg)
    assert abs(ratio - Rt) < _tolerance(Rt), msg


@pytest.mark.parametrize("name, Rt_expected", CASES)
def test_reflected_wave_returning_into_the_vessel(name, Rt_expected):
    model, Rt, res = _run(name, mu=0.0)
    k = vessel_constants(model)
    t = res.times
    Pf, Pb = split_waves(res.probe("z150", "P"), res.probe("z150", "Q"), k.Z0)
    # the incident pulse passes z = 1.5 m during [1.5/c0, 1.5/c0 + 0.2 s]; its reflection
    # comes back after travelling 2 x 1.0 m more: compare the two windows only
    t_in = 1.5 / k.c0
    t_back = 3.5 / k.c0
    incident = Pf[(t > t_in - 0.05) & (t < t_in + 0.25)]
    reflected = Pb[(t > t_back - 0.05) & (t < t_back + 0.25)]
    assert t[-1] > t_back + 0.25, "run too short to see the reflected wave"
    ratio = signed_extreme(reflected) / signed_extreme(incident)
    msg = (f"{name} (inviscid): reflected/incident at z150 = {ratio:.5f}, R_t = {Rt}, "
           f"tolerance {_tolerance(Rt):.3g}")
    print(msg)
    assert abs(ratio - Rt) < _tolerance(Rt), msg
