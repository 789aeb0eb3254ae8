"""The steady mean state of a network: the mean inflow pushed through its resistances.

A periodic run reaches its periodic state slowly because the Windkessels'
capacitors charge with the time constant R2 C, several cardiac periods.  Started
from the state that the *mean* inflow would hold for ever (capacitor pressures,
vessel areas and flows at their mean values), the run begins near the middle of
the periodic state instead of at rest.

The state solved here is the steady solution of the solver's own 1D equations
with every port at its mean:

* along a vessel, Q is constant and the steady momentum equation
  d(Q^2/A)/dz + (A/rho) dP/dz = -K_R Q/A (friction -K_R Q/A, as in the kernel;
  Poiseuille's dP/dz = -rho K_R Q/A^2 plus the convective term, which matters
  where a tapered vessel accelerates the flow) is integrated with the
  trapezoidal rule between the boundary points and the cell centres;
* a junction conserves flow and has one total pressure P + rho u^2/2 at all its
  ends (the core's junction law at steady flow);
* a stenosis conserves flow and its total pressure drops by Young and Tsai's
  R_v Q + R_t |Q| Q (the core's stenosis law at steady flow; |Q| lagged);
* ports at their mean:
  - flow: Q = the time average of its waveform over one period (the waveform's
    period, or the run's when the waveform has none), or its set value;
  - pressure: P = the time average of its waveform (the same period rule);
  - Windkessel: the capacitor carries the mean flow, P_C = P_out + R2 Q, and
    the end sees P = P_out + (R1 + R2) Q (Q outward);
  - Thevenin: P = P_src + R Q (Q outward) with the current P_src; a valve is
    closed (Q = 0) where that flow would run backwards, and ``open = false``
    closes it.  A source that varies at run time (a heart FMU) has no mean known
    here: such runs start from rest (the tree FMUs do);
  - reflective: the steady form of the law, outward velocity
    u = (2/m) (c - c0) (1 - R_t)/(1 + R_t); R_t = 1 is a closed end, R_t = -1 an open
    end at P = p0, and near rest the end is the resistance
    (rho c0 / A0) (1 + R_t)/(1 - R_t) to p0.

The nonlinear terms (areas in the resistances, the convective and dynamic
pressures, a reflective end's secant resistance, valves) are lagged: each
iteration solves the linear flow-split problem of the network, then updates
the areas along every vessel from its new pressure profile.  They are small
(the areas change by parts in a thousand), so a handful of iterations reach
round-off.
"""
from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass

import numpy as np

from .errors import SimulationError
from .model import DISTAL, Model, Waveform
from .network import vessel_law
from .stenosis import young_tsai_coefficients
from .physics import (area_powers, areas_from_powers, areas_from_pressures,
                      friction_coefficient, wave_speeds_squared)

MAX_ITERATIONS = 100
PRESSURE_RTOL = 1e-10  # iteration stops when no pressure moves by more than this (relative;
# the linear solves reach ~1e-11 round-off on the body networks)


class SteadyStateNotConverged(SimulationError):
    """The fixed-point iteration of the steady mean state did not settle (e.g. the loop
    flows of a network with almost no friction, which the mean inflow does not fix)."""


class NoSteadyState(SimulationError):
    """The network has no steady state under its mean inflow (no outlet fixes the pressure)."""


@dataclass
class SteadyState:
    """The steady mean state, in the solver's layout order (vessels as in the model)."""
    A: np.ndarray  # per cell [m^2]
    Q: np.ndarray  # per cell [m^3/s], vessel direction
    P: np.ndarray  # per cell [Pa]
    A_end: np.ndarray  # per end (2v proximal, 2v+1 distal) [m^2]
    Q_end: np.ndarray  # per end [m^3/s], vessel direction
    P_end: np.ndarray  # per end [Pa]
    Q_vessel: np.ndarray  # per vessel [m^3/s]
    P_C: dict  # Windkessel port name -> capacitor pressure [Pa]
    iterations: int


