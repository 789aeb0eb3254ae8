"""The tube laws (elastic, olufsen, power) as one family, checked against each law as it is
written in its source, and their scenario keys.

The family (physics.py) is P = p0 + (G/(2m)) (A^m - A0^m) with c^2 = G A^m / (2 rho).  Each
law is written out here again in its own published form (Olufsen's (4/3)(Eh/r0)(1 -
sqrt(A0/A)), Nektar++'s PowerPressureArea with b = 2 rho c0^2 / (P_ext - P_collapse)), and
the derived quantities (wave speed, invariants, pressure flux) are integrated or
differentiated numerically from that written pressure, so the closed forms of the family
cannot agree with themselves by construction.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import quad

from hemo_fmu import Simulation, SimulationError, core, physics
from hemo_fmu.errors import ScenarioError
from hemo_fmu.profiles import Linear
from hemo_fmu.scenario import model_from_dict

RHO = 1060.0
A0 = 3.0e-5  # m^2 (r0 = 3.1 mm)
BETA = 4.0e6  # Pa/m
P0 = 1.0e3  # Pa
P_COLLAPSE = -1.5e3  # Pa
R0 = math.sqrt(A0 / math.pi)


def _olufsen_written(A, k1=2.0e6, k2=-2253.0, k3=8.65e4):
    """Olufsen's law: P = p0 + (4/3)(Eh/r0)(1 - sqrt(A0/A)), Eh/r0 = k1 exp(k2 r0) + k3."""
    eh_r0 = k1 * math.exp(k2 * R0) + k3
    return P0 + 4.0 / 3.0 * eh_r0 * (1.0 - math.sqrt(A0 / A))


def _power_written(A):
    """Nektar++'s PowerPressureArea: c0 from the beta law, b = 2 rho c0^2 / (P_ext - P_collapse),
    P = P_ext + (2 rho c0^2 / b) ((A/A0)^(b/2) - 1)."""
    c0 = math.sqrt(BETA * math.sqrt(A0) / (2.0 * RHO))
    b = 2.0 * RHO * c0 * c0 / (P0 - P_COLLAPSE)
    return P0 + 2.0 * RHO * c0 * c0 / b * ((A / A0) ** (b / 2.0) - 1.0)


def _elastic_written(A):
    return P0 + BETA * (math.sqrt(A) - math.sqrt(A0))


WRITTEN = {"elastic": _elastic_written, "olufsen": _olufsen_written, "power": _power_written}


def _law(name):
    m, G, A0m, c0 = physics.law_parameters(name, np.array([A0]), np.array([BETA]), RHO, p0=P0,
                                           P_collapse=P_COLLAPSE)
    return float(m[0]), float(G[0]), float(A0m[0]), float(c0[0])


def _dP_dA(P, A):
    h = 1e-5 * A
    return (P(A + h) - P(A - h)) / (2.0 * h)


@pytest.mark.parametrize("name", sorted(WRITTEN))
def test_family_matches_each_law_as_written(name):
    m, G, A0m, c0 = _law(name)
    written = WRITTEN[name]
    # the rest wave speed: c0^2 = (A0/rho) dP/dA at A0
    assert c0 ** 2 == pytest.approx(A0 / RHO * _dP_dA(written, A0), rel=1e-7)
    for ratio in (0.3, 0.7, 1.0, 1.4, 2.0):
        A = ratio * A0
        P = written(A)
        assert core.pressure(A, G, A0m, P0, m) == pytest.approx(P, rel=1e-12, abs=1e-9)
        assert core.area_from_pressure(P, G, A0m, P0, m) == pytest.approx(A, rel=1e-10)
        c = core.wave_speed(A, G, RHO, m)
        assert c ** 2 == pytest.approx(A / RHO * _dP_dA(written, A), rel=1e-7)
        # the invariant's integral int_A0^A c/a da is (2/m)(c - c0), c from the written law
        integral = quad(lambda a: math.sqrt(a / RHO * _dP_dA(written, a)) / a, A0, A,
                        epsabs=0, epsrel=1e-11)[0]
        assert (2.0 / m) * (c - c0) == pytest.approx(integral, rel=1e-7,
                                                                       abs=1e-12)
        # the pressure flux (1/rho) int_0^A a dP/da da
        flux = quad(lambda a: a / RHO * _dP_dA(written, a), 1e-12 * A0, A, epsabs=0,
                    epsrel=1e-9, limit=200)[0]
        assert core.pressure_flux(A, G, RHO, m) == pytest.approx(flux, rel=1e-6)


def test_family_exponents_and_olufsen_defaults_in_si():
    assert _law("elastic")[0] == 0.5
    assert _law("olufsen")[0] == -0.5
    m, _, _, c0 = _law("power")
    assert m == pytest.approx(RHO * c0 ** 2 / (P0 - P_COLLAPSE), rel=1e-14)
    # Olufsen's k1 = 2e7 g/(cm s^2), k2 = -22.53 1/cm, k3 = 8.65e5 g/(cm s^2) in SI
    g_per_cm_s2 = 1e-3 / 1e-2  # Pa
    assert physics.OLUFSEN_K1 == pytest.approx(2.0e7 * g_per_cm_s2)
    assert physics.OLUFSEN_K2 == pytest.approx(-22.53 * 100.0)
    assert physics.OLUFSEN_K3 == pytest.approx(8.65e5 * g_per_cm_s2)


