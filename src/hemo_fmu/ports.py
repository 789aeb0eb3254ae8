"""Port laws: every vessel end that is not a junction, solved through its outgoing characteristic.

A port gets the outgoing Riemann invariant ``w`` of its end (in the end's
outward orientation, w = s u + (2/m) c with s = -1 at a proximal end and +1 at a
distal end; 4c for the elastic law) and returns the boundary state (A, Q) that
satisfies both the invariant and its law.  With the vessel's tube law (physics.py:
exponent m, stiffness G), k = sqrt(G / (2 rho)) and c(A) = k A^(m/2), the invariant
fixes the outward velocity ``u_out(A) = w - (2/m) c(A)`` and the outward flow
``q_out(A) = A u_out(A)`` (dq_out/dA = u_out - c for every law); each port law adds
one equation in A:

* flow:        q_out(A) = s Q(t)                       (Newton)
* pressure:    P(A) = P(t)                             (explicit)
* reflective:  incoming v = v0 - R_t (w - w0)          (explicit, exact inverse)
* Thevenin:    P(A) - R q_out(A) = P_s                 (Newton; f' > 0 when subsonic)
               i.e. P(A) + sign R Q = P_s with sign = +1 proximal, -1 distal;
               a one-way valve closes (Q = 0, R -> infinity) instead of letting
               flow run backwards, and ``open = 0`` closes it from outside
* Windkessel:  Thevenin with P_s = P_C (capacitor pressure) and R = R1; P_C is
               integrated with the volume that actually passed the port.

Q in results and in the volume integrals is always in the vessel's direction
(proximal -> distal), so an inlet reports the flow into the tree and an outlet
the flow out of it.
"""
from __future__ import annotations

import math

import numba

from .physics import (area_from_invariants, area_from_pressure, area_from_wave_speed,
                      invariant_factor, outward_flow, pressure, pressure_slope,
                      speed_power)

# The rows of the per-end arrays, port kinds, waveform columns (rows.py; re-exported)
from .rows import (  # noqa: F401
    E_A0, E_BETA, E_C, E_C0, E_M, E_OPEN, E_P0, E_POUT, E_PS, E_R, E_R2, E_RT, E_SQRTA0,
    E_STEN, E_STEN_RT, E_STEN_RV, E_VALUE, E_VALVE, E_WF, KIND_NAMES, K_FLOW, K_JUNCTION,
    K_PRESSURE, K_REFLECTIVE, K_THEVENIN, K_WINDKESSEL, N_END_PARAMS, N_PORT_STATE,
    PORT_INPUTS, S_PC, S_QPREV, S_VOUT, WF_CONSTANT, WF_HALF_SINE, WF_TABLE, WP_AMPLITUDE,
    WP_DURATION, WP_PERIOD, WP_SCALE, OK, ERR_PORT, NEWTON_LAST_STEP)

# _nrt=False: no reference counting in these compiled functions (see kernel.py, _FAST)

NEWTON_MAX_IT = 50



@numba.njit(cache=True, error_model="numpy", _nrt=False)
def waveform_value(w, t, wf_kind, wf_ptr, wf_t, wf_v, wf_par):
    """Value of waveform ``w`` at time t: periodic table (linear), half-sine pulse or constant."""
    kind = wf_kind[w]
    period = wf_par[w, WP_PERIOD]
    scale = wf_par[w, WP_SCALE]
    if period > 0.0:
        t = t - period * math.floor(t / period)
    if kind == WF_TABLE:
        lo = wf_ptr[w]
        hi = wf_ptr[w + 1] - 1
        if t <= wf_t[lo]:
            return scale * wf_v[lo]
        if t >= wf_t[hi]:
            return scale * wf_v[hi]
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if wf_t[mid] <= t:
                lo = mid
            else:
                hi = mid
        theta = (t - wf_t[lo]) / (wf_t[hi] - wf_t[lo])
        return scale * ((1.0 - theta) * wf_v[lo] + theta * wf_v[hi])
    if kind == WF_HALF_SINE:
        # review's single-vessel pulse: Q_c sin(2 pi t / T_c) H(T_c/2 - t)
        duration = wf_par[w, WP_DURATION]
        if t < 0.5 * duration:
            return scale * wf_par[w, WP_AMPLITUDE] * math.sin(2.0 * math.pi * t / duration)
        return 0.0
    return scale * wf_par[w, WP_AMPLITUDE]


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _port_value(e, t, ep, wf_kind, wf_ptr, wf_t, wf_v, wf_par):
    w = int(ep[E_WF, e])
    if w < 0:
        return ep[E_VALUE, e]
    return waveform_value(w, t, wf_kind, wf_ptr, wf_t, wf_v, wf_par)


