"""The steady mean state (steady.py) and runs that start from it ([run] initial = "mean").

The steady state is checked against what it claims, with formulas written out here
again: flow conserved and one total pressure at every junction, the Poiseuille drop of
a uniform vessel, the Windkessel law P_C = P_out + R2 Q, the mean of the inflow
waveforms; then against the solver itself (with a constant inflow the discrete state
stays where the analytic one put it), and a bundled periodic run from the mean state
must pass the periodicity test in no more cycles than from rest, to the same waveform.
"""
from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from hemo_fmu import ScenarioError, Simulation, SimulationError, load_scenario
from hemo_fmu.fmu.tree_unit import TreeUnit
from hemo_fmu.model import DISTAL, Waveform
from hemo_fmu.physics import MMHG
from hemo_fmu.core import waveform_value
from hemo_fmu.network import build_layout
from hemo_fmu.scenario import model_from_dict
from hemo_fmu.steady import NoSteadyState, port_mean, steady_state, waveform_mean

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
RHO, MU = 1060.0, 4.0e-3


def _friction(gamma):
    """K_R = 2 pi (gamma + 2) mu / rho [m^2/s] (the review's friction coefficient)."""
    return 2.0 * math.pi * (gamma + 2.0) * MU / RHO


def _single(inflow, outlet, cells=100, length=0.2, A0=3.0e-4, beta=4.0e6, period=1.0,
            allow_unphysical=False, **vessel):
    data = dict(scenario=dict(name="single", allow_unphysical=allow_unphysical), blood=dict(rho=RHO, mu=MU), run=dict(period=period),
                vessels=[dict(name="v", length=length, A0=A0, beta=beta, cells=cells, **vessel)],
                ports=[dict(name="in", at="v:proximal", type="flow", waveform=dict(constant=inflow)),
                       dict(name="out", at="v:distal", **outlet)])
    return model_from_dict(data, "<test>", SCENARIOS)


def _cell_pressures(sim):
    """Tube-law pressure of every cell of a Simulation [Pa], from its layout's parameters."""
    P = np.empty(sim.layout.n_cells)
    for vessel in sim.model.vessels:
        cells = sim.layout.cells_of(vessel.name)
        z = sim.layout.z_cells[cells]
        P[cells] = vessel.p0 + vessel.beta_at(z) * (np.sqrt(sim.A[cells]) - np.sqrt(vessel.A0_at(z)))
    return P


def _rest_areas(sim):
    return np.concatenate([v.A0_at(sim.layout.z_cells[sim.layout.cells_of(v.name)])
                           for v in sim.model.vessels])


def _with_constant_inflow(model):
    """The model with every flow waveform replaced by its mean (a truly steady problem)."""
    m = copy.deepcopy(model)
    for port in m.ports:
        if port.kind == "flow":
            port.waveform = Waveform("constant", amplitude=port_mean(port, m.run.period))
    return m


# ---------------------------------------------------------------------- the steady state itself
def test_uniform_vessel_has_the_poiseuille_drop():
    """dP/dz = -rho K_R Q / A^2 with A(P) from the tube law (plus the convective term that a
    uniform vessel keeps: d(Q^2/A)/dz).  Written out for the uniform tube law P = beta
    (sqrt(A) - sqrt(A0)), it integrates to F(A) = beta A^(5/2)/(5 rho) - Q^2 ln A,
    F(A(0)) - F(A(L)) = K_R Q L; the drop must match within 1e-6 of itself."""
    A0, beta, L, Q, p_out = 3.0e-4, 4.0e6, 0.2, 2.0e-4, 1.2e4
    model = _single(Q, dict(type="pressure", value=p_out), cells=200, length=L, A0=A0, beta=beta)
    st = steady_state(model)
    K = _friction(2.0)
    area = lambda P: (math.sqrt(A0) + P / beta) ** 2
    F = lambda A: beta * A ** 2.5 / (5.0 * RHO) - Q * Q * math.log(A)
    A_L = area(p_out)
    A_in = brentq(lambda A: F(A) - F(A_L) - K * Q * L, A_L, 2.0 * A_L, xtol=1e-18, rtol=1e-15)
    expected_drop = beta * (math.sqrt(A_in) - math.sqrt(A_L))
    drop = st.P_end[0] - st.P_end[1]
    assert drop == pytest.approx(expected_drop, rel=1e-6)
    # and at a flow small enough that A stays A0, the linear Poiseuille formula rho K_R Q L / A0^2
    q = 1.0e-9
    st = steady_state(_single(q, dict(type="pressure", value=0.0), cells=200, length=L, A0=A0, beta=beta))
    assert st.P_end[0] - st.P_end[1] == pytest.approx(RHO * K * q * L / A0 ** 2, rel=1e-6)


