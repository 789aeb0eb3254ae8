"""The compiled hot path: MUSCL/minmod + Rusanov + AB2 on one flat array.

All vessels' cells live in one array; one pass updates every vessel.  Vessel
ends are *boundary states* ``(Ub_A, Ub_Q)``: each end's face flux is the
physical flux of its boundary state, and the boundary state is produced either
by a port law (ports.py) or by a junction (junctions.py), both solved through
the outgoing characteristic.  This file knows nothing about files, FMUs or the
master: it takes arrays and advances them.

Layout (see network.py for how the arrays are built):

* cells ``i``, vessel ``v`` owns cells ``vstart[v] .. vstart[v]+vn[v]-1``;
* faces: vessel ``v`` owns faces ``vstart[v]+v .. vstart[v]+v+vn[v]``;
* ends: ``2v`` is the proximal end of vessel v, ``2v+1`` the distal end.

Well-balancing for tapered vessels: the area is reconstructed as the deviation
``A - A0`` added to the face value of A0, so a vessel at rest has identical
left/right face states; the momentum source of a varying A0(z), beta(z) gets a
precomputed per-cell correction (``C_BAL``) that makes the discrete rest state
exact (the correction is O(dz^2) for smooth tapering and zero for uniform
vessels).
"""
from __future__ import annotations

import math
from collections import namedtuple

import numba
import numpy as np
from numba import types
from numba.core.compiler import Compiler
from numba.extending import overload

from .physics import area_power, invariant_factor, pressure, pressure_flux, wave_speed
from . import ports as _ports
from . import junctions as _junctions
from . import team as _team

# The rows of the arrays and the status codes (rows.py; re-exported: K.C_BETA, K.OK, ...)
from .rows import (  # noqa: F401
    CLK_DT1, CLK_DT_PREV, CLK_STARTED, CLK_STEPS, CLK_T, C_A0, C_BAL, C_BETA, C_C0, C_DBETA,
    C_DSQRTA0, C_DZ, C_KR, C_M, C_P0, C_SQRTA0, C_TAPER, C_VISC, ERR_JUNCTION, ERR_MAXSTEPS,
    ERR_NONFINITE, ERR_PORT, ERR_RAISED, ERR_SUPERSONIC, F_A0, F_BETA, F_VISC, INT_AB2,
    INT_HANCOCK, N_CELL_PARAMS, N_CLOCK, N_FACE_PARAMS, OK)

# The kernel's contract: its arrays come as a few named tuples, one per role (numba
# compiles a namedtuple's fields as attributes: no magic indices, no 30-argument calls).
# What evolves (``get_state`` copies these and the port inputs, nothing else):
State = namedtuple("State", ["A", "Q", "UbA", "UbQ", "PhiA_prev", "PhiQ_prev", "clock",
                             "vol", "pstate"])
# Fixed by the layout (network.py): per-cell and per-face parameters, the vessels' cell
# ranges; and how threads share the work out (partition.py): contiguous vessel groups
# and contiguous groups of boundary tasks (pointers into the vessels and the tasks)
Geometry = namedtuple("Geometry", ["cp", "fp", "vstart", "vn", "groups", "task_groups"])
# The vessel ends: per-end parameters and port inputs (``ep``, rows in ports.py), the
# port kind of each end, the junction nodes (node_end[node_ptr[k]:node_ptr[k+1]]) and
# the boundary tasks: task k solves the ends task_end[task_ptr[k]:task_ptr[k+1]], one
# port end (task_node[k] = -1) or junction node task_node[k] (network.boundary_tasks)
Network = namedtuple("Network", ["ep", "ekind", "node_ptr", "node_end", "task_ptr",
                                 "task_end", "task_node"])
# The waveform tables (ports.waveform_value)
Waveforms = namedtuple("Waveforms", ["kind", "ptr", "t", "v", "par"])
# Probes: cells and weights, their parameters, and the outputs the kernel writes
Probes = namedtuple("Probes", ["cells", "weights", "par", "samples", "field_cells",
                               "fieldA", "fieldQ"])
# Scratch arrays, allocated once per Simulation (``allocate_work``); per cell, face, end,
# probe or vessel as the names say
Work = namedtuple("Work", [
    "slopeA", "slopeQ", "dev", "PhiA", "PhiQ", "A_old", "Q_old",  # cells (AB2 / Heun)
    "hA", "hQ",  # cells: Hancock's half-step states
    "visc_rhs", "visc_c",  # cells: the viscous tridiagonal solve
    "FA", "FQ", "LAM", "SUB",  # faces: fluxes, speeds, subsonic margins (AB2's)
    "w_out", "UbA_old", "UbQ_old", "UbA_half", "UbQ_half", "qb_mid",
    "newton_res",  # ends: invariants (AB2), boundary states, Newton residuals
    "aq_old", "aq_new",  # probes: (A, Q) before and after a step
    "lam_v",  # vessels: the largest characteristic speed
    "group_res", "group_info", "group_scratch",  # per thread group (group_work)
    "team", "team_par",  # the threads' control words and phase parameters (team.py)
    "cap_line",  # ends: the Windkessel capacitors' lines over an AB2 step (ports.capacitor_line)
])
_WORK_SIZES = ("cell",) * 11 + ("face",) * 4 + ("end",) * 7 + ("probe",) * 2 + ("vessel",)


@numba.njit(cache=True, inline="always")
def _minmod(a, b):
    """minmod(a, b): the smaller in magnitude when both have one sign, else 0 (branch-free)."""
    m = min(abs(a), abs(b))
    return math.copysign(m, a) if a * b > 0.0 else 0.0


@numba.njit(cache=True, inline="always")
def _momentum_flux(A, Q, beta, rho, m):
    """F2 = Q^2/A + the law's pressure flux (beta A^(3/2) / (3 rho) for the elastic law)."""
    return Q * Q / A + pressure_flux(A, beta, rho, m)


# The per-vessel helpers are inlined into their caller (numba IR inlining), which removes
# the call and reference-counting overhead of passing ~20 arrays per call; the once-per-step
# helpers (boundaries, characteristics, probes) are ordinary calls, so that their code is
# compiled once (compile time and cache size). The kernels keep IEEE arithmetic (fast-math
# only for the sign of zero): the serial and the threaded kernel, and the copy of this
# package inside each FMU, are separate compilations, and only a fixed order of operations
# without FMA contraction makes them give bit-identical results (with reassociation or
# contraction they differed in the last bit; measured cost about 6 %). error_model="numpy"
# on every compiled function of the step (here and in ports, junctions, stenosis): x/0
# gives inf/NaN, caught by the health check, instead of a Python exception whose check
# stops vectorisation, and which would leave a thread team waiting (team.py).
_FAST = {"nsz"}
# ``_nrt=False`` on every compiled function of the step that is not inlined (here and in
# ports, junctions, stenosis): numba's reference counting is off there.  They allocate
# nothing: every array belongs to the Simulation (or FMU) that calls the kernel and
# outlives the call.  Counting costs an atomic increment and decrement of every array
# argument at every call and of every array read from a named tuple; measured, it was a
# third of a Hancock step on the 126-cell CCA (3.6 -> 2.5 us) and a fifth on the circle
# of Willis.  (``_nrt`` is numba's CPU-target option for this; a function that needs to
# allocate does not compile without it, so the mistake cannot pass silently.)
_U = numba.uint64  # hot-loop index type (see _limited_slopes)


class _NoAliasCompiler(Compiler):
    """numba's compiler, with LLVM told that no two array arguments of the function share
    memory (numba's flag for its parallel loops' bodies): without it LLVM checks at run time,
    before every vectorised loop, whether any array written overlaps any other, and runs a
    scalar copy of the loop if so; 55 vessels x 5 loops of those checks a step cost sherwin55
    4 % (77.2 against 73.8 us per step, alternating runs; results bit-identical)."""

    def define_pipelines(self):
        self.state.flags.noalias = True
        return super().define_pipelines()


# The passes over vessels' cells (``_VESSEL_PASS``): each array argument is a separate
# allocation (allocate_work, the State) or a row of one, and none is passed twice, as the
# no-alias promise requires.
_VESSEL_PASS = dict(cache=True, fastmath=_FAST, error_model="numpy", _nrt=False,
                    pipeline_class=_NoAliasCompiler)


@numba.njit(cache=True, inline="always")
def _limited_slopes(A, Q, UbA, UbQ, a0_c, a0_f, s, n, f0, e0, dev, slopeA, slopeQ):
    """minmod slopes (as differences per cell) of d = A - A0 and Q in one vessel.

    The boundary state sits half a cell from the end cell, so its difference counts twice.
    Indices are unsigned (``_U``): numba then emits no negative-index wraparound and the
    loops vectorise.
    """
    su, nu = _U(s), _U(n)
    for j in range(nu):
        dev[su + j] = A[su + j] - a0_c[su + j]
    last = s + n - 1
    dB0 = UbA[e0] - a0_f[f0]
    dB1 = UbA[e0 + 1] - a0_f[f0 + n]
    slopeA[s] = _minmod(2.0 * (dev[s] - dB0), dev[s + 1] - dev[s])
    slopeQ[s] = _minmod(2.0 * (Q[s] - UbQ[e0]), Q[s + 1] - Q[s])
    one = _U(1)
    for j in range(_U(1), nu - one):
        i = su + j
        slopeA[i] = _minmod(dev[i] - dev[i - one], dev[i + one] - dev[i])
        slopeQ[i] = _minmod(Q[i] - Q[i - one], Q[i + one] - Q[i])
    slopeA[last] = _minmod(dev[last] - dev[last - 1], 2.0 * (dB1 - dev[last]))
    slopeQ[last] = _minmod(Q[last] - Q[last - 1], 2.0 * (UbQ[e0 + 1] - Q[last]))


@numba.njit(cache=True, inline="always")
def _rusanov_face(aL, qL, aR, qR, beta, rho, m):
    """Rusanov flux (F_A, F_Q) of one face, its spectral radius and subsonic margin.

    ``beta``, ``m``: the face's tube law (physics.py): c^2 = beta A^m / (2 rho) and the
    pressure flux beta A^(m+1) / (2 rho (m+1)).  The callers pass the literal 0.5 for an
    elastic vessel, so that A^m compiles to the square root of the elastic law."""
    sL = area_power(aL, m)
    sR = area_power(aR, m)
    k = beta * (0.5 / rho)
    cL = math.sqrt(k * sL)
    cR = math.sqrt(k * sR)
    uL = qL / aL
    uR = qR / aR
    # spectral radius max(|u| + c) of both sides (the review's u + c is it only while u >= 0)
    lam = max(abs(uL) + cL, abs(uR) + cR)
    margin = min(cL - abs(uL), cR - abs(uR))
    fa = 0.5 * (qL + qR) - 0.5 * lam * (aR - aL)
    third_rho = 1.0 / (2.0 * (m + 1.0) * rho)  # 1 / (3 rho) for the elastic law
    fq = (0.5 * (qL * uL + beta * aL * sL * third_rho + qR * uR + beta * aR * sR * third_rho)
          - 0.5 * lam * (qR - qL))
    return fa, fq, lam, margin


