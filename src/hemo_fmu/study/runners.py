"""Runners: what a study samples.  A runner turns parameter values into one periodic run.

The study machinery (sampling, Dask, storage, features, indices) talks to a
runner only through the small interface of ``Runner`` (base.py):

* ``probe_names``: the probes whose last cycle each sample returns;
* ``run_sample(values) -> SampleOutput``: apply the values to a copy of the
  base and run it to its periodic state; raise ``SimulationError`` (the
  physics failed) or ``ParameterError`` (values that cannot be applied);
* ``describe()``: a small dict for the results' manifest;
* ``identity()``: bytes of the base's data beyond its main file (inflow tables,
  later the FMUs of an SSP system), part of the results' fingerprint.

A runner is built once in the driver (where the study file is read and
checked) and shipped to the workers by pickling, so it must not hold open
files or compiled state; the scenario runner holds the base Model itself, so
workers need no access to the scenario files.

``ScenarioRunner`` runs network models (TOML scenarios, openBF YAML models) with ``Simulation``;
``ssp_runner.SSPRunner`` runs SSP systems (.ssd) with the cosim master and
accepts ``heart.*`` and ``<component>.<parameter>`` parameters.
"""
from __future__ import annotations

import math
import numpy as np

from ..cost import check_run_cost
from ..errors import ScenarioError
from ..model import DISTAL, PROXIMAL
from .apply import apply_parameters, apply_run_overrides, resolve_targets
from .base import Runner, SampleOutput
from .spec import ParameterError, StudyError

# the [run] override that decides each field of check_run_cost's errors
_OVERRIDE_OF = {"vessels": "cell_size", "run.max_cycles": "max_cycles", "run.output_dt": "output_dt"}


def check_base_cost(study, model):
    """The base with the study's [run] overrides is costed as ``hemo-fmu run`` costs a
    scenario, before any cluster starts: ``cell_size = 1e-10`` or ``max_cycles = 1e9`` is
    refused with the estimate, naming the override."""
    try:
        check_run_cost(model, study.source)
    except ScenarioError as exc:
        key = _OVERRIDE_OF.get(exc.field.split("[")[0])
        overridden = key in study.run
        field = f"run.{key}" if overridden else exc.field
        source = study.source if overridden else study.base
        problem = f"with the study's [run] overrides, {exc.problem}" if overridden else exc.problem
        raise StudyError(source, field, problem, exc.fix) from None


def check_sample_cost(model):
    """One sample is costed before it runs: a sample over budget (a stiffness scale of 1e300
    makes the time step vanish) is refused by itself, with the estimate; the study goes on."""
    try:
        return check_run_cost(model, "sample")
    except ScenarioError as exc:
        raise ParameterError(f"not run, over budget: {exc.field}: {exc.problem}. Fix: {exc.fix}") from None