def test_power_law_runs_below_its_reference_area_down_to_collapse():
    m, G, A0m, c0 = _law("power")
    P_prev = P0
    for ratio in (0.8, 0.5, 0.2):  # below the reference area, the pressure falls towards collapse
        P = core.pressure(ratio * A0, G, A0m, P0, m)
        assert P_COLLAPSE < P < P_prev
        P_prev = P
    assert core.pressure(1e-6 * A0, G, A0m, P0, m) == pytest.approx(P_COLLAPSE, abs=1e-6)
    # a pressure between collapse and p0 has an area below A0; at collapse there is none
    a = core.area_from_pressure(0.5 * (P0 + P_COLLAPSE), G, A0m, P0, m)
    assert 0.0 < a < A0
    assert core.area_from_pressure(P_COLLAPSE, G, A0m, P0, m) <= 0.0


laws = st.sampled_from(sorted(WRITTEN))


@settings(deadline=None, max_examples=300)
@given(laws, st.floats(0.2, 3.0), st.floats(-0.6, 0.6))
def test_invariants_and_inverse_round_trip(name, ratio, frac):
    m, G, _, _ = _law(name)
    A = ratio * A0
    c = core.wave_speed(A, G, RHO, m)
    Q = frac * c * A
    W1, W2 = Q / A + (2.0 / m) * c, Q / A - (2.0 / m) * c  # u +- (2/m) c
    A2 = core.area_from_invariants(W1, W2, G, RHO, m)
    Q2 = A2 * 0.5 * (W1 + W2)
    assert A2 == pytest.approx(A, rel=1e-12)
    assert Q2 == pytest.approx(Q, rel=1e-9, abs=1e-12 * c * A)


@settings(deadline=None, max_examples=200)
@given(laws, st.floats(0.3, 2.5), st.floats(-0.4, 0.4), st.floats(1e7, 1e10))
def test_port_newton_solves_every_law(name, ratio, frac, R):
    """Flow and Thevenin ports: the solution satisfies the port law and the invariant."""
    m, G, A0m, c0 = _law(name)
    k = math.sqrt(G / (2.0 * RHO))
    A = ratio * A0
    c = core.wave_speed(A, G, RHO, m)
    w = frac * c + (2.0 / m) * c  # an outgoing invariant of a subsonic state
    q_target = 0.5 * frac * c * A
    a = core.area_for_outward_flow(q_target, w, k, A, m)  # guess: the state (as the kernel)
    assert a > 0.0
    assert core.outward_flow(a, w, k, m) == pytest.approx(q_target, rel=1e-9, abs=1e-15)
    p_src = core.pressure(A, G, A0m, P0, m)
    a = core.area_for_thevenin(p_src, R, w, k, G, A0m, P0, A, m)
    assert a > 0.0
    q_out = core.outward_flow(a, w, k, m)
    residual = core.pressure(a, G, A0m, P0, m) - R * q_out - p_src
    assert abs(residual) <= 1e-9 * (RHO * c0 ** 2 + abs(p_src) + R * abs(q_out))


# ------------------------------------------------------------------ scenario keys
def _scenario(**vessel):
    v = dict(name="v", length=0.1, radius=3e-3, cells=10)
    v.update(vessel)
    return dict(scenario=dict(name="t"), blood=dict(rho=RHO, mu=4e-3),
                run=dict(end_time=0.01), vessels=[v],
                ports=[dict(name="in", at="v:proximal", type="flow",
                            waveform=dict(constant=0.0)),
                       dict(name="out", at="v:distal", type="reflective", Rt=0.0)])


def test_scenario_reads_the_laws_with_their_defaults():
    v = model_from_dict(_scenario(law="olufsen"), "<test>", None).vessels[0]
    assert (v.law, v.k1, v.k2, v.k3) == ("olufsen", 2.0e6, -2253.0, 8.65e4)
    v = model_from_dict(_scenario(law="olufsen", k1=3e6, k2=-2000.0, k3=9e4), "<t>", None).vessels[0]
    assert (v.k1, v.k2, v.k3) == (3e6, -2000.0, 9e4)
    v = model_from_dict(_scenario(law="power", beta=4e6, P_collapse=-500.0), "<t>", None).vessels[0]
    assert (v.law, v.P_collapse) == ("power", -500.0)
    v = model_from_dict(_scenario(law="power", beta=4e6), "<t>", None).vessels[0]
    assert v.P_collapse == pytest.approx(-10.0 * 133.322387415)
    assert model_from_dict(_scenario(beta=4e6), "<t>", None).vessels[0].law == "elastic"


