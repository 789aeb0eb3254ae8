"""Lay a Model out on the flat arrays the kernel steps: cells, faces, ends, nodes, probes.

In two parts.  ``PrimaryLayout`` is what Python computes from the model: the network's
structure (cell ranges, port kinds, nodes, boundary tasks, waveforms, probe stencils, the
ports' values) and its geometry sampled where the rows need it (A0, beta and Gamma at the
cells, faces and probe points; per vessel its tube law and constants, velocity profile,
dz, taper flag and viscous term; per stenosis its A0, length, Kv, Kt, Ku and upstream
end).  ``LayoutParameters`` are the numbers a tree FMU may change: rho, mu, a beta scale
and a Gamma per vessel, an area ratio per stenosis.  Every derived row (cp, fp, the ends'
tube law and stenosis rows of ep, the probes' rows) is filled from the two by the solver
core's hemo_layout_fill (native/core/layout_rows.c, through hemo_fmu.core), so the package
and a native FMU, which carries a PrimaryLayout's arrays, run one code.
"""
from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass

import numpy as np

from . import core
from . import rows as K  # the rows of the core's arrays
from . import ports as P
from .model import DISTAL, PROXIMAL, Model
from .errors import SimulationError
from .physics import TUBE_LAWS, law_parameters

_WF_KINDS = {"table": P.WF_TABLE, "half_sine": P.WF_HALF_SINE, "constant": P.WF_CONSTANT}
_VISC_TERMS = {"kelvin_voigt": K.VISC_KELVIN_VOIGT, "openbf": K.VISC_OPENBF}

_I = np.int64


