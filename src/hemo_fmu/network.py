"""Lay a Model out on the flat arrays the kernel steps: cells, faces, ends, nodes, probes.

This is where per-cell parameters are computed once (the tube law's exponent m,
stiffness G and A0^m, A0, friction, the taper source terms and their
well-balancing correction), so the kernel only reads arrays.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import rows as K  # the rows of the core's arrays
from . import ports as P
from .model import DISTAL, PROXIMAL, Model
from .errors import SimulationError
from .physics import friction_coefficient, law_parameters
from .stenosis import young_tsai_coefficients, young_tsai_inertance

_WF_KINDS = {"table": P.WF_TABLE, "half_sine": P.WF_HALF_SINE, "constant": P.WF_CONSTANT}


@dataclass
class Layout:
    """Every array of the flat network plus the maps from names to indices."""
    cp: np.ndarray
    fp: np.ndarray
    ep: np.ndarray
    ekind: np.ndarray
    vstart: np.ndarray
    vn: np.ndarray
    node_ptr: np.ndarray
    node_end: np.ndarray
    task_ptr: np.ndarray  # the boundary tasks (boundary_tasks)
    task_end: np.ndarray
    task_node: np.ndarray
    wf_kind: np.ndarray
    wf_ptr: np.ndarray
    wf_t: np.ndarray
    wf_v: np.ndarray
    wf_par: np.ndarray
    vessel_index: dict
    port_end: dict  # port name -> end index
    node_names: list
    z_cells: np.ndarray  # cell centre positions within their vessel [m]

    @property
    def n_cells(self):
        return self.cp.shape[1]

    def cells_of(self, vessel_name):
        v = self.vessel_index[vessel_name]
        return np.arange(self.vstart[v], self.vstart[v] + self.vn[v])

    def end_index(self, vessel_name, end):
        return 2 * self.vessel_index[vessel_name] + (1 if end == DISTAL else 0)

    def end_label(self, e):
        names = list(self.vessel_index)
        return f"{names[e // 2]}:{PROXIMAL if e % 2 == 0 else DISTAL}"


def vessel_law(vessel, z, rho):
    """(m, G, A0^m, c0) of a vessel's tube law at the points z (physics.law_parameters)."""
    return law_parameters(vessel.law, vessel.A0_at(z), vessel.beta_at(z), rho, p0=vessel.p0,
                          k1=vessel.k1, k2=vessel.k2, k3=vessel.k3, P_collapse=vessel.P_collapse)


def _vessel_params(vessel, blood):
    """Per-cell and per-face parameter blocks of one vessel, and its two ends' law
    parameters (m, G, A0^m, c0) as a (4, 2) block."""
    n = vessel.n_cells
    dz = vessel.length / n
    zf = np.linspace(0.0, vessel.length, n + 1)
    zc = 0.5 * (zf[1:] + zf[:-1])
    rho = blood.rho
    law = vessel.law
    if law != "elastic" and vessel.is_tapered():
        raise SimulationError(
            f"vessel {vessel.name!r}: a tapered vessel with the {law!r} tube law is not "
            "supported (the well-balanced taper source is the elastic law's). Fix: give the "
            "vessel one radius (and stiffness), or split it into uniform vessels")
    A0c, A0f = vessel.A0_at(zc), vessel.A0_at(zf)
    mc, betac, A0mc, c0c = vessel_law(vessel, zc, rho)
    mf, betaf, A0mf, c0f = vessel_law(vessel, zf, rho)
    cp = np.zeros((K.N_CELL_PARAMS, n))
    cp[K.C_BETA] = betac
    cp[K.C_A0] = A0c
    cp[K.C_SQRTA0] = A0mc
    cp[K.C_M] = mc
    cp[K.C_P0] = vessel.p0
    cp[K.C_KR] = friction_coefficient(vessel.gamma, blood.mu, rho)
    cp[K.C_DZ] = dz
    cp[K.C_C0] = c0c
    if vessel.is_tapered():
        dbeta = np.diff(betaf) / dz
        dsqrt = np.diff(np.sqrt(A0f)) / dz
        cp[K.C_DBETA] = dbeta
        cp[K.C_DSQRTA0] = dsqrt
        # rest-state balance: face flux difference of beta A0^(3/2)/(3 rho) minus the
        # continuous source at A = A0 (O(dz^2) for smooth tapering)
        g = betaf * A0f ** 1.5 / (3.0 * rho)
        src_rest = -(dbeta * (2.0 / 3.0 * A0c ** 1.5 - A0c * np.sqrt(A0c)) - betac * A0c * dsqrt) / rho
        cp[K.C_BAL] = np.diff(g) / dz - src_rest
        cp[K.C_TAPER] = 1.0
    cp[K.C_VISC], visc_f, cp[K.C_CV] = wall_viscosity_rows(vessel, rho)
    fp = np.vstack([betaf, A0f, visc_f])
    ends = np.array([mf[[0, -1]], betaf[[0, -1]], A0mf[[0, -1]], c0f[[0, -1]]])
    return cp, fp, zc, ends