@numba.njit(cache=True, inline="always")
def _face_fluxes(Q, beta_f, a0_f, s, n, f0, dev, slopeA, slopeQ, rho, FA, FQ, LAM, SUB, m):
    """Rusanov flux of each interior face of one vessel, with its spectral radius (LAM) and
    subsonic margin (SUB); no reductions and unsigned indices, so the loop vectorises.
    ``m``: the vessel's tube-law exponent (see _other_law_fluxes)."""
    su, fu, one = _U(s), _U(f0), _U(1)
    for j in range(_U(n) - one):
        iL = su + j
        iR = iL + one
        f = fu + j + one
        a0 = a0_f[f]
        fa, fq, lam, margin = _rusanov_face(
            a0 + dev[iL] + 0.5 * slopeA[iL], Q[iL] + 0.5 * slopeQ[iL],
            a0 + dev[iR] - 0.5 * slopeA[iR], Q[iR] - 0.5 * slopeQ[iR], beta_f[f], rho, m)
        FA[f] = fa
        FQ[f] = fq
        LAM[f] = lam
        SUB[f] = margin


@numba.njit(**_VESSEL_PASS)
def _other_law_fluxes(Q, beta_f, a0_f, s, n, f0, dev, slopeA, slopeQ, rho, FA, FQ, LAM, SUB,
                      m):
    """The interior face fluxes (AB2) of a vessel whose tube law is not the elastic one
    (exponent m, powers).

    An elastic vessel's loops are inlined into the time loop with m = 1/2 as a constant
    (square roots: the hot path as fast as before the tube-law family); these are one
    ordinary call per integrator (this one and _other_law_hancock_fluxes), compiled once
    and only by the time loop that uses it, so the other laws add little compile time.
    Such a vessel is uniform (the scenario refuses a tapered one).
    """
    _face_fluxes(Q, beta_f, a0_f, s, n, f0, dev, slopeA, slopeQ, rho, FA, FQ, LAM, SUB, m)


@numba.njit(**_VESSEL_PASS)
def _other_law_hancock_fluxes(A, Q, cp, beta_f, a0_f, s, n, f0, dev, slopeA, slopeQ, hA, hQ,
                              rho, dt, FA, FQ, m):
    """_other_law_fluxes of the Hancock step: the predictor first (its output in hA, hQ),
    then the fluxes of the predicted edge states; returns their health."""
    half_dt = 0.5 * dt
    _uniform_predictor(A, Q, cp[C_KR], beta_f[f0] * (0.5 / rho), half_dt * (1.0 / cp[C_DZ, s]),
                       half_dt, _U(s), n, slopeA, slopeQ, hA, hQ, m)
    return _hancock_face_fluxes(Q, beta_f, a0_f, s, n, f0, dev, slopeA, slopeQ, hA, hQ, rho,
                                FA, FQ, m)


# The bit pattern of +inf: a double of sign 0 is NaN iff its bits (as int64) are above it
_INF_BITS = 0x7FF0000000000000


@numba.njit(cache=True, inline="always")
def _face_health(f0, n, LAM, SUB):
    """Largest spectral radius of a vessel's interior faces, or -1 if a face state is NaN,
    collapsed (the square root of a negative area is NaN) or supersonic.

    It reduces the faces' bit patterns (int64 views): for doubles of sign 0 the integer
    order is the floating-point order, a negative, zero or NaN value of either sign falls
    outside 0 < bits <= _INF_BITS (+inf passes, as it passes lam > 0), and integer
    min/max reductions vectorise, where floating-point ones need fast-math's no-NaN, which
    a health check cannot assume (the loop with an early exit cost 9 % of a sherwin55
    step; tests/test_health_check.py holds it to the floating-point rule).  The Hancock
    face loop takes the same reduction face by face (_health_add, _health_value)."""
    lam_bits = LAM.view(np.int64)
    sub_bits = SUB.view(np.int64)
    lam_hi, lo, sub_hi = 0, _INF_BITS, 0
    fu = _U(f0)
    for j in range(_U(1), _U(n)):
        lam_hi, lo, sub_hi = _health_add(lam_hi, lo, sub_hi, lam_bits[fu + j], sub_bits[fu + j])
    return _health_value(n, lam_hi, lo, sub_hi)


@numba.njit(cache=True, inline="always")
def _health_add(lam_hi, lo, sub_hi, b, sb):
    """One face's spectral radius and subsonic margin (their bits b, sb) into the
    reduction (see _face_health)."""
    return max(lam_hi, b), min(lo, min(b, sb)), max(sub_hi, sb)


@numba.njit(cache=True, inline="always")
def _health_value(n, lam_hi, lo, sub_hi):
    """The health check's answer from its reduction (see _face_health)."""
    if n > 1 and not (lo > 0 and lam_hi <= _INF_BITS and sub_hi <= _INF_BITS):
        return -1.0
    return np.int64(lam_hi).view(np.float64)


@numba.njit(cache=True, inline="always")
def _taper_source(a, cp, i, inv_rho):
    """Momentum source of A0(z), beta(z) plus the rest-state balance (see module doc)."""
    sa = math.sqrt(a)
    return cp[C_BAL, i] - (cp[C_DBETA, i] * (2.0 / 3.0 * a * sa - a * cp[C_SQRTA0, i])
                           - cp[C_BETA, i] * a * cp[C_DSQRTA0, i]) * inv_rho


@numba.njit(cache=True, inline="always")
def _cell_rates(A, Q, cp, s, n, f0, rho, FA, FQ, PhiA, PhiQ):
    """Phi = -(F_{i+1/2} - F_{i-1/2})/dz + friction (+ taper source) of one vessel's cells."""
    inv_dz = 1.0 / cp[C_DZ, s]  # cells are uniform within a vessel
    kr = cp[C_KR]
    su, fu, one = _U(s), _U(f0), _U(1)
    for j in range(_U(n)):
        i = su + j
        f = fu + j
        PhiA[i] = -(FA[f + one] - FA[f]) * inv_dz
        PhiQ[i] = -(FQ[f + one] - FQ[f]) * inv_dz - kr[i] * Q[i] / A[i]
    if cp[C_TAPER, s] != 0.0:
        inv_rho = 1.0 / rho
        for i in range(s, s + n):
            PhiQ[i] += _taper_source(A[i], cp, i, inv_rho)


@numba.njit(cache=True, inline="always")
def _ab2_update(A, Q, cp, s, n, f0, rho, FA, FQ, PhiA_prev, PhiQ_prev, dt, c1, c2):
    """U += dt (c1 Phi^n + c2 Phi^{n-1}) in place, keeping Phi^n for the next step.

    The rates are formed here from the face fluxes, so a step reads each cell once more.
    Tapered vessels take a plain loop with the taper source; uniform ones a vectorised one.
    """
    inv_dz = 1.0 / cp[C_DZ, s]
    kr = cp[C_KR]
    if cp[C_TAPER, s] != 0.0:
        inv_rho = 1.0 / rho
        for i in range(s, s + n):
            f = f0 + (i - s)
            a = A[i]
            q = Q[i]
            phia = -(FA[f + 1] - FA[f]) * inv_dz
            phiq = (-(FQ[f + 1] - FQ[f]) * inv_dz - kr[i] * q / a
                    + _taper_source(a, cp, i, inv_rho))
            A[i] = a + dt * (c1 * phia + c2 * PhiA_prev[i])
            Q[i] = q + dt * (c1 * phiq + c2 * PhiQ_prev[i])
            PhiA_prev[i] = phia
            PhiQ_prev[i] = phiq
        return
    su, fu, one = _U(s), _U(f0), _U(1)
    for j in range(_U(n)):
        i = su + j
        f = fu + j
        a = A[i]
        q = Q[i]
        phia = -(FA[f + one] - FA[f]) * inv_dz
        phiq = -(FQ[f + one] - FQ[f]) * inv_dz - kr[i] * q / a
        A[i] = a + dt * (c1 * phia + c2 * PhiA_prev[i])
        Q[i] = q + dt * (c1 * phiq + c2 * PhiQ_prev[i])
        PhiA_prev[i] = phia
        PhiQ_prev[i] = phiq


@numba.njit(**_VESSEL_PASS)
def _ab2_vessels(v0, v1, A, Q, UbA, UbQ, cp, ep, vstart, vn, rho, FA, FQ, PhiA_prev, PhiQ_prev,
                 dt, c1, c2, w_out):
    """The AB2 update of vessels v0 .. v1-1, after tracing their ends' outgoing invariants
    in U^n over dt into w_out (an end's invariant reads its own vessel only, so each
    group traces its own ends before it updates its own cells)."""
    _outgoing_invariants(2 * v0, 2 * v1, A, Q, UbA, UbQ, cp, ep, vstart, vn, rho, dt, w_out)
    for v in range(v0, v1):
        _ab2_update(A, Q, cp, vstart[v], vn[v], vstart[v] + v, rho, FA, FQ, PhiA_prev,
                    PhiQ_prev, dt, c1, c2)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _locate_bad_cell(A, Q, cp, rho, info):
    """After a failed health check: the first cell that is non-finite, collapsed or supersonic."""
    for i in range(A.shape[0]):
        a = A[i]
        if not (a > 0.0) or not math.isfinite(Q[i]) or not math.isfinite(a):
            info[0] = i
            info[1] = ERR_NONFINITE
            return
    for i in range(A.shape[0]):
        if abs(Q[i] / A[i]) >= wave_speed(A[i], cp[C_BETA, i], rho, cp[C_M, i]):
            info[0] = i
            info[1] = ERR_SUPERSONIC
            return
    info[0] = 0
    info[1] = ERR_SUPERSONIC  # a reconstructed face state failed although no cell did


@numba.njit(cache=True, inline="always")
def _vessel_fluxes(v, A, Q, UbA, UbQ, cp, fp, rho, vstart, vn, dev, slopeA, slopeQ, FA, FQ,
                   LAM, SUB):
    """Face fluxes of vessel v (boundary faces: the physical flux of the boundary state);
    returns its largest face speed, or -1 on a NaN, collapsed or supersonic face state."""
    a0_c = cp[C_A0]
    beta_f = fp[F_BETA]
    a0_f = fp[F_A0]
    s = vstart[v]
    n = vn[v]
    f0 = s + v
    e0 = 2 * v
    _limited_slopes(A, Q, UbA, UbQ, a0_c, a0_f, s, n, f0, e0, dev, slopeA, slopeQ)
    m = cp[C_M, s]
    FA[f0] = UbQ[e0]
    FQ[f0] = _momentum_flux(UbA[e0], UbQ[e0], beta_f[f0], rho, m)
    FA[f0 + n] = UbQ[e0 + 1]
    FQ[f0 + n] = _momentum_flux(UbA[e0 + 1], UbQ[e0 + 1], beta_f[f0 + n], rho, m)
    if m == 0.5:  # the elastic law: m a constant (see _other_law_fluxes)
        _face_fluxes(Q, beta_f, a0_f, s, n, f0, dev, slopeA, slopeQ, rho, FA, FQ, LAM, SUB,
                     0.5)
    else:
        _other_law_fluxes(Q, beta_f, a0_f, s, n, f0, dev, slopeA, slopeQ, rho, FA, FQ, LAM,
                          SUB, m)
    return _face_health(f0, n, LAM, SUB)


