"""Networks: the general junction, tapering at rest, graph validation, the bundled networks.

Each test asserts one fact that fails if the physics or the bookkeeping is wrong:
mass and total pressure at junction nodes, linear-theory reflection at a
bifurcation, a transparent conjunction, exact rest in tapered vessels, named
errors for broken graphs and for a failed junction Newton.
"""
from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest

from hemo_fmu import ScenarioError, Simulation, SimulationError, load_scenario
from hemo_fmu import ports as P
from hemo_fmu.model import DISTAL, PROXIMAL
from hemo_fmu.physics import MMHG
from hemo_fmu.scenario import model_from_dict

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
RHO = 1060.0


# ---------------------------------------------------------------------- helpers
def _vessel(name, length, A0, beta, cell=2e-3, **extra):
    return dict(name=name, length=length, A0=A0, beta=beta, cell_size=cell, **extra)


def _pulse_inlet(vessel, amplitude=1e-6, duration=0.1):
    return dict(name="inlet", at=f"{vessel}:proximal", type="flow",
                waveform=dict(kind="half_sine", amplitude=amplitude, duration=duration))


def _absorbing(vessel, name=None):
    return dict(name=name or f"out_{vessel}", at=f"{vessel}:distal", type="reflective", Rt=0.0)


def _model(vessels, ports, junctions, probes=(), end_time=0.4, mu=0.0):
    data = dict(scenario=dict(name="test"), blood=dict(rho=RHO, mu=mu),
                run=dict(end_time=end_time, output_dt=5e-4),  # the solver's default CFL
                vessels=list(vessels), ports=list(ports), junctions=list(junctions),
                probes=list(probes))
    return model_from_dict(data, "<test>", SCENARIOS)


def _junction_ends(sim, junction):
    return [(sim.layout.end_index(v, end), end) for v, end in junction.ends]


def _node_checks(sim, junction):
    """Mass imbalance and total-pressure spread at one node now, each on its round-off scale.

    Flow is measured against sum_e A_e c_e (the flow unit of the invariants, whose
    round-off sets the floor of q = A (w - 4c)), total pressure against
    max_e beta_e sqrt(A_e) (the tube law's pressure unit).
    """
    ep = sim.layout.ep
    inflow, q_unit, p_unit, H = 0.0, 0.0, 0.0, []
    for e, end in _junction_ends(sim, junction):
        A, Q = sim.UbA[e], sim.UbQ[e]
        beta = ep[P.E_BETA, e]
        inflow += Q if end == DISTAL else -Q  # distal ends feed the node, proximal ends drain it
        q_unit += A * math.sqrt(beta * math.sqrt(A) / (2 * RHO))
        p_unit = max(p_unit, beta * math.sqrt(A))
        p = ep[P.E_P0, e] + beta * (math.sqrt(A) - ep[P.E_SQRTA0, e])
        H.append(p + 0.5 * RHO * (Q / A) ** 2)
    return abs(inflow) / q_unit, float(np.ptp(H)) / p_unit


def _coarsen(model, cell):
    for v in model.vessels:
        v.n_cells = max(3, int(round(v.length / cell)))
    return model


# ---------------------------------------------------------------------- junction conservation
def _loop_model():
    """inlet -> a -> node -> (b, c unequal) -> anastomosis -> d -> Windkessel: a loop."""
    vessels = [_vessel("a", 0.2, 3e-4, 2e6), _vessel("b", 0.15, 1.2e-4, 4e6),
               _vessel("c", 0.25, 0.8e-4, 6e6), _vessel("d", 0.2, 2e-4, 3e6)]
    ports = [_pulse_inlet("a", amplitude=1e-4, duration=0.3),
             dict(name="out", at="d:distal", type="windkessel", R2=1e9, C=2e-9)]
    junctions = [dict(name="split", ends=["a:distal", "b:proximal", "c:proximal"]),
                 dict(name="merge", ends=["b:distal", "c:distal", "d:proximal"])]
    return _model(vessels, ports, junctions, end_time=0.8, mu=4e-3)


