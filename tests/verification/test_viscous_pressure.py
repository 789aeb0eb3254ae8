"""Probes report the total pressure on a viscoelastic wall: the elastic P(A) plus the wall's
viscous part, with the elastic part beside it (issue 27, item 2).

For the Kelvin-Voigt wall the viscous part is (Gamma / (A0 sqrt(A))) dA/dt; for openBF's
form openBF's writer's C_v rho / A dA/dt.  Checked against those formulas evaluated here
on the run's own A(t) (central differences of the samples), within 2 % of the largest
viscous part (the run takes dA/dt over its own step, the check over the samples'
spacing); an elastic wall's total and elastic pressures are the same numbers.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from hemo_fmu import Simulation
from hemo_fmu.rows import SMP_A, SMP_P, SMP_P_ELASTIC

from .conftest import load

DT = 2e-5  # s: the sample spacing
T_END = 0.4


def _run(model):
    sim = Simulation(model)
    n = int(round(T_END / DT)) + 1
    return sim, sim.advance(T_END, 0.0, DT, n)


@pytest.mark.parametrize("term", ["kelvin_voigt", "openbf"])
def test_total_pressure_is_elastic_plus_the_wall_s_viscous_part(term):
    model = load("single_vessel_visco")
    vessel = model.vessels[0]
    vessel.viscous_term = term
    sim, s = _run(model)
    k = sim.probe_names.index("z100")
    z = next(p.position for p in model.probes if p.name == "z100")
    A = s[:, k, SMP_A]
    dadt = np.gradient(A, DT)
    Gamma, A0 = float(vessel.Gamma_at(z)), float(vessel.A0_at(z))
    if term == "kelvin_voigt":
        expected = Gamma / (A0 * np.sqrt(A)) * dadt
    else:
        expected = Gamma / (model.blood.rho * math.sqrt(A0)) * model.blood.rho / A * dadt
    viscous = s[:, k, SMP_P] - s[:, k, SMP_P_ELASTIC]
    scale = np.max(np.abs(expected))
    assert scale > 0.1  # Pa: the pulse moves the wall (the check is not of zeros)
    err = np.max(np.abs(viscous[2:-2] - expected[2:-2])) / scale
    print(f"{term}: largest viscous part {scale:.1f} Pa, off by {100 * err:.2f} %")
    assert err < 0.02


def test_an_elastic_wall_s_total_pressure_is_its_elastic_pressure():
    sim, s = _run(load("single_vessel"))
    assert np.array_equal(s[..., SMP_P], s[..., SMP_P_ELASTIC])


def test_probes_csv_gives_the_elastic_part_beside_the_total(tmp_path, integrator):
    """hemo-fmu run of a viscoelastic scenario: <probe>:P is the total pressure and
    <probe>:P_elastic follows it, for every probe on a viscous wall (and only there)."""
    from hemo_fmu.results import probe_table, viscous_probes
    model = load("aortic_bifurcation_visco")
    model.run.max_cycles = 1
    result = Simulation(model).run()
    header, table = probe_table(result, viscous=viscous_probes(model))
    for k, name in enumerate(result.probe_names):
        i = header.index(f"{name}:P")
        assert header[i + 4] == f"{name}:P_elastic"
        assert np.array_equal(table[:, i], result.samples[:, k, SMP_P])
        assert np.array_equal(table[:, i + 4], result.samples[:, k, SMP_P_ELASTIC])
        assert np.max(np.abs(table[:, i] - table[:, i + 4])) > 0.1  # Pa: they differ
    plain = load("aortic_bifurcation")
    assert viscous_probes(plain) == set()


@pytest.mark.parametrize("term", ["kelvin_voigt", "openbf"])
def test_a_port_on_a_viscous_wall_reports_the_total_pressure(term):
    """Simulation.port_pressure (a tree FMU's <port>.P) is the port law's elastic pressure
    plus the wall's viscous part, with the boundary state's dA/dt; port_pressure_elastic
    is the elastic part.  Checked on the port's own A(t): each call below is one time step
    (DT is shorter than the step the CFL number allows), so the viscous part must be the
    formula with the backward difference of the recorded areas, to round-off."""
    model = load("single_vessel_visco")
    vessel = model.vessels[0]
    vessel.viscous_term = term
    port = next(p for p in model.ports if p.end == "proximal")
    sim = Simulation(model)
    t = np.arange(1, 2001) * DT
    A, P, P_e = np.empty(len(t)), np.empty(len(t)), np.empty(len(t))
    e = sim.layout.port_end[port.name]
    for k, tk in enumerate(t):
        sim.advance(tk)
        A[k], P[k], P_e[k] = sim.UbA[e], sim.port_pressure(port.name), sim.port_pressure_elastic(port.name)
    Gamma, A0 = float(vessel.Gamma_at(0.0)), float(vessel.A0_at(0.0))
    k_visc = Gamma / A0 if term == "kelvin_voigt" else Gamma / math.sqrt(A0)
    power = 0.5 if term == "kelvin_voigt" else 1.0
    assert sim.steps == len(t)  # one step a call
    expected = k_visc / A[1:] ** power * np.diff(A) / DT
    scale = np.max(np.abs(expected))
    assert scale > 0.1
    err = np.max(np.abs((P - P_e)[1:] - expected)) / scale
    print(f"{term}: the port's viscous part up to {scale:.2f} Pa, off by {err:.1e} of it")
    assert err < 1e-9
