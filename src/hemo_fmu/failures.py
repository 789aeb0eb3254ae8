"""What a failed step of the core means, in words: the status code of hemo_advance (and where
it happened, info = [cell, end or node; status; Newton iterations]) as one SimulationError
that names the place, the time and the fix.  (The native FMUs word the same statuses in C,
native/fmi/tree.c.)"""
from __future__ import annotations

import numpy as np

from . import ports as P
from . import rows as K
from .core import wave_speed
from .errors import SimulationError


def core_failure(sim, status, max_steps) -> SimulationError:
    """The error of status ``status`` of ``sim`` (a Simulation, just after its failed
    advance: its layout, state, info and last Newton residual); ``max_steps`` the advance's
    step limit."""
    lay, info, t = sim.layout, sim._info, sim.t
    names = list(lay.vessel_index)
    if status in (K.ERR_NONFINITE, K.ERR_SUPERSONIC):
        i = int(info[0])
        v = int(np.searchsorted(lay.vstart, i, side="right") - 1)
        where = f"vessel {names[v]!r} at z = {lay.z_cells[i]:.4g} m (cell {i - lay.vstart[v]})"
        if status == K.ERR_NONFINITE:
            return SimulationError(
                f"the state turned NaN or its area non-positive in {where} at t = {t:.6g} s. "
                "Fix: lower run.cfl, refine the cells, or check that the inflow and port "
                "parameters are physiological (a vessel is collapsing).", t)
        return SimulationError(
            f"the flow became supersonic (|u| >= c) in {where} at t = {t:.6g} s "
            f"({_speeds(sim, i)}). Fix: lower the inflow, or raise the wave speed c: raise "
            "beta (or E, h) or widen the vessel; check blood.rho (c ~ 1/sqrt(rho)).", t)
    if status == K.ERR_PORT:
        e = int(info[0])
        port = next((n for n, pe in lay.port_end.items() if pe == e), lay.end_label(e))
        return SimulationError(
            f"port {port!r} ({lay.end_label(e)}) has no subsonic solution at t = {t:.6g} s "
            "(the prescribed flow or pressure cannot pass the outgoing characteristic). Fix: "
            "lower the prescribed flow, raise the prescribed pressure, or stiffen the vessel.", t)
    if status == K.ERR_JUNCTION:
        nd = int(info[0])
        ends = lay.node_end[lay.node_ptr[nd]:lay.node_ptr[nd + 1]]
        vessels = ", ".join(lay.end_label(int(e)) for e in ends)
        stenosis = lay.ep[P.E_STEN, lay.node_end[lay.node_ptr[nd]]] != 0.0
        return SimulationError(
            f"{'stenosis' if stenosis else 'junction'} {lay.node_names[nd]!r} "
            f"(ends {vessels}) did not converge at "
            f"t = {t:.6g} s: residual {sim._newton_res:.3g} after {int(info[2])} Newton "
            "iterations. Fix: check the vessels' areas and stiffness at this node, or lower "
            "run.cfl.", t)
    if status == K.ERR_ARGUMENT:  # hemo_advance refused its arguments: our bug, not the model's
        return SimulationError(
            f"the solver core refused its arguments at t = {t:.6g} s (integrator code "
            f"{sim._method.code}). This is a bug in hemo-fmu: please report it.", t)
    return SimulationError(f"the run exceeded {max_steps} steps in one call at t = {t:.6g} s")


def _speeds(sim, i) -> str:
    """'u = .. m/s, c = .. m/s, rho = .. kg/m^3' in cell i: which of them made u >= c."""
    cp, A, rho = sim.layout.cp, sim.A[i], sim.model.blood.rho
    c = wave_speed(A, cp[K.C_BETA, i], rho, cp[K.C_M, i]) if A > 0 else float("nan")
    return f"u = {sim.Q[i] / A if A > 0 else float('nan'):.3g} m/s, c = {c:.3g} m/s, rho = {rho:g} kg/m^3"
