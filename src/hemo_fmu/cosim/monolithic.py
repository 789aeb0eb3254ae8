"""The monolithic reference: heart + tree + Windkessels (+ venous return) in one process.

The same models the FMUs wrap (``Simulation`` of the tree scenario, ``LeftHeart``,
``Windkessel3``, ``VenousReturn``) coupled directly, without FMI, through the
tree's Thevenin ports at every step ``dt`` of the solver (default 25 us: the
aortic bifurcation's CFL step is 26-27 us, so the kernel takes one step per
exchange there; where the CFL step is smaller, as in the circle of Willis
with 14 us, it takes two).  The 0D units receive the step-mean flows of each solver step and the
tree the 0D units' Thevenin sources at the step start, in the order tree ->
heart -> Windkessels -> venous return: the limit of the co-simulation as the
macro step shrinks to the solver's own step.

Result columns are named like the bundled systems' results.csv
(``<component>.<variable>``), sampled every ``record_dt`` (macro-step points).
"""
from __future__ import annotations

import copy
import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..lumped.heart import HeartParameters, LeftHeart
from ..lumped.windkessel import Windkessel3, WindkesselParameters
from ..model import Model
from ..simulation import Simulation


@dataclass
class MonolithicResult:
    columns: list
    data: np.ndarray
    wall_time: float
    dt: float
    steps: int
    extra: dict = field(default_factory=dict)

    @property
    def t(self):
        return self.data[:, 0]

    def __getitem__(self, name):
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"no column {name!r}; columns: {', '.join(self.columns[1:])}") from None


def tree_model_for_units(model: Model) -> Model:
    """The scenario with its external Windkessel ports turned into Thevenin ports (the 0D unit
    takes the Windkessel over), starting from rest, as the tree FMU does."""
    m = copy.deepcopy(model)
    m.run.initial = "rest"  # as the tree FMU: the heart's inflow is not known before the run
    for p in m.ports:
        if p.external and p.kind == "windkessel":
            p.kind = "thevenin"
            p.P_src = p.initial_capacitor_pressure
            p.valve = False
    return m


def windkessel_parameters(port) -> WindkesselParameters:
    """A scenario's Windkessel port as the Windkessel unit's parameters."""
    return WindkesselParameters(R1=float(port.R), R2=float(port.R2), C=float(port.C),
                                P_C0=float(port.initial_capacitor_pressure))


