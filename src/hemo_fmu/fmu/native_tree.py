"""A tree unit (TreeUnit) as the sections of a native FMU's unit file.

The arrays are the ones ``Simulation`` hands the core (network.build_layout,
network.probe_arrays, the initial state of ``Simulation.reset``, the thread partitions of
partition.py for every thread count), so the native FMU steps the very arrays the Python
package steps.  Every variable of the unit gets a *target*: what native/fmi/tree.c does
with it (the end-parameter row an input or parameter is written to, or what an output
reads), and its range.
"""
from __future__ import annotations

import numpy as np

from ..cost import MAX_STEP_SECONDS, SECONDS_PER_CELL_STEP
from ..integrators import integrator
from ..partition import task_groups, vessel_groups
from ..simulation import MAX_STEPS_PER_CALL, _STATE_ARRAYS
from .native_vars import NativeVar
from .tree_unit import TreeUnit, _probe_var, quote_identifier

MAX_THREADS = 256  # tree_unit's threads range


def tree_targets(unit: TreeUnit) -> dict:
    """{unit variable name: (target, index)} for every variable of the unit."""
    model, lay = unit.sim_model, unit.sim.layout
    out = {}
    for port in unit.ports:
        e = lay.port_end[port.name]
        if port.mode == "thevenin":
            for what in ("P_src", "R", "open"):
                out[f"{port.name}.{what}"] = (f"port.{what}", e)
        else:
            key = "Q_set" if port.mode == "flow" else "P_set"
            out[f"{port.name}.{key}"] = (f"port.{key}", e)
        out[f"{port.name}.Q"] = ("port.Q", e)
        out[f"{port.name}.P"] = ("port.P", e)
        out[f"{port.name}.P_elastic"] = ("port.P_elastic", e)
    for port in unit.base_model.ports:
        if port.external:
            continue
        e = lay.port_end[port.name]
        if port.kind == "windkessel":
            out[f"{port.name}.Q"] = ("port.Q", e)
            out[f"{port.name}.P"] = ("port.P", e)
            out[f"{port.name}.P_elastic"] = ("port.P_elastic", e)
            for what in ("P_C", "Q_ven", "R1", "R2", "C", "P_out"):
                out[f"{port.name}.{what}"] = (f"wk.{what}", e)
        elif port.kind == "thevenin":
            out[f"{port.name}.P_src"] = ("port.P_src", e)
            out[f"{port.name}.R"] = ("port.R", e)
    for k, probe in enumerate(model.probes):
        var = _probe_var(model, probe.name)
        out[f"{var}.P"] = ("probe.P", k)
        out[f"{var}.Q"] = ("probe.Q", k)
        out[f"{var}.P_elastic"] = ("probe.P_elastic", k)
    out["V_vessels"] = ("V_vessels", -1)
    out["cfl"] = ("cfl", -1)
    out["threads"] = ("threads", -1)
    out["blood.rho"] = ("blood.rho", -1)
    out["blood.mu"] = ("blood.mu", -1)
    for v, vessel in enumerate(model.vessels):
        out[f"{vessel.name}.beta_scale"] = ("vessel.beta_scale", v)
        out[f"{vessel.name}.Gamma"] = ("vessel.Gamma", v)
    for k, st in enumerate(model.stenoses):
        out[f"{st.name}.area_ratio"] = ("stenosis.area_ratio", k)
    return out


# ranges by target: (min, max, min exclusive, max exclusive); None = unbounded
_RANGES = {
    "port.R": (0.0, None, False, False), "wk.R1": (0.0, None, False, False),
    "wk.R2": (0.0, None, True, False), "wk.C": (0.0, None, True, False),
    "threads": (1, MAX_THREADS, False, False), "blood.rho": (0.0, None, True, False),
    "blood.mu": (0.0, None, False, False), "vessel.beta_scale": (0.0, None, True, False),
    "vessel.Gamma": (0.0, None, False, False), "stenosis.area_ratio": (0.0, 1.0, True, False),
}


def tree_variables(unit: TreeUnit) -> list[NativeVar]:
    """The unit's variables, in its order, with targets and ranges."""
    targets = tree_targets(unit)
    cfl_limit = integrator(unit.sim_model.run.integrator).cfl_limit
    out = []
    for var in unit.variables:
        if var.name not in targets:
            raise AssertionError(f"tree variable {var.name!r} has no native target "
                                 "(native_tree.tree_targets must know every variable)")
        target, index = targets[var.name]
        lo, hi, lo_x, hi_x = _RANGES.get(target, (None, None, False, False))
        if target == "cfl":
            lo, hi, lo_x, hi_x = 0.0, cfl_limit, True, False
        out.append(NativeVar(name=var.fmi_name, causality=var.kind, variability=var.variability,
                             type=var.type, unit=var.unit, description=var.description,
                             start=var.start, target=target, index=index, min=lo, max=hi,
                             min_exclusive=lo_x, max_exclusive=hi_x))
    return out