def test_junctions_conserve_mass_and_total_pressure_every_check_and_volume_overall():
    model = _loop_model()
    sim = Simulation(model)
    v0 = sim.vessel_volume()
    worst_mass, worst_h, reversed_b = 0.0, 0.0, False
    t = 0.0
    while t < model.run.end_time - 1e-12:
        t += 2e-3
        sim.advance(t)
        for j in model.junctions:
            m, h = _node_checks(sim, j)
            worst_mass, worst_h = max(worst_mass, m), max(worst_h, h)
        q_branches = sim.UbQ[[sim.layout.end_index("b", DISTAL), sim.layout.end_index("c", DISTAL)]]
        reversed_b |= q_branches.min() < -1e-7  # 0.1 % of the peak inflow, backwards
    assert worst_mass < 1e-13, f"mass imbalance at a node: {worst_mass:.3g} (units of A c)"
    assert worst_h < 1e-11, f"total pressure differs between the ends of a node by {worst_h:.3g}"
    # volume: what came in minus what went out is what the vessels hold (round-off)
    inflow = sim.port_volume("inlet")
    outflow = sim.port_volume("out")
    stored = sim.vessel_volume() - v0
    assert abs(inflow - outflow - stored) < 1e-11 * abs(inflow), (inflow, outflow, stored)
    assert reversed_b, "the unequal loop never carried flow backwards: the test lost its point"


def test_flow_reversal_through_a_bifurcation_keeps_node_conditions():
    """The Boileau inflow reverses in early diastole (min -24 mL/s): the node must follow."""
    model = _coarsen(load_scenario(SCENARIOS / "aortic_bifurcation.toml"), 4e-3)
    sim = Simulation(model)
    j = model.junctions[0]
    e_parent = sim.layout.end_index("aorta", DISTAL)
    q_min, worst = 0.0, (0.0, 0.0)
    t = 0.0
    while t < 1.1 - 1e-12:
        t += 2e-3
        sim.advance(t)
        q = sim.UbQ[e_parent]
        if q < 0:
            m, h = _node_checks(sim, j)
            worst = (max(worst[0], m), max(worst[1], h))
        q_min = min(q_min, q)
    assert q_min < -1e-6, f"no flow reversal at the node (min Q = {q_min:.3g} m^3/s)"
    assert worst[0] < 1e-13 and worst[1] < 1e-11, worst


# ---------------------------------------------------------------------- wave transmission
def _straight_or_split(split):
    A0, beta = 3.22e-4, 1.87e6
    probes = [dict(name="up", vessel="a", position=0.25)]
    if split:
        vessels = [_vessel("a", 0.5, A0, beta, cell=1e-3), _vessel("b", 0.5, A0, beta, cell=1e-3)]
        ports = [_pulse_inlet("a"), _absorbing("b")]
        junctions = [dict(name="stent", ends=["a:distal", "b:proximal"])]
        probes.append(dict(name="down", vessel="b", position=0.25))
    else:
        vessels = [_vessel("a", 1.0, A0, beta, cell=1e-3)]
        ports = [_pulse_inlet("a"), _absorbing("a")]
        junctions = []
        probes.append(dict(name="down", vessel="a", position=0.75))
    return _model(vessels, ports, junctions, probes, end_time=0.4)


def test_conjunction_of_identical_vessels_is_transparent():
    split = Simulation(_straight_or_split(True)).run()
    whole = Simulation(_straight_or_split(False)).run()
    for name in ("up", "down"):
        ps, pw = split.probe(name, "P"), whole.probe(name, "P")
        peak = np.max(np.abs(pw))
        assert np.max(np.abs(ps - pw)) < 5e-3 * peak, f"{name}: split differs from unsplit"
    # after the incident pulse has passed z = 0.25 m (c0 ~ 4 m/s, 0.05 s long), anything seen
    # there before the outlet could answer is a reflection from the conjunction
    t = split.times
    window = (t > 0.16) & (t < 0.38)
    p_up = split.probe("up", "P")
    assert np.max(np.abs(p_up[window])) < 1e-2 * np.max(np.abs(p_up)), "the conjunction reflects"