@numba.njit(**_VESSEL_PASS)
def _flux_vessels(v0, v1, A, Q, UbA, UbQ, cp, fp, rho, vstart, vn, dev, slopeA, slopeQ, FA,
                  FQ, LAM, SUB, lam_v):
    """_vessel_fluxes of vessels v0 .. v1-1, their largest face speeds in lam_v."""
    for v in range(v0, v1):
        lam_v[v] = _vessel_fluxes(v, A, Q, UbA, UbQ, cp, fp, rho, vstart, vn, dev, slopeA,
                                  slopeQ, FA, FQ, LAM, SUB)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _flux_time_step(A, Q, cp, rho, vstart, lam_v, cfl, info):
    """cfl times the smallest dz / lam over the vessels (a vessel without interior faces,
    lam 0, sets no limit), or 0 with info naming the cell when a vessel was unhealthy."""
    dt_min = 1e300
    info[1] = OK
    for v in range(vstart.shape[0]):
        if lam_v[v] < 0.0:
            _locate_bad_cell(A, Q, cp, rho, info)
            return 0.0
        dt_v = cp[C_DZ, vstart[v]] / lam_v[v]
        if dt_v < dt_min:
            dt_min = dt_v
    return cfl * dt_min


@numba.njit(**_VESSEL_PASS)
def _cell_rates_all(A, Q, cp, vstart, vn, rho, FA, FQ, PhiA, PhiQ):
    """Phi(U) = -(F_{i+1/2} - F_{i-1/2})/dz + S for every cell, from the face fluxes."""
    for v in range(vstart.shape[0]):
        _cell_rates(A, Q, cp, vstart[v], vn[v], vstart[v] + v, rho, FA, FQ, PhiA, PhiQ)


@numba.njit(cache=True, inline="always")
def _foot_value(wb, w1, w2, foot, dz):
    """Linear interpolation of w at the foot: between the boundary (z = 0, wb) and the end
    cell's centre (dz/2, w1), or between the centres of the end cell and its neighbour."""
    if foot <= 0.5 * dz:
        return wb + (w1 - wb) * foot / (0.5 * dz)
    return w1 + (w2 - w1) * (foot - 0.5 * dz) / dz


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _outgoing_invariants(e0, e1, A, Q, UbA, UbQ, cp, ep, vstart, vn, rho, dt, w_out):
    """Outgoing invariant at the vessel ends e0 .. e1-1, traced back along their characteristics.

    In the end's outward orientation (s = -1 proximal, +1 distal) the outgoing
    invariant is w = s u + (2/m) c (4c for the elastic law); it is carried relative to
    the local rest value c0 so that a tapered vessel at rest gives exactly
    w = (2/m) c0(end).  Its value
    at t + dt is the value at t at the foot of the characteristic, a distance
    (s u + c) dt inside the vessel, interpolated linearly between the boundary
    state (z = 0) and the cell centres (dz/2, 3dz/2), plus the friction it meets on
    the way.  ``w_out`` gets the values at t + dt (_hancock_boundaries also takes those
    at t + dt/2 from _end_invariants, from the same cell values).
    """
    for e in range(e0, e1):
        _end_invariants(e, A, Q, UbA, UbQ, cp, ep, vstart, vn, rho, dt, w_out, w_out, False)


@numba.njit(cache=True, inline="always")
def _end_invariants(e, A, Q, UbA, UbQ, cp, ep, vstart, vn, rho, dt, w_out, w_half, half):
    """_outgoing_invariants of end e (w_half[e] too when ``half``): it reads the end's
    boundary state and its vessel's end cells, and writes entry e only."""
    v = e // 2
    distal = e % 2
    sgn = 1.0 if distal else -1.0
    n = vn[v]
    if distal:
        i1 = vstart[v] + n - 1
        i2 = i1 - 1 if n > 1 else i1
    else:
        i1 = vstart[v]
        i2 = i1 + 1 if n > 1 else i1
    beta_e = ep[_ports.E_BETA, e]
    c0_e = ep[_ports.E_C0, e]
    m = ep[_ports.E_M, e]
    wf = invariant_factor(m)
    ab = UbA[e]
    cb = wave_speed(ab, beta_e, rho, m)
    ub = sgn * UbQ[e] / ab
    wb = ub + wf * (cb - c0_e)
    a1 = A[i1]
    w1 = sgn * Q[i1] / a1 + wf * (wave_speed(a1, cp[C_BETA, i1], rho, m) - cp[C_C0, i1])
    dz = cp[C_DZ, i1]
    foot = (ub + cb) * dt
    w2 = w1
    if foot > 0.5 * dz:
        w2 = sgn * Q[i2] / A[i2] + wf * (wave_speed(A[i2], cp[C_BETA, i2], rho, m)
                                         - cp[C_C0, i2])
    # friction acts along the characteristic too: dw/dt = s du/dt = -s K_R u / A, taken
    # at the end cell; without it the traced state lags the flux by O(dt) in steady flow
    drift = sgn * cp[C_KR, i1] * Q[i1] / (a1 * a1)
    w_out[e] = _foot_value(wb, w1, w2, foot, dz) + wf * c0_e - dt * drift
    if half:
        w_half[e] = _foot_value(wb, w1, w2, 0.5 * foot, dz) + wf * c0_e - 0.5 * dt * drift


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _probe_states(A, Q, UbA, UbQ, pr_i, pr_w, aq):
    """(A, Q) at every probe: the blend (1-w) X[i0] + w X[i1] of two points, where a point
    index >= 0 is a cell and < 0 the boundary state of end -index-1."""
    for p in range(pr_i.shape[0]):
        a = 0.0
        q = 0.0
        for m in range(2):
            idx = pr_i[p, m]
            wgt = pr_w[p] if m == 1 else 1.0 - pr_w[p]
            if wgt == 0.0:
                continue
            if idx >= 0:
                a += wgt * A[idx]
                q += wgt * Q[idx]
            else:
                a += wgt * UbA[-idx - 1]
                q += wgt * UbQ[-idx - 1]
        aq[p, 0] = a
        aq[p, 1] = q


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _write_sample(theta, aq_old, aq_new, pr_par, out, k):
    """Sample k of every probe, linear in time between the states before and after a step."""
    for p in range(aq_old.shape[0]):
        a = (1.0 - theta) * aq_old[p, 0] + theta * aq_new[p, 0]
        q = (1.0 - theta) * aq_old[p, 1] + theta * aq_new[p, 1]
        out[k, p, 0] = pressure(a, pr_par[p, 0], pr_par[p, 1], pr_par[p, 2], pr_par[p, 3])
        out[k, p, 1] = q
        out[k, p, 2] = a
        out[k, p, 3] = q / a


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _record_fields(field_cells, A, Q, fieldA, fieldQ, k):
    if fieldA.shape[0] > k:
        for m in range(field_cells.shape[0]):
            fieldA[k, m] = A[field_cells[m]]
            fieldQ[k, m] = Q[field_cells[m]]


@numba.njit(cache=True, inline="always")
def _solve_boundaries(t_new, w_out, UbA, UbQ, p_cap, r_cap, net, wf, rho, work, info):
    """New boundary state at every end from its outgoing invariant: every port and junction
    (``p_cap``, ``r_cap``: the Windkessel capacitors at t_new, ports.capacitor_line), on
    one thread, in place."""
    scr = work.group_scratch[0]
    return _solve_tasks(0, net.task_node.shape[0], t_new, w_out, UbA, UbQ, p_cap, r_cap, net.ep,
                        net.ekind, net.task_ptr, net.task_end, net.task_node, net.node_ptr,
                        net.node_end, wf.kind, wf.ptr, wf.t, wf.v, wf.par, rho, scr[SCR_DH],
                        scr[SCR_DA], work.newton_res, info)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _solve_tasks(k0, k1, t_new, w_out, UbA, UbQ, p_cap, r_cap, ep, ekind, task_ptr, task_end,
                 task_node, node_ptr, node_end, wf_kind, wf_ptr, wf_t, wf_v, wf_par, rho,
                 dH_end, dA_end, res, info):
    """Solve the boundary tasks k0 .. k1-1 at t_new: a task is one port end (task_node -1)
    or one junction node, and touches only its own ends (task_end[task_ptr[k]:
    task_ptr[k+1]]), so task ranges can go to different threads.  All of them in order
    (network.boundary_tasks) is the serial solve, and its first failure is the one
    reported.

    The tuples are unpacked by the callers: on plain arrays this ordinary call compiles in
    half the time of one taking the named tuples (measured: 5.7 s against 11 s)."""
    for k in range(k0, k1):
        nd = task_node[k]
        if nd < 0:
            status = _ports.solve_port(task_end[task_ptr[k]], t_new, w_out, UbA, UbQ, ep, ekind,
                                       p_cap, r_cap, wf_kind, wf_ptr, wf_t, wf_v, wf_par, rho, info)
        else:
            status = _junctions.solve_node(nd, w_out, UbA, UbQ, ep, node_ptr, node_end, rho,
                                           dH_end, dA_end, res, info)
        if status != OK:
            return status
    return OK


# ---------------------------------------------------------------- MUSCL-Hancock
@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _cell_speed_max(A, Q, UbA, UbQ, cp, s, n, e0, rho):
    """max(|u| + c) over one vessel's cells and its two boundary states."""
    m = cp[C_M, s]  # one law per vessel
    if m == 0.5:  # the elastic law: m a constant (square roots)
        return _speed_max(A, Q, UbA, UbQ, cp, s, n, e0, rho, 0.5)
    return _speed_max(A, Q, UbA, UbQ, cp, s, n, e0, rho, m)


@numba.njit(cache=True, inline="always")
def _speed_max(A, Q, UbA, UbQ, cp, s, n, e0, rho, m):
    lam = 0.0
    for i in range(s, s + n):
        a = A[i]
        sp = abs(Q[i] / a) + wave_speed(a, cp[C_BETA, i], rho, m)
        if not (sp <= lam):  # also catches NaN
            lam = sp
    for e in (e0, e0 + 1):
        i = s if e == e0 else s + n - 1
        a = UbA[e]
        sp = abs(UbQ[e] / a) + wave_speed(a, cp[C_BETA, i], rho, m)
        if not (sp <= lam):
            lam = sp
    return lam


