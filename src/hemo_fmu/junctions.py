"""The general junction: any number of vessel ends meeting at a node, one node per call.

Conjunction (stent), bifurcation, trifurcation and anastomosis are one solver.
At a node with ends e = 1..n, in each end's outward orientation (flow out of
the vessel, into the node), the outgoing invariant w_e fixes (with the end's own
tube law, physics.py: 4 = 2/m_e for the elastic law)

    q_e(A_e) = A_e (w_e - (2/m_e) c_e(A_e))                  (flow into the node)
    H_e(A_e) = P_e(A_e) + rho/2 (w_e - (2/m_e) c_e(A_e))^2   (total pressure)

and the node asks for mass conservation, sum_e q_e = 0, and one total
pressure, H_e = H_1 for e = 2..n: n equations in the n areas (the review's
equations with Q eliminated through the invariants).  Newton uses the analytic
Jacobian

    dq_e/dA_e = u_e - c_e,   dH_e/dA_e = rho c_e (c_e - u_e) / A_e   (every law),

whose arrow structure is solved exactly by elimination in O(n), so no matrix
is built.  Flow may have either sign at every end (loops, reversal).

A node whose first end is marked E_STEN is a stenosis (two ends, a Young-Tsai drop of
total pressure instead of one total pressure): stenosis.py solves it.
"""
from __future__ import annotations

import math

import numba

from .physics import end_state, outward_flow
from .rows import OK, ERR_JUNCTION, E_BETA, E_M, E_P0, E_SQRTA0, E_STEN, NEWTON_LAST_STEP
from . import stenosis as _stenosis

# _nrt=False: no reference counting in these compiled functions (see kernel.py, _FAST)

MAX_IT = 40


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _end_terms(a, w, ep, e, rho):
    """(q, H, dq/dA, dH/dA) of end e at area a (physics.end_state with the end's law; the
    elastic law's exponent as the constant 1/2: square roots, no division by m)."""
    m = ep[E_M, e]
    if m == 0.5:
        return end_state(a, w, ep[E_BETA, e], ep[E_SQRTA0, e], ep[E_P0, e], 0.5, rho)
    return end_state(a, w, ep[E_BETA, e], ep[E_SQRTA0, e], ep[E_P0, e], m, rho)


@numba.njit(cache=True, inline="always")
def solve_node(nd, w_out, UbA, UbQ, ep, node_ptr, node_end, rho, dH_end, dA_end, res, info):
    """Solve node nd; on failure set info = [node, status, iterations] and res[0] = residual.

    ``dH_end``, ``dA_end``: per-end scratch (each end's H - H1 and dH/dA of an iteration).
    It reads and writes the node's own ends only (and res, info on failure), so nodes can
    be solved on any thread in any order."""
    lo = node_ptr[nd]
    hi = node_ptr[nd + 1]
    if ep[E_STEN, node_end[lo]] != 0.0:
        its = _stenosis.solve_stenosis(node_end[lo], node_end[lo + 1], w_out, UbA, UbQ,
                                       ep, rho, res)
        if its > _stenosis.MAX_IT:
            info[0] = nd
            info[1] = ERR_JUNCTION
            info[2] = _stenosis.MAX_IT
            return ERR_JUNCTION
        return OK
    converged = False
    resid = 0.0
    for it in range(MAX_IT):
        # residuals and Jacobian entries, eliminated onto the first end's area
        e1 = node_end[lo]
        q1, H1, a1, h1 = _end_terms(UbA[e1], w_out[e1], ep, e1, rho)
        mass = q1
        num = 0.0
        den = a1
        qscale = abs(q1)
        hmax = 0.0
        for m in range(lo + 1, hi):
            e = node_end[m]
            q, H, a_e, h_e = _end_terms(UbA[e], w_out[e], ep, e, rho)
            mass += q
            qscale += abs(q)
            dH = H - H1
            if abs(dH) > hmax:
                hmax = abs(dH)
            r = a_e / h_e
            num += r * dH
            den += h1 * r
            dH_end[e] = dH  # kept for the update below, at the same linearisation point
            dA_end[e] = h_e
        resid = abs(mass) / (qscale + 1e-30) + hmax / (abs(H1) + 1.0)
        d1 = (-mass + num) / den
        a_old = UbA[e1]
        small = abs(d1) <= NEWTON_LAST_STEP * a_old  # the relative step, without a division
        a_new = a_old + d1
        UbA[e1] = a_new if a_new > 0.0 else 0.5 * a_old
        for m in range(lo + 1, hi):
            e = node_end[m]
            de = (h1 * d1 - dH_end[e]) / dA_end[e]
            a_old = UbA[e]
            small = small and abs(de) <= NEWTON_LAST_STEP * a_old
            a_new = a_old + de
            UbA[e] = a_new if a_new > 0.0 else 0.5 * a_old
        if small or resid < 1e-14:
            converged = True
            break
    if not converged:
        info[0] = nd
        info[1] = ERR_JUNCTION
        info[2] = MAX_IT
        res[0] = resid
        return ERR_JUNCTION
    for m in range(lo, hi):
        e = node_end[m]
        sgn = 1.0 if e % 2 == 1 else -1.0
        k = math.sqrt(ep[E_BETA, e] / (2.0 * rho))
        UbQ[e] = sgn * outward_flow(UbA[e], w_out[e], k, ep[E_M, e])
    return OK