def test_junctions_conserve_flow_and_total_pressure():
    """Circle of Willis (a loop, 33 vessels): sum of flows into every node is zero to round-off,
    and its ends share one total pressure P + rho u^2 / 2."""
    model = load_scenario(SCENARIOS / "circle_of_willis.toml")
    st = steady_state(model)
    names = [v.name for v in model.vessels]
    q_in = abs(st.Q_vessel[0])
    for junction in model.junctions:
        inflow, H = 0.0, []
        for vessel, end in junction.ends:
            e = 2 * names.index(vessel) + (1 if end == DISTAL else 0)
            Q = st.Q_end[e]
            inflow += Q if end == DISTAL else -Q
            H.append(st.P_end[e] + 0.5 * RHO * (Q / st.A_end[e]) ** 2)
        # the flows come from linear solves whose round-off is ~1e-11 relative (steady.py):
        # 1e-12 held on one machine and missed by 2x on another
        assert abs(inflow) < 1e-10 * q_in, junction.name
        assert np.ptp(H) < 1e-9 * max(H), junction.name


def test_windkessel_ports_obey_their_steady_law():
    """At every Windkessel: P_C = P_out + R2 Q and the end pressure P = P_out + (R1 + R2) Q; and
    the outlets together pass the mean inflow."""
    model = load_scenario(SCENARIOS / "circle_of_willis.toml")
    st = steady_state(model)
    names = [v.name for v in model.vessels]
    total = 0.0
    for port in model.ports:
        if port.kind != "windkessel":
            continue
        e = 2 * names.index(port.vessel) + 1
        Q = st.Q_end[e]
        assert st.P_C[port.name] == pytest.approx(port.P_out + port.R2 * Q, rel=1e-12)
        assert st.P_end[e] == pytest.approx(port.P_out + (port.R + port.R2) * Q, rel=1e-9)
        total += Q
    inlet = next(p for p in model.ports if p.kind == "flow")
    assert total == pytest.approx(port_mean(inlet, model.run.period), rel=1e-12)


@pytest.mark.parametrize("Rt", [0.0, 0.5, -0.5])
def test_reflective_outlet_obeys_the_steady_form_of_its_law(Rt):
    """Incoming invariant = rest value - R_t (outgoing - rest) at steady flow: the outward velocity
    is u = 4 (c - c0) (1 - R_t)/(1 + R_t), with c = sqrt(beta sqrt(A) / (2 rho))."""
    A0, beta, Q = 3.0e-4, 4.0e6, 5.0e-5
    st = steady_state(_single(Q, dict(type="reflective", Rt=Rt), A0=A0, beta=beta))
    A = st.A_end[1]
    c, c0 = (math.sqrt(beta * math.sqrt(a) / (2.0 * RHO)) for a in (A, A0))
    assert st.Q_end[1] / A == pytest.approx(4.0 * (c - c0) * (1.0 - Rt) / (1.0 + Rt), rel=1e-9)
    assert st.Q_end[1] == pytest.approx(Q, rel=1e-12)


