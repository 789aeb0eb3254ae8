"""A small pulse travels at the Moens-Korteweg speed c0 = sqrt(beta sqrt(A0) / (2 rho)).

The review's single vessel (scenarios/single_vessel.toml: 2.5 m, A0 = 3.22 cm^2,
beta = 1.87e6 Pa/m, half-sine inflow 1 mL/s, non-reflecting outlet).  The pulse is
linear (u/c ~ 1e-3), so its arrival times at the probes z = 0.5, 1.0, 1.5, 2.5 m lie on
a line whose slope is c0.  Cells are coarsened to 2 mm (the measured speed changes by
< 0.05 % between 1 and 2 mm) and probes are sampled every 0.2 ms.

Tolerance: 1 % of c0 (the verification suite's bound for an analytic value).  Two arrival measures: the pulse centroid (robust to
the small friction wake) and the parabola-refined peak.
"""
from __future__ import annotations

import numpy as np
import pytest

from hemo_fmu import Simulation

from .conftest import centroid_time, load, peak_time, vessel_constants

TOL = 0.01  # relative error of the measured speed
PROBES = ("z50", "z100", "z150", "z250")


def _measured_speed(beta_factor=1.0, A0_factor=1.0, dz=2.0e-3):
    model = load("single_vessel")
    v = model.vessels[0]
    v.A0, v.beta = v.A0.scaled(A0_factor), v.beta.scaled(beta_factor)
    v.n_cells = int(round(v.length / dz))
    k = vessel_constants(model)
    c0 = k.c0
    # until the whole pulse (0.2 s long) has passed the last probe
    # (a whole number of output steps: see test_sampling.py for why)
    model.run.output_dt = 2.0e-4
    model.run.end_time = np.ceil((2.5 / c0 + 0.3) / 2.0e-4) * 2.0e-4
    res = Simulation(model).run()
    z = np.array([p.position for p in model.probes if p.name in PROBES])
    t_c = np.array([centroid_time(res.times, res.probe(n, "P")) for n in PROBES])
    t_p = np.array([peak_time(res.times, res.probe(n, "P")) for n in PROBES])
    c_centroid = np.polyfit(t_c, z, 1)[0]
    c_peak = np.polyfit(t_p, z, 1)[0]
    return c0, c_centroid, c_peak


@pytest.mark.parametrize("beta_factor, A0_factor", [(1.0, 1.0), (4.0, 1.0), (1.0, 0.25)],
                         ids=["review", "beta_x4", "A0_quarter"])
def test_pulse_travels_at_moens_korteweg_speed(beta_factor, A0_factor):
    c0, c_centroid, c_peak = _measured_speed(beta_factor, A0_factor)
    err_c = (c_centroid - c0) / c0
    err_p = (c_peak - c0) / c0
    msg = (f"c0 = {c0:.5f} m/s; centroid speed {c_centroid:.5f} m/s ({100 * err_c:+.3f} %), "
           f"peak speed {c_peak:.5f} m/s ({100 * err_p:+.3f} %); tolerance {100 * TOL} %")
    print(msg)
    assert abs(err_c) < TOL, msg
    assert abs(err_p) < TOL, msg