def run_monolithic(model: Model, t_end, heart: HeartParameters | None = None, wk_names=None,
                   wk_params=None, venous=None, venous_inlets=None, inlet="inlet", dt=2.5e-5,
                   record_dt=1.0e-3, progress=None) -> MonolithicResult:
    """Run heart + tree + Windkessels (+ venous return) coupled at every solver step.

    ``model``: the tree scenario (its external Windkessel ports become Windkessel3 units);
    ``wk_names``: {port name: component name} for the result columns (default ``wk_<port>``);
    ``wk_params``: {port name: WindkesselParameters} (default: the scenario's port values);
    ``venous``: a ``VenousReturn`` closing the loop (its inlets, in ``venous_inlets`` order of
    port names, collect the Windkessels' venous outflow; it sets the heart's P_la and the
    Windkessels' P_out).
    """
    tree_model = tree_model_for_units(model)
    sim = Simulation(tree_model)
    hp = heart if heart is not None else HeartParameters()
    lv = LeftHeart(copy.deepcopy(hp))
    wk_ports = [p for p in model.ports if p.external and p.kind == "windkessel"]
    names = wk_names or {p.name: f"wk_{p.name}" for p in wk_ports}
    wk_params = wk_params or {}
    wks = [(p.name, Windkessel3(copy.deepcopy(wk_params.get(p.name) or windkessel_parameters(p))))
           for p in wk_ports]
    if venous is not None:
        order = venous_inlets or [p.name for p in wk_ports]
        ven_index = {port: k for k, port in enumerate(order)}
        lv.P_la = venous.P_la
        for _, wk in wks:
            wk.P_out = venous.P_sv
    n_sub = int(round(record_dt / dt))
    if abs(n_sub * dt - record_dt) > 1e-12 * record_dt:
        raise ValueError(f"dt = {dt} must divide record_dt = {record_dt}")
    n_rec = int(round(t_end / record_dt))
    cols = ["t", "tree.inlet.P", "tree.inlet.Q", "tree.V_vessels", "heart.P_lv", "heart.V_lv",
            "heart.V_ao", "heart.V_mv", "heart.Q_mv"]
    for port, _ in wks:
        n = names[port]
        cols += [f"tree.{port}.P", f"tree.{port}.Q", f"{n}.P_C", f"{n}.V_ven", f"{n}.Q_ven", f"{n}.V_in"]
    if venous is not None:
        cols += ["venous.P_la", "venous.P_sv", "venous.V_total"]
    data = np.full((n_rec + 1, len(cols)), np.nan)
    ports = [inlet] + [p for p, _ in wks]
    qs = np.zeros(len(ports))
    vol0 = np.zeros(len(ports))

    def record(k):
        row = [k * record_dt, sim.port_pressure(inlet), qs[0], sim.vessel_volume(), lv.P_lv, lv.V_lv,
               lv.state.V_ao, lv.state.V_mv, lv.state.Q_mv]
        for j, (port, wk) in enumerate(wks, start=1):
            row += [sim.port_pressure(port), qs[j], wk.P_C, wk.state.V_ven, wk.state.Q_ven, wk.state.V_in]
        if venous is not None:
            row += [venous.P_la, venous.P_sv, venous.total_volume]
        data[k] = row

    record(0)
    wall0 = _time.perf_counter()
    steps0 = sim.steps
    set_thevenin, port_volume, advance = sim.set_thevenin, sim.port_volume, sim.advance
    for k in range(n_rec):
        for sub in range(n_sub):
            t = k * record_dt + sub * dt
            set_thevenin(inlet, P_src=lv.P_src, R=lv.R, open=lv.open)
            for port, wk in wks:
                set_thevenin(port, P_src=wk.P_C, R=wk.R)
            for j, port in enumerate(ports):
                vol0[j] = port_volume(port)
            t_next = k * record_dt + (sub + 1) * dt
            advance(t_next)
            for j, port in enumerate(ports):
                qs[j] = (port_volume(port) - vol0[j]) / (t_next - t)
            lv.Q_ao = qs[0]
            lv.P_ao = sim.port_pressure(inlet)
            lv.step(t_next - t)
            for j, (port, wk) in enumerate(wks, start=1):
                wk.Q = qs[j]
                wk.step(t_next - t)
            if venous is not None:
                q_ven = [0.0] * len(ven_index)
                for port, wk in wks:
                    q_ven[ven_index[port]] = wk.state.Q_ven
                venous.set_inflows(q_ven)
                venous.Q_mv = lv.state.Q_mv
                venous.step(t_next - t)
                lv.P_la = venous.P_la
                for _, wk in wks:
                    wk.P_out = venous.P_sv
        record(k + 1)
        if progress is not None and (k + 1) % max(1, n_rec // 50) == 0:
            progress(k + 1, n_rec, None)
    wall = _time.perf_counter() - wall0
    return MonolithicResult(columns=cols, data=data, wall_time=wall, dt=dt, steps=sim.steps - steps0,
                            extra={"n_cells": sim.layout.n_cells})


def stroke_volume(t, V_ao, period, t_end=None):
    """Volume ejected over the last full period ending at t_end (default: the last sample)."""
    t_end = t[-1] if t_end is None else t_end
    k1 = int(np.argmin(np.abs(t - t_end)))
    k0 = int(np.argmin(np.abs(t - (t_end - period))))
    return float(V_ao[k1] - V_ao[k0])


def rms(a, b):
    return float(math.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def run_bundled_monolithic(system_name, t_end, dt=2.5e-5, record_dt=1.0e-3, progress=None):
    """The monolithic twin of a bundled system (same scenario, heart, Windkessel and venous
    parameters as its .ssd, hemo_fmu.cosim.bundled)."""
    from ..lumped.venous_return import VenousReturn
    from ..scenario import load_scenario
    from .bundled import (bundled_system, heart_parameters, scenarios_dir, venous_parameters,
                          windkessel_values, wk_component_name)

    bs = bundled_system(system_name)
    model = load_scenario(scenarios_dir() / bs.tree_scenario)
    wk_ports = [p for p in model.ports if p.external and p.kind == "windkessel"]
    wk_params = {p.name: WindkesselParameters(**windkessel_values(p, bs)) for p in wk_ports}
    names = {p.name: wk_component_name(p.name) for p in wk_ports}
    venous = VenousReturn(venous_parameters(bs), n_inlets=len(wk_ports)) if bs.venous else None
    return run_monolithic(model, t_end, heart=heart_parameters(bs), wk_names=names, wk_params=wk_params,
                          venous=venous, dt=dt, record_dt=record_dt, progress=progress)