def test_thevenin_inlet_and_its_valve():
    """A Thevenin inlet P_src behind R feeding a pressure outlet: Q = (P_src - P_in)/R while the
    source is higher; a valve closes (Q = 0, one pressure everywhere) when it is lower."""
    def model(p_src, valve):
        data = dict(scenario=dict(name="thevenin"), blood=dict(rho=RHO, mu=MU), run=dict(period=1.0),
                    vessels=[dict(name="v", length=0.2, A0=3e-4, beta=4e6, cells=50)],
                    ports=[dict(name="in", at="v:proximal", type="thevenin", R=1e7, P_src=p_src,
                                valve=valve),
                           dict(name="out", at="v:distal", type="pressure", value=1.0e4)])
        return model_from_dict(data, "<test>", SCENARIOS)
    st = steady_state(model(1.2e4, True))
    assert st.Q_vessel[0] > 0.0
    assert st.Q_vessel[0] == pytest.approx((1.2e4 - st.P_end[0]) / 1e7, rel=1e-12)
    closed = steady_state(model(0.8e4, True))
    assert closed.Q_vessel[0] == 0.0
    assert np.allclose(closed.P, 1.0e4, rtol=1e-12)
    backwards = steady_state(model(0.8e4, False))  # without a valve the flow runs back
    assert backwards.Q_vessel[0] == pytest.approx((0.8e4 - backwards.P_end[0]) / 1e7, rel=1e-12)
    assert backwards.Q_vessel[0] < 0.0


def _dense_mean(wf, T, n=400_000):
    """Mean over [0, T] of the waveform as the kernel reads it, by the midpoint rule."""
    model = _single(0.0, dict(type="pressure", value=0.0))
    model.ports[0].waveform = wf
    lay = build_layout(model)
    times = (np.arange(n) + 0.5) * T / n
    return float(np.mean([waveform_value(lay, 0, t) for t in times]))


@pytest.mark.parametrize("which", ["table", "half_sine"])
def test_waveform_mean_is_the_average_the_kernel_sees(which):
    if which == "table":
        model = load_scenario(SCENARIOS / "cca.toml")
        wf = model.ports[0].waveform
        T = wf.period
    else:
        wf = Waveform("half_sine", amplitude=1.0e-6, duration=0.4, period=0.0)
        T = 1.1
    assert waveform_mean(wf, T) == pytest.approx(_dense_mean(wf, T), rel=1e-6)


# ---------------------------------------------------------------------- the solver from it
@pytest.mark.parametrize("name, max_mmHg, max_rel_q", [
    # measured at 1 mm cells: 1.07e-3 mmHg and 1.5e-4 (cca), 2.6e-5 mmHg and 1.5e-5 (bifurcation),
    # both at the inlet cell, where the solver's boundary treatment is first order in dz (halving
    # the cells halves them; in the interior they fall as dz^2, median 1e-6 mmHg)
    ("cca", 3e-3, 5e-4),
    ("aortic_bifurcation", 1e-4, 5e-5),
])
def test_solver_stays_at_the_mean_state_under_constant_inflow(name, max_mmHg, max_rel_q):
    model = _with_constant_inflow(load_scenario(SCENARIOS / f"{name}.toml"))
    model.run.initial = "mean"
    sim = Simulation(model)
    st = sim.steady
    q = abs(st.Q_vessel[0])
    sim.advance(0.5)
    P_half = _cell_pressures(sim)
    sim.advance(1.0)
    P = _cell_pressures(sim)
    assert np.max(np.abs(P - st.P)) / MMHG < max_mmHg
    assert np.max(np.abs(sim.Q - st.Q)) / q < max_rel_q
    assert np.max(np.abs(P - P_half)) / MMHG < 1e-6  # and it does not move any more
    for port, p_c in st.P_C.items():
        assert abs(sim.capacitor_pressure(port) - p_c) / MMHG < 1e-6