# ---------------------------------------------------------------------- port means
def waveform_mean(wf: Waveform, run_period: float) -> float:
    """Time average of a waveform over one period: its own, or ``run_period`` if it has none."""
    T = wf.period if wf.period > 0.0 else run_period
    if wf.kind == "constant":
        return wf.scale * wf.amplitude
    if wf.kind == "half_sine":
        # integral of sin(2 pi t / d) over the pulse [0, min(d/2, T)]
        x = min(0.5 * wf.duration, T)
        integral = wf.duration / (2.0 * math.pi) * (1.0 - math.cos(2.0 * math.pi * x / wf.duration))
        return wf.scale * wf.amplitude * integral / T
    # a table, linear between its points and held constant outside them (as the kernel reads
    # it): the trapezoidal rule on the table points and the period's ends is exact
    t = np.asarray(wf.times, dtype=float)
    v = np.asarray(wf.values, dtype=float)
    knots = np.unique(np.concatenate([[0.0, T], t[(t > 0.0) & (t < T)]]))
    return wf.scale * float(np.trapezoid(np.interp(knots, t, v), knots)) / T


def port_mean(port, run_period: float) -> float:
    """The mean of a flow [m^3/s] or pressure [Pa] port: its waveform's mean, or its value."""
    if port.waveform is None:
        return float(port.value)
    return waveform_mean(port.waveform, run_period)


# ---------------------------------------------------------------------- vessel geometry
@dataclass
class _Points:
    """Boundary points and cell centres of every vessel: n + 2 points and n + 1 segments each."""
    start: np.ndarray  # first point of each vessel
    n: np.ndarray  # cells of each vessel
    vessel: np.ndarray  # vessel of each point
    beta: np.ndarray  # the tube law's stiffness G (beta for the elastic law; physics.py)
    sqrt_a0: np.ndarray  # A0^m (sqrt(A0) for the elastic law)
    m: np.ndarray  # the tube law's exponent
    c0: np.ndarray  # wave speed at rest
    p0: np.ndarray
    dsqrt_a0: np.ndarray  # d sqrt(A0)/dz
    dbeta: np.ndarray  # d beta/dz
    kr: np.ndarray  # friction coefficient K_R of the point's vessel
    seg_len: np.ndarray  # length of the segment from each point to the next (0 at a distal end)


def _derivative(f, z, length):
    """df/dz by a central difference (exact for the linear and quadratic profiles of a taper)."""
    h = 1e-4 * length
    return (f(z + h) - f(z - h)) / (2.0 * h)


def _points(model: Model) -> _Points:
    parts = {k: [] for k in ("vessel", "beta", "sqrt_a0", "m", "c0", "p0", "dsqrt_a0", "dbeta", "kr",
                             "seg_len")}
    start = []
    n_pts = 0
    for v, vessel in enumerate(model.vessels):
        n, L = vessel.n_cells, vessel.length
        dz = L / n
        z = np.concatenate([[0.0], (np.arange(n) + 0.5) * dz, [L]])
        start.append(n_pts)
        n_pts += n + 2
        sqrt_a0 = lambda zz, v=vessel: np.sqrt(v.A0_at(zz))
        parts["vessel"].append(np.full(n + 2, v))
        m, G, A0m, c0 = vessel_law(vessel, z, model.blood.rho)
        parts["beta"].append(G)
        parts["sqrt_a0"].append(A0m)
        parts["m"].append(m)
        parts["c0"].append(c0)
        parts["p0"].append(np.full(n + 2, vessel.p0))
        tapered = vessel.is_tapered()
        parts["dsqrt_a0"].append(_derivative(sqrt_a0, z, L) if tapered else np.zeros(n + 2))
        parts["dbeta"].append(_derivative(vessel.beta_at, z, L) if tapered else np.zeros(n + 2))
        parts["kr"].append(np.full(n + 2, friction_coefficient(vessel.gamma, model.blood.mu,
                                                               model.blood.rho)))
        parts["seg_len"].append(np.concatenate([[0.5 * dz], np.full(n - 1, dz), [0.5 * dz], [0.0]]))
    arrays = {k: np.concatenate(x).astype(int if k == "vessel" else float) for k, x in parts.items()}
    return _Points(start=np.array(start), n=np.array([v.n_cells for v in model.vessels]), **arrays)


def _area(P, pts):
    """Tube law inverted at the points (NaN where the law has no area for P: collapsed)."""
    return areas_from_pressures(P, pts.beta, pts.sqrt_a0, pts.p0, pts.m)