# The two Newton solves take the elastic law's exponent as the constant 1/2 (a branch
# outside the loop), so that each iteration costs square roots and no division by m
# (measured with the junctions' end terms, which do the same: the circle of Willis's
# boundary solve 3.7 -> 3.4 us).  The results are the same to the bit (1/2 is exact).
@numba.njit(cache=True, error_model="numpy", _nrt=False)
def area_for_outward_flow(q_out, w, k, a_guess, m=0.5):
    """Solve A (w - (2/m) k A^(m/2)) = q_out on the subsonic branch; -1 if impossible."""
    if m == 0.5:
        return _outward_flow_newton(q_out, w, k, a_guess, 0.5)
    return _outward_flow_newton(q_out, w, k, a_guess, m)


@numba.njit(cache=True, inline="always")
def _outward_flow_newton(q_out, w, k, a_guess, m):
    a = a_guess
    wf = invariant_factor(m)
    for _ in range(NEWTON_MAX_IT):
        c = k * speed_power(a, m)
        f = a * (w - wf * c) - q_out
        df = w - (wf + 1.0) * c  # = u_out - c < 0 on the subsonic branch
        if df >= 0.0:
            a = 1.5 * a  # pushed onto the supersonic side: step back up
            continue
        a_new = a - f / df
        if a_new <= 0.0:
            a_new = 0.5 * a
        if abs(a_new - a) <= NEWTON_LAST_STEP * a:
            return a_new
        a = a_new
    return -1.0


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def area_for_thevenin(p_src, R, w, k, beta, sqrt_a0, p0, a_guess, m=0.5):
    """Solve P(A) - R A (w - (2/m) c(A)) = p_src; f is increasing when subsonic. -1 on failure.

    ``beta``, ``sqrt_a0``: the law's G and A0^m (beta and sqrt(A0) for the elastic law)."""
    if m == 0.5:
        return _thevenin_newton(p_src, R, w, k, beta, sqrt_a0, p0, a_guess, 0.5)
    return _thevenin_newton(p_src, R, w, k, beta, sqrt_a0, p0, a_guess, m)


@numba.njit(cache=True, inline="always")
def _thevenin_newton(p_src, R, w, k, beta, sqrt_a0, p0, a_guess, m):
    a = a_guess
    wf = invariant_factor(m)
    for _ in range(NEWTON_MAX_IT):
        c = k * speed_power(a, m)
        f = pressure(a, beta, sqrt_a0, p0, m) - R * a * (w - wf * c) - p_src
        df = pressure_slope(a, beta, m) - R * (w - (wf + 1.0) * c)
        a_new = a - f / df
        if a_new <= 0.0:
            a_new = 0.5 * a
        if abs(a_new - a) <= NEWTON_LAST_STEP * a:
            return a_new
        a = a_new
    return -1.0


