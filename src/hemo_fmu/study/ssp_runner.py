"""The SSP runner: a study whose base is an SSP system (.ssd), run by the co-simulation master.

Parameters (``[[parameters]] type = ...``) of an SSP base:

* ``"<component>.<parameter>"``: an FMU parameter (causality ``parameter``,
  variability ``fixed`` or ``tunable``, Real or Integer) of the component(s)
  named; the component part may be a glob pattern (``"wk_*.R2"`` sets R2 of
  every Windkessel to the same value).  ``heart.<parameter>`` (``heart.E_max``,
  ``heart.R_av``, ``heart.period``, ...) is the case of the component named
  ``heart``.  The parameter name is everything after the first dot, so FMU
  parameters with dots work too (``tree.aorta.beta_scale``).
* ``"R1"``, ``"R2"``, ``"C"`` with ``ports = [...]`` (glob patterns, default
  every port): as in scenario studies, the Windkessel parameter of the
  component that feeds the tree's port (the component whose output drives
  ``tree.<port>.P_src``).

``mode = "scale"`` (default) multiplies the base value (the system's binding,
else the FMU's start value) by the sample's factor (finite, > 0);
``mode = "value"`` sets the SI value.  Values are applied as one more
ParameterBinding of the component on a copy of the validated system (later
bindings win; the master sets them before initialization): no file is written.

Period and cycles: a sample runs ``[run] max_cycles`` periods (default: the
system's own length, stopTime / period).  The period is the master
annotation's ``period`` or, when the study varies ``heart.period`` or the
annotation has none, the heart's ``period`` parameter; varying
``heart.period`` also sets the ``period`` of the other components that bind
one (the venous return of closed_loop) and the master's period.  The last
cycle is resampled uniformly at the output interval; ``converged`` is the
maximum over the probes of the RMS difference between the last two cycles'
pressures < ``[run] tolerance`` (mmHg, default 1.0 as for scenarios).

Probes: the tree component's (``tree``) probe outputs ``<probe>.P`` /
``<probe>.Q`` (a probe named like a port is ``probe.<name>`` in the FMU and
``<name>`` in the study).  A is not an output of the tree FMU: it is NaN.
PWV pairs need an explicit ``distance`` (the runner has no geometry).

Each sample instantiates the FMUs, runs, and frees them (``run_cosim`` frees
them in a ``finally``); the runner holds only the validated description of
the system (picklable, no FMU instance), so it ships to Dask workers.
"""
from __future__ import annotations

import copy
import fnmatch
import hashlib
import math
from pathlib import Path

import numpy as np

from ..errors import SimulationError
from .base import Runner, SampleOutput
from .spec import INFLOW_TYPES, PORT_TYPES, VESSEL_TYPES, ParameterError, StudyError
from ..units import MMHG

PORT_PARAMETER_TYPES = ("R1", "R2", "C")
DEFAULT_TOLERANCE_MMHG = 1.0  # model.RunControls.tolerance_mmHg