@numba.njit(cache=True, inline="always")
def _hancock_half_step(A, Q, cp, beta_f, a0_f, s, n, f0, rho, dt, dev, slopeA, slopeQ, hA, hQ):
    """Hancock predictor: the change of each cell's edge states over dt/2.

    Both edges of cell i move by (dt/2) [-(F(U_i^+) - F(U_i^-))/dz + S(U_i)], the rate of
    the cell evaluated with its own reconstructed edge states.  In a uniform vessel the
    flux difference is taken through the Jacobian at the cell centre, J(U_i) (U^+ - U^-)
    with dF2/dA = c^2 - u^2 and dF2/dQ = 2u (second order like the exact difference, at
    one division and one square root per cell instead of three and two).  A tapered
    vessel keeps the exact difference: at rest it cancels the taper source, so the step
    stays well balanced.  The elastic law's (other laws: _other_law_hancock_fluxes).
    """
    inv_dz = 1.0 / cp[C_DZ, s]
    half_dt = 0.5 * dt
    kr = cp[C_KR]
    su, fu, one = _U(s), _U(f0), _U(1)
    if cp[C_TAPER, s] == 0.0:
        k2 = beta_f[f0] * (0.5 / rho)  # c^2 = k2 sqrt(A)
        _uniform_predictor(A, Q, kr, k2, half_dt * inv_dz, half_dt, su, n, slopeA, slopeQ,
                           hA, hQ, 0.5)
        return
    inv_rho = 1.0 / rho
    for j in range(_U(n)):
        i = su + j
        f = fu + j
        aM = a0_f[f] + dev[i] - 0.5 * slopeA[i]
        aP = a0_f[f + one] + dev[i] + 0.5 * slopeA[i]
        qM = Q[i] - 0.5 * slopeQ[i]
        qP = Q[i] + 0.5 * slopeQ[i]
        a = A[i]
        src = -kr[i] * Q[i] / a + _taper_source(a, cp, i, inv_rho)
        hA[i] = -half_dt * slopeQ[i] * inv_dz
        hQ[i] = half_dt * ((_momentum_flux(aM, qM, beta_f[f], rho, 0.5)
                            - _momentum_flux(aP, qP, beta_f[f + one], rho, 0.5)) * inv_dz + src)


@numba.njit(cache=True, inline="always")
def _uniform_predictor(A, Q, kr, k2, h, half_dt, su, n, slopeA, slopeQ, hA, hQ, m):
    """The Hancock predictor of a uniform vessel through the Jacobian (c^2 = k2 A^m)."""
    for j in range(_U(n)):
        i = su + j
        a = A[i]
        u = Q[i] / a
        c2 = k2 * area_power(a, m)
        hA[i] = -h * slopeQ[i]
        hQ[i] = -h * ((c2 - u * u) * slopeA[i] + 2.0 * u * slopeQ[i]) - half_dt * kr[i] * u



@numba.njit(cache=True, inline="always")
def _hancock_face_fluxes(Q, beta_f, a0_f, s, n, f0, dev, slopeA, slopeQ, hA, hQ, rho,
                         FA, FQ, m):
    """Rusanov flux of each interior face from the predicted (t + dt/2) edge states; returns
    the faces' health (_face_health, reduced in the same loop: one pass less per vessel)."""
    su, fu, one = _U(s), _U(f0), _U(1)
    lam_hi, lo, sub_hi = 0, _INF_BITS, 0
    for j in range(_U(n) - one):
        iL = su + j
        iR = iL + one
        f = fu + j + one
        a0 = a0_f[f]
        fa, fq, lam, margin = _rusanov_face(
            a0 + dev[iL] + 0.5 * slopeA[iL] + hA[iL], Q[iL] + 0.5 * slopeQ[iL] + hQ[iL],
            a0 + dev[iR] - 0.5 * slopeA[iR] + hA[iR], Q[iR] - 0.5 * slopeQ[iR] + hQ[iR],
            beta_f[f], rho, m)
        FA[f] = fa
        FQ[f] = fq
        lam_hi, lo, sub_hi = _health_add(lam_hi, lo, sub_hi, np.float64(lam).view(np.int64),
                                         np.float64(margin).view(np.int64))
    return _health_value(n, lam_hi, lo, sub_hi)


@numba.njit(cache=True, inline="always")
def _hancock_update(A, Q, cp, s, n, f0, rho, dt, FA, FQ, hA, hQ):
    """U^{n+1} = U^n - dt/dz (F_{i+1/2} - F_{i-1/2}) + dt S(U^{n+1/2})."""
    dt_dz = dt / cp[C_DZ, s]
    kr = cp[C_KR]
    tapered = cp[C_TAPER, s] != 0.0
    inv_rho = 1.0 / rho
    su, fu, one = _U(s), _U(f0), _U(1)
    for j in range(_U(n)):
        i = su + j
        f = fu + j
        a_half = A[i] + hA[i]
        q_half = Q[i] + hQ[i]
        src = -kr[i] * q_half / a_half
        if tapered:
            src += _taper_source(a_half, cp, i, inv_rho)
        A[i] -= dt_dz * (FA[f + one] - FA[f])
        Q[i] += -dt_dz * (FQ[f + one] - FQ[f]) + dt * src


@numba.njit(cache=True, inline="always")
def _hancock_vessel(v, A, Q, UbA_old, UbQ_old, UbA_half, UbQ_half, UbA, UbQ, cp, fp, vstart,
                    vn, rho, dt, dev, slopeA, slopeQ, hA, hQ, FA, FQ, lam_v):
    """One MUSCL-Hancock step of vessel v; lam_v[v] = its largest face speed (-1 if unhealthy).

    The slopes of the end cells use the boundary states at t; the boundary faces carry the
    physical flux of the boundary states at t + dt/2 (solved from characteristics traced
    in U^n before the step), time-centred like the Hancock interior fluxes, and the port
    volumes are dt times that flux: exactly the volume the update moved.  (A trapezoid of
    the states at t and t + dt would lag the boundary by a step and leave a weakly damped
    two-step mode at the ends, measured as a 1e-5 noise floor in a steady Poiseuille run.)
    """
    s = vstart[v]
    n = vn[v]
    f0 = s + v
    e0 = 2 * v
    a0_c = cp[C_A0]
    beta_f = fp[F_BETA]
    a0_f = fp[F_A0]
    _limited_slopes(A, Q, UbA_old, UbQ_old, a0_c, a0_f, s, n, f0, e0, dev, slopeA, slopeQ)
    m = cp[C_M, s]
    if m == 0.5:  # the elastic law, m a constant (see _other_law_fluxes)
        _hancock_half_step(A, Q, cp, beta_f, a0_f, s, n, f0, rho, dt, dev, slopeA, slopeQ, hA,
                           hQ)
        lam = _hancock_face_fluxes(Q, beta_f, a0_f, s, n, f0, dev, slopeA, slopeQ, hA, hQ,
                                   rho, FA, FQ, 0.5)
    else:
        lam = _other_law_hancock_fluxes(A, Q, cp, beta_f, a0_f, s, n, f0, dev, slopeA, slopeQ,
                                        hA, hQ, rho, dt, FA, FQ, m)
    for e, f in ((e0, f0), (e0 + 1, f0 + n)):
        FA[f] = UbQ_half[e]
        FQ[f] = _momentum_flux(UbA_half[e], UbQ_half[e], beta_f[f], rho, m)
    lam_v[v] = lam
    if lam < 0.0:
        return
    _hancock_update(A, Q, cp, s, n, f0, rho, dt, FA, FQ, hA, hQ)
    # a vessel of one cell has no interior face: its speed comes from the cell itself
    if n == 1:
        lam_v[v] = _cell_speed_max(A, Q, UbA, UbQ, cp, s, n, e0, rho)


# Each pass over the vessels (this one; AB2's _flux_vessels and _ab2_vessels; the viscous
# passes) and over the boundary tasks is an ordinary function over a range, called once
# per step and per group (inlined into the time loop, the Hancock pass saved 4 % per step
# on a single vessel of 126 cells with reference counting on, nothing measurable on a
# network, and cost 6 s of compile time); a *phase* runs it over the groups (_run_task,
# _phase_alone in the serial loop, _phase_with_team on the team's threads in a threaded one).
# Each vessel touches only its own cells, faces and lam_v entry, and each boundary task
# only its own ends, so the result does not depend on how the groups are spread over
# threads (bit-identical for any thread count).
@numba.njit(**_VESSEL_PASS)
def _hancock_vessels(v0, v1, A, Q, UbA_old, UbQ_old, UbA_half, UbQ_half, UbA, UbQ, cp, fp,
                     vstart, vn, rho, dt, dev, slopeA, slopeQ, hA, hQ, FA, FQ, lam_v):
    """The MUSCL-Hancock step of vessels v0 .. v1-1."""
    for v in range(v0, v1):
        _hancock_vessel(v, A, Q, UbA_old, UbQ_old, UbA_half, UbQ_half, UbA, UbQ, cp, fp,
                        vstart, vn, rho, dt, dev, slopeA, slopeQ, hA, hQ, FA, FQ, lam_v)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _courant_time_step(A, Q, UbA, UbQ, cp, vstart, vn, rho, lam_v, info):
    """min over vessels of dz / lam (the time step at Courant number 1), or 0 when a vessel
    reported an unhealthy state (info then names the cell)."""
    dt1 = 1e300
    for v in range(vstart.shape[0]):
        lam = lam_v[v]
        if not (lam > 0.0 and lam < 1e300):  # NaN, unhealthy (-1) or infinite
            _locate_bad_cell(A, Q, cp, rho, info)
            return 0.0
        d = cp[C_DZ, vstart[v]] / lam
        if d < dt1:
            dt1 = d
    return dt1


# The rows of a thread group's private boundary scratch (Work.group_scratch[g]): the
# invariants over dt and dt/2, the capacitors' lines (ports.capacitor_line), the states at
# t + dt/2 and t + dt while Newton iterates on them, and the junctions' Newton terms
(SCR_W, SCR_W_HALF, SCR_P_CAP, SCR_R_CAP, SCR_A_HALF, SCR_Q_HALF, SCR_A, SCR_Q, SCR_DH,
 SCR_DA) = range(10)
N_SCRATCH_ROWS = 10


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _boundaries_in_scratch(k0, k1, t_new, UbA, UbQ, w_out, p_cap, r_cap, scr, ep, ekind, task_ptr,
                           task_end, task_node, node_ptr, node_end, wf_kind, wf_ptr, wf_t, wf_v,
                           wf_par, rho, res, info):
    """_solve_tasks k0 .. k1-1, Newton iterating in a thread group's own scratch ``scr``
    (rows SCR_*) from the states in UbA, UbQ, each result written back once.  A junction's
    ends lie anywhere in the end arrays, and two threads iterating in place on neighbouring
    entries made the threaded solve slower than the serial one on sherwin55 (cache lines
    passed back and forth at every iteration)."""
    a_new, q_new = scr[SCR_A], scr[SCR_Q]
    for m in range(task_ptr[k0], task_ptr[k1]):
        e = task_end[m]
        a_new[e] = UbA[e]
        q_new[e] = UbQ[e]
    status = _solve_tasks(k0, k1, t_new, w_out, a_new, q_new, p_cap, r_cap, ep, ekind, task_ptr,
                          task_end, task_node, node_ptr, node_end, wf_kind, wf_ptr, wf_t, wf_v,
                          wf_par, rho, scr[SCR_DH], scr[SCR_DA], res, info)
    if status != OK:
        return status
    for m in range(task_ptr[k0], task_ptr[k1]):
        e = task_end[m]
        UbA[e] = a_new[e]
        UbQ[e] = q_new[e]
    return OK