def tree_sections(unit: TreeUnit) -> dict:
    """The tree's own sections of the unit file (native/fmi/tree.c reads them)."""
    sim, lay = unit.sim, unit.sim.layout
    sim.reset()
    n_ends = lay.ep.shape[1]
    sizes = [lay.n_cells, lay.fp.shape[1], n_ends, lay.vn.shape[0], lay.node_ptr.shape[0] - 1,
             lay.task_node.shape[0], lay.wf_kind.shape[0], lay.probe_cells.shape[0]]
    controls = [unit._dt_per_cfl, SECONDS_PER_CELL_STEP, MAX_STEP_SECONDS,
                MAX_STEPS_PER_CALL, sim._method.code]
    # the vessel groups and boundary-task groups of every thread count (partition.py)
    group_ptr, groups_flat, tasks_flat = [0], [], []
    for threads in range(1, min(MAX_THREADS, lay.vn.shape[0]) + 1):
        groups = vessel_groups(lay.vn, threads)
        groups_flat += list(groups)
        tasks_flat += list(task_groups(lay.task_ptr, lay.task_end, groups))
        group_ptr.append(len(groups_flat))
    names = list(lay.vessel_index)
    port_of_end = [""] * n_ends
    for name, e in lay.port_end.items():
        port_of_end[e] = name
    sections = {
        "sizes": np.array(sizes, dtype=np.int64),
        "controls": np.array(controls, dtype=float),
        "cp": lay.cp, "fp": lay.fp, "ep": lay.ep, "ekind": lay.ekind, "vstart": lay.vstart,
        "vn": lay.vn, "node_ptr": lay.node_ptr, "node_end": lay.node_end,
        "task_ptr": lay.task_ptr, "task_end": lay.task_end, "task_node": lay.task_node,
        "wf_kind": lay.wf_kind, "wf_ptr": lay.wf_ptr, "wf_t": lay.wf_t, "wf_v": lay.wf_v,
        "wf_par": lay.wf_par,
        "probe_cells": lay.probe_cells, "probe_weights": lay.probe_weights,
        "probe_par": lay.probe_par, "end_visc": lay.end_visc, "z_cells": lay.z_cells,
        "group_ptr": np.array(group_ptr, dtype=np.int64),
        "group_flat": np.array(groups_flat, dtype=np.int64),
        "task_group_flat": np.array(tasks_flat, dtype=np.int64),
        "vessel_names": "\n".join(names),
        "node_names": "\n".join(lay.node_names),
        "port_names": "\n".join(port_of_end),
    }
    # the primary description: a changed blood, beta scale, wall or throat is filled from it
    # by the core (hemo_layout_fill), as TreeUnit's rebuild and tunable parameters do
    for name, value in lay.primary.arrays().items():
        sections[f"pr_{name}"] = value
    for name in _STATE_ARRAYS:
        sections[name] = np.array(getattr(sim, name), dtype=float)
    sections["ep"] = np.array(lay.ep, dtype=float)
    return sections


def tree_fields(unit: TreeUnit) -> list[NativeVar]:
    """FMI 3.0's whole-vessel fields: area, flow and elastic pressure at every cell."""
    out = []
    for v, vessel in enumerate(unit.sim_model.vessels):
        base = quote_identifier(vessel.name)
        for what, unit_name, text in (("A", "m2", "cross-sectional area"),
                                      ("Q", "m3/s", "flow"),
                                      ("P", "Pa", "elastic pressure P(A) (a viscous wall adds "
                                                  "its part at the ports and probes)")):
            out.append(NativeVar(name=f"{base}.{what}_cells", causality="output",
                                 variability="continuous", type="real", unit=unit_name,
                                 description=f"{text} at the {vessel.n_cells} cell centres of "
                                             f"vessel {vessel.name!r}, proximal to distal",
                                 target=f"field.{what}", index=v, count=vessel.n_cells))
    return out


def tree_terminals(unit: TreeUnit, variables: list[NativeVar]) -> dict:
    """{port: [its variables' FMI names]} for the ports that have variables."""
    out = {}
    names = {v.name for v in variables}
    for port in unit.base_model.ports:
        base = quote_identifier(port.name)
        members = [n for n in sorted(names) if n.startswith(base + ".")
                   and "." not in n[len(base) + 1:]]
        if members:
            out[port.name] = members
    return out


def native_tree_unit(unit: TreeUnit, identifier: str, description: str):
    """The NativeUnit of a tree (native_build writes it as an FMU)."""
    from ..progress import count
    from .native_build import NativeUnit
    model = unit.base_model
    ports = ", ".join(f"{p.name} ({p.mode})" for p in unit.ports) or "none"
    return NativeUnit(
        identifier=identifier, kind="tree", model_name=model.name, description=description,
        variables=(variables := tree_variables(unit)), sections=tree_sections(unit),
        fmi3_variables=tree_fields(unit), terminals=tree_terminals(unit, variables),
        default_experiment={"startTime": 0.0, "stopTime": float(model.run.period),
                            "stepSize": 1.0e-3},
        documentation=(f"<p>The 1D arterial network <code>{model.name}</code>: "
                       f"{count(len(model.vessels), 'vessel')}, {count(unit.sim.layout.n_cells, 'cell')}; "
                       f"external ports: {ports}. Inputs act over the next step; outputs are "
                       "step means (flows) and end-of-step values (pressures, probes). See "
                       "hemo-fmu's fmus/README.md for the port convention.</p>"))