@pytest.mark.parametrize("vessel, field", [
    (dict(law="linear", beta=4e6), "law"),
    (dict(beta=4e6, k1=2e6), "k1"),
    (dict(law="power", beta=4e6, k3=2e6), "k3"),
    (dict(beta=4e6, P_collapse=-100.0), "P_collapse"),
    (dict(law="olufsen", P_collapse=-100.0), "P_collapse"),
    (dict(law="power", beta=4e6, P_collapse=0.0), "P_collapse"),
    (dict(law="power", beta=4e6, P_ext=-200.0, P_collapse=-100.0), "P_collapse"),
    (dict(law="olufsen", beta=4e6), "beta"),
    (dict(law="olufsen", E=4e5, h=3e-4), "E"),
    (dict(law="olufsen", k1=-1e9), "k1"),  # Eh/r0 < 0 at r0 = 3 mm
    (dict(law="olufsen", radius=None, radius_proximal=3e-3, radius_distal=2e-3), "radius_proximal"),
    (dict(law="power", beta=None, beta_proximal=4e6, beta_distal=5e6), "beta_proximal"),
])
def test_scenario_errors_name_the_field(vessel, field):
    v = dict(name="v", length=0.1, radius=3e-3, cells=10)
    v.update(vessel)
    v = {k: x for k, x in v.items() if x is not None}  # None removes a default key
    data = _scenario()
    data["vessels"] = [v]
    with pytest.raises(ScenarioError) as err:
        model_from_dict(data, "<test>", None)
    assert err.value.field.endswith(field), str(err.value)
    assert "Fix:" in str(err.value)


def test_a_tapered_vessel_of_another_law_is_refused_before_the_run():
    """The well-balanced taper source is the elastic law's: a model built in Python with a
    tapered olufsen vessel gets a named error at layout, not a drifting rest state."""

    data = _scenario(beta=4e6)
    model = model_from_dict(data, "<test>", None)
    v = model.vessels[0]
    v.A0 = Linear(3e-5, 2e-5)
    v.law = "olufsen"
    with pytest.raises(SimulationError, match="tapered.*olufsen.*Fix:"):
        Simulation(model)


# ------------------------------------------------------------------ the steady mean state
def _written_cell_pressures(sim):
    """Each cell's pressure from its vessel's law as written (elastic, Olufsen, Nektar++)."""
    P = np.empty(sim.layout.n_cells)
    for v in sim.model.vessels:
        cells = sim.layout.cells_of(v.name)
        A, A0 = sim.A[cells], float(v.A0_at(np.array([0.0]))[0])
        beta = float(v.beta_at(np.array([0.0]))[0])
        if v.law == "olufsen":
            eh_r0 = v.k1 * math.exp(v.k2 * math.sqrt(A0 / math.pi)) + v.k3
            P[cells] = v.p0 + 4.0 / 3.0 * eh_r0 * (1.0 - np.sqrt(A0 / A))
        elif v.law == "power":
            c0_sq = beta * math.sqrt(A0) / (2.0 * RHO)
            b = 2.0 * RHO * c0_sq / (v.p0 - v.P_collapse)
            P[cells] = v.p0 + 2.0 * RHO * c0_sq / b * ((A / A0) ** (b / 2.0) - 1.0)
        else:
            P[cells] = v.p0 + beta * (np.sqrt(A) - math.sqrt(A0))
    return P


def test_solver_stays_at_the_mixed_law_mean_state_under_constant_inflow():
    """The steady mean state of an elastic parent with an olufsen and a power-law daughter
    (laws in the steady solve's inverse tube law and wave speeds) is where the solver stays
    under a constant inflow (bounds as for the elastic networks in test_steady_start.py)."""
    mmHg = 133.322387415
    vessels = [dict(name="parent", length=0.2, radius=6e-3, beta=1.25e6, cell_size=1e-3),
               dict(name="olu", length=0.15, radius=4e-3, law="olufsen", cell_size=1e-3),
               dict(name="pow", length=0.15, radius=4.5e-3, beta=2e6, law="power",
                    P_collapse=-1500.0, cell_size=1e-3)]
    ports = [dict(name="inlet", at="parent:proximal", type="flow", waveform=dict(constant=2e-5)),
             dict(name="out_olu", at="olu:distal", type="windkessel", R2=1.5e9, C=4e-10),
             dict(name="out_pow", at="pow:distal", type="windkessel", R2=2.0e9, C=3e-10)]
    model = model_from_dict(dict(
        scenario=dict(name="mixed"), blood=dict(rho=RHO, mu=4e-3),
        run=dict(period=1.0, initial="mean"), vessels=vessels, ports=ports,
        junctions=[dict(name="split", ends=["parent:distal", "olu:proximal", "pow:proximal"])]),
        "<test>", None)
    sim = Simulation(model)
    st = sim.steady
    assert st.Q_vessel[0] == pytest.approx(st.Q_vessel[1] + st.Q_vessel[2], rel=1e-12)
    assert np.all(st.A[sim.layout.cells_of("pow")] > 0)
    sim.advance(0.5)
    P_half = _written_cell_pressures(sim)
    sim.advance(1.0)
    P = _written_cell_pressures(sim)
    assert np.max(np.abs(P - st.P)) / mmHg < 3e-3
    assert np.max(np.abs(sim.Q - st.Q)) / st.Q_vessel[0] < 5e-4
    assert np.max(np.abs(P - P_half)) / mmHg < 1e-6