def _segment_drops(P, Qv, pts, rho):
    """Per segment: the pressure drop P_a - P_b = r Q + b of the steady momentum equation.

    At each point dP/dz = -rho (K_R Q/A - u^2 dA/dz|_P) / (A (1 - u^2/c^2)), where
    dA/dz|_P = 2 sqrt(A) (d sqrt(A0)/dz - (P - p0) (d beta/dz) / beta^2) is the taper's
    change of the area at fixed pressure; r collects the friction (per unit flow) and b the
    convective part, both integrated with the trapezoidal rule.
    """
    A = _area(P, pts)
    u = Qv[pts.vessel] / A
    c2 = wave_speeds_squared(A, pts.beta, pts.m, rho)
    mach2 = u * u / c2
    if not np.all(np.isfinite(A)):
        raise SimulationError("the steady mean state collapses a vessel (the mean inflow's "
                              "pressure drop exceeds the vessel's rest pressure). Fix: check the "
                              "inflow and the resistances, or set [run] initial = \"rest\"")
    if np.any(mach2 >= 1.0):
        raise SimulationError("the steady mean flow is supersonic in a vessel. Fix: check the "
                              "inflow and the vessel sizes, or set [run] initial = \"rest\"")
    dA_dz = 2.0 * np.sqrt(A) * (pts.dsqrt_a0 - (P - pts.p0) * pts.dbeta / pts.beta ** 2)
    scale = rho / (A * (1.0 - mach2))
    g_fric = scale * pts.kr / A
    g_conv = -scale * u * u * dA_dz
    half = 0.5 * pts.seg_len[:-1]
    r = half * (g_fric[:-1] + g_fric[1:])
    b = half * (g_conv[:-1] + g_conv[1:])
    distal = pts.seg_len[:-1] == 0.0  # no segment from a vessel's distal end to the next vessel
    r[distal] = 0.0
    b[distal] = 0.0
    return np.append(r, 0.0), np.append(b, 0.0), A, u


# ---------------------------------------------------------------------- the network
_PRESSURE_SETTING = ("pressure", "windkessel", "thevenin")


def _sets_pressure(port):
    if port.kind == "reflective":
        return port.Rt < 1.0
    if port.kind == "thevenin":
        return port.open
    return port.kind in _PRESSURE_SETTING


def _reflective_resistance(P, A, pts, i, port, rho):
    """Secant resistance (P - p0)/q_out of a reflective end at pressure P (its steady law)."""
    c0 = pts.c0[i]
    ratio = (1.0 + port.Rt) / (1.0 - port.Rt)
    c = math.sqrt(wave_speeds_squared(A, pts.beta[i], pts.m[i], rho))
    dp = P - pts.p0[i]
    q_out = A * (2.0 / pts.m[i]) * (c - c0) / ratio  # 2/m: the invariants' factor
    if abs(dp) < 1e-9 * pts.beta[i] * pts.sqrt_a0[i] or q_out == 0.0:  # 2 rho c0^2
        A0 = float(areas_from_powers(pts.sqrt_a0[i], pts.m[i]))
        return ratio * rho * c0 / A0  # the linear limit near rest
    return dp / q_out


class _Assembly:
    """The linear system of one iteration: x = [Q per vessel, P per end, H per junction]."""

    def __init__(self, n_vessels, n_junctions):
        self.nv = n_vessels
        n = 3 * n_vessels + n_junctions
        self.M = np.zeros((n, n))
        self.rhs = np.zeros(n)
        self.row = 0

    def q(self, v):
        return v

    def p(self, e):
        return self.nv + e

    def h(self, j):
        return 3 * self.nv + j

    def equation(self, coefficients, rhs):
        for col, value in coefficients:
            self.M[self.row, col] += value
        self.rhs[self.row] = rhs
        self.row += 1


def _end_point(pts, e):
    """Point index of end e (2v proximal, 2v+1 distal)."""
    v = e // 2
    return pts.start[v] + (pts.n[v] + 1 if e % 2 == 1 else 0)


def _port_equation(eqs, port, e, pts, P, A, rho, run_period, valve_closed, capacitors):
    """One row: the port's mean law at end e (outward flow s Q, s = +1 distal, -1 proximal).

    ``capacitors`` (Windkessel port name -> P_C) holds those capacitors at the given pressure:
    the end is then a source P_C behind R1, as at one instant of a run."""
    v = e // 2
    s = 1.0 if e % 2 == 1 else -1.0
    i = _end_point(pts, e)
    kind = port.kind
    if kind == "flow":
        eqs.equation([(eqs.q(v), 1.0)], port_mean(port, run_period))
    elif kind == "pressure":
        eqs.equation([(eqs.p(e), 1.0)], port_mean(port, run_period))
    elif kind == "windkessel" and capacitors is not None:
        eqs.equation([(eqs.p(e), 1.0), (eqs.q(v), -port.R * s)], capacitors[port.name])
    elif kind == "windkessel":
        eqs.equation([(eqs.p(e), 1.0), (eqs.q(v), -(port.R + port.R2) * s)], port.P_out)
    elif kind == "thevenin":
        if not port.open or valve_closed.get(port.name, False):
            eqs.equation([(eqs.q(v), 1.0)], 0.0)
        else:
            eqs.equation([(eqs.p(e), 1.0), (eqs.q(v), -port.R * s)], port.P_src)
    elif port.Rt >= 1.0:  # reflective, closed end
        eqs.equation([(eqs.q(v), 1.0)], 0.0)
    elif port.Rt <= -1.0:  # reflective, open end at rest pressure
        eqs.equation([(eqs.p(e), 1.0)], pts.p0[i])
    else:
        R_eff = _reflective_resistance(P[i], A[i], pts, i, port, rho)
        eqs.equation([(eqs.p(e), 1.0), (eqs.q(v), -R_eff * s)], pts.p0[i])