@numba.njit(cache=True, inline="always")
def _first_group_failure(n_groups, work, info):
    """OK, or the status of the first thread group that failed, with its report copied to
    info (and its Newton residual to work.newton_res[0]): the groups split the tasks in
    order, so this is the report the serial solve would give."""
    ginfo = work.group_info
    for g in range(n_groups):
        if ginfo[g, 3] != OK:
            for j in range(3):
                info[j] = ginfo[g, j]
            work.newton_res[0] = work.group_res[g]
            return ginfo[g, 3]
    return OK


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _hancock_boundaries(k0, k1, t, dt, A, Q, UbA, UbQ, UbA_old, UbQ_old, UbA_half, UbQ_half,
                        scr, pstate, cp, vstart, vn, ep, ekind, task_ptr, task_end, task_node,
                        node_ptr, node_end, wf_kind, wf_ptr, wf_t, wf_v, wf_par, rho, res, info):
    """The boundary tasks k0 .. k1-1 of a Hancock step: their ends' outgoing invariants
    traced in U^n over dt and dt/2, then their boundary states at t + dt/2 (UbA_half,
    UbQ_half: the fluxes) and t + dt (UbA, UbQ: the next step's slopes); UbA_old, UbQ_old
    keep the states at t.

    It touches only these tasks' ends and reads only the cells, so task ranges can go to
    different threads while no vessel is updated; Newton iterates in ``scr``, the group's
    own scratch (see _boundaries_in_scratch)."""
    w_out, w_half = scr[SCR_W], scr[SCR_W_HALF]
    p_cap, r_cap = scr[SCR_P_CAP], scr[SCR_R_CAP]
    a_half, q_half = scr[SCR_A_HALF], scr[SCR_Q_HALF]
    for m in range(task_ptr[k0], task_ptr[k1]):
        e = task_end[m]
        _end_invariants(e, A, Q, UbA, UbQ, cp, ep, vstart, vn, rho, dt, w_out, w_half, True)
        a_half[e] = UbA[e]
        q_half[e] = UbQ[e]
        _ports.capacitor_line(e, 0.5 * dt, ep, ekind, pstate, p_cap, r_cap)
    status = _solve_tasks(k0, k1, t + 0.5 * dt, w_half, a_half, q_half, p_cap, r_cap, ep, ekind,
                          task_ptr, task_end, task_node, node_ptr, node_end, wf_kind, wf_ptr,
                          wf_t, wf_v, wf_par, rho, scr[SCR_DH], scr[SCR_DA], res, info)
    if status != OK:
        return status
    for m in range(task_ptr[k0], task_ptr[k1]):
        e = task_end[m]
        _ports.capacitor_line(e, dt, ep, ekind, pstate, p_cap, r_cap)
        UbA_old[e] = UbA[e]
        UbQ_old[e] = UbQ[e]
        UbA_half[e] = a_half[e]
        UbQ_half[e] = q_half[e]
        guess = 2.0 * a_half[e] - UbA[e]  # Newton starts from t and t + dt/2, extrapolated
        if guess > 0.0:
            UbA[e] = guess
    return _boundaries_in_scratch(k0, k1, t + dt, UbA, UbQ, w_out, p_cap, r_cap, scr, ep, ekind,
                                  task_ptr, task_end, task_node, node_ptr, node_end, wf_kind,
                                  wf_ptr, wf_t, wf_v, wf_par, rho, res, info)


@numba.njit(cache=True, inline="always")
def _hancock_step(phase, t, dt, state, geom, net, wf, rho, work, info):
    """One MUSCL-Hancock step: the boundary states at t + dt/2 and t + dt from the
    characteristics of U^n, then one pass per vessel (predictor, fluxes, update), then
    the port volumes and states.  Each of the two passes is a phase over the groups (on
    the team's threads in a threaded time loop); the vessels do not wait for each other
    within a phase, the boundaries wait for every vessel (their characteristics read the
    end cells).

    Returns the Courant-1 time step of the new state's faces (the next step's dt / cfl),
    or 0 on failure with info set.
    """
    A, Q, UbA, UbQ, vol, pstate = state.A, state.Q, state.UbA, state.UbQ, state.vol, state.pstate
    ep, ekind = net.ep, net.ekind
    NE = UbA.shape[0]
    n_groups = geom.groups.shape[0] - 1
    phase(_hancock_boundaries_task, n_groups, t, dt, 0.0, state, geom, net, wf, rho,
           work)
    if _first_group_failure(n_groups, work, info) != OK:
        return 0.0
    phase(_hancock_vessels_task, n_groups, dt, 0.0, 0.0, state, geom, net, wf, rho,
           work)
    dt1 = _courant_time_step(A, Q, UbA, UbQ, geom.cp, geom.vstart, geom.vn, rho, work.lam_v,
                             info)
    if dt1 == 0.0:
        return 0.0
    UbQ_half = work.UbQ_half
    for e in range(NE):
        dv = dt * UbQ_half[e]
        vol[e] += dv
        _ports.integrate_port_state(e, dv, dt, ekind, ep, pstate)
    return dt1


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _initial_courant_step(A, Q, UbA, UbQ, cp, vstart, vn, rho, lam_v, info):
    """Courant-1 time step of the current cells and boundary states (the first Hancock step)."""
    for v in range(vstart.shape[0]):
        lam_v[v] = _cell_speed_max(A, Q, UbA, UbQ, cp, vstart[v], vn[v], 2 * v, rho)
    return _courant_time_step(A, Q, UbA, UbQ, cp, vstart, vn, rho, lam_v, info)


# ---------------------------------------------------------------- AB2
@numba.njit(cache=True, inline="always")
def _ab2_step(phase, t, dt, state, geom, net, wf, rho, cfl, work, info):
    """One AB2 step (Heun on the first), entered with the face fluxes of U^n in FA/FQ: the
    outgoing invariants traced in U^n, the update, the port volumes and states, and the
    boundary states at t + dt.  The vessels and the boundaries are phases over the groups
    (on the team's threads in a threaded time loop; Heun's single step stays on one)."""
    A, Q, UbA, UbQ, vol, pstate = state.A, state.Q, state.UbA, state.UbQ, state.vol, state.pstate
    cp, vstart, vn = geom.cp, geom.vstart, geom.vn
    ep, ekind = net.ep, net.ekind
    clock = state.clock
    NE = UbA.shape[0]
    n_groups = geom.groups.shape[0] - 1
    UbQ_old = work.UbQ_old
    p_cap, r_cap = work.cap_line[0], work.cap_line[1]
    for e in range(NE):
        UbQ_old[e] = UbQ[e]
        # the capacitors over this step, from their state at t: the boundary states at
        # t + dt take them through these lines (Heun's predictor too)
        _ports.capacitor_line(e, dt, ep, ekind, pstate, p_cap, r_cap)
    if clock[CLK_STARTED] == 0.0:
        _outgoing_invariants(0, NE, A, Q, UbA, UbQ, cp, ep, vstart, vn, rho, dt, work.w_out)
        status = _heun_bootstrap(t, dt, state, geom, net, wf, rho, cfl, work, info)
        if status != OK:
            return status
        clock[CLK_STARTED] = 1.0
    else:
        r = dt / clock[CLK_DT_PREV]
        c1 = 1.0 + 0.5 * r
        c2 = -0.5 * r
        phase(_ab2_vessels_task, n_groups, dt, c1, c2, state, geom, net, wf, rho,
               work)
        for e in range(NE):
            dv = dt * (c1 * UbQ_old[e] + c2 * pstate[_ports.S_QPREV, e])
            vol[e] += dv
            _ports.integrate_port_state(e, dv, dt, ekind, ep, pstate)
    for e in range(NE):
        pstate[_ports.S_QPREV, e] = UbQ_old[e]
    phase(_boundaries_task, n_groups, t + dt, 0.0, 0.0, state, geom, net, wf, rho,
           work)
    return _first_group_failure(n_groups, work, info)


# ---------------------------------------------------------------- Kelvin-Voigt wall
# The viscoelastic wall P = P_e(A) + (Gamma / (A0 sqrt(A))) dA/dt, with dA/dt = -dQ/dx
# from the mass equation, adds to the momentum equation dQ/dt = ... - (A/rho) dP/dx the
# term
#
#     dQ/dt = (A / rho) d/dx( nu(A) dQ/dx ) =: L(A) Q,     nu = Gamma / (A0 sqrt(A)),
#
# a diffusion of Q whose linearised coefficient C_v = Gamma / (rho sqrt(A0)) [m^2/s] is
# openBF's.  Its explicit stability limit dt <= dz^2 / (2 C_v) would cut the hyperbolic
# step by 10-100x on 1 mm cells, so L is treated implicitly, by Crank-Nicolson (second
# order, unconditionally stable; backward Euler would be first order in time):
#
# * hancock (one-step): Strang splitting, a Crank-Nicolson half step of L before and one
#   after the hyperbolic step.  Crank-Nicolson alone damps the stiffest grid mode only by
#   (1 - 2a)/(1 + 2a) -> -1 for a = C_v dt / dz^2 >> 1; the two halves of a step multiply
#   to a positive factor < 1 and the Rusanov flux damps the rest.
# * ab2 (multistep): splitting would feed AB2 rates from a trajectory the viscous jumps
#   break (measured: first order), so it is the IMEX pair Crank-Nicolson/Adams-Bashforth
#   (CNAB): Q^{n+1} = Q^n + dt AB2(hyperbolic) + dt/2 (L(A^n) Q^n + L(A^{n+1}) Q^{n+1}).
#
# Each implicit part is one linear tridiagonal solve along the vessel (nu at the current
# areas).  Only Q changes, never A: the cell volumes and the port volumes are untouched,
# so mass stays exact.  Vessel ends: Dirichlet, Q = the boundary state's flow (UbQ, the
# port's or junction's solution, at the time the term is evaluated), half a cell from the
# end cell; the ports and junctions themselves see the elastic pressure (as openBF's), so
# they keep working unchanged.


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def has_viscous_wall(cp, vstart):
    """True when any vessel has a Kelvin-Voigt wall (otherwise the term is skipped)."""
    for v in range(vstart.shape[0]):
        if cp[C_VISC, vstart[v]] != 0.0:
            return True
    return False


@numba.njit(cache=True, inline="always")
def _face_viscosity(nu0, a):
    """nu = Gamma / (A0 sqrt(A)) at a face, from nu0 = Gamma / A0 there and the face area."""
    return nu0 / math.sqrt(a)


@numba.njit(cache=True, inline="always")
def _viscous_apply(v, A, Q, UbA, UbQ, cp, fp, vstart, vn, rho, h, out):
    """out_i += h (L Q)_i in vessel v (explicit part), L as in _viscous_solve."""
    s = vstart[v]
    n = vn[v]
    f0 = s + v
    e0 = 2 * v
    dz = cp[C_DZ, s]
    k = h / (rho * dz * dz)
    nu0 = fp[F_VISC]
    nu_m = 2.0 * _face_viscosity(nu0[f0], UbA[e0])
    q_left = UbQ[e0]
    for j in range(n):
        i = s + j
        if j == n - 1:
            nu_p = 2.0 * _face_viscosity(nu0[f0 + n], UbA[e0 + 1])
            q_right = UbQ[e0 + 1]
        else:
            nu_p = _face_viscosity(nu0[f0 + j + 1], 0.5 * (A[i] + A[i + 1]))
            q_right = Q[i + 1]
        q = Q[i]
        out[i] += k * A[i] * (nu_p * (q_right - q) - nu_m * (q - q_left))
        nu_m = nu_p
        q_left = q