class ScenarioRunner(Runner):
    """A network model (a TOML scenario or an openBF YAML model, ``load_model``) run to
    periodic state by ``Simulation`` for each sample."""
    kind = "scenario"

    def __init__(self, study, model=None):
        from ..load import load_model
        self.study = study
        base = model if model is not None else load_model(study.base, "a study's base")
        self.model = apply_run_overrides(base, study.run)
        if self.model.run.end_time is not None:
            raise StudyError(study.base, "run.end_time", "the base scenario is a transient run of fixed length",
                             "a study samples periodic states: give the base run.period and max_cycles "
                             "instead of end_time")
        from ..integrators import cfl_fix, cfl_problem
        ctl = self.model.run
        problem = cfl_problem(ctl.integrator, ctl.cfl)
        if problem:
            raise StudyError(study.source, "run.cfl", problem, cfl_fix(ctl.integrator))
        check_base_cost(study, self.model)
        if not self.model.probes:
            raise StudyError(study.base, "probes", "the base scenario has no probes",
                             "add [[probes]] where the study should measure the features")
        self.targets = resolve_targets(study, self.model)
        self.probe_names = [p.name for p in self.model.probes]
        for k, q in enumerate(study.pwv):
            for key, name in (("from", q.start), ("to", q.end)):
                if name not in self.probe_names:
                    raise StudyError(study.source, f"pwv[{k}].{key}", f"unknown probe {name!r}",
                                     f"use one of: {', '.join(self.probe_names)}")

    def model_for(self, values):
        """The Model of one sample (the base with the run overrides and the values applied)."""
        return apply_parameters(self.model, self.study, self.targets, values)

    def run_sample(self, values):
        from ..simulation import Simulation
        model = self.model_for(values)
        check_sample_cost(model)
        result = Simulation(model).run()
        S = result.samples
        return SampleOutput(times=result.times - result.times[0], P=S[:, :, 0], Q=S[:, :, 1],
                            A=S[:, :, 2], converged=bool(result.converged), cycles=int(result.cycles),
                            cycle_difference_mmHg=result.cycle_difference_mmHg,
                            distance=lambda a, b: probe_distance(model, a, b))

    def identity(self):
        """The waveform tables the scenario read (inflow files)."""
        parts = []
        for port in self.model.ports:
            wf = port.waveform
            if wf is not None and wf.times is not None:
                parts += [np.ascontiguousarray(wf.times, dtype=float).tobytes(),
                          np.ascontiguousarray(wf.values, dtype=float).tobytes()]
        return b"".join(parts)

    def __getstate__(self):
        # sent to Dask workers as data: the Model as its to_dict(), not pickled objects
        return {**self.__dict__, "model": self.model.to_dict()}

    def __setstate__(self, state):
        from ..model import Model
        self.__dict__.update(state, model=Model.from_dict(state["model"]))

    def describe(self):
        return {"kind": self.kind, "base": str(self.study.base), "model": self.model.name,
                "probes": list(self.probe_names), "vessels": [v.name for v in self.model.vessels],
                "ports": [p.name for p in self.model.ports]}


def make_runner(study) -> Runner:
    if study.runner == "ssp":
        from .ssp_runner import SSPRunner
        return SSPRunner(study)
    for p in study.parameters:
        if "." in p.type and not p.type.startswith("heart."):
            raise StudyError(study.source, f"{p.field}.type", f"{p.type!r} is an FMU parameter and the base "
                             f"{study.base.name} is a network scenario", "vary it in a study whose base "
                             "is an SSP system (.ssd), or remove this parameter")
    return ScenarioRunner(study)


def probe_distance(model, a, b):
    """Shortest path length [m] along the vessels between probes a and b of a model.

    The network is a graph whose nodes are vessel ends (the ends of one
    junction are one node) and whose edges are vessels weighted by length.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra
    index = {v.name: i for i, v in enumerate(model.vessels)}
    parent = list(range(2 * len(model.vessels)))

    def node(vessel, end):
        n = 2 * index[vessel] + (1 if end == DISTAL else 0)
        while parent[n] != n:
            n = parent[n]
        return n

    for j in model.junctions:
        first = node(*j.ends[0])
        for end in j.ends[1:]:
            parent[node(*end)] = first
    weights = {}
    for v in model.vessels:
        key = tuple(sorted((node(v.name, PROXIMAL), node(v.name, DISTAL))))
        weights[key] = min(weights.get(key, math.inf), v.length)
    rows, cols, w = [], [], []
    for (i, j), length in weights.items():
        if i != j:
            rows += [i, j]
            cols += [j, i]
            w += [length, length]
    n = len(parent)
    D = dijkstra(csr_matrix((w, (rows, cols)), shape=(n, n))) if w else np.full((n, n), np.inf)
    np.fill_diagonal(D, 0.0)
    probes = {p.name: p for p in model.probes}
    pa, pb = probes[a], probes[b]
    La, Lb = model.vessel(pa.vessel).length, model.vessel(pb.vessel).length
    best = abs(pa.position - pb.position) if pa.vessel == pb.vessel else math.inf
    for ea, da in ((PROXIMAL, pa.position), (DISTAL, La - pa.position)):
        for eb, db in ((PROXIMAL, pb.position), (DISTAL, Lb - pb.position)):
            best = min(best, da + D[node(pa.vessel, ea), node(pb.vessel, eb)] + db)
    return float(best)
