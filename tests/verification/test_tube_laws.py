"""The olufsen and power tube laws in the solver: wave speed, a vein below its reference
area, grid order, and a bifurcation of mixed laws.

Analytic quantities are written out here from each law's published form (not taken from
hemo_fmu.physics):

* Olufsen: P = p0 + (4/3)(Eh/r0)(1 - sqrt(A0/A)), Eh/r0 = k1 exp(k2 r0) + k3, so
  c0^2 = (A0/rho) dP/dA(A0) = (2/3)(Eh/r0)/rho;
* Nektar++'s power law: c0^2 = beta sqrt(A0)/(2 rho), b = 2 rho c0^2/(p0 - P_collapse),
  P = p0 + (2 rho c0^2/b)((A/A0)^(b/2) - 1), so A(P) = A0 (1 + b (P - p0)/(2 rho c0^2))^(2/b).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from hemo_fmu import Simulation
from hemo_fmu.model import Waveform
from hemo_fmu.scenario import model_from_dict

from .conftest import (DISTAL, PROXIMAL, Port, cell_average_restrict, centroid_time, load,
                       peak_time, pressure_port, reflective_port, single_vessel_model,
                       use_integrator)

RHO = 1060.0
K1, K2, K3 = 2.0e6, -2253.0, 8.65e4  # Olufsen's constants in SI (Pa, 1/m, Pa)
TOL = 0.01  # relative error of a measured wave speed (as the elastic wave-speed test)


def olufsen_c0(A0, rho=RHO):
    eh_r0 = K1 * math.exp(K2 * math.sqrt(A0 / math.pi)) + K3
    return math.sqrt(2.0 / 3.0 * eh_r0 / rho)


def olufsen_pressure(A, A0, p0=0.0):
    eh_r0 = K1 * math.exp(K2 * math.sqrt(A0 / math.pi)) + K3
    return p0 + 4.0 / 3.0 * eh_r0 * (1.0 - np.sqrt(A0 / np.asarray(A)))


def power_c0(A0, beta, rho=RHO):
    return math.sqrt(beta * math.sqrt(A0) / (2.0 * rho))


def power_b(A0, beta, p0, P_collapse, rho=RHO):
    return 2.0 * rho * power_c0(A0, beta, rho) ** 2 / (p0 - P_collapse)


def power_pressure(A, A0, beta, p0, P_collapse, rho=RHO):
    c0, b = power_c0(A0, beta, rho), power_b(A0, beta, p0, P_collapse, rho)
    return p0 + 2.0 * rho * c0 * c0 / b * ((np.asarray(A) / A0) ** (b / 2.0) - 1.0)


def power_area(P, A0, beta, p0, P_collapse, rho=RHO):
    c0, b = power_c0(A0, beta, rho), power_b(A0, beta, p0, P_collapse, rho)
    return A0 * (1.0 + b * (P - p0) / (2.0 * rho * c0 * c0)) ** (2.0 / b)


# ------------------------------------------------------------------ wave speed
PROBES = ("z50", "z100", "z150", "z250")
VEIN_BETA_FACTOR = 0.25  # the power-law case: a softer wall (c0 ~ 2 m/s), m = b/2 ~ 3


def _measured_speed(law, dz=2.0e-3):
    """The review's single vessel (2.5 m, A0 = 3.22 cm^2, half-sine inflow, absorbing outlet)
    with another law; the inflow is 10 times smaller than the review's, so the pulse stays
    linear also for the power law's large exponent."""
    model = load("single_vessel")
    v = model.vessels[0]
    v.law = law
    A0 = float(v.A0_at(np.array([0.0]))[0])
    if law == "olufsen":
        c0 = olufsen_c0(A0)
    else:
        v.beta = v.beta.scaled(VEIN_BETA_FACTOR)
        c0 = power_c0(A0, float(v.beta_at(np.array([0.0]))[0]))
    v.n_cells = int(round(v.length / dz))
    inlet = next(p for p in model.ports if p.kind == "flow")
    inlet.waveform.scale *= 0.1
    model.run.output_dt = 2.0e-4
    model.run.end_time = np.ceil((2.5 / c0 + 0.3) / 2.0e-4) * 2.0e-4
    res = Simulation(model).run()
    z = np.array([p.position for p in model.probes if p.name in PROBES])
    P = [res.probe(n, "P") for n in PROBES]
    assert all(np.all(np.isfinite(p)) for p in P)
    t_c = np.array([centroid_time(res.times, p) for p in P])
    t_p = np.array([peak_time(res.times, p) for p in P])
    return c0, np.polyfit(t_c, z, 1)[0], np.polyfit(t_p, z, 1)[0]