@dataclass
class PrimaryLayout:
    """A network's primary description: flat float64 / int64 arrays (``arrays()``), the
    members of native/core/hemo_layout.h's hemo_primary (shapes and units there) plus the
    structure.  nv vessels, nc cells, nf = nc + nv faces, ne = 2 nv ends, ns stenoses, np
    probe points (the model's probes, then each vessel's midpoint)."""
    # per vessel [nv]
    vstart: np.ndarray       # int64: first cell
    vn: np.ndarray           # int64: cells
    law: np.ndarray          # int64: LAW_* (physics.TUBE_LAWS' index)
    tapered: np.ndarray      # int64: 1 when A0 or beta vary along the vessel
    visc_term: np.ndarray    # int64: VISC_KELVIN_VOIGT or VISC_OPENBF (a viscous wall's term)
    p0: np.ndarray           # [Pa]
    k1: np.ndarray           # Olufsen's [Pa]
    k2: np.ndarray           # [1/m]
    k3: np.ndarray           # [Pa]
    p_collapse: np.ndarray   # the power law's [Pa]
    profile: np.ndarray      # the velocity profile's gamma [-]
    dz: np.ndarray           # cell length [m]
    gamma_mid: np.ndarray    # the sampled Gamma(z) at the midpoint [Pa s m] (0: none)
    # per cell [nc] and per face [nf]: A0 [m^2], beta before its scale [Pa/m], Gamma [Pa s m]
    cell_A0: np.ndarray
    cell_beta: np.ndarray
    cell_Gamma: np.ndarray
    cell_A0_15: np.ndarray   # A0^(3/2) [m^3] (numpy's power: the taper balance's, see hemo_layout.h)
    face_A0: np.ndarray
    face_beta: np.ndarray
    face_Gamma: np.ndarray
    face_A0_15: np.ndarray
    # per stenosis [ns]
    sten_end: np.ndarray     # int64: its upstream end
    sten_A0: np.ndarray      # [m^2]
    sten_length: np.ndarray  # [m]
    sten_Kv: np.ndarray      # [-], NaN: Young-Tsai's default
    sten_Kt: np.ndarray      # [-]
    sten_Ku: np.ndarray      # [-]
    # per probe point [np]
    probe_vessel: np.ndarray   # int64
    probe_z: np.ndarray        # [m] from the vessel's proximal end
    probe_A0: np.ndarray       # [m^2]
    probe_beta: np.ndarray     # [Pa/m] before the scale
    probe_Gamma: np.ndarray    # [Pa s m]
    probe_cells: np.ndarray    # int64 [np, 2]: the stencil (>= 0 a cell, < 0 end -p-1)
    probe_weights: np.ndarray  # [np]: the second point's weight
    # the structure (what hemo_arrays takes as it is)
    end_rows: np.ndarray     # [N_END_PARAMS, ne]: the ports' rows of ep (the fill writes the rest)
    ekind: np.ndarray        # int64 [ne]: port kinds
    node_ptr: np.ndarray     # int64 [nodes + 1]
    node_end: np.ndarray     # int64
    task_ptr: np.ndarray     # int64 [tasks + 1]
    task_end: np.ndarray     # int64 [ne]
    task_node: np.ndarray    # int64 [tasks]
    wf_kind: np.ndarray      # int64 [waveforms]
    wf_ptr: np.ndarray       # int64 [waveforms + 1]
    wf_t: np.ndarray         # [s]
    wf_v: np.ndarray         # [m^3/s or Pa]
    wf_par: np.ndarray       # [waveforms, N_WF_PAR]
    z_cells: np.ndarray      # [nc]: cell centres within their vessel [m]

    def arrays(self) -> dict:
        """{name: array}: everything a native FMU needs to rebuild the layout."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_arrays(cls, arrays: dict) -> "PrimaryLayout":
        return cls(**{f.name: arrays[f.name] for f in dataclasses.fields(cls)})

    @property
    def n_model_probes(self) -> int:
        """The probe points that are the model's probes (the rest: vessel midpoints)."""
        return self.probe_vessel.shape[0] - self.vn.shape[0]

    def with_wall(self, v, vessel) -> "PrimaryLayout":
        """A copy whose vessel v has the Gamma(z) of ``vessel`` (the arrays not shared)."""
        s, n = int(self.vstart[v]), int(self.vn[v])
        cell, face, probe = self.cell_Gamma.copy(), self.face_Gamma.copy(), self.probe_Gamma.copy()
        zf, zc = _cell_points(vessel)
        cell[s:s + n] = vessel.Gamma_at(zc)
        face[s + v:s + v + n + 1] = vessel.Gamma_at(zf)
        for k in np.flatnonzero(self.probe_vessel == v):
            probe[k] = float(vessel.Gamma_at(float(self.probe_z[k])))
        mid = self.gamma_mid.copy()
        mid[v] = _midpoint_gamma(vessel)
        visc = self.visc_term.copy()
        visc[v] = _VISC_TERMS[vessel.viscous_term]
        return dataclasses.replace(self, cell_Gamma=cell, face_Gamma=face, probe_Gamma=probe,
                                   gamma_mid=mid, visc_term=visc)

    @classmethod
    def from_model(cls, model: Model) -> "PrimaryLayout":
        return _primary(model)


@dataclass
class LayoutParameters:
    """The parameters of the fill (hemo_layout_params): rho [kg/m^3], mu [Pa s], per vessel
    a beta scale [-] and Gamma [Pa s m] (0: elastic; else the primary's Gamma(z) scaled to
    have it at the midpoint, uniform if it has none), per stenosis A_s / A0."""
    rho: float
    mu: float
    beta_scale: np.ndarray
    Gamma: np.ndarray
    area_ratio: np.ndarray

    @classmethod
    def of_model(cls, model: Model) -> "LayoutParameters":
        """The model's own values (beta scale 1, its vessels' midpoint Gamma, its throats)."""
        return cls(rho=float(model.blood.rho), mu=float(model.blood.mu),
                   beta_scale=np.ones(len(model.vessels)),
                   Gamma=np.array([_midpoint_gamma(v) for v in model.vessels], dtype=float),
                   area_ratio=np.array([st.A_s / st.A0 for st in model.stenoses], dtype=float))

    def arrays(self) -> dict:
        return {"rho": self.rho, "mu": self.mu, "beta_scale": self.beta_scale,
                "Gamma": self.Gamma, "area_ratio": self.area_ratio}

    def copy(self) -> "LayoutParameters":
        return LayoutParameters(self.rho, self.mu, self.beta_scale.copy(), self.Gamma.copy(),
                                self.area_ratio.copy())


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
    # the probe points of the primary (the model's probes, then each vessel's midpoint)
    probe_cells: np.ndarray = None
    probe_weights: np.ndarray = None
    probe_par: np.ndarray = None
    end_visc: np.ndarray = None  # [2, ends]: each end's wall viscous term (VISC_*) and coefficient
    primary: PrimaryLayout = None
    params: LayoutParameters = None
    stenosis_names: list = None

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

    def refill(self):
        """Fill the derived rows again (in place) from ``primary`` and ``params``."""
        try:
            core.layout_fill(self.primary.arrays(), self.params.arrays(), self.cp, self.fp,
                             self.ep, self.probe_par, self.end_visc)
        except core.LayoutInvalid as exc:
            raise SimulationError(_named(str(exc), list(self.vessel_index),
                                         self.stenosis_names or [])) from None