def _sha256(path, chunk=1 << 20):
    """SHA-256 of a file read in chunks (an FMU may be large: never read whole)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(chunk), b""):
            h.update(block)
    return h.digest()


class _Described:
    """What check_experiment reads of a ValidatedSystem: its system."""

    def __init__(self, system):
        self.system = system


def _split(ptype):
    comp, _, name = ptype.partition(".")
    return comp, name


class SSPRunner(Runner):
    """An SSP system (.ssd) run by the co-simulation master for each sample."""
    kind = "ssp"

    def __init__(self, study, system=None, tree="tree"):
        from ..cosim.validate import load_system
        self.study = study
        self.vsys = system if system is not None else load_system(study.base)
        s = self.vsys.system
        src = study.source
        for key in ("cfl", "output_dt", "cell_size", "initial"):
            if key in study.run:
                raise StudyError(src, f"run.{key}", "is a control of network scenarios; an SSP system's "
                                 "step and output interval are its master settings",
                                 "remove it (vary e.g. tree.cfl as a parameter, or edit the system)")
        self.tolerance = float(study.run.get("tolerance", DEFAULT_TOLERANCE_MMHG))
        names = [c.name for c in s.components]
        if tree not in names:
            raise StudyError(study.base, "components", f"the system has no component named {tree!r} "
                             "whose probes a study measures", f"name the 1D tree component {tree!r}")
        self.tree = tree
        tvars = self.vsys.variables[tree]
        outs = {n for n, v in tvars.items() if v.causality == "output"}
        self.port_names = [n[:-len(".P_src")] for n, v in tvars.items()
                           if v.causality == "input" and n.endswith(".P_src")]
        self.probe_vars = [n[:-2] for n in tvars if n.endswith(".P") and n in outs
                           and f"{n[:-2]}.Q" in outs and n[:-2] not in self.port_names]
        self.probe_names = [v[len("probe."):] if v.startswith("probe.") else v for v in self.probe_vars]
        if not self.probe_names:
            raise StudyError(study.base, f"component {tree!r}", "the tree FMU has no probe outputs",
                             "add [[probes]] to the tree's scenario and rebuild its FMU")
        for k, q in enumerate(study.pwv):
            for key, name in (("from", q.start), ("to", q.end)):
                if name not in self.probe_names:
                    raise StudyError(src, f"pwv[{k}].{key}", f"unknown probe {name!r}",
                                     f"use one of: {', '.join(self.probe_names)}")
            if q.distance is None:
                raise StudyError(src, f"pwv[{k}].distance", "an SSP system has no vessel geometry "
                                 "for the path length", "give distance = <m> of the pair")
        self.targets = self._resolve_targets()
        self.varies_period = any(c == "heart" and n == "period" for tg in self.targets.values()
                                 for c, n in tg)
        self.base_period = self._period(s)
        span = s.stop_time - s.start_time
        self.cycles = int(study.run.get("max_cycles", max(1, round(span / self.base_period))))
        self._check_length(s)

    def _check_length(self, s):
        """The base run of ``cycles`` periods is costed as `hemo-fmu cosim` costs a system
        (``max_cycles = 1e9`` is refused here, before any cluster starts)."""
        from ..cosim.errors import SSPError
        from ..cosim.run import check_experiment
        base = copy.copy(s)  # shallow: only the stop time differs
        base.stop_time = s.start_time + self.cycles * self.base_period
        try:
            check_experiment(_Described(base), None)
        except SSPError as exc:
            field = "run.max_cycles" if "max_cycles" in self.study.run else "study.base"
            raise StudyError(self.study.source, field, f"{self.cycles} cycles of {self.base_period:g} s: "
                             f"{exc.problem}", "give fewer max_cycles (or a larger master step)") from None

    # ------------------------------------------------------------------ setup
    def _settable(self, comp, name):
        var = self.vsys.variables[comp].get(name)
        return (var is not None and var.causality == "parameter" and var.variability in ("fixed", "tunable")
                and var.type in ("Real", "Integer"))

    def _resolve_targets(self):
        study, s = self.study, self.vsys.system
        comps = [c.name for c in s.components]
        targets = {}
        for p in study.parameters:
            fld = f"{p.field}.type"
            if p.type in PORT_PARAMETER_TYPES:
                feeders = {c.end_connector[:-len(".P_src")]: c.start_element for c in s.connections
                           if c.end_element == self.tree and c.end_connector.endswith(".P_src")}
                usable = [n for n in self.port_names if n in feeders and self._settable(feeders[n], p.type)]
                pats = p.ports or ["*"]
                names = [n for n in usable if any(fnmatch.fnmatchcase(n, q) for q in pats)]
                if not names:
                    raise StudyError(study.source, f"{p.field}.ports", f"no port of the tree matches "
                                     f"{pats} with a component that has a parameter {p.type}",
                                     f"choose among: {', '.join(usable) or 'none'}")
                targets[p.name] = [(feeders[n], p.type) for n in names]
                continue
            if p.type in VESSEL_TYPES + PORT_TYPES + INFLOW_TYPES or "." not in p.type:
                raise StudyError(study.source, fld, f"{p.type!r} is a network-scenario parameter; the "
                                 f"base {study.base.name} is an SSP system",
                                 'vary FMU parameters: type = "<component>.<parameter>" (e.g. '
                                 '"heart.E_max", "wk_*.R2"), or R1 / R2 / C with ports')
            if p.ports is not None:
                raise StudyError(study.source, f"{p.field}.ports", f"{p.type} names its component(s)",
                                 "remove ports")
            pat, name = _split(p.type)
            matched = [c for c in comps if fnmatch.fnmatchcase(c, pat)]
            if not matched:
                raise StudyError(study.source, fld, f"no component matches {pat!r}",
                                 f"use one of: {', '.join(comps)}")
            for c in matched:
                if not self._settable(c, name):
                    ok = [n for n in self.vsys.variables[c] if self._settable(c, n)]
                    raise StudyError(study.source, fld, f"component {c!r} has no settable Real or "
                                     f"Integer parameter {name!r}", f"use one of: {', '.join(ok) or 'none'}")
            targets[p.name] = [(c, name) for c in matched]
        return targets

    def base_value(self, comp, name, system=None):
        """The value a parameter has in the (base) system: its last binding, else the FMU start."""
        s = system if system is not None else self.vsys.system
        value = None
        for q in s.component(comp).parameter_values():
            if q.name == name:
                value = q.value
        if value is None:
            start = self.vsys.variables[comp][name].start
            value = None if start is None else float(start)
        return value

    def _period(self, s):
        heart = s.component("heart")
        hp = None
        if heart is not None and "period" in self.vsys.variables["heart"]:
            hp = self.base_value("heart", "period", s)
        if self.varies_period or s.master.period is None:
            if hp is None or not hp > 0:
                raise StudyError(self.study.base, "master period", "the system gives no heart period",
                                 'add period="..." to the hemo:Master annotation')
            return float(hp)
        return float(s.master.period)

    # ------------------------------------------------------------------ samples
    def system_for(self, values):
        """The ValidatedSystem of one sample: a copy of the base with the values bound."""
        from ..cosim.ssp import Parameter, ParameterBinding
        from ..cosim.validate import ValidatedSystem
        s = copy.deepcopy(self.vsys.system)
        overrides = {}
        for p in self.study.parameters:
            v = values[p.name]
            try:
                v = float(v)
            except (TypeError, ValueError):
                raise ParameterError(f"{p.name} = {v!r} is not a number") from None
            if not math.isfinite(v) or (p.mode == "scale" and v <= 0):
                raise ParameterError(f"{p.name} = {v!r}: " + ("a scale factor must be a finite number > 0"
                                                              if p.mode == "scale" else "not a finite number"))
            for comp, name in self.targets[p.name]:
                if p.mode == "scale":
                    base = self.base_value(comp, name)
                    if base is None:
                        raise ParameterError(f"{p.name}: {comp}.{name} has no base value to scale")
                    value = v * float(base)
                else:
                    value = v
                overrides[(comp, name)] = value
        T = self.base_period
        if self.varies_period:
            T = float(overrides[("heart", "period")])
            for c in s.components:
                if c.name != "heart" and (c.name, "period") not in overrides and \
                        any(q.name == "period" for q in c.parameter_values()):
                    overrides[(c.name, "period")] = T
            s.master.period = T
        by_comp = {}
        for (comp, name), value in overrides.items():
            var = self.vsys.variables[comp][name]
            if var.type == "Integer":
                if value != round(value):
                    raise ParameterError(f"{comp}.{name} = {value!r} is not an integer")
                value = int(round(value))
            by_comp.setdefault(comp, []).append(Parameter(name, var.type, value))
        for comp, params in by_comp.items():
            s.component(comp).bindings.append(ParameterBinding(params, name="study"))
        h = s.master.step_size
        s.stop_time = s.start_time + max(1, int(round(self.cycles * T / h))) * h
        rec = s.master.record
        for var in self.probe_vars:
            for q in ("P", "Q"):
                if f"{self.tree}.{var}.{q}" not in rec:
                    rec.append(f"{self.tree}.{var}.{q}")
        vs = self.vsys
        return ValidatedSystem(system=s, descriptions=vs.descriptions, variables=vs.variables,
                               inputs=vs.inputs, order=vs.order), T

    def run_sample(self, values):
        from ..cosim.errors import CosimError, FMUFailure
        from ..cosim.run import run_cosim
        from ..cosim.errors import SSPError
        from ..cosim.run import check_experiment
        vsys, T = self.system_for(values)
        try:  # a sample over budget (heart.period = 1e9 s) fails by itself, with the estimate
            check_experiment(vsys, None)
        except SSPError as exc:
            raise ParameterError(f"not run, over budget: {exc.where}: {exc.problem}. Fix: {exc.fix}") from None
        try:
            result = run_cosim(None, None, system=vsys)
        except FMUFailure as exc:
            raise SimulationError(str(exc), getattr(exc, "time", None)) from None
        except CosimError as exc:
            raise SimulationError(str(exc)) from None
        return self.last_cycle(result, T, vsys.system.master)

    def last_cycle(self, result, T, ms):
        """SampleOutput of a run: the last period resampled uniformly at the output interval."""
        t = result.t
        dt = ms.output_interval or ms.step_size
        n = max(4, int(round(T / dt)))
        t_end = float(t[-1])
        cycles = int(round((t_end - float(t[0])) / T))
        grid = t_end - T + np.arange(n + 1) * (T / n)
        grid[-1] = t_end
        cols = [f"{self.tree}.{v}" for v in self.probe_vars]
        P = np.column_stack([np.interp(grid, t, result[c + ".P"]) for c in cols])
        Q = np.column_stack([np.interp(grid, t, result[c + ".Q"]) for c in cols])
        diff = None
        if cycles >= 2:
            prev = np.column_stack([np.interp(grid - T, t, result[c + ".P"]) for c in cols])
            diff = float(np.max(np.sqrt(np.mean((P[:n] - prev[:n]) ** 2, axis=0))) / MMHG)
        if not (np.all(np.isfinite(P)) and np.all(np.isfinite(Q))):
            raise SimulationError("the co-simulation produced non-finite probe values")
        return SampleOutput(times=grid - grid[0], P=P, Q=Q, A=np.full_like(P, np.nan),
                            converged=diff is not None and diff < self.tolerance, cycles=cycles,
                            cycle_difference_mmHg=diff, distance=None)

    # ------------------------------------------------------------------ manifest
    def identity(self):
        """SHA-256 of every FMU (and .ssv parameter file) the system uses."""
        parts = []
        s = self.vsys.system
        for c in s.components:
            path = Path(c.path) if c.path is not None else Path(c.source)
            parts.append(c.name.encode() + _sha256(path))
            base_dir = Path(s.source).parent if s.source is not None else Path(".")
            for b in c.bindings:
                if b.source:
                    parts.append(_sha256(base_dir / b.source))
        return b"".join(parts)

    def describe(self):
        s = self.vsys.system
        return {"kind": self.kind, "base": str(self.study.base), "system": s.name,
                "probes": list(self.probe_names), "components": [c.name for c in s.components],
                "period_s": self.base_period, "cycles": self.cycles,
                "targets": {k: [f"{c}.{n}" for c, n in v] for k, v in self.targets.items()}}