def wall_viscosity_rows(vessel, rho):
    """The rows of a vessel's viscous wall: (its viscous term, rows.VISC_*; Gamma / A0 at
    the n + 1 faces [Pa s m^-1] (the Kelvin-Voigt term's); openBF's C_v = Gamma / (rho
    sqrt(A0)) at the n cells [m^2/s] (its operator's))."""
    zf = np.linspace(0.0, vessel.length, vessel.n_cells + 1)
    zc = 0.5 * (zf[:-1] + zf[1:])
    if not vessel.is_viscoelastic():
        return K.VISC_NONE, np.zeros(zf.shape), np.zeros(zc.shape)
    if vessel.viscous_term == "openbf":
        return K.VISC_OPENBF, np.zeros(zf.shape), vessel.Gamma_at(zc) / (rho * np.sqrt(vessel.A0_at(zc)))
    return K.VISC_KELVIN_VOIGT, vessel.Gamma_at(zf) / vessel.A0_at(zf), np.zeros(zc.shape)


def _waveform_arrays(waveforms):
    kinds, ptr, ts, vs, par = [], [0], [], [], []
    for wf in waveforms:
        kinds.append(_WF_KINDS[wf.kind])
        t = np.asarray(wf.times if wf.times is not None else [0.0], dtype=float)
        v = np.asarray(wf.values if wf.values is not None else [0.0], dtype=float)
        ts.append(t)
        vs.append(v)
        ptr.append(ptr[-1] + len(t))
        row = np.zeros(4)
        row[P.WP_PERIOD] = wf.period
        row[P.WP_SCALE] = wf.scale
        row[P.WP_AMPLITUDE] = wf.amplitude
        row[P.WP_DURATION] = wf.duration
        par.append(row)
    return (np.array(kinds, dtype=np.int64), np.array(ptr, dtype=np.int64),
            np.concatenate(ts) if ts else np.zeros(1), np.concatenate(vs) if vs else np.zeros(1),
            np.array(par).reshape(-1, 4))


def build_layout(model: Model) -> Layout:
    blood = model.blood
    blocks = [_vessel_params(v, blood) for v in model.vessels]
    cp = np.hstack([b[0] for b in blocks])
    fp = np.hstack([b[1] for b in blocks])
    z_cells = np.concatenate([b[2] for b in blocks])
    vn = np.array([v.n_cells for v in model.vessels], dtype=np.int64)
    vstart = np.concatenate([[0], np.cumsum(vn)[:-1]]).astype(np.int64)
    vessel_index = {v.name: i for i, v in enumerate(model.vessels)}

    n_ends = 2 * len(model.vessels)
    ep = np.zeros((P.N_END_PARAMS, n_ends))
    ep[P.E_WF] = -1.0
    ep[P.E_OPEN] = 1.0
    for v, vessel in enumerate(model.vessels):
        law_ends = blocks[v][3]
        for k, (e, f) in enumerate(((2 * v, vstart[v] + v), (2 * v + 1, vstart[v] + v + vn[v]))):
            ep[P.E_M, e] = law_ends[0, k]
            ep[P.E_BETA, e] = law_ends[1, k]
            ep[P.E_A0, e] = fp[K.F_A0, f]
            ep[P.E_SQRTA0, e] = law_ends[2, k]
            ep[P.E_P0, e] = vessel.p0
            ep[P.E_C0, e] = law_ends[3, k]

    ekind = np.full(n_ends, P.K_JUNCTION, dtype=np.int64)
    port_end, waveforms = {}, []
    for port in model.ports:
        e = 2 * vessel_index[port.vessel] + (1 if port.end == DISTAL else 0)
        port_end[port.name] = e
        ekind[e] = P.KIND_NAMES[port.kind]
        ep[P.E_R, e] = port.R
        ep[P.E_PS, e] = port.P_src
        ep[P.E_RT, e] = port.Rt
        ep[P.E_R2, e] = port.R2
        ep[P.E_C, e] = port.C
        ep[P.E_POUT, e] = port.P_out
        ep[P.E_VALVE, e] = 1.0 if port.valve else 0.0
        ep[P.E_OPEN, e] = 1.0 if port.open else 0.0
        ep[P.E_VALUE, e] = port.value
        if port.waveform is not None:
            ep[P.E_WF, e] = len(waveforms)
            waveforms.append(port.waveform)

    node_ptr, node_end = [0], []
    for j in list(model.junctions) + list(model.stenoses):
        for vessel_name, end in j.ends:
            node_end.append(2 * vessel_index[vessel_name] + (1 if end == DISTAL else 0))
        node_ptr.append(len(node_end))
    for k, st in enumerate(model.stenoses):  # their nodes follow the junctions'
        set_stenosis_coefficients(ep, node_end[node_ptr[len(model.junctions) + k]], st, blood)

    wf_kind, wf_ptr, wf_t, wf_v, wf_par = _waveform_arrays(waveforms)
    task_ptr, task_end, task_node = boundary_tasks(ekind, node_ptr, node_end)
    return Layout(cp=cp, fp=fp, ep=ep, ekind=ekind, vstart=vstart, vn=vn,
                  node_ptr=np.array(node_ptr, dtype=np.int64),
                  node_end=np.array(node_end if node_end else [0], dtype=np.int64),
                  task_ptr=task_ptr, task_end=task_end, task_node=task_node,
                  wf_kind=wf_kind, wf_ptr=wf_ptr, wf_t=wf_t, wf_v=wf_v, wf_par=wf_par,
                  vessel_index=vessel_index, port_end=port_end,
                  node_names=[j.name for j in model.junctions] + [s.name for s in model.stenoses],
                  z_cells=z_cells)