_WHO = re.compile(r"^(vessel|stenosis) (\d+): ")


def _named(message, vessel_names, stenosis_names):
    """The core's 'vessel 3: ...' as 'vessel 'name': ...'."""
    m = _WHO.match(message)
    if m:
        names = vessel_names if m.group(1) == "vessel" else stenosis_names
        k = int(m.group(2))
        if k < len(names):
            return f"{m.group(1)} {names[k]!r}: " + message[m.end():]
    return message


def vessel_law(vessel, z, rho):
    """(m, G, A0^m, c0) of a vessel's tube law at the points z (physics.law_parameters)."""
    return law_parameters(vessel.law, vessel.A0_at(z), vessel.beta_at(z), rho, p0=vessel.p0,
                          k1=vessel.k1, k2=vessel.k2, k3=vessel.k3, P_collapse=vessel.P_collapse)


def _cell_points(vessel):
    """(the n + 1 faces, the n cell centres) of a vessel [m from its proximal end]."""
    zf = np.linspace(0.0, vessel.length, vessel.n_cells + 1)
    return zf, 0.5 * (zf[1:] + zf[:-1])


def _midpoint_gamma(vessel) -> float:
    """Gamma [Pa s m] at the vessel's midpoint (0 for an elastic wall)."""
    if vessel.Gamma is None:
        return 0.0
    return float(vessel.Gamma_at(np.array([0.5 * vessel.length]))[0])


def _probe_stencil(n, s, v, dz, z):
    """(the two points, the weight) of the interpolation at z in vessel v of n cells from s."""
    x = z / dz - 0.5  # fractional cell index
    if x <= 0.0:  # between the proximal boundary state and the first cell
        idx, w = (-(2 * v) - 1, s), (z / (0.5 * dz))
    elif x >= n - 1:
        idx, w = (s + n - 1, -(2 * v + 1) - 1), (z - (n - 0.5) * dz) / (0.5 * dz)
    else:
        i0 = int(np.floor(x))
        idx, w = (s + i0, s + i0 + 1), x - i0
    return idx, min(max(w, 0.0), 1.0)  # a probe at z = L must not extrapolate by round-off


def _probe_points(model, vessel_index, vstart, vn, points):
    """(vessel, A0, beta, Gamma, stencil cells, weights) of the points [(vessel, z)]."""
    k_n = len(points)
    vessel = np.zeros(k_n, dtype=_I)
    A0, beta, Gamma, w = (np.zeros(k_n) for _ in range(4))
    idx = np.zeros((k_n, 2), dtype=_I)
    for k, (vname, z) in enumerate(points):
        v = vessel_index[vname]
        vs = model.vessel(vname)
        idx[k], w[k] = _probe_stencil(vn[v], vstart[v], v, vs.length / vn[v], z)
        vessel[k] = v
        A0[k] = vs.A0_at(np.array([z]))[0]
        beta[k] = vs.beta_at(np.array([z]))[0]
        Gamma[k] = float(vs.Gamma_at(z))
    return vessel, A0, beta, Gamma, idx, w


