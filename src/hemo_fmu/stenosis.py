"""A stenosis: a two-end node whose total pressure drops by the Young-Tsai law.

Between the ends 1 (upstream) and 2 (downstream) of two vessels, with the flow
Q = q_1 through it (q_e is the flow out of vessel e into the node, in each end's
outward orientation, as in junctions.py), the element asks for

    q_1 + q_2 = 0                                   (no volume is stored)
    H_1 - H_2 = R_v Q + R_t |Q| Q                   (Young & Tsai 1973, quasi-steady)

with H = P + rho u^2 / 2 (so that R_v = R_t = 0 is exactly the junction's conjunction)
and the coefficients of the unobstructed vessel (A0, r0 = sqrt(A0/pi), D0 = 2 r0) and
the stenosis (length L_s, throat area A_s):

    R_v = K_v mu / (2 pi r0^3),          K_v = 32 (L_s / D0) (A0 / A_s)^2 by default,
    R_t = K_t rho / (2 A0^2) (A0 / A_s - 1)^2,   K_t = 1.52 by default.

The flow's inertance through the throat (Young-Tsai's K_u term) is left out: the element
is quasi-steady.  Like a junction, it is solved by Newton on the two ends' areas with the
outgoing invariants w_1, w_2 fixed; the 2 x 2 Jacobian is solved exactly.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .physics import end_state, outward_flow
from .rows import (OK, ERR_JUNCTION, E_BETA, E_M, E_P0, E_SQRTA0, E_STEN_RT, E_STEN_RV,
                   NEWTON_LAST_STEP)

# _nrt=False: no reference counting in these compiled functions (see kernel.py, _FAST)

KT_DEFAULT = 1.52
MAX_IT = 40


def young_tsai_coefficients(A0, A_s, length, mu, rho, Kv=None, Kt=KT_DEFAULT):
    """(R_v [Pa s m^-3], R_t [Pa s^2 m^-6]) of the Young-Tsai drop R_v Q + R_t |Q| Q."""
    r0 = math.sqrt(A0 / math.pi)
    if Kv is None:
        Kv = 32.0 * length / (2.0 * r0) * (A0 / A_s) ** 2
    return Kv * mu / (2.0 * math.pi * r0 ** 3), Kt * rho / (2.0 * A0 * A0) * (A0 / A_s - 1.0) ** 2


def young_tsai_drop(Q, Rv, Rt):
    """The pressure drop [Pa] at flow Q [m^3/s] (numpy; for callers outside the kernel)."""
    return Rv * np.asarray(Q) + Rt * np.abs(Q) * np.asarray(Q)


@numba.njit(cache=True, inline="always")
def _end_state(a, w, ep, e, rho):
    """(q, H, dq/dA, dH/dA) of end e at area a, with its tube law (see junctions.py)."""
    return end_state(a, w, ep[E_BETA, e], ep[E_SQRTA0, e], ep[E_P0, e], ep[E_M, e], rho)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def solve_stenosis(e1, e2, w_out, UbA, UbQ, ep, rho, res):
    """Boundary states of the two ends of one stenosis; returns the Newton iterations
    used (MAX_IT + 1 if it did not converge, with res[0] = the last residual)."""
    Rv = ep[E_STEN_RV, e1]
    Rt = ep[E_STEN_RT, e1]
    resid = 0.0
    for it in range(MAX_IT):
        a1 = UbA[e1]
        a2 = UbA[e2]
        q1, H1, dq1, dH1 = _end_state(a1, w_out[e1], ep, e1, rho)
        q2, H2, dq2, dH2 = _end_state(a2, w_out[e2], ep, e2, rho)
        drop = Rv * q1 + Rt * abs(q1) * q1
        f1 = q1 + q2
        f2 = H1 - H2 - drop
        resid = abs(f1) / (abs(q1) + abs(q2) + 1e-30) + abs(f2) / (abs(H1) + 1.0)
        # J = [[dq1, dq2], [dH1 - drop'(q1) dq1, -dH2]]
        j21 = dH1 - (Rv + 2.0 * Rt * abs(q1)) * dq1
        det = -dq1 * dH2 - dq2 * j21
        d1 = (-f1 * -dH2 + dq2 * f2) / det
        d2 = (-f2 * dq1 + j21 * f1) / det
        n1 = a1 + d1
        n2 = a2 + d2
        UbA[e1] = n1 if n1 > 0.0 else 0.5 * a1
        UbA[e2] = n2 if n2 > 0.0 else 0.5 * a2
        small = abs(d1) <= NEWTON_LAST_STEP * a1 and abs(d2) <= NEWTON_LAST_STEP * a2
        if small or resid < 1e-14:
            for e in (e1, e2):
                sgn = 1.0 if e % 2 == 1 else -1.0
                k = math.sqrt(ep[E_BETA, e] / (2.0 * rho))
                UbQ[e] = sgn * outward_flow(UbA[e], w_out[e], k, ep[E_M, e])
            return it + 1
    res[0] = resid
    return MAX_IT + 1
