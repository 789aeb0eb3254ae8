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
def solve_port(e, t, w_out, UbA, UbQ, ep, ekind, p_cap, wf_kind, wf_ptr, wf_t, wf_v, wf_par,
               rho, info):
    """Boundary state of port end e (not a junction end) at time t.

    ``p_cap[e]`` is the capacitor pressure a Windkessel end sees at t (its state, or a
    prediction of it when the integrator needs the boundary before the state is advanced).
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
        if kind == K_WINDKESSEL:
            p_src = p_cap[e]
        else:
            p_src = ep[E_PS, e]
        closed = ep[E_OPEN, e] == 0.0
        a = UbA[e]
        if not closed:
            a = area_for_thevenin(p_src, ep[E_R, e], w, k, beta, ep[E_SQRTA0, e],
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
def predicted_capacitor_pressure(e, dt, UbQ, ep, ekind, pstate):
    """Explicit-Euler prediction of the Windkessel P_C of end e at t + dt from the state at t
    (the state's P_C if the end has no Windkessel).

    A one-step integrator needs the boundary state at t + dt before the volume that passes
    in the step is known; the prediction is O(dt^2) off, which keeps the step second order.
    """
    p_c = pstate[S_PC, e]
    if ekind[e] == K_WINDKESSEL:
        sgn = 1.0 if e % 2 == 1 else -1.0
        q_out = (pstate[S_PC, e] - ep[E_POUT, e]) / ep[E_R2, e]
        p_c += dt * (sgn * UbQ[e] - q_out) / ep[E_C, e]
    return p_c


@numba.njit(cache=True, inline="always")
def integrate_port_state(e, dv, dt, ekind, ep, pstate):
    """Advance a port's own state with the volume ``dv`` (vessel direction) that passed it in dt.

    Windkessel: C dP_C/dt = q_in - (P_C - P_out)/R2, integrated with the exact
    volume so that tree + Windkessel conserve volume to round-off.
    """
    if ekind[e] == K_WINDKESSEL:
        sgn = 1.0 if e % 2 == 1 else -1.0
        v_in = sgn * dv
        v_out = dt * (pstate[S_PC, e] - ep[E_POUT, e]) / ep[E_R2, e]
        pstate[S_VOUT, e] += v_out
        pstate[S_PC, e] += (v_in - v_out) / ep[E_C, e]