def _primary(model: Model) -> PrimaryLayout:
    vessels = model.vessels
    vn = np.array([v.n_cells for v in vessels], dtype=_I)
    vstart = np.concatenate([[0], np.cumsum(vn)[:-1]]).astype(_I)
    vessel_index = {v.name: i for i, v in enumerate(vessels)}
    cells, faces = {"A0": [], "beta": [], "Gamma": [], "z": []}, {"A0": [], "beta": [], "Gamma": []}
    for vessel in vessels:
        zf, zc = _cell_points(vessel)
        for d, z in ((cells, zc), (faces, zf)):
            d["A0"].append(vessel.A0_at(z))
            d["beta"].append(vessel.beta_at(z))
            d["Gamma"].append(vessel.Gamma_at(z))
        cells["z"].append(zc)
    per_vessel = {name: np.array([float(getattr(v, attr)) for v in vessels], dtype=float)
                  for name, attr in (("p0", "p0"), ("k1", "k1"), ("k2", "k2"), ("k3", "k3"),
                                     ("p_collapse", "P_collapse"), ("profile", "gamma"))}

    n_ends = 2 * len(vessels)
    end_rows = np.zeros((P.N_END_PARAMS, n_ends))
    end_rows[P.E_WF] = -1.0
    end_rows[P.E_OPEN] = 1.0
    ekind = np.full(n_ends, P.K_JUNCTION, dtype=_I)
    waveforms = []
    for port in model.ports:
        e = 2 * vessel_index[port.vessel] + (1 if port.end == DISTAL else 0)
        ekind[e] = P.KIND_NAMES[port.kind]
        end_rows[P.E_R, e] = port.R
        end_rows[P.E_PS, e] = port.P_src
        end_rows[P.E_RT, e] = port.Rt
        end_rows[P.E_R2, e] = port.R2
        end_rows[P.E_C, e] = port.C
        end_rows[P.E_POUT, e] = port.P_out
        end_rows[P.E_VALVE, e] = 1.0 if port.valve else 0.0
        end_rows[P.E_OPEN, e] = 1.0 if port.open else 0.0
        end_rows[P.E_VALUE, e] = port.value
        if port.waveform is not None:
            end_rows[P.E_WF, e] = len(waveforms)
            waveforms.append(port.waveform)

    node_ptr, node_end = [0], []
    for j in list(model.junctions) + list(model.stenoses):
        for vessel_name, end in j.ends:
            node_end.append(2 * vessel_index[vessel_name] + (1 if end == DISTAL else 0))
        node_ptr.append(len(node_end))
    nj = len(model.junctions)
    sts = model.stenoses
    sten_end = np.array([node_end[node_ptr[nj + k]] for k in range(len(sts))], dtype=_I)

    points = [(p.vessel, p.position) for p in model.probes] + [(v.name, 0.5 * v.length) for v in vessels]
    pv, pA0, pbeta, pGamma, pidx, pw = _probe_points(model, vessel_index, vstart, vn, points)
    wf_kind, wf_ptr, wf_t, wf_v, wf_par = _waveform_arrays(waveforms)
    task_ptr, task_end, task_node = boundary_tasks(ekind, node_ptr, node_end)
    return PrimaryLayout(
        vstart=vstart, vn=vn,
        law=np.array([_law_code(v) for v in vessels], dtype=_I),
        tapered=np.array([1 if v.is_tapered() else 0 for v in vessels], dtype=_I),
        visc_term=np.array([_VISC_TERMS[v.viscous_term] for v in vessels], dtype=_I),
        dz=np.array([v.length / v.n_cells for v in vessels], dtype=float),
        gamma_mid=np.array([_midpoint_gamma(v) for v in vessels], dtype=float),
        **per_vessel,
        **{f"cell_{k}": _cat(cells[k]) for k in ("A0", "beta", "Gamma")},
        **{f"face_{k}": _cat(faces[k]) for k in ("A0", "beta", "Gamma")},
        cell_A0_15=_cat(cells["A0"]) ** 1.5, face_A0_15=_cat(faces["A0"]) ** 1.5,
        sten_end=sten_end,
        sten_A0=np.array([st.A0 for st in sts], dtype=float),
        sten_length=np.array([st.length for st in sts], dtype=float),
        sten_Kv=np.array([np.nan if st.Kv is None else st.Kv for st in sts], dtype=float),
        sten_Kt=np.array([st.Kt for st in sts], dtype=float),
        sten_Ku=np.array([st.Ku for st in sts], dtype=float),
        probe_vessel=pv, probe_z=np.array([z for _, z in points], dtype=float),
        probe_A0=pA0, probe_beta=pbeta, probe_Gamma=pGamma,
        probe_cells=pidx, probe_weights=pw,
        end_rows=end_rows, ekind=ekind,
        node_ptr=np.array(node_ptr, dtype=_I),
        node_end=np.array(node_end if node_end else [0], dtype=_I),
        task_ptr=task_ptr, task_end=task_end, task_node=task_node,
        wf_kind=wf_kind, wf_ptr=wf_ptr, wf_t=wf_t, wf_v=wf_v, wf_par=wf_par,
        z_cells=_cat(cells["z"]))