@pytest.mark.parametrize("law", ["olufsen", "power"])
def test_pulse_travels_at_the_laws_wave_speed(law):
    c0, c_centroid, c_peak = _measured_speed(law)
    err_c, err_p = (c_centroid - c0) / c0, (c_peak - c0) / c0
    msg = (f"{law}: c0 = {c0:.5f} m/s; centroid speed {c_centroid:.5f} m/s ({100 * err_c:+.3f} %), "
           f"peak speed {c_peak:.5f} m/s ({100 * err_p:+.3f} %); tolerance {100 * TOL} %")
    print(msg)
    assert abs(err_c) < TOL, msg
    assert abs(err_p) < TOL, msg


# ------------------------------------------------------------------ a vein below A0
def test_power_law_vein_settles_at_a_negative_transmural_pressure():
    """A vein (power law, P_collapse = -10 mmHg) between a pressure port held at -6 mmHg,
    between collapse and p0 = 0, and a closed end drains from rest to the area the
    inverse law gives (21 % below A0), with no NaN on the way; friction damps the sloshing."""
    A0, beta, p0 = 1.2e-5, 3.0e6, 0.0
    P_collapse, P_in = -10.0 * 133.322387415, -6.0 * 133.322387415
    inlet = pressure_port("in", "v", PROXIMAL, P_in)
    model = single_vessel_model(inlet, reflective_port("out", "v", DISTAL, 1.0), length=0.1,
                                n_cells=50, A0=A0, beta=beta, mu=4.0e-3, end_time=6.0,
                                output_dt=1e-2)
    v = model.vessels[0]
    v.law, v.P_collapse = "power", P_collapse
    sim = Simulation(model)
    res = sim.run()
    A_expected = power_area(P_in, A0, beta, p0, P_collapse)
    assert A_expected < 0.8 * A0
    assert np.all(np.isfinite(res.samples))
    assert np.all(res.probe("pL", "A") < A0 + 1e-12)  # drained, never above rest
    err_A = float(np.max(np.abs(sim.A / A_expected - 1.0)))
    err_P = float(np.max(np.abs(power_pressure(sim.A, A0, beta, p0, P_collapse) - P_in)))
    q_max = float(np.max(np.abs(sim.Q)))
    msg = (f"A/A0 expected {A_expected / A0:.6f}; max |A/A_expected - 1| = {err_A:.2e}; "
           f"max |P - P_in| = {err_P:.2e} Pa; max |Q| = {q_max:.2e} m^3/s")
    print(msg)
    assert err_A < 1e-9, msg  # friction damps the sloshing to round-off in 6 s
    assert err_P < 1e-6, msg


# ------------------------------------------------------------------ grid order, olufsen
A0_ORDER, L_ORDER = 3.22e-4, 0.75
T_PULSE, Q_AMP, T_EVAL = 0.1, 2.0e-5, 0.1
ORDER_MIN = 1.8


def _olufsen_area_at(n_cells):
    """The smooth sin^2 pulse of test_convergence.py in a uniform olufsen vessel (c0 = 7.4 m/s:
    evaluated at 0.1 s, when the 0.74 m pulse has just entered the 0.75 m vessel)."""
    t = np.linspace(0.0, T_PULSE, 20001)
    q = Q_AMP * np.sin(math.pi * t / T_PULSE) ** 2
    wf = Waveform("table", times=np.append(t, 100.0), values=np.append(q, 0.0), period=0.0)
    inlet = Port(name="in", vessel="v", end=PROXIMAL, kind="flow", waveform=wf)
    model = single_vessel_model(inlet, reflective_port("out", "v", DISTAL, 0.0),
                                length=L_ORDER, n_cells=n_cells, A0=A0_ORDER, mu=0.0,
                                end_time=T_EVAL)
    model.vessels[0].law = "olufsen"
    sim = Simulation(model)
    sim.advance(T_EVAL)
    assert sim.t == T_EVAL
    return sim.A.copy()