def _bifurcation(daughters, mu=0.0):
    A0, beta = 3.22e-4, 1.87e6
    vessels = [_vessel("p", 1.0, A0, beta, cell=1e-3)]
    ports = [_pulse_inlet("p")]
    ends = ["p:distal"]
    probes = [dict(name="incident", vessel="p", position=0.85)]
    for k, (fa, fb) in enumerate(daughters):
        name = f"d{k}"
        vessels.append(_vessel(name, 1.0, fa * A0, fb * beta, cell=1e-3))
        ports.append(_absorbing(name))
        ends.append(f"{name}:proximal")
        probes.append(dict(name=name, vessel=name, position=0.15))
    junctions = [dict(name="bifurcation", ends=ends)]
    return _model(vessels, ports, junctions, probes, end_time=0.42, mu=mu)


def _admittance(A0, beta):
    return A0 / (RHO * math.sqrt(beta * math.sqrt(A0) / (2 * RHO)))


@pytest.mark.parametrize("daughters", [[(0.3, 2.0), (0.3, 2.0)],    # narrow, stiff: R ~ +0.27
                                       [(0.8, 1.0), (0.6, 0.8)]])   # wide, unequal: R ~ -0.23
def test_bifurcation_reflects_and_transmits_as_linear_theory(daughters):
    model = _bifurcation(daughters)
    res = Simulation(model).run()
    A0, beta = 3.22e-4, 1.87e6
    Yp = _admittance(A0, beta)
    Yd = sum(_admittance(fa * A0, fb * beta) for fa, fb in daughters)
    R_theory = (Yp - Yd) / (Yp + Yd)
    t, p = res.times, res.probe("incident", "P")
    # incident pulse passes z = 0.85 m at t ~ 0.21-0.27 s; its reflection ~0.075 s later
    inc = np.max(p[(t > 0.15) & (t < 0.28)])
    refl_window = (t > 0.28) & (t < 0.40)
    refl = p[refl_window][np.argmax(np.abs(p[refl_window]))]
    R = refl / inc
    assert abs(R - R_theory) < 0.02 * abs(R_theory), f"R = {R:.4f}, linear theory {R_theory:.4f}"
    trans = np.max(res.probe("d0", "P"))
    assert abs(trans / inc - (1 + R_theory)) < 0.02 * (1 + R_theory), \
        f"T = {trans / inc:.4f}, linear theory {1 + R_theory:.4f}"


def test_symmetric_bifurcation_gives_identical_daughters():
    res = Simulation(_bifurcation([(0.5, 1.5), (0.5, 1.5)], mu=4e-3)).run()
    for q in "PQ":
        a, b = res.probe("d0", q), res.probe("d1", q)
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(a)), q


# ---------------------------------------------------------------------- tapering
def test_tapered_network_at_rest_stays_at_rest():
    vessels = [
        dict(name="t1", length=0.3, radius_proximal=6e-3, radius_distal=4e-3, E_proximal=4e5,
             E_distal=8e5, h_proximal=1.0e-3, h_distal=0.6e-3, cell_size=2e-3, P_ext=1000.0),
        dict(name="t2", length=0.2, radius_proximal=3.5e-3, radius_distal=2.5e-3,
             beta_proximal=3e6, beta_distal=6e6, cell_size=2e-3, P_ext=1000.0),
        dict(name="t3", length=0.2, A0_proximal=2.0e-5, A0_distal=1.2e-5, E=1.2e6, h=0.4e-3,
             cell_size=2e-3, P_ext=1000.0),
    ]
    ports = [dict(name="inlet", at="t1:proximal", type="flow", waveform=dict(constant=0.0)),
             dict(name="o2", at="t2:distal", type="windkessel", R2=1e9, C=1e-10, P_out=1000.0,
                  P_C0=1000.0),
             dict(name="o3", at="t3:distal", type="reflective", Rt=0.7)]
    junctions = [dict(name="split", ends=["t1:distal", "t2:proximal", "t3:proximal"])]
    model = _model(vessels, ports, junctions, end_time=1.0, mu=4e-3)
    sim = Simulation(model)
    sim.advance(1.0)
    assert sim.steps > 1000
    u = np.abs(sim.Q / sim.A)
    ub = np.abs(sim.UbQ / sim.UbA)
    assert max(u.max(), ub.max()) <= 1e-10, f"max |u| = {max(u.max(), ub.max()):.3g} m/s after 1 s"