def _cat(parts):
    return np.ascontiguousarray(np.concatenate(parts), dtype=float) if parts else np.zeros(0)


def _law_code(vessel):
    if vessel.law not in TUBE_LAWS:
        raise SimulationError(f"vessel {vessel.name!r}: unknown tube law {vessel.law!r}: use one "
                              f"of {', '.join(TUBE_LAWS)}")
    return TUBE_LAWS.index(vessel.law)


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


def build_layout(model: Model, params: LayoutParameters | None = None,
                 primary: PrimaryLayout | None = None) -> Layout:
    """The layout of a model: its primary description (``primary``, else the model's) with
    the rows filled by the core from ``params`` (else the model's own values)."""
    primary = _primary(model) if primary is None else primary
    params = LayoutParameters.of_model(model) if params is None else params.copy()
    n_cells, n_vessels = primary.cell_A0.shape[0], primary.vn.shape[0]
    lay = Layout(cp=np.zeros((K.N_CELL_PARAMS, n_cells)),
                 fp=np.zeros((K.N_FACE_PARAMS, n_cells + n_vessels)),
                 ep=primary.end_rows.copy(), ekind=primary.ekind, vstart=primary.vstart,
                 vn=primary.vn, node_ptr=primary.node_ptr, node_end=primary.node_end,
                 task_ptr=primary.task_ptr, task_end=primary.task_end,
                 task_node=primary.task_node, wf_kind=primary.wf_kind, wf_ptr=primary.wf_ptr,
                 wf_t=primary.wf_t, wf_v=primary.wf_v, wf_par=primary.wf_par,
                 vessel_index={v.name: i for i, v in enumerate(model.vessels)},
                 port_end={p.name: 2 * [v.name for v in model.vessels].index(p.vessel)
                           + (1 if p.end == DISTAL else 0) for p in model.ports},
                 node_names=[j.name for j in model.junctions] + [s.name for s in model.stenoses],
                 z_cells=primary.z_cells, probe_cells=primary.probe_cells,
                 probe_weights=primary.probe_weights,
                 probe_par=np.zeros((primary.probe_vessel.shape[0], K.N_PROBE_PAR)),
                 end_visc=np.zeros((2, 2 * n_vessels)), primary=primary, params=params,
                 stenosis_names=[s.name for s in model.stenoses])
    lay.refill()
    return lay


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


def probe_arrays(layout: Layout, model: Model, extra=()):
    """Interpolation stencils of the probes: two points (cell >= 0, end < 0), a weight, and
    the probe's rows (PR_*: the tube law there and its wall's viscous part, filled by the
    core from the layout's parameters).

    ``extra`` adds (vessel, position) points such as each vessel's midpoint.
    """
    points = [(p.vessel, p.position) for p in model.probes] + list(extra)
    vessel, A0, beta, Gamma, idx, w = _probe_points(model, layout.vessel_index, layout.vstart,
                                                    layout.vn, points)
    # the points are the model's (its beta and Gamma as they are now): so are the vessels'
    # laws and walls and the parameters the core fills their rows with
    try:
        par = core.layout_probe_rows(_primary(model).arrays(),
                                     LayoutParameters.of_model(model).arrays(), vessel, A0,
                                     beta, Gamma)
    except core.LayoutInvalid as exc:
        raise SimulationError(_named(str(exc), list(layout.vessel_index),
                                     layout.stenosis_names or [])) from None
    return idx, w, par