def test_tapered_vessel_mean_state_is_the_solvers_limit():
    """A vessel whose radius halves: the steady state keeps the taper's convective term, and the
    solver's discrete steady state approaches it as the cells shrink (first order, from the
    boundary cells), within 0.25 mmHg at 1 mm cells (measured at the inlet cell, of a 2.5 mmHg
    drop: 0.213 with MUSCL-Hancock, 0.152 with AB2, halving with the cells; without the
    convective term it is 1.9-2.1 mmHg at either cell size)."""
    errors = []
    for cells in (100, 200):
        model = model_from_dict(dict(
            scenario=dict(name="taper"), blood=dict(rho=RHO, mu=MU), run=dict(period=1.0),
            vessels=[dict(name="v", length=0.2, radius_proximal=0.8e-2, radius_distal=0.4e-2,
                          E=500e3, h=1e-3, cells=cells)],
            ports=[dict(name="in", at="v:proximal", type="flow", waveform=dict(constant=1e-4)),
                   dict(name="out", at="v:distal", type="windkessel", R1=1e7, R2=1e9, C=1e-9)]),
            "<test>", SCENARIOS)
        sim = Simulation(model)
        sim.advance(1.0)
        errors.append(np.max(np.abs(_cell_pressures(sim) - sim.steady.P)) / MMHG)
    assert errors[1] < 0.25
    assert errors[0] / errors[1] > 1.8


# ---------------------------------------------------------------------- periodic runs
def test_mean_start_reaches_the_same_periodic_state_in_no_more_cycles():
    model = load_scenario(SCENARIOS / "cca.toml")
    runs = {}
    for initial in ("rest", "mean"):
        m = copy.deepcopy(model)
        m.run.initial = initial
        runs[initial] = Simulation(m).run()
    rest, mean = runs["rest"], runs["mean"]
    assert rest.converged and mean.converged
    assert mean.cycles <= rest.cycles
    assert mean.cycles < rest.cycles  # measured: 3 against 5
    p_rest, p_mean = rest.samples[:, :, 0] / MMHG, mean.samples[:, :, 0] / MMHG
    rmse = np.sqrt(np.mean((p_rest - p_mean) ** 2, axis=0))
    assert np.max(rmse) < model.run.tolerance_mmHg


def test_default_initial_state():
    """Periodic runs start from the mean state unless told otherwise, transient runs from rest."""
    periodic = load_scenario(SCENARIOS / "cca.toml")
    assert Simulation(periodic).initial == "mean"
    periodic.run.initial = "rest"
    sim = Simulation(periodic)
    assert sim.initial == "rest"
    assert np.array_equal(sim.A, _rest_areas(sim))
    assert not np.any(sim.Q)
    transient = load_scenario(SCENARIOS / "single_vessel.toml")
    assert Simulation(transient).initial == "rest"


def test_tree_fmu_starts_from_rest():
    """A tree FMU gets its inflow at run time, so it starts from rest (A = A0, Q = 0)."""
    unit = TreeUnit(load_scenario(SCENARIOS / "fmu_aortic_bifurcation.toml"))
    sim = unit.sim
    assert sim.initial == "rest"
    assert np.array_equal(sim.A, _rest_areas(sim))
    assert not np.any(sim.Q)


def test_bad_initial_is_a_named_error(tmp_path):
    text = (SCENARIOS / "cca.toml").read_text().replace(
        'output_dt = 1.0e-3  # s', 'output_dt = 1.0e-3  # s\ninitial = "periodic"', 1)
    path = tmp_path / "x.toml"
    path.write_text(text.replace("data/boileau2015_cca", str(SCENARIOS / "data/boileau2015_cca")))
    with pytest.raises(ScenarioError, match=r"run\.initial.*'periodic'.*mean, rest"):
        load_scenario(path)


def test_network_without_a_pressure_level_has_no_mean_state():
    """Inflow into a closed vessel: no steady state. Asked for, a named error; by default, rest.
    (The reader refuses such a network unless allowed: the solver's own answer is tested.)"""
    model = _single(1e-6, dict(type="reflective", Rt=1.0), allow_unphysical=True)
    sim = Simulation(model)
    assert sim.initial == "rest"
    model.run.initial = "mean"
    with pytest.raises(NoSteadyState, match="initial = \"rest\""):
        Simulation(model)
    with pytest.raises(SimulationError):
        steady_state(model)