def test_observed_order_olufsen():
    grids = [300, 600, 1200, 2400]
    areas = [_olufsen_area_at(n) for n in grids]
    errors = [float(np.sum(np.abs(areas[k] - cell_average_restrict(areas[k + 1], 2))))
              * L_ORDER / grids[k] for k in range(len(grids) - 1)]
    orders = [math.log2(errors[k] / errors[k + 1]) for k in range(len(errors) - 1)]
    peak = (areas[-1].max() - A0_ORDER) / A0_ORDER
    msg = (f"olufsen: grids {grids}; L1 self-differences {['%.3e' % e for e in errors]} m^3; "
           f"orders {['%.3f' % p for p in orders]} (required >= {ORDER_MIN}); peak dA/A0 {peak:.4f}")
    print(msg)
    assert peak > 0.003, "the pulse is not in the vessel at the evaluation time"
    assert min(orders) >= ORDER_MIN, msg


# ------------------------------------------------------------------ mixed-law bifurcation
def _mixed_bifurcation():
    """An elastic parent splitting into an olufsen and a power-law daughter, Windkessel outlets."""
    vessels = [dict(name="parent", length=0.2, radius=6e-3, beta=1.5e6 / 1.2, cell_size=2e-3),
               dict(name="olu", length=0.15, radius=4e-3, law="olufsen", cell_size=2e-3),
               dict(name="pow", length=0.15, radius=4.5e-3, beta=2.0e6, law="power",
                    P_collapse=-1500.0, cell_size=2e-3)]
    ports = [dict(name="inlet", at="parent:proximal", type="flow",
                  waveform=dict(kind="half_sine", amplitude=1.5e-4, duration=0.3)),
             dict(name="out_olu", at="olu:distal", type="windkessel", R2=1.5e9, C=4e-10),
             dict(name="out_pow", at="pow:distal", type="windkessel", R2=2.0e9, C=3e-10)]
    data = dict(scenario=dict(name="mixed"), blood=dict(rho=RHO, mu=4e-3),
                run=dict(end_time=0.8, output_dt=1e-3), vessels=vessels, ports=ports,
                junctions=[dict(name="split", ends=["parent:distal", "olu:proximal",
                                                    "pow:proximal"])])
    return use_integrator(model_from_dict(data, "<mixed>", None))


def _written_pressure(vessel, A):
    A0 = float(vessel.A0_at(np.array([0.0]))[0])
    if vessel.law == "olufsen":
        return float(olufsen_pressure(A, A0, vessel.p0))
    beta = float(vessel.beta_at(np.array([0.0]))[0])
    if vessel.law == "power":
        return float(power_pressure(A, A0, beta, vessel.p0, vessel.P_collapse))
    return vessel.p0 + beta * (math.sqrt(A) - math.sqrt(A0))


def test_mixed_law_bifurcation_conserves_mass_and_total_pressure():
    model = _mixed_bifurcation()
    sim = Simulation(model)
    v0 = sim.vessel_volume()
    ends = [(sim.layout.end_index(n, e), e, model.vessel(n)) for n, e in model.junctions[0].ends]
    worst_mass, worst_h, peak_dp = 0.0, 0.0, 0.0
    t = 0.0
    while t < model.run.end_time - 1e-12:
        t += 2e-3
        sim.advance(t)  # a Newton failure would raise here
        inflow, q_unit, H, P = 0.0, 0.0, [], []
        for e, end, vessel in ends:
            A, Q = sim.UbA[e], sim.UbQ[e]
            inflow += Q if end == DISTAL else -Q
            p = _written_pressure(vessel, A)
            # the flow unit of the invariants, A c, whose round-off sets the floor of q
            h = 1e-6 * A
            dp_da = (_written_pressure(vessel, A + h) - _written_pressure(vessel, A - h)) / (2 * h)
            q_unit += A * math.sqrt(A / RHO * dp_da)
            P.append(p)
            H.append(p + 0.5 * RHO * (Q / A) ** 2)
        worst_mass = max(worst_mass, abs(inflow) / q_unit)
        worst_h = max(worst_h, float(np.ptp(H)) / (max(abs(h) for h in H) + 1.0))
        peak_dp = max(peak_dp, max(P))
    assert np.all(np.isfinite(sim.A)) and np.all(np.isfinite(sim.Q))
    assert peak_dp > 500.0, f"the pulse never reached the node (peak pressure {peak_dp:.3g} Pa)"
    assert worst_mass < 1e-13, f"mass imbalance at the node: {worst_mass:.3g} (units of A c)"
    assert worst_h < 1e-10, f"total pressure differs between the node's ends by {worst_h:.3g}"
    inflow = sim.port_volume("inlet")
    outflow = sim.port_volume("out_olu") + sim.port_volume("out_pow")
    stored = sim.vessel_volume() - v0
    assert abs(inflow - outflow - stored) < 1e-11 * abs(inflow), (inflow, outflow, stored)