# ---------------------------------------------------------------------- junction failure
@pytest.mark.parametrize("threads", [1, 2])  # 2: the report comes from a thread group's row
def test_junction_newton_failure_names_node_vessels_time_and_residual(threads, monkeypatch):
    monkeypatch.setattr("hemo_fmu.partition.THREAD_OVERHEAD_CELLS", 0)  # split it although small
    model = _loop_model()
    model.run.threads = threads
    sim = Simulation(model)
    assert sim.threads_used == threads
    sim.advance(0.05)
    assert sim._core.threads == threads
    # a corrupted boundary state (as a runaway state would leave it) at one end of "merge":
    # its outgoing invariant turns NaN and the node's Newton cannot converge
    sim.UbQ[sim.layout.end_index("c", DISTAL)] = np.nan
    with pytest.raises(SimulationError) as err:
        sim.advance(0.06)
    text = str(err.value)
    for word in ("'merge'", "b:distal", "c:distal", "d:proximal", "t = 0.05", "residual"):
        assert word in text, f"{word!r} missing from: {text}"
    assert err.value.time == pytest.approx(0.05, abs=1e-3)


# ---------------------------------------------------------------------- validation
def _valid_bifurcation():
    return dict(scenario=dict(name="v"), run=dict(end_time=0.1),
                vessels=[_vessel("p", 0.1, 3e-4, 2e6), _vessel("d1", 0.1, 1e-4, 3e6),
                         _vessel("d2", 0.1, 1e-4, 3e6)],
                ports=[_pulse_inlet("p"), _absorbing("d1"), _absorbing("d2")],
                junctions=[dict(name="j", ends=["p:distal", "d1:proximal", "d2:proximal"])])


def _error(data):
    with pytest.raises(ScenarioError) as err:
        model_from_dict(data, "<test>", SCENARIOS)
    return str(err.value)


def test_valid_bifurcation_loads():
    model = model_from_dict(_valid_bifurcation(), "<test>", SCENARIOS)
    assert [j.ends for j in model.junctions] == [[("p", DISTAL), ("d1", PROXIMAL), ("d2", PROXIMAL)]]


def test_unknown_vessel_in_junction_is_named():
    data = _valid_bifurcation()
    data["junctions"][0]["ends"][2] = "d3:proximal"
    text = _error(data)
    assert "junctions[0].ends[2]" in text and "unknown vessel 'd3'" in text


def test_end_used_twice_is_named():
    data = _valid_bifurcation()
    data["ports"].append(_absorbing("d1", name="again"))
    text = _error(data)
    assert "d1:distal already used by port 'out_d1'" in text
    data = _valid_bifurcation()
    data["ports"][0]["at"] = "d1:proximal"
    data["ports"].append(_pulse_inlet("p"))
    data["ports"][-1]["at"] = "p:proximal"
    data["ports"][-1]["name"] = "inlet2"
    text = _error(data)
    assert "d1:proximal already used by port 'inlet'" in text and "junctions[0].ends" in text


def test_end_without_junction_or_port_is_named():
    data = _valid_bifurcation()
    del data["ports"][2]
    text = _error(data)
    assert "d2:distal" in text and "neither a port nor a junction" in text


def test_disconnected_network_is_named():
    data = _valid_bifurcation()
    data["vessels"].append(_vessel("island", 0.1, 1e-4, 3e6))
    data["ports"] += [dict(name="in2", at="island:proximal", type="flow", waveform=dict(constant=0.0)),
                      _absorbing("island")]
    text = _error(data)
    assert "disconnected" in text and "['island']" in text


def test_network_without_inlet_is_named():
    data = _valid_bifurcation()
    data["ports"][0] = dict(name="closed", at="p:proximal", type="reflective", Rt=1.0)
    text = _error(data)
    assert "no inlet" in text


def test_node_based_graph_form_builds_the_same_junction():
    data = _valid_bifurcation()
    del data["junctions"]
    data["vessels"][0].update(start_node=0, end_node=1)
    data["vessels"][1].update(start_node=1, end_node=2)
    data["vessels"][2].update(start_node=1, end_node=3)
    model = model_from_dict(data, "<test>", SCENARIOS)
    assert [(j.name, sorted(j.ends)) for j in model.junctions] == \
        [("node 1", sorted([("p", DISTAL), ("d1", PROXIMAL), ("d2", PROXIMAL)]))]
    data["vessels"][2]["start_node"] = 4  # d2 now hangs loose at node 4: no port there
    assert "d2:proximal" in _error(data)