def boundary_tasks(ekind, node_ptr, node_end):
    """The kernel's boundary tasks: each port end and each node (junction or stenosis), in
    the order of their first vessel end; task k solves the ends task_end[task_ptr[k]:
    task_ptr[k+1]], of port task_node[k] = -1 or of node task_node[k].  Every end belongs
    to one task, so tasks are independent (kernel._solve_tasks), and in this order a
    contiguous range of tasks writes about the ends of a contiguous range of vessels: a
    thread's boundary states stay in the cache lines its vessels read (partition.py)."""
    tasks = [([e], -1) for e in range(len(ekind)) if ekind[e] != P.K_JUNCTION]
    tasks += [(list(node_end[a:b]), nd) for nd, (a, b) in enumerate(zip(node_ptr[:-1], node_ptr[1:]))]
    tasks.sort(key=lambda task: min(task[0]))
    flat = [e for ends, _ in tasks for e in ends]
    if sorted(flat) != list(range(len(ekind))):  # a layout bug, not a user's mistake
        raise AssertionError("vessel ends and boundary tasks do not match one to one")
    task_ptr = np.concatenate(([0], np.cumsum([len(ends) for ends, _ in tasks]))).astype(np.int64)
    task_node = np.array([nd for _, nd in tasks], dtype=np.int64)
    return task_ptr, np.array(flat, dtype=np.int64), task_node


def set_stenosis_coefficients(ep, e_up, stenosis, blood):
    """Mark end e_up as a stenosis's upstream end and store its Young-Tsai coefficients."""
    Rv, Rt = young_tsai_coefficients(stenosis.A0, stenosis.A_s, stenosis.length, blood.mu,
                                     blood.rho, stenosis.Kv, stenosis.Kt)
    ep[P.E_STEN, e_up] = 1.0
    ep[P.E_STEN_RV, e_up] = Rv
    ep[P.E_STEN_RT, e_up] = Rt
    ep[P.E_STEN_L, e_up] = young_tsai_inertance(stenosis.A0, stenosis.length, blood.rho,
                                                stenosis.Ku)


def wall_viscosity_at(vessel, z):
    """(the wall's viscous term, VISC_*; its pressure coefficient at z): the viscous part of
    the pressure is k / sqrt(A) dA/dt with k = Gamma / A0 (Kelvin-Voigt), k / A dA/dt with
    k = Gamma / sqrt(A0) = C_v rho (openBF's writer)."""
    if not vessel.is_viscoelastic():
        return K.VISC_NONE, 0.0
    Gamma, A0 = float(vessel.Gamma_at(z)), float(vessel.A0_at(z))
    if vessel.viscous_term == "openbf":
        return K.VISC_OPENBF, Gamma / np.sqrt(A0)
    return K.VISC_KELVIN_VOIGT, Gamma / A0


def probe_arrays(layout: Layout, model: Model, extra=()):
    """Interpolation stencils of the probes: two points (cell >= 0, end < 0) and a weight.

    ``extra`` adds (vessel, position) points such as each vessel's midpoint.
    """
    points = [(p.vessel, p.position) for p in model.probes] + list(extra)
    idx = np.zeros((len(points), 2), dtype=np.int64)
    w = np.zeros(len(points))
    par = np.zeros((len(points), K.N_PROBE_PAR))  # the tube law there, its viscous part
    for k, (vname, z) in enumerate(points):
        v = layout.vessel_index[vname]
        vessel = model.vessel(vname)
        n, s = layout.vn[v], layout.vstart[v]
        dz = vessel.length / n
        x = z / dz - 0.5  # fractional cell index
        if x <= 0.0:  # between the proximal boundary state and the first cell
            idx[k] = (-(2 * v) - 1, s)
            w[k] = (z / (0.5 * dz))
        elif x >= n - 1:
            idx[k] = (s + n - 1, -(2 * v + 1) - 1)
            w[k] = (z - (n - 0.5) * dz) / (0.5 * dz)
        else:
            i0 = int(np.floor(x))
            idx[k] = (s + i0, s + i0 + 1)
            w[k] = x - i0
        w[k] = min(max(w[k], 0.0), 1.0)  # a probe at z = L must not extrapolate by round-off
        m, G, A0m, _ = vessel_law(vessel, np.array([z]), model.blood.rho)
        term, visc_k = wall_viscosity_at(vessel, z)
        par[k] = (float(G[0]), float(A0m[0]), vessel.p0, float(m[0]), visc_k, term)
    return idx, w, par