@numba.njit(cache=True, inline="always")
def _back_substitute(Q, c, d, s, n):
    """The Thomas algorithm's back substitution: Q[i] = d[i] - c[i] Q[i+1] over one vessel."""
    q_next = d[s + n - 1]
    Q[s + n - 1] = q_next
    for j in range(n - 2, -1, -1):
        i = s + j
        q_next = d[i] - c[i] * q_next
        Q[i] = q_next


@numba.njit(cache=True, inline="always")
def _viscous_solve(v, A, Q, UbA, UbQ, cp, fp, vstart, vn, rho, h, rhs_add, cw):
    """Q <- (I - h L)^{-1} (Q + rhs_add) in vessel v, with the ends' flows UbQ (Dirichlet).

    (L Q)_i = (A_i / (rho dz^2)) [nu_{i+1/2} (Q_{i+1} - Q_i) - nu_{i-1/2} (Q_i - Q_{i-1})],
    interior face areas the mean of their cells; at an end the neighbour is the boundary
    state (UbQ, UbA) half a cell away, so that face's gradient is (Q_i - Q_b) / (dz/2).
    Thomas algorithm (the matrix is strictly diagonally dominant: no pivoting); the
    forward sweep leaves c'_i in cw and d'_i in rhs_add.
    """
    s = vstart[v]
    n = vn[v]
    f0 = s + v
    e0 = 2 * v
    dz = cp[C_DZ, s]
    k = h / (rho * dz * dz)
    nu0 = fp[F_VISC]
    nu_m = 2.0 * _face_viscosity(nu0[f0], UbA[e0])
    c_prev = 0.0
    d_prev = 0.0
    for j in range(n):
        i = s + j
        r = k * A[i]
        rhs = Q[i] + rhs_add[i]
        if j == 0:
            rhs += r * nu_m * UbQ[e0]
        if j == n - 1:
            nu_p = 2.0 * _face_viscosity(nu0[f0 + n], UbA[e0 + 1])
            rhs += r * nu_p * UbQ[e0 + 1]
            upper = 0.0
        else:
            nu_p = _face_viscosity(nu0[f0 + j + 1], 0.5 * (A[i] + A[i + 1]))
            upper = -r * nu_p
        lower = 0.0 if j == 0 else -r * nu_m
        inv = 1.0 / (1.0 + r * (nu_m + nu_p) - lower * c_prev)
        c_prev = upper * inv
        d_prev = (rhs - lower * d_prev) * inv
        cw[i] = c_prev
        rhs_add[i] = d_prev
        nu_m = nu_p
    _back_substitute(Q, cw, rhs_add, s, n)


@numba.njit(cache=True, inline="always")
def _viscous_cn_vessel(v, A, Q, UbA, qb_exp, qb_imp, cp, fp, vstart, vn, rho, h, cw, dw):
    """Q <- (I - h L)^{-1} (I + h L) Q in vessel v: _viscous_apply then _viscous_solve in
    one pass (each face's nu computed once), the ends' flows qb_exp in the explicit half
    and qb_imp in the implicit one."""
    s = vstart[v]
    n = vn[v]
    f0 = s + v
    e0 = 2 * v
    dz = cp[C_DZ, s]
    k = h / (rho * dz * dz)
    nu0 = fp[F_VISC]
    nu_m = 2.0 * _face_viscosity(nu0[f0], UbA[e0])
    q_left = qb_exp[e0]
    c_prev = 0.0
    d_prev = 0.0
    for j in range(n):
        i = s + j
        r = k * A[i]
        q = Q[i]
        if j == n - 1:
            nu_p = 2.0 * _face_viscosity(nu0[f0 + n], UbA[e0 + 1])
            q_right = qb_exp[e0 + 1]
            upper = 0.0
        else:
            nu_p = _face_viscosity(nu0[f0 + j + 1], 0.5 * (A[i] + A[i + 1]))
            q_right = Q[i + 1]
            upper = -r * nu_p
        rhs = q + r * (nu_p * (q_right - q) - nu_m * (q - q_left))
        if j == 0:
            rhs += r * nu_m * qb_imp[e0]
        if j == n - 1:
            rhs += r * nu_p * qb_imp[e0 + 1]
        lower = 0.0 if j == 0 else -r * nu_m
        inv = 1.0 / (1.0 + r * (nu_m + nu_p) - lower * c_prev)
        c_prev = upper * inv
        d_prev = (rhs - lower * d_prev) * inv
        cw[i] = c_prev
        dw[i] = d_prev
        nu_m = nu_p
        q_left = q
    _back_substitute(Q, cw, dw, s, n)


@numba.njit(**_VESSEL_PASS)
def _viscous_half_steps(v0, v1, A, Q, UbA, UbQ_exp, UbQ_imp, cp, fp, vstart, vn, rho, tau,
                        ew, cw):
    """Crank-Nicolson over tau of dQ/dt = L Q in the viscoelastic vessels among v0 .. v1-1
    (the ends' flows UbQ_exp in the explicit half, UbQ_imp in the implicit one)."""
    for v in range(v0, v1):
        if cp[C_VISC, vstart[v]] != 0.0:
            _viscous_cn_vessel(v, A, Q, UbA, UbQ_exp, UbQ_imp, cp, fp, vstart, vn, rho,
                               0.5 * tau, cw, ew)


@numba.njit(**_VESSEL_PASS)
def _viscous_explicit(v0, v1, A, Q, UbA, UbQ, cp, fp, vstart, vn, rho, h, ew):
    """ew = h L(A) Q in the viscoelastic vessels among v0 .. v1-1 (CNAB's explicit half)."""
    for v in range(v0, v1):
        if cp[C_VISC, vstart[v]] != 0.0:
            for i in range(vstart[v], vstart[v] + vn[v]):
                ew[i] = 0.0
            _viscous_apply(v, A, Q, UbA, UbQ, cp, fp, vstart, vn, rho, h, ew)


@numba.njit(**_VESSEL_PASS)
def _viscous_implicit(v0, v1, A, Q, UbA, UbQ, cp, fp, vstart, vn, rho, h, ew, cw):
    """Q <- (I - h L)^{-1} (Q + ew) in the viscoelastic vessels among v0 .. v1-1 (CNAB's
    implicit half)."""
    for v in range(v0, v1):
        if cp[C_VISC, vstart[v]] != 0.0:
            _viscous_solve(v, A, Q, UbA, UbQ, cp, fp, vstart, vn, rho, h, ew, cw)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _extrapolated_end_flows(UbQ, UbQ_prev, dt_prev, ahead, out):
    """Boundary flows ``ahead`` seconds after now, linear through the last two steps'
    (UbQ_prev: the flows one step, dt_prev, ago; the first step holds them), then
    UbQ_prev <- UbQ for the next step.  UbQ_prev is the port state row S_QPREV, so a
    restored state extrapolates exactly as the original run did."""
    f = ahead / dt_prev if dt_prev > 0.0 else 0.0
    for e in range(UbQ.shape[0]):
        out[e] = UbQ[e] + f * (UbQ[e] - UbQ_prev[e])
        UbQ_prev[e] = UbQ[e]


# ---------------------------------------------------------------- phases
# The passes a step runs over its groups: a *phase* is the tasks g = 0 .. n_groups-1 of
# one pass, independent of each other.  Each task function below runs task g of its
# pass, with one signature for all: ``args`` = (par, state, geom, net, wf, rho, work), the
# phase's parameters in par[0 .. 2] (named at each); ``kind`` is unused, it is the helpers'
# dispatch argument (_run_task).  A call site names the task function, so the serial loop
# and the team's leader call it directly (and compile only the passes their loop uses; a
# switch on the kind inlined at every site cost 26 s of cold compile); the helpers learn
# the phase's kind, its index in PHASE_TASKS (phase_kind).
@numba.njit(cache=True, inline="always")
def _hancock_boundaries_task(kind, g, args):
    """_hancock_boundaries of task group g (status in work.group_info[g, 3])."""
    par, state, geom, net, wf, rho, work = args
    t, dt = par[0], par[1]
    tg = geom.task_groups
    work.group_info[g, 3] = _hancock_boundaries(
        tg[g], tg[g + 1], t, dt, state.A, state.Q, state.UbA, state.UbQ, work.UbA_old,
        work.UbQ_old, work.UbA_half, work.UbQ_half, work.group_scratch[g], state.pstate,
        geom.cp, geom.vstart, geom.vn, net.ep, net.ekind, net.task_ptr, net.task_end,
        net.task_node, net.node_ptr, net.node_end, wf.kind, wf.ptr, wf.t, wf.v, wf.par, rho,
        work.group_res[g:g + 1], work.group_info[g])


@numba.njit(cache=True, inline="always")
def _hancock_vessels_task(kind, g, args):
    """_hancock_vessels of vessel group g."""
    par, state, geom, net, wf, rho, work = args
    dt = par[0]
    _hancock_vessels(geom.groups[g], geom.groups[g + 1], state.A, state.Q, work.UbA_old,
                     work.UbQ_old, work.UbA_half, work.UbQ_half, state.UbA, state.UbQ,
                     geom.cp, geom.fp, geom.vstart, geom.vn, rho, dt, work.dev, work.slopeA,
                     work.slopeQ, work.hA, work.hQ, work.FA, work.FQ, work.lam_v)


@numba.njit(cache=True, inline="always")
def _boundaries_task(kind, g, args):
    """The boundary states at t_new of task group g, from the invariants in work.w_out
    (status in work.group_info[g, 3])."""
    par, state, geom, net, wf, rho, work = args
    t_new = par[0]
    tg = geom.task_groups
    work.group_info[g, 3] = _boundaries_in_scratch(
        tg[g], tg[g + 1], t_new, state.UbA, state.UbQ, work.w_out, work.cap_line[0],
        work.cap_line[1], work.group_scratch[g], net.ep, net.ekind, net.task_ptr, net.task_end,
        net.task_node, net.node_ptr, net.node_end, wf.kind, wf.ptr, wf.t, wf.v, wf.par, rho,
        work.group_res[g:g + 1], work.group_info[g])


@numba.njit(cache=True, inline="always")
def _flux_vessels_task(kind, g, args):
    """_flux_vessels of vessel group g."""
    par, state, geom, net, wf, rho, work = args
    _flux_vessels(geom.groups[g], geom.groups[g + 1], state.A, state.Q, state.UbA, state.UbQ,
                  geom.cp, geom.fp, rho, geom.vstart, geom.vn, work.dev, work.slopeA,
                  work.slopeQ, work.FA, work.FQ, work.LAM, work.SUB, work.lam_v)


@numba.njit(cache=True, inline="always")
def _ab2_vessels_task(kind, g, args):
    """_ab2_vessels of vessel group g (c1, c2: AB2's weights)."""
    par, state, geom, net, wf, rho, work = args
    dt, c1, c2 = par[0], par[1], par[2]
    _ab2_vessels(geom.groups[g], geom.groups[g + 1], state.A, state.Q, state.UbA, state.UbQ,
                 geom.cp, net.ep, geom.vstart, geom.vn, rho, work.FA, work.FQ,
                 state.PhiA_prev, state.PhiQ_prev, dt, c1, c2, work.w_out)