def _assemble(model, pts, P, A, u, r, b, ports_at, junction_of, valve_closed, capacitors, Q):
    rho = model.blood.rho
    nv, nj = len(model.vessels), len(model.junctions) + 2 * len(model.stenoses)
    eqs = _Assembly(nv, nj)
    for v in range(nv):
        seg = slice(pts.start[v], pts.start[v] + model.vessels[v].n_cells + 1)
        eqs.equation([(eqs.p(2 * v), 1.0), (eqs.p(2 * v + 1), -1.0), (eqs.q(v), -r[seg].sum())],
                     b[seg].sum())
    for e in range(2 * nv):
        if e in ports_at:
            _port_equation(eqs, ports_at[e], e, pts, P, A, rho, model.run.period, valve_closed,
                           capacitors)
        else:
            i = _end_point(pts, e)
            # static pressure = the node's total pressure less the end's dynamic pressure
            eqs.equation([(eqs.p(e), 1.0), (eqs.h(junction_of[e]), -1.0)], -0.5 * rho * u[i] ** 2)
    for j, junction in enumerate(model.junctions):
        ends = [_end_index(model, name, end) for name, end in junction.ends]
        eqs.equation([(eqs.q(e // 2), 1.0 if e % 2 == 1 else -1.0) for e in ends], 0.0)
    for k, st in enumerate(model.stenoses):
        _stenosis_equations(eqs, model, st, len(model.junctions) + 2 * k, Q)
    return eqs


def _stenosis_equations(eqs, model, st, h_up, Q):
    """A stenosis's two rows: no volume stored, and H_up - H_down = (R_v + R_t |q|) q with q
    the flow out of the upstream vessel (its |q| from the last iteration)."""
    e1, e2 = (_end_index(model, name, end) for name, end in st.ends)
    s1, s2 = (1.0 if e % 2 == 1 else -1.0 for e in (e1, e2))
    eqs.equation([(eqs.q(e1 // 2), s1), (eqs.q(e2 // 2), s2)], 0.0)
    Rv, Rt = young_tsai_coefficients(st.A0, st.A_s, st.length, model.blood.mu, model.blood.rho,
                                     st.Kv, st.Kt)
    R_eff = Rv + Rt * abs(s1 * Q[e1 // 2])
    eqs.equation([(eqs.h(h_up), 1.0), (eqs.h(h_up + 1), -1.0), (eqs.q(e1 // 2), -R_eff * s1)],
                 0.0)


def _end_index(model, vessel_name, end):
    names = [v.name for v in model.vessels]
    return 2 * names.index(vessel_name) + (1 if end == DISTAL else 0)


def _update_valves(ports_at, P_end, Qv, valve_closed):
    """Close a valve whose flow runs backwards, reopen one whose source would push forwards.

    Returns True when a valve changed."""
    changed = False
    for e, port in ports_at.items():
        if port.kind != "thevenin" or not port.valve or not port.open:
            continue
        closed = valve_closed.get(port.name, False)
        if closed:
            # forward flow: proximal P_src > P, distal P > P_src
            forward = (port.P_src - P_end[e]) if e % 2 == 0 else (P_end[e] - port.P_src)
            now_closed = not forward > 0.0
        else:
            now_closed = Qv[e // 2] < 0.0
        if now_closed != closed:
            valve_closed[port.name] = now_closed
            changed = True
    return changed


INITIAL_STATES = ("mean", "rest")


def has_steady_state(model: Model) -> bool:
    """Whether some port fixes the pressure level (else a steady state is undetermined)."""
    return any(_sets_pressure(p) for p in model.ports)


def initial_state_kind(model: Model) -> str:
    """run.initial, or its default: "mean" for a periodic run with a steady state, else "rest"
    (a transient run is a pulse into a network at rest)."""
    initial = model.run.initial
    if initial is None:
        periodic = model.run.end_time is None
        return "mean" if periodic and has_steady_state(model) else "rest"
    if initial not in INITIAL_STATES:
        raise SimulationError(f"run.initial = {initial!r} is not known. Fix: use one of: "
                              f"{', '.join(INITIAL_STATES)}")
    return initial


def _one_blas_thread():
    """A context that holds OpenBLAS to one thread (threadpoolctl), for the steady solve.

    Its systems are small (117 unknowns for the circle of Willis, 192 for sherwin55), but
    OpenBLAS factorises those on all its threads, which then spin for about 0.1 s after the
    call: on a 2-core machine they took the second core from the kernel's threads, and
    the circle of Willis on 2 threads ran 2x slower than on one for 0.1-0.2 s after every
    steady solve (the start and each capacitor re-balance).  threadpoolctl is the standard
    tool for limiting a native thread pool at run time; an FMU host's Python may lack it
    (an FMU needs only numpy and scipy there), and then the solve runs as before."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def steady_state(model: Model, capacitors: dict | None = None) -> SteadyState:
    """The steady state of ``model`` under the mean of every port (see the module doc).

    With ``capacitors`` (Windkessel port name -> pressure [Pa]) those capacitors are held at
    the given pressures instead of carrying the mean flow: the quasi-static state of the
    vessels between the inflow's mean and the capacitors' present charge."""
    if not has_steady_state(model):
        raise NoSteadyState(
            "the network has no steady mean state: no port fixes its pressure (every end is a "
            "prescribed flow or a closed end). Fix: set [run] initial = \"rest\"")
    rho = model.blood.rho
    pts = _points(model)
    ports_at = {_end_index(model, p.vessel, p.end): p for p in model.ports}
    junction_of = {_end_index(model, name, end): j
                   for j, junction in enumerate(model.junctions) for name, end in junction.ends}
    # a stenosis's two ends each have a total pressure of their own (the drop between them)
    nj = len(model.junctions)
    for k, st in enumerate(model.stenoses):
        for side, (name, end) in enumerate(st.ends):
            junction_of[_end_index(model, name, end)] = nj + 2 * k + side
    with _one_blas_thread():  # once for all the iterations' solves (see _one_blas_thread)
        P, Qv, iteration = _iterate(model, pts, rho, ports_at, junction_of, capacitors)
    _segment_drops(P, Qv, pts, rho)  # the final state must be subsonic and open too
    return _state(model, pts, P, Qv, ports_at, iteration, capacitors)


def _iterate(model, pts, rho, ports_at, junction_of, capacitors):
    """The fixed-point iteration of steady_state: (P, Qv, iterations taken)."""
    nv = len(model.vessels)
    P = pts.p0.copy()
    Qv = np.zeros(nv)
    valve_closed = {}
    for iteration in range(1, MAX_ITERATIONS + 1):
        r, b, A, u = _segment_drops(P, Qv, pts, rho)
        eqs = _assemble(model, pts, P, A, u, r, b, ports_at, junction_of, valve_closed,
                        capacitors, Qv)
        try:
            x = np.linalg.solve(eqs.M, eqs.rhs)
        except np.linalg.LinAlgError:
            raise NoSteadyState(
                "the network has no steady mean state (its flow-split problem is singular: "
                "prescribed flows that cannot all pass, or a part without an outlet). Fix: set "
                "[run] initial = \"rest\"") from None
        Qv = x[:nv]
        P_end = x[nv:3 * nv]
        P_new = _profile(pts, P_end, Qv, r, b, nv)
        change = np.max(np.abs(P_new - P)) / max(1.0, float(np.max(np.abs(P_new))))
        P = P_new
        valves_changed = _update_valves(ports_at, P_end, Qv, valve_closed)
        if change <= PRESSURE_RTOL and not valves_changed:
            return P, Qv, iteration
    raise SteadyStateNotConverged(f"the steady mean state did not converge in {MAX_ITERATIONS} "
                                  "iterations. Fix: set [run] initial = \"rest\"")


def _profile(pts, P_end, Qv, r, b, nv):
    """Pressure at every point: the proximal end's pressure less the cumulative segment drops."""
    drop = r * Qv[pts.vessel] + b
    P = np.empty_like(drop)
    for v in range(nv):
        lo = pts.start[v]
        hi = pts.start[v + 1] if v + 1 < nv else len(drop)
        P[lo] = P_end[2 * v]
        P[lo + 1:hi] = P_end[2 * v] - np.cumsum(drop[lo:hi - 1])
    return P


def _state(model, pts, P, Qv, ports_at, iterations, capacitors) -> SteadyState:
    A = _area(P, pts)
    nv = len(model.vessels)
    cells = np.ones(len(P), dtype=bool)
    ends = [_end_point(pts, e) for e in range(2 * nv)]
    cells[ends] = False
    n_cells = np.array([v.n_cells for v in model.vessels])
    P_C = {}
    for e, port in ports_at.items():
        if port.kind == "windkessel":
            s = 1.0 if e % 2 == 1 else -1.0
            P_C[port.name] = (port.P_out + port.R2 * s * Qv[e // 2] if capacitors is None
                              else capacitors[port.name])
    return SteadyState(A=A[cells], Q=np.repeat(Qv, n_cells), P=P[cells], A_end=A[ends],
                       Q_end=np.repeat(Qv, 2), P_end=P[ends], Q_vessel=Qv.copy(), P_C=P_C,
                       iterations=iterations)


# ---------------------------------------------------------------------- between cycles
def capacitor_correction(mean_now, mean_periodic, period, tau):
    """Error [Pa] left in a capacitor's pressure at the end of a cycle, from its cycle mean.

    The pressure is the periodic one plus an error decaying as exp(-t/tau), whose cycle mean
    is ``mean_now - mean_periodic``.  An exponential whose mean over [0, T] is m ends at
    m x e^-x / (1 - e^-x), x = T/tau.
    """
    x = period / tau
    return (mean_now - mean_periodic) * x * math.exp(-x) / -math.expm1(-x)


def vessel_compliance(model: Model, steady: SteadyState) -> float:
    """dV/dP of all vessels at a state [m^3/Pa]: sum of A/(rho c^2) dz = 2 A^(1-m)/G dz
    (2 sqrt(A)/beta dz for the elastic law)."""
    parts, ms = [], []
    for vessel in model.vessels:
        n = vessel.n_cells
        z = (np.arange(n) + 0.5) * vessel.length / n
        m, G, _, _ = vessel_law(vessel, z, model.blood.rho)
        parts.append(vessel.length / n / G)
        ms.append(m)
    dz_over_beta = np.concatenate(parts)
    m = np.concatenate(ms)
    A = steady.A
    return float(np.sum(np.where(m == 0.5, 2.0 * np.sqrt(A), 2.0 * A / area_powers(A, m))
                        * dz_over_beta))


def balanced_capacitors(model: Model, steady: SteadyState, now: dict, inflow: dict, outflow: dict,
                        vessel_gain, period, first=False):
    """Capacitor pressures [Pa] with the slow mode's error taken out, after one cycle.

    ``now``: each Windkessel's capacitor pressure at the cycle's end; ``inflow`` / ``outflow``:
    the volumes it took in from its vessel and let out through R2 during the cycle [m^3];
    ``vessel_gain``: the volume the vessels gained in the cycle.  A periodic capacitor lets out
    what it takes in, and a periodic tree gains nothing, so the capacitor's periodic mean
    pressure is P_out + R2 (inflow + its share of vessel_gain)/T against its cycle mean
    P_out + R2 outflow/T (both exact once the run is periodic: the move then vanishes).  After
    the ``first`` cycle from the mean state, where the vessels' gain is mostly their own fast
    settling, the steady state's P_C is the better periodic mean (exact for one Windkessel,
    within the nonlinearity of the flow split for several).  The mode's time constant is R2
    times the capacitor's compliance plus its share (by compliance) of the vessels', which
    charge with it.
    """
    windkessels = [p for p in model.ports if p.kind == "windkessel"]
    c_total = sum(p.C for p in windkessels)
    c_vessels = vessel_compliance(model, steady)
    moved = {}
    for port in windkessels:
        share = port.C / c_total
        tau = port.R2 * port.C * (1.0 + c_vessels / c_total)
        periodic_mean = (steady.P_C[port.name] if first else
                         port.P_out + port.R2 * (inflow[port.name] + share * vessel_gain) / period)
        cycle_mean = port.P_out + port.R2 * outflow[port.name] / period
        moved[port.name] = now[port.name] - capacitor_correction(cycle_mean, periodic_mean, period, tau)
    return moved