def test_capacitor_moves_stop_at_a_tight_tolerance():
    """The between-cycle moves vanish as the run becomes periodic, so a tolerance far below the
    scenario's still converges (aortic bifurcation at 1e-3 mmHg: 5 cycles from the mean state,
    26 from rest)."""
    model = load_scenario(SCENARIOS / "aortic_bifurcation.toml")
    model.run.tolerance_mmHg = 1e-3
    model.run.max_cycles = 12
    diffs = []
    res = Simulation(model).run(progress=lambda done, total, diff: diffs.append(diff))
    assert res.converged and res.cycles <= 8
    assert diffs[-1] < 1e-3


def test_the_steady_solve_keeps_openblas_to_one_thread(monkeypatch):
    # OpenBLAS factorises the circle of Willis's 120-odd unknowns on all its threads, which
    # then spin and take the cores from the kernel's threads: the solve must hold it to one
    import threadpoolctl
    during = []
    solve = np.linalg.solve

    def spy(M, rhs):
        during.append({i["num_threads"] for i in threadpoolctl.threadpool_info()
                       if i["user_api"] == "blas"})
        return solve(M, rhs)

    monkeypatch.setattr(np.linalg, "solve", spy)
    model = load_scenario(SCENARIOS / "circle_of_willis.toml")
    with threadpoolctl.threadpool_limits(limits=2, user_api="blas"):  # numpy's own on 2 cores
        steady_state(model)
        after = {i["num_threads"] for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"}
    assert during and all(threads == {1} for threads in during), during
    assert after == {2}  # and gives the user's setting back


def test_a_loop_without_friction_starts_from_rest_with_a_note():
    """The circle of Willis with mu = 1e-9 has loop flows its mean inflow does not fix:
    the steady iteration does not settle.  The default start falls back to rest and says
    so; asking for the mean state explicitly keeps the error."""
    from hemo_fmu.rows import C_A0
    from hemo_fmu.steady import SteadyStateNotConverged
    model = load_scenario(SCENARIOS / "circle_of_willis.toml")
    model.blood.mu = 1e-9  # the friction coefficient follows mu when the layout is built
    sim = Simulation(model)
    assert sim.initial == "rest" and "did not converge" in sim.initial_note
    assert np.array_equal(sim.A, sim.layout.cp[C_A0])  # at rest
    model.run.initial = "mean"
    with pytest.raises(SteadyStateNotConverged):
        Simulation(model)


def test_the_steady_state_knows_stenoses():
    """cca_stenosis: the steady mean state passes the mean inflow through the stenosis with
    Young and Tsai's drop of total pressure, H_up - H_down = R_v Q + R_t Q^2 (to the
    iteration's tolerance), and a periodic run starts from it (the default), reaching the
    periodic state in fewer cycles than from rest and the same one."""
    from hemo_fmu.stenosis import young_tsai_coefficients
    model = load_scenario(SCENARIOS / "cca_stenosis.toml")
    st = model.stenoses[0]
    state = steady_state(model)
    names = [v.name for v in model.vessels]
    ends = [2 * names.index(v) + (1 if e == DISTAL else 0) for v, e in st.ends]
    rho = model.blood.rho
    H = [state.P_end[e] + 0.5 * rho * (state.Q_end[e] / state.A_end[e]) ** 2 for e in ends]
    Q = state.Q_end[ends[0]]
    assert Q > 0 and state.Q_end[ends[1]] == pytest.approx(Q, rel=1e-12)
    Rv, Rt = young_tsai_coefficients(st.A0, st.A_s, st.length, model.blood.mu, rho, st.Kv, st.Kt)
    assert H[0] - H[1] == pytest.approx(Rv * Q + Rt * Q * Q, rel=1e-8)
    assert H[0] - H[1] > 100.0  # Pa: a real drop (75 % area reduction)
    runs = {}
    for initial in ("rest", "mean"):
        m = load_scenario(SCENARIOS / "cca_stenosis.toml")
        m.run.initial = initial
        runs[initial] = Simulation(m).run()
    assert runs["mean"].converged and runs["mean"].cycles < runs["rest"].cycles
    for name in runs["rest"].probe_names:
        mean = [runs[k].probe(name, "P").mean() for k in ("rest", "mean")]
        assert mean[1] == pytest.approx(mean[0], abs=0.1 * 133.322)  # the same periodic state