@numba.njit(cache=True, inline="always")
def _viscous_opening_task(kind, g, args):
    """Strang's first viscous half step (tau = dt/2) of vessel group g: the ends' flows
    at t, then extrapolated to t + dt/2 (work.qb_mid)."""
    par, state, geom, net, wf, rho, work = args
    tau = par[0]
    _viscous_half_steps(geom.groups[g], geom.groups[g + 1], state.A, state.Q, state.UbA,
                        state.UbQ, work.qb_mid, geom.cp, geom.fp, geom.vstart, geom.vn, rho,
                        tau, work.visc_rhs, work.visc_c)


@numba.njit(cache=True, inline="always")
def _viscous_closing_task(kind, g, args):
    """Strang's second viscous half step (tau = dt/2) of vessel group g: the ends' flows
    at t + dt/2 (work.UbQ_half), then t + dt."""
    par, state, geom, net, wf, rho, work = args
    tau = par[0]
    _viscous_half_steps(geom.groups[g], geom.groups[g + 1], state.A, state.Q, state.UbA,
                        work.UbQ_half, state.UbQ, geom.cp, geom.fp, geom.vstart, geom.vn, rho,
                        tau, work.visc_rhs, work.visc_c)


@numba.njit(cache=True, inline="always")
def _viscous_explicit_task(kind, g, args):
    """CNAB's explicit viscous half (h = dt/2) of vessel group g."""
    par, state, geom, net, wf, rho, work = args
    h = par[0]
    _viscous_explicit(geom.groups[g], geom.groups[g + 1], state.A, state.Q, state.UbA,
                      state.UbQ, geom.cp, geom.fp, geom.vstart, geom.vn, rho, h, work.visc_rhs)


@numba.njit(cache=True, inline="always")
def _viscous_implicit_task(kind, g, args):
    """CNAB's implicit viscous half (h = dt/2) of vessel group g."""
    par, state, geom, net, wf, rho, work = args
    h = par[0]
    _viscous_implicit(geom.groups[g], geom.groups[g + 1], state.A, state.Q, state.UbA,
                      state.UbQ, geom.cp, geom.fp, geom.vstart, geom.vn, rho, h,
                      work.visc_rhs, work.visc_c)


PHASE_TASKS = (_hancock_boundaries_task, _hancock_vessels_task, _boundaries_task,
               _flux_vessels_task, _ab2_vessels_task, _viscous_opening_task,
               _viscous_closing_task, _viscous_explicit_task, _viscous_implicit_task)


def phase_kind(task):
    """The kind of a phase whose tasks ``task`` runs: its index in PHASE_TASKS, from 1
    (a compile-time constant in compiled code)."""
    return PHASE_TASKS.index(task) + 1


@overload(phase_kind)
def _phase_kind_constant(task):
    if isinstance(task, types.Dispatcher):
        kind = phase_kind(task.dispatcher)
        return lambda task: kind


@numba.njit(cache=True, inline="always")
def _run_task(kind, g, args):
    """Task g of a phase of a kind known only at run time (the helpers')."""
    if kind == phase_kind(_hancock_boundaries_task):
        _hancock_boundaries_task(kind, g, args)
    elif kind == phase_kind(_hancock_vessels_task):
        _hancock_vessels_task(kind, g, args)
    elif kind == phase_kind(_boundaries_task):
        _boundaries_task(kind, g, args)
    elif kind == phase_kind(_flux_vessels_task):
        _flux_vessels_task(kind, g, args)
    elif kind == phase_kind(_ab2_vessels_task):
        _ab2_vessels_task(kind, g, args)
    elif kind == phase_kind(_viscous_opening_task):
        _viscous_opening_task(kind, g, args)
    elif kind == phase_kind(_viscous_closing_task):
        _viscous_closing_task(kind, g, args)
    elif kind == phase_kind(_viscous_explicit_task):
        _viscous_explicit_task(kind, g, args)
    elif kind == phase_kind(_viscous_implicit_task):
        _viscous_implicit_task(kind, g, args)


@numba.njit(cache=True, inline="always")
def _phase_parameters(work, p0, p1, p2):
    """The phase's parameters where its tasks read them (work.team_par, the team's)."""
    par = work.team_par
    par[0] = p0
    par[1] = p1
    par[2] = p2
    return par


@numba.njit(cache=True, inline="always")
def _phase_alone(task, n_tasks, p0, p1, p2, state, geom, net, wf, rho, work):
    """The phase of ``task`` (one of PHASE_TASKS) in the serial loop: its tasks in order."""
    kind = phase_kind(task)
    args = (_phase_parameters(work, p0, p1, p2), state, geom, net, wf, rho, work)
    for g in range(n_tasks):
        task(kind, g, args)


@numba.njit(cache=True, inline="always")
def _phase_with_team(task, n_tasks, p0, p1, p2, state, geom, net, wf, rho, work):
    """The phase of ``task`` (one of PHASE_TASKS) in a threaded loop: published to the
    team, its tasks taken with it, and waited for (every task done before the loop goes
    on)."""
    args = (_phase_parameters(work, p0, p1, p2), state, geom, net, wf, rho, work)
    _team.lead_phase(work.team, phase_kind(task), n_tasks, task, args)


@numba.njit(cache=True, fastmath=_FAST, error_model="numpy", _nrt=False)
def _help(state, geom, net, wf, rho, work):
    """A helper of the team: the tasks of each phase the leader publishes, by kind, until
    it ends the run (team.py says why this cannot wait forever)."""
    _team.help_until_ended(work.team, _run_task,
                           (work.team_par, state, geom, net, wf, rho, work))


# ---------------------------------------------------------------- the time loop


@numba.njit(cache=True, inline="always")
def _advance_body(integrator, phase, t_end, sample_t0, sample_dt, n_samples, max_steps,
                  cfl, rho, state, geom, net, wf, probes, work, info):
    """Advance the network from ``clock[CLK_T]`` to exactly ``t_end``, running each phase
    with ``phase``: _phase_alone, or _phase_with_team as the leader of a team.

    ``clock`` = [t, dt_prev, steps_taken, started, dt_courant1]; ``vol[e]`` accumulates
    the volume through end e in the vessel's direction (the time integral of the
    boundary face flux with the weights the update used, so that volume bookkeeping is
    exact).  Samples are taken at ``sample_t0 + k*sample_dt`` for k < n_samples;
    ``info`` returns [where, status, extra-int] and ``work`` holds scratch arrays.
    Returns the status code (0 = OK).

    The arrays come as the named tuples of the kernel's contract (top of this file):
    ``state`` (State), ``geom`` (Geometry), ``net`` (Network), ``wf`` (Waveforms),
    ``probes`` (Probes) and ``work`` (Work).

    AB2 step: the face fluxes of U^n and the CFL dt; the outgoing invariants traced in
    U^n; one in-place pass per vessel forming Phi^n and applying AB2; the port volumes
    and states; the new boundary states from the ports and junctions.
    Hancock step: dt from the last step's face speeds; the outgoing invariants traced in
    U^n; the boundary states at t + dt; one pass per vessel (predictor, fluxes, update);
    the port volumes and states.
    With a Kelvin-Voigt wall in any vessel, its viscous term is added implicitly around
    each step (Hancock: Strang halves; AB2: CNAB; see the Kelvin-Voigt section); the time
    step stays the hyperbolic one.
    """
    A, Q, UbA, UbQ, clock, pstate = state.A, state.Q, state.UbA, state.UbQ, state.clock, state.pstate
    cp, vstart, vn = geom.cp, geom.vstart, geom.vn
    n_groups = geom.groups.shape[0] - 1
    viscous = has_viscous_wall(cp, vstart)
    pr_i, pr_w, pr_par, samples = probes.cells, probes.weights, probes.par, probes.samples
    field_cells, fieldA, fieldQ = probes.field_cells, probes.fieldA, probes.fieldQ
    aq_old = work.aq_old.reshape((-1, 2))
    aq_new = work.aq_new.reshape((-1, 2))
    k_sample = np.int64(0)  # not the literal 0: one compiled _write_sample, not two
    # first sample may coincide with the current time
    while k_sample < n_samples and sample_t0 + k_sample * sample_dt <= clock[CLK_T] + 1e-12:
        _probe_states(A, Q, UbA, UbQ, pr_i, pr_w, aq_new)
        _write_sample(1.0, aq_new, aq_new, pr_par, samples, k_sample)
        _record_fields(field_cells, A, Q, fieldA, fieldQ, k_sample)
        k_sample += 1
    steps = 0
    while clock[CLK_T] < t_end - 1e-14 * max(1.0, abs(t_end)):
        t = clock[CLK_T]
        if integrator == INT_HANCOCK:
            if clock[CLK_STARTED] == 0.0:
                clock[CLK_DT1] = _initial_courant_step(A, Q, UbA, UbQ, cp, vstart, vn, rho,
                                                       work.lam_v, info)
                if clock[CLK_DT1] == 0.0:
                    return info[1]
                clock[CLK_STARTED] = 1.0
            dt = cfl * clock[CLK_DT1]
        else:
            phase(_flux_vessels_task, n_groups, 0.0, 0.0, 0.0, state, geom, net, wf,
                   rho, work)
            dt = _flux_time_step(A, Q, cp, rho, vstart, work.lam_v, cfl, info)
            if info[1] != OK:
                return info[1]
            # smooth growth keeps variable-step AB2 stable after a shortened step
            if clock[CLK_STARTED] > 0.0 and dt > 1.25 * clock[CLK_DT_PREV]:
                dt = 1.25 * clock[CLK_DT_PREV]
        remaining = t_end - t
        if dt >= remaining:
            dt = remaining
        elif 2.0 * dt > remaining:
            dt = 0.5 * remaining
        sampling = k_sample < n_samples and sample_t0 + k_sample * sample_dt <= t + dt + 1e-12
        if sampling:
            _probe_states(A, Q, UbA, UbQ, pr_i, pr_w, aq_old)
        if viscous:  # the Kelvin-Voigt wall's term, explicit part (see _viscous_solve)
            if integrator == INT_HANCOCK:  # Strang: the first half step, ends' flows at t, t + dt/2
                _extrapolated_end_flows(UbQ, pstate[_ports.S_QPREV], clock[CLK_DT_PREV],
                                        0.5 * dt, work.qb_mid)
                phase(_viscous_opening_task, n_groups, 0.5 * dt, 0.0, 0.0, state, geom,
                       net, wf, rho, work)
            else:  # CNAB: dt/2 L(A^n) Q^n, kept for the implicit half after the step
                phase(_viscous_explicit_task, n_groups, 0.5 * dt, 0.0, 0.0, state, geom,
                       net, wf, rho, work)
        if integrator == INT_HANCOCK:  # (its characteristics: in _hancock_boundaries)
            dt1 = _hancock_step(phase, t, dt, state, geom, net, wf, rho, work, info)
            if dt1 == 0.0:
                return info[1]
            clock[CLK_DT1] = dt1
        else:  # (its characteristics: in _ab2_step)
            status = _ab2_step(phase, t, dt, state, geom, net, wf, rho, cfl, work, info)
            if status != OK:
                return status
        if viscous:  # the implicit part, with the boundary states at t + dt
            if integrator == INT_HANCOCK:  # Strang: the second half step
                phase(_viscous_closing_task, n_groups, 0.5 * dt, 0.0, 0.0, state, geom,
                       net, wf, rho, work)
            else:
                phase(_viscous_implicit_task, n_groups, 0.5 * dt, 0.0, 0.0, state, geom,
                       net, wf, rho, work)
        clock[CLK_T] = t + dt
        clock[CLK_DT_PREV] = dt
        clock[CLK_STEPS] += 1.0
        steps += 1
        if sampling:
            _probe_states(A, Q, UbA, UbQ, pr_i, pr_w, aq_new)
            while k_sample < n_samples:
                ts = sample_t0 + k_sample * sample_dt
                if ts > clock[CLK_T] + 1e-12:
                    break
                _write_sample((ts - t) / dt, aq_old, aq_new, pr_par, samples, k_sample)
                _record_fields(field_cells, A, Q, fieldA, fieldQ, k_sample)
                k_sample += 1
        if steps >= max_steps:
            info[1] = ERR_MAXSTEPS
            return ERR_MAXSTEPS
    clock[CLK_T] = t_end
    return OK