@numba.njit(cache=True, inline="always")
def solve_port(e, t, w_out, UbA, UbQ, ep, ekind, p_cap, r_cap, wf_kind, wf_ptr, wf_t, wf_v,
               wf_par, rho, info):
    """Boundary state of port end e (not a junction end) at time t.

    A Windkessel end sees its capacitor at t as the line P_C = p_cap[e] + r_cap[e] q in the
    flow q into the port (capacitor_line): the capacitor is implicit in the boundary solve,
    a Thevenin source p_cap[e] behind R1 + r_cap[e].
    It reads and writes end e only (and info on failure), so ports can be solved on any
    thread in any order.
    """
    kind = ekind[e]
    sgn = 1.0 if e % 2 == 1 else -1.0
    w = w_out[e]
    beta = ep[E_BETA, e]
    m = ep[E_M, e]
    k = math.sqrt(beta / (2.0 * rho))
    if kind == K_FLOW:
        q = _port_value(e, t, ep, wf_kind, wf_ptr, wf_t, wf_v, wf_par)
        a = area_for_outward_flow(sgn * q, w, k, UbA[e], m)
        if a <= 0.0:
            info[0] = e
            info[1] = ERR_PORT
            return ERR_PORT
        UbA[e] = a
        UbQ[e] = q
    elif kind == K_PRESSURE:
        p = _port_value(e, t, ep, wf_kind, wf_ptr, wf_t, wf_v, wf_par)
        a = area_from_pressure(p, beta, ep[E_SQRTA0, e], ep[E_P0, e], m)
        if a <= 0.0:
            info[0] = e
            info[1] = ERR_PORT
            return ERR_PORT
        UbA[e] = a
        UbQ[e] = sgn * outward_flow(a, w, k, m)
    elif kind == K_REFLECTIVE:
        w0 = invariant_factor(m) * ep[E_C0, e]
        v = -w0 - ep[E_RT, e] * (w - w0)
        a = area_from_invariants(w, v, beta, rho, m)
        UbA[e] = a
        UbQ[e] = sgn * a * 0.5 * (w + v)
    else:
        R = ep[E_R, e]
        if kind == K_WINDKESSEL:
            p_src = p_cap[e]
            R += r_cap[e]
        else:
            p_src = ep[E_PS, e]
        closed = ep[E_OPEN, e] == 0.0
        a = UbA[e]
        if not closed:
            a = area_for_thevenin(p_src, R, w, k, beta, ep[E_SQRTA0, e],
                                  ep[E_P0, e], UbA[e], m)
            if a <= 0.0:
                info[0] = e
                info[1] = ERR_PORT
                return ERR_PORT
            q = sgn * outward_flow(a, w, k, m)
            # a one-way valve passes forward (proximal -> distal) flow only
            closed = ep[E_VALVE, e] != 0.0 and q < 0.0
        if closed:
            c = 0.5 * m * w  # q_out = 0  <=>  w = (2/m) c(A)
            a = area_from_wave_speed(c, k, m)
            q = 0.0
        UbA[e] = a
        UbQ[e] = q
    return OK


@numba.njit(cache=True, inline="always")
def relaxed_capacitor_pressure(p_c, q_in, dt, R2, C, p_out):
    """P_C after dt of C dP_C/dt = q_in - (P_C - P_out)/R2 with q_in held constant: the
    exact solution, P_C relaxing towards P_out + R2 q_in with time constant R2 C.

    Exact for any dt, so a Windkessel whose R2 C is shorter than the time step neither
    oscillates nor overshoots (explicit Euler did, once R2 C < dt/2: an openBF outlet with
    Cc = 1e-13 failed at t = 1 ms at CFL 0.9).  expm1 keeps the small-dt limit accurate
    (1 - exp(-x) would lose the digits of x)."""
    p_eq = p_out + R2 * q_in
    return p_c - (p_eq - p_c) * math.expm1(-dt / (R2 * C))


@numba.njit(cache=True, inline="always")
def capacitor_line(e, h, ep, ekind, pstate, p_cap, r_cap):
    """The Windkessel capacitor of end e, h after now, as a line in the inflow q held over
    h: P_C(t + h) = p_cap[e] + r_cap[e] q (relaxed_capacitor_pressure is linear in q).

    The boundary solve takes the capacitor implicitly through it.  Fed a pressure computed
    from the last step's inflow instead, a capacitor whose R2 C is shorter than the step
    answers the port with R2 times a lagged flow: a two-step oscillation that grows when R2
    exceeds R1 (measured: the CCA with R2 C = dt/10 lost its subsonic outlet in two steps).
    Nothing for an end that is not a Windkessel."""
    if ekind[e] == K_WINDKESSEL:
        R2 = ep[E_R2, e]
        C = ep[E_C, e]
        p_cap[e] = relaxed_capacitor_pressure(pstate[S_PC, e], 0.0, h, R2, C, ep[E_POUT, e])
        r_cap[e] = -R2 * math.expm1(-h / (R2 * C))


@numba.njit(cache=True, inline="always")
def integrate_port_state(e, dv, dt, ekind, ep, pstate):
    """Advance a port's own state with the volume ``dv`` (vessel direction) that passed it in dt.

    Windkessel: C dP_C/dt = q_in - (P_C - P_out)/R2, solved exactly over dt with the
    inflow q_in = dv/dt the step moved (relaxed_capacitor_pressure); the volume that left
    through R2 is what the capacitor did not store, so tree + Windkessel conserve volume
    to round-off.
    """
    if ekind[e] == K_WINDKESSEL and dt > 0.0:
        sgn = 1.0 if e % 2 == 1 else -1.0
        v_in = sgn * dv
        C = ep[E_C, e]
        p_old = pstate[S_PC, e]
        p_new = relaxed_capacitor_pressure(p_old, v_in / dt, dt, ep[E_R2, e], C,
                                           ep[E_POUT, e])
        pstate[S_VOUT, e] += v_in - C * (p_new - p_old)
        pstate[S_PC, e] = p_new