# ---------------------------------------------------------------------- bundled networks
def test_bundled_networks_probe_every_vessel_midpoint_by_table_number():
    for name, n in (("sherwin55", 55), ("circle_of_willis", 33)):
        model = load_scenario(SCENARIOS / f"{name}.toml")
        assert len(model.vessels) == n
        assert [p.name for p in model.probes] == [f"v{k}" for k in range(1, n + 1)]
        for p, v in zip(model.probes, model.vessels):
            assert p.vessel == v.name and p.position == pytest.approx(0.5 * v.length)
        assert min(v.n_cells for v in model.vessels) >= 3
    model = load_scenario(SCENARIOS / "aortic_bifurcation.toml")
    assert [(p.name, p.vessel, p.position) for p in model.probes] == \
        [(v.name, v.name, pytest.approx(0.5 * v.length)) for v in model.vessels]


def test_sherwin55_units_and_outlets():
    model = load_scenario(SCENARIOS / "sherwin55.toml")
    aorta = model.vessels[0]
    z = np.array([0.0])
    assert aorta.length == pytest.approx(0.04)
    assert aorta.A0_at(z)[0] == pytest.approx(6.789e-4)
    assert aorta.beta_at(z)[0] == pytest.approx(2.3e6)  # 0.023 x 1e8 Pa/m (the table gives beta in 1e8 Pa/m)
    outlets = [p for p in model.ports if p.kind == "reflective"]
    assert len(outlets) == 28 and len(model.junctions) == 27
    assert {p.vessel: p.Rt for p in outlets}["r_vertebral"] == pytest.approx(0.906)


def test_circle_of_willis_windkessels_and_graph_match_openbf_yaml():
    from hemo_fmu.openbf import load_openbf

    toml = load_scenario(SCENARIOS / "circle_of_willis.toml")
    yaml_model = load_openbf(SCENARIOS / "data/alastruey2007_circle_of_willis/circle_of_willis.yaml")
    # Windkessel: R1 = rho c0 / A0, R1 + R2 = the table's total (thoracic aorta 0.18e9)
    wk = {p.vessel: p for p in toml.ports if p.kind == "windkessel"}
    assert len(wk) == 11
    thoracic = wk["thoracic_aorta"]
    assert thoracic.R + thoracic.R2 == pytest.approx(0.18e9)
    assert thoracic.C == pytest.approx(38.7e-10)
    # same graph as openBF's YAML once its PCoAs (19, 20) are pointed the other way
    number = {v.name: k + 1 for k, v in enumerate(toml.vessels)}
    ynumber = {v.name: int(v.name.split("-")[0]) for v in yaml_model.vessels}

    def nodes(model, numbers, flip=()):
        out = set()
        for j in model.junctions:
            ends = []
            for v, end in j.ends:
                n = numbers[v]
                if n in flip:
                    end = PROXIMAL if end == DISTAL else DISTAL
                ends.append((n, end))
            out.add(frozenset(ends))
        return out

    assert nodes(toml, number) == nodes(yaml_model, ynumber, flip=(19, 20))
    assert nodes(toml, number) != nodes(yaml_model, ynumber)  # the orientation does differ


def test_aortic_bifurcation_reaches_a_physiological_periodic_state():
    """Periodic to 0.05 mmHg within its 40 cycles, with aortic pressure in the benchmark's range.

    Check: converged; diastolic 50-90 mmHg, systolic 90-160 mmHg, pulse pressure 20-70 mmHg at
    the aorta's midpoint; iliac mean pressure within 5 mmHg of the aortic (short, wide vessels).
    """
    model = load_scenario(SCENARIOS / "aortic_bifurcation.toml")
    res = Simulation(model).run()
    # from the steady mean state (the default) 4 cycles, from rest 17; a verdict needs two
    assert res.converged and res.cycle_difference_mmHg < 0.05 and res.cycles >= 2
    p = res.probe("aorta", "P") / MMHG
    sys_, dia = p.max(), p.min()
    assert 50 < dia < 90 and 90 < sys_ < 160 and 20 < sys_ - dia < 70, (sys_, dia)
    assert abs(np.mean(res.probe("iliac_1", "P")) / MMHG - p.mean()) < 5