# One compiled time loop per integrator, serial and threaded: ``integrator`` is a
# constant in each, so numba prunes the other integrator's branches before typing, and a
# run compiles only the loop it uses (the first run after install: cold compile time).
# The serial and the threaded loop are one code (_advance_body); the threaded one runs it
# as the leader of a team (team.py), whose other members take the phases' tasks with it.
@numba.njit(cache=True, fastmath=_FAST, error_model="numpy", _nrt=False)
def advance_hancock(t_end, sample_t0, sample_dt, n_samples, max_steps, cfl, rho,
                    state, geom, net, wf, probes, work, info):
    """The MUSCL-Hancock time loop on one thread (see _advance_body)."""
    return _advance_body(INT_HANCOCK, _phase_alone, t_end, sample_t0, sample_dt, n_samples,
                         max_steps, cfl, rho, state, geom, net, wf, probes, work, info)


@numba.njit(cache=True, fastmath=_FAST, error_model="numpy", _nrt=False)
def advance_ab2(t_end, sample_t0, sample_dt, n_samples, max_steps, cfl, rho,
                state, geom, net, wf, probes, work, info):
    """The AB2 time loop on one thread (see _advance_body)."""
    return _advance_body(INT_AB2, _phase_alone, t_end, sample_t0, sample_dt, n_samples,
                         max_steps, cfl, rho, state, geom, net, wf, probes, work, info)


@numba.njit(cache=True, inline="always")
def _member(integrator, t_end, sample_t0, sample_dt, n_samples, max_steps, cfl, rho,
            state, geom, net, wf, probes, work, info):
    """A member of a threaded time loop's team: the first to arrive leads."""
    if _team.take_lead(work.team):
        status = ERR_RAISED  # compiled code that raised (team.py: the helpers must not wait)
        try:
            status = _advance_body(integrator, _phase_with_team, t_end, sample_t0, sample_dt,
                                   n_samples, max_steps, cfl, rho, state, geom, net, wf,
                                   probes, work, info)
        except Exception:  # noqa: BLE001 (compiled code: no exception object to keep)
            pass
        _team.end(work.team, status)
    else:
        _help(state, geom, net, wf, rho, work)


# Each member runs as a function of its own: inlined into the prange body (where numba's
# parfor passes transform the code), the time loop missed a failed junction's status and
# ran on with NaN boundary states (tests/test_networks.py caught it).
@numba.njit(cache=True, fastmath=_FAST, error_model="numpy", _nrt=False)
def _hancock_member(t_end, sample_t0, sample_dt, n_samples, max_steps, cfl, rho,
                    state, geom, net, wf, probes, work, info):
    """A member of advance_hancock_threads' team."""
    _member(INT_HANCOCK, t_end, sample_t0, sample_dt, n_samples, max_steps, cfl, rho,
            state, geom, net, wf, probes, work, info)


@numba.njit(cache=True, fastmath=_FAST, error_model="numpy", _nrt=False)
def _ab2_member(t_end, sample_t0, sample_dt, n_samples, max_steps, cfl, rho,
                state, geom, net, wf, probes, work, info):
    """A member of advance_ab2_threads' team."""
    _member(INT_AB2, t_end, sample_t0, sample_dt, n_samples, max_steps, cfl, rho,
            state, geom, net, wf, probes, work, info)


# A threaded time loop forks numba's threads once per call (team.py says why): one
# member per vessel group; Simulation asks numba for that many threads.
@numba.njit(cache=True, parallel=True, fastmath=_FAST, error_model="numpy", _nrt=False)
def advance_hancock_threads(t_end, sample_t0, sample_dt, n_samples, max_steps, cfl, rho,
                            state, geom, net, wf, probes, work, info):
    """The MUSCL-Hancock time loop, vessel groups on a team of numba's threads (compiled on
    first use)."""
    _team.reset(work.team)
    for _ in numba.prange(geom.groups.shape[0] - 1):
        _hancock_member(t_end, sample_t0, sample_dt, n_samples, max_steps, cfl, rho,
                        state, geom, net, wf, probes, work, info)
    return work.team[_team.STATUS]


@numba.njit(cache=True, parallel=True, fastmath=_FAST, error_model="numpy", _nrt=False)
def advance_ab2_threads(t_end, sample_t0, sample_dt, n_samples, max_steps, cfl, rho,
                        state, geom, net, wf, probes, work, info):
    """The AB2 time loop, vessel groups on a team of numba's threads (compiled on first
    use)."""
    _team.reset(work.team)
    for _ in numba.prange(geom.groups.shape[0] - 1):
        _ab2_member(t_end, sample_t0, sample_dt, n_samples, max_steps, cfl, rho,
                    state, geom, net, wf, probes, work, info)
    return work.team[_team.STATUS]


_TIME_LOOPS = {(INT_HANCOCK, False): advance_hancock, (INT_AB2, False): advance_ab2,
               (INT_HANCOCK, True): advance_hancock_threads, (INT_AB2, True): advance_ab2_threads}


def time_loop(integrator, threaded):
    """The compiled time loop of an integrator code (rows.INT_*), serial or threaded."""
    return _TIME_LOOPS[integrator, bool(threaded)]


try:  # numba's C fingerprint of an argument's type (the dispatcher's own key)
    from numba._dispatcher import compute_fingerprint as _fingerprint
except ImportError:  # another numba: the dispatcher itself, which is right, only slower
    _fingerprint = None

_ENTRY_POINTS = {}  # (time loop, argument classes, their fingerprints) -> entry point


def entry_point(loop, args):
    """The compiled function that ``loop(*args)`` runs (compiled, or loaded from the cache,
    on first use), for arguments of exactly the types of ``args``.

    numba's dispatcher finds it anew on every call, through type codes keyed by a
    fingerprint of each argument; a named tuple's fingerprint holds its class's name and
    fields, not the class, so when another copy of this kernel (an FMU's private one)
    typed its tuples first in the process, no compiled loop matches and every call types
    the ~60 arrays in Python, 1.3 ms (30 times the solver's work in a 1 ms FMU step;
    tests/test_kernel_dispatch.py).  Here the key is the fingerprints and the classes
    themselves, and the entry point unboxes the arguments natively, without that search.
    """
    if _fingerprint is None:
        return loop
    key = (loop, tuple(map(type, args)), tuple(map(_fingerprint, args)))
    found = _ENTRY_POINTS.get(key)
    if found is None:
        found = _ENTRY_POINTS[key] = loop.compile(tuple(map(loop.typeof_pyval, args)))
    return found


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _heun_bootstrap(t, dt, state, geom, net, wf, rho, cfl, work, info):
    """The first step: Heun (second order, one-step), so AB2 starts from a true Phi^{n-1}.

    Entered with the face fluxes of U^0 in FA/FQ and the outgoing invariants in w_out;
    leaves Phi(U^0) in PhiA_prev/PhiQ_prev.
    """
    A, Q, UbA, UbQ, vol, pstate = state.A, state.Q, state.UbA, state.UbQ, state.vol, state.pstate
    PhiA_prev, PhiQ_prev = state.PhiA_prev, state.PhiQ_prev
    cp, fp, vstart, vn = geom.cp, geom.fp, geom.vstart, geom.vn
    PhiA, PhiQ, A_old, Q_old = work.PhiA, work.PhiQ, work.A_old, work.Q_old
    FA, FQ, UbQ_old = work.FA, work.FQ, work.UbQ_old
    N = A.shape[0]
    NE = UbA.shape[0]
    _cell_rates_all(A, Q, cp, vstart, vn, rho, FA, FQ, PhiA_prev, PhiQ_prev)
    for i in range(N):
        A_old[i] = A[i]
        Q_old[i] = Q[i]
        A[i] = A_old[i] + dt * PhiA_prev[i]
        Q[i] = Q_old[i] + dt * PhiQ_prev[i]
    # predictor boundary states at t + dt (port states are still those of t)
    status = _solve_boundaries(t + dt, work.w_out, UbA, UbQ, work.cap_line[0], work.cap_line[1],
                               net, wf, rho, work, info)
    if status != OK:
        return status
    _flux_vessels(0, vstart.shape[0], A, Q, UbA, UbQ, cp, fp, rho, vstart, vn, work.dev,
                  work.slopeA, work.slopeQ, FA, FQ, work.LAM, work.SUB, work.lam_v)
    _flux_time_step(A, Q, cp, rho, vstart, work.lam_v, cfl, info)
    if info[1] != OK:
        return info[1]
    _cell_rates_all(A, Q, cp, vstart, vn, rho, FA, FQ, PhiA, PhiQ)
    for i in range(N):
        A[i] = A_old[i] + 0.5 * dt * (PhiA_prev[i] + PhiA[i])
        Q[i] = Q_old[i] + 0.5 * dt * (PhiQ_prev[i] + PhiQ[i])
    for e in range(NE):
        dv = 0.5 * dt * (UbQ_old[e] + UbQ[e])
        vol[e] += dv
        _ports.integrate_port_state(e, dv, dt, net.ekind, net.ep, pstate)
    return OK


def allocate_work(n_cells, n_faces, n_ends, n_probes, n_vessels, n_groups=1):
    """The scratch arrays (``Work``) and ``info`` for ``advance``: allocated once, reused.

    Separate contiguous arrays, so that numba knows every one is contiguous and
    vectorises the loops.
    """
    n = {"cell": n_cells, "face": n_faces, "end": n_ends, "probe": 2 * max(1, n_probes),
         "vessel": n_vessels}
    shared = [np.zeros(n[kind]) for kind in _WORK_SIZES]
    return (Work(*shared, *group_work(n_groups, n_ends), *_team.allocate_team(),
                 np.zeros((2, n_ends))),
            np.zeros(4, dtype=np.int64))


def group_work(n_groups, n_ends):
    """Each thread group's own arrays: its failure report (residual; info and status) and
    its boundary scratch (rows SCR_*, padded to whole cache lines so that no two groups
    share one)."""
    padded = -(-n_ends // 8) * 8 + 8
    return (np.zeros(n_groups), np.zeros((n_groups, 4), dtype=np.int64),
            np.zeros((n_groups, N_SCRATCH_ROWS, padded)))
