"""A network scenario as a co-simulation unit: the tree FMU's semantics, without FMI.

``TreeUnit`` is what the tree FMU's slave wraps, and what an in-process
reference (the monolithic side of a co-simulation check) drives directly, so
both paths run one code.  It translates named inputs/outputs into the
``Simulation`` API and nothing else: no numerics live here.

Ports the scenario marks ``external = true`` become the unit's ports:

* ``thevenin``: inputs ``<port>.P_src`` [Pa], ``<port>.R`` [Pa s m^-3],
  ``<port>.open`` (bool); the law P(A) + sign R Q = P_src is solved with the
  outgoing characteristic at every internal step (ports.py).
* ``windkessel``: the Windkessel moves out of the tree (into a Windkessel
  FMU); the end becomes a Thevenin port with start values R = R1 and
  P_src = P_C0, so the same scenario runs standalone (``hemo-fmu run``) and
  as an FMU.
* ``flow`` / ``pressure``: input ``<port>.Q_set`` [m^3/s] / ``<port>.P_set`` [Pa]
  (any waveform of the scenario is dropped; the input drives the port).

Every external port has outputs ``<port>.Q`` [m^3/s], the step-mean flow in the
vessel's direction (volume passed during the step / step size), and
``<port>.P`` [Pa], the port pressure at the end of the step.  Internal
Windkessel ports report ``<port>.Q``, ``<port>.P``, ``<port>.P_C`` and
``<port>.Q_ven`` (step-mean venous outflow).  Probes report ``<probe>.P`` and
``<probe>.Q`` at the end of the step (a probe whose name is also a port's gets
the prefix ``probe.``).  ``V_vessels`` [m^3] is the blood volume in the vessels.

Parameters: ``cfl``, ``threads``, the internal ports' Windkessel (``R1``, ``R2``, ``C``,
``P_out``) and Thevenin (``P_src``, ``R``) values, every vessel's Kelvin-Voigt wall
coefficient ``<vessel>.Gamma`` [Pa s m] (0 = elastic; a tapered Gamma(z) of the scenario
is scaled so that its midpoint value is the one set, a uniform one is replaced) and every
stenosis's ``<stenosis>.area_ratio`` (A_s / A0, in (0, 1]) are tunable (they act from
the next step on); ``blood.rho``, ``blood.mu`` and ``<vessel>.beta_scale`` are
structural ("fixed") and rebuild the network when changed before the run.
"""
from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field

import numpy as np

from ..cost import rest_time_step, tree_step_problem
from ..errors import SimulationError
from ..model import Model
from ..network import LayoutParameters, PrimaryLayout
from ..profiles import Linear
from ..integrators import cfl_problem
from ..rows import SMP_P, SMP_P_ELASTIC, SMP_Q
from ..simulation import Simulation

EXTERNAL_KINDS = ("thevenin", "windkessel", "flow", "pressure")
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_RESERVED_PREFIXES = ("probe", "blood")


def quote_identifier(part: str) -> str:
    """An FMI 2.0 structured-name identifier: the part itself, or a quoted Q-name."""
    if _IDENT.fullmatch(part):
        return part
    return "'" + part.replace("\\", "\\\\").replace("'", "\\'") + "'"


def fmi_structured_name(name: str) -> str:
    """Unit variable name -> FMI name.  The last part is ours (P_src, Q, ...), and so are the
    prefixes ``probe.`` and ``blood.``; what lies between is a user's name, quoted if needed."""
    head, _, suffix = name.rpartition(".")
    if not head:
        return name
    if head in _RESERVED_PREFIXES:
        return f"{head}.{suffix}"
    if head.startswith("probe."):
        return f"probe.{quote_identifier(head[len('probe.'):])}.{suffix}"
    return f"{quote_identifier(head)}.{suffix}"


@dataclass
class Var:
    """One named scalar of the unit: what it is, its unit, and where it lives."""
    name: str
    kind: str  # "input" | "output" | "parameter"
    type: str  # "real" | "int" | "bool"
    unit: str
    description: str
    variability: str = "continuous"  # parameters: "fixed" | "tunable"; bool inputs: "discrete"
    start: float | bool = 0.0
    fmi_name: str = ""  # the FMI structured name (user-given parts quoted when not identifiers)

    def __post_init__(self):
        if not self.fmi_name:
            self.fmi_name = fmi_structured_name(self.name)


@dataclass
class ExternalPort:
    name: str
    mode: str  # "thevenin" | "flow" | "pressure"
    origin: str  # the scenario's port type


@dataclass
class TreeUnit:
    """See the module docstring.  ``model`` is left untouched (the unit works on a copy)."""
    model: Model
    fixed: dict = field(default_factory=dict)

    def __post_init__(self):
        self.base_model = self.model
        self.ports, self.variables = _interface(self.base_model)
        self._vars = {v.name: v for v in self.variables}
        self._pending = set()
        self._defaults_fixed = {v.name: v.start for v in self.variables if v.variability == "fixed"}
        unknown = set(self.fixed) - set(self._defaults_fixed)
        if unknown:
            raise ValueError(f"unknown structural parameter(s) {sorted(unknown)}; known: "
                             f"{sorted(self._defaults_fixed)}")
        self.values = {v.name: v.start for v in self.variables}
        self.values.update(self.fixed)
        self._primary = None
        self._build()

    # ------------------------------------------------------------------ building
    def _build(self):
        """(Re)build the Simulation from the base model, the port conversions and the fixed values."""
        model = _prepared_model(self.base_model, self.ports)
        if self._primary is None:  # the layout's primary description: the same every rebuild
            self._primary = PrimaryLayout.from_model(model)
            self._base_parameters = LayoutParameters.of_model(model)
        params = self._base_parameters.copy()
        params.rho = model.blood.rho = float(self.values["blood.rho"])
        params.mu = model.blood.mu = float(self.values["blood.mu"])
        for k, v in enumerate(model.vessels):
            scale = float(self.values[f"{v.name}.beta_scale"])
            if not (math.isfinite(scale) and scale > 0.0):
                raise ValueError(f"{v.name}.beta_scale = {scale!r} must be a positive number")
            params.beta_scale[k] = scale
            if scale != 1.0:  # the model says what the rows hold (rest_time_step, steady.py)
                v.beta = v.beta.scaled(scale)
        if not (model.blood.rho > 0.0 and model.blood.mu >= 0.0):
            raise ValueError(f"blood.rho = {model.blood.rho!r} must be > 0 and blood.mu = "
                             f"{model.blood.mu!r} >= 0")
        self.sim_model = model
        # the CFL step at rest per unit of cfl (cfl is tunable): what a step costs
        self._dt_per_cfl = rest_time_step(model)[0] / model.run.cfl
        # the rows: the core's fill of the primary description with these parameters (the
        # tunable Gamma and area_ratio values follow below, as they do between steps)
        self.sim = Simulation(model, parameters=params, primary=self._primary)
        self._built_fixed = self._fixed_now()
        self._pending = set()
        for name in (v.name for v in self.variables if v.variability == "tunable"):
            self._apply_parameter(name, self.values[name])
        self._probe_index = {p.name: k for k, p in enumerate(model.probes)}
        self._probe_out = [(k, _probe_var(model, p.name)) for k, p in enumerate(model.probes)]
        self._internal_wk = [p.name for p in model.ports if p.kind == "windkessel"]
        self._flow_ports = [p.name for p in self.ports] + self._internal_wk
        self._compute_outputs(h=0.0)

    def rebuild_if_needed(self) -> bool:
        """Rebuild when a structural value differs from the ones the network was built with."""
        if self._fixed_now() == self._built_fixed:
            return False
        self._build()
        return True

    def _fixed_now(self):
        return {k: self.values[k] for k in self._defaults_fixed}

    # ------------------------------------------------------------------ values
    def set(self, name, value):
        """Set an input or parameter by name (tunable parameters act from the next step on)."""
        var = self._var(name)
        if var.kind == "output":
            raise ValueError(f"{name!r} is an output")
        if var.type == "bool":
            value = bool(value)
        elif var.type == "int":
            value = int(value)
        else:
            value = float(value)
        self.values[name] = value
        if var.variability == "tunable":
            self._pending.add(name)

    def apply_pending(self):
        """Validate and apply the tunable parameters set since the last step (errors name them)."""
        while self._pending:
            name = self._pending.pop()
            self._apply_parameter(name, self.values[name])

    def get(self, name):
        return self.values[name]

    def _var(self, name) -> Var:
        try:
            return self._vars[name]
        except KeyError:
            raise KeyError(f"no variable {name!r} in tree unit {self.base_model.name!r}") from None

    def _apply_parameter(self, name, value):
        sim = self.sim
        if name == "cfl":
            problem = cfl_problem(sim.model.run.integrator, value)
            if problem:
                raise ValueError(problem)
            sim.model.run.cfl = value
            return
        if name == "threads":
            if int(value) != value or not 1 <= value <= 256:
                raise ValueError(f"threads = {value!r}: give an integer in 1..256")
            sim.model.run.threads = int(value)
            return
        port, _, what = name.rpartition(".")
        if not math.isfinite(value):
            raise ValueError(f"{name} = {value!r} must be finite")
        if what == "Gamma":
            self._apply_wall_viscosity(port, value)
        elif what == "area_ratio":
            if not 0.0 < value <= 1.0:
                raise ValueError(f"{name} = {value!r} must be in (0, 1] (A_s / A0)")
            sim.set_stenosis(port, value)
        elif what == "R1" or what == "R":
            if value < 0.0:
                raise ValueError(f"{name} = {value!r} must be >= 0")
            sim.set_thevenin(port, R=value)
        elif what == "P_src":
            sim.set_thevenin(port, P_src=value)
        else:
            # R2, C, P_out of an internal Windkessel port
            if what != "P_out" and value <= 0.0:
                raise ValueError(f"{name} = {value!r} must be > 0")
            sim.set_windkessel(port, **{what: value})

    def _apply_wall_viscosity(self, vessel_name, value):
        if value < 0.0:
            raise ValueError(f"{vessel_name}.Gamma = {value!r} must be >= 0 Pa s m")
        # the rows: the core's fill (the base Gamma(z) scaled to value at its midpoint, or
        # value uniform when it has none); the model's description follows
        self.sim.set_wall_gamma(vessel_name, value)
        base = self.base_model.vessel(vessel_name).Gamma
        mid = _midpoint_gamma(self.base_model.vessel(vessel_name))
        vessel = self.sim.model.vessel(vessel_name)
        if base is not None and mid > 0.0 and value > 0.0:
            vessel.Gamma = base.scaled(value / mid)
        else:
            vessel.Gamma = Linear.uniform(value) if value > 0.0 else None

    def set_start_time(self, t0):
        """Start the run at t0 (only before the first step)."""
        if self.sim.steps == 0 and t0 != self.sim.t:
            self.sim.set_time(t0)
            self._compute_outputs(h=0.0)

    # ------------------------------------------------------------------ stepping
    def step_cost_problem(self, h):
        """Why a step of h s would cost more than one call may (hemo_fmu.cost), or None."""
        return tree_step_problem(self.sim.layout.n_cells, h, self._dt_per_cfl * self.sim.model.run.cfl)

    def step(self, t, h):
        """Advance over [t, t+h] with the inputs held; outputs are step means / end values."""
        sim = self.sim
        if not (math.isfinite(h) and h >= 0.0):
            raise ValueError(f"step size h = {h!r} must be finite and >= 0")
        if abs(t - sim.t) > 1e-9 * max(1.0, abs(t)):
            raise SimulationError(
                f"the step starts at t = {t:.9g} s but the tree is at t = {sim.t:.9g} s. Fix: "
                "call doStep at the FMU's current time (after a rollback, at the restored time)")
        self.apply_pending()
        self._apply_inputs()
        vol0 = np.array([sim.port_volume(p) for p in self._flow_ports])
        ven0 = np.array([sim.venous_volume(p) for p in self._internal_wk])
        n = 1 if self._probe_out else 0
        samples = sim.advance(t + h, t + h, 1.0, n)
        self._compute_outputs(h, vol0, ven0, samples)

    def _apply_inputs(self):
        sim, vals = self.sim, self.values
        for port in self.ports:
            name = port.name
            if port.mode == "thevenin":
                p_src, r = vals[f"{name}.P_src"], vals[f"{name}.R"]
                if not math.isfinite(p_src):
                    raise ValueError(f"input {name}.P_src = {p_src!r} is not finite")
                if not (math.isfinite(r) and r >= 0.0):
                    raise ValueError(f"input {name}.R = {r!r} must be finite and >= 0")
                sim.set_thevenin(name, P_src=p_src, R=r, open=vals[f"{name}.open"])
            else:
                key = f"{name}.Q_set" if port.mode == "flow" else f"{name}.P_set"
                value = vals[key]
                if not math.isfinite(value):
                    raise ValueError(f"input {key} = {value!r} is not finite")
                sim.set_port_value(name, value)

    def _compute_outputs(self, h, vol0=None, ven0=None, samples=None):
        sim, vals = self.sim, self.values
        for k, name in enumerate(self._flow_ports):
            if h > 0.0 and vol0 is not None:
                vals[f"{name}.Q"] = float((sim.port_volume(name) - vol0[k]) / h)
            else:
                vals[f"{name}.Q"] = sim.port_flow(name)
            vals[f"{name}.P"] = sim.port_pressure(name)
            vals[f"{name}.P_elastic"] = sim.port_pressure_elastic(name)
        for k, name in enumerate(self._internal_wk):
            vals[f"{name}.P_C"] = sim.capacitor_pressure(name)
            if h > 0.0 and ven0 is not None:
                vals[f"{name}.Q_ven"] = float((sim.venous_volume(name) - ven0[k]) / h)
        if self._probe_out:
            values = sim.probe_values() if samples is None else samples[0]
            for k, var in self._probe_out:
                vals[f"{var}.P"] = float(values[k, SMP_P])
                vals[f"{var}.Q"] = float(values[k, SMP_Q])
                vals[f"{var}.P_elastic"] = float(values[k, SMP_P_ELASTIC])
        vals["V_vessels"] = sim.vessel_volume()

    # ------------------------------------------------------------------ state
    def get_state(self) -> dict:
        """A snapshot: the solver's arrays, every named value, the structural values built with."""
        return {"sim": self.sim.get_state(), "values": dict(self.values),
                "built_fixed": dict(self._built_fixed)}

    def set_state(self, snapshot: dict):
        values = dict(snapshot["values"])
        self.values = values
        if snapshot["built_fixed"] != self._built_fixed:
            self._build()
        self.values = dict(snapshot["values"])
        self._pending = set()
        self.sim.model.run.cfl = float(values["cfl"])
        self.sim.model.run.threads = int(values["threads"])
        for name in values:  # wall and stenosis parameters live in the layout, not the state
            if name.endswith(".Gamma") or name.endswith(".area_ratio"):
                self._apply_parameter(name, values[name])
        self.sim.set_state(snapshot["sim"])


# ---------------------------------------------------------------------- interface
def _interface(model: Model):
    """The external ports and every variable of the unit, with start values from the scenario."""
    ports, variables = [], []
    port_names = {p.name for p in model.ports}
    for p in model.ports:
        if not p.external:
            continue
        if p.kind not in EXTERNAL_KINDS:
            raise ValueError(
                f"port {p.name!r} is of type {p.kind!r} and marked external: an FMU port must be "
                f"one of {', '.join(EXTERNAL_KINDS)}. Fix: change its type or drop external = true")
        mode = "thevenin" if p.kind in ("thevenin", "windkessel") else p.kind
        ports.append(ExternalPort(p.name, mode, p.kind))
        if mode == "thevenin":
            p_src = p.P_src if p.kind == "thevenin" else p.initial_capacitor_pressure
            variables += [
                Var(f"{p.name}.P_src", "input", "real", "Pa", "Thevenin source pressure (e.g. P_lv, P_C)",
                    start=float(p_src)),
                Var(f"{p.name}.R", "input", "real", "Pa s m^-3", "Thevenin series resistance (e.g. R_valve, R1)",
                    start=float(p.R)),
                Var(f"{p.name}.open", "input", "bool", "", "valve open (false: no flow through the port)",
                    variability="discrete", start=bool(p.open)),
            ]
        elif mode == "flow":
            variables.append(Var(f"{p.name}.Q_set", "input", "real", "m3/s",
                                 "prescribed flow in the vessel's direction", start=float(p.value)))
        else:
            variables.append(Var(f"{p.name}.P_set", "input", "real", "Pa", "prescribed pressure",
                                 start=float(p.value)))
    for p in ports:
        variables += _port_outputs(p.name)
    for p in model.ports:
        if p.external:
            continue
        if p.kind == "windkessel":
            variables += _port_outputs(p.name)
            variables += [
                Var(f"{p.name}.P_C", "output", "real", "Pa", "capacitor pressure of the Windkessel"),
                Var(f"{p.name}.Q_ven", "output", "real", "m3/s", "step-mean venous outflow through R2"),
                Var(f"{p.name}.R1", "parameter", "real", "Pa s m^-3", "Windkessel R1",
                    variability="tunable", start=float(p.R)),
                Var(f"{p.name}.R2", "parameter", "real", "Pa s m^-3", "Windkessel R2",
                    variability="tunable", start=float(p.R2)),
                Var(f"{p.name}.C", "parameter", "real", "m3/Pa", "Windkessel compliance",
                    variability="tunable", start=float(p.C)),
                Var(f"{p.name}.P_out", "parameter", "real", "Pa", "Windkessel outflow pressure",
                    variability="tunable", start=float(p.P_out)),
            ]
        elif p.kind == "thevenin":
            variables += [
                Var(f"{p.name}.P_src", "parameter", "real", "Pa", "Thevenin source pressure",
                    variability="tunable", start=float(p.P_src)),
                Var(f"{p.name}.R", "parameter", "real", "Pa s m^-3", "Thevenin series resistance",
                    variability="tunable", start=float(p.R)),
            ]
    for pr in model.probes:
        var = _probe_var(model, pr.name, port_names)
        variables += [
            Var(f"{var}.P", "output", "real", "Pa", f"pressure at probe {pr.name!r} (end of step; "
                "a viscoelastic wall's viscous part included)"),
            Var(f"{var}.Q", "output", "real", "m3/s", f"flow at probe {pr.name!r} (end of step)"),
            Var(f"{var}.P_elastic", "output", "real", "Pa",
                f"elastic pressure P(A) at probe {pr.name!r} (end of step; = P on an elastic wall)"),
        ]
    variables.append(Var("V_vessels", "output", "real", "m3", "blood volume in all vessels"))
    variables.append(Var("cfl", "parameter", "real", "1", "CFL number of the internal steps",
                         variability="tunable", start=float(model.run.cfl)))
    variables.append(Var("threads", "parameter", "int", "1",
                         "threads that advance the vessels (results bit-identical for any count)",
                         variability="tunable", start=int(model.run.threads)))
    variables.append(Var("blood.rho", "parameter", "real", "kg/m3", "blood density",
                         variability="fixed", start=float(model.blood.rho)))
    variables.append(Var("blood.mu", "parameter", "real", "Pa s", "blood viscosity",
                         variability="fixed", start=float(model.blood.mu)))
    for v in model.vessels:
        variables.append(Var(f"{v.name}.beta_scale", "parameter", "real", "1",
                             f"factor on the stiffness beta of vessel {v.name!r}",
                             variability="fixed", start=1.0))
        variables.append(Var(f"{v.name}.Gamma", "parameter", "real", "Pa s m",
                             f"Kelvin-Voigt wall coefficient of vessel {v.name!r} (0 = elastic)",
                             variability="tunable", start=_midpoint_gamma(v)))
    for st in model.stenoses:
        variables.append(Var(f"{st.name}.area_ratio", "parameter", "real", "1",
                             f"throat area / rest area A_s / A0 of stenosis {st.name!r}",
                             variability="tunable", start=float(st.area_ratio)))
    names = [v.name for v in variables]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ValueError(f"variable names {sorted(dup)} are used twice (a port, probe or vessel "
                         "name repeats another). Fix: rename one of them in the scenario")
    return ports, variables


def _midpoint_gamma(vessel) -> float:
    """Gamma [Pa s m] at the vessel's midpoint (0 for an elastic wall)."""
    if vessel.Gamma is None:
        return 0.0
    return float(vessel.Gamma_at(np.array([0.5 * vessel.length]))[0])


def _port_outputs(name):
    return [Var(f"{name}.Q", "output", "real", "m3/s",
                "step-mean flow in the vessel's direction (volume passed / step)"),
            Var(f"{name}.P", "output", "real", "Pa", "port pressure at the end of the step (a "
                "viscoelastic wall's viscous part included)"),
            Var(f"{name}.P_elastic", "output", "real", "Pa", "the port's elastic pressure P(A) at the "
                "end of the step (what the port law couples with; = P on an elastic wall)")]


def _probe_var(model, probe_name, port_names=None):
    if port_names is None:
        port_names = {p.name for p in model.ports}
    return f"probe.{probe_name}" if probe_name in port_names else probe_name


def _prepared_model(model: Model, ports) -> Model:
    """A copy of the model with the external ports turned into what the unit drives."""
    m = copy.deepcopy(model)
    # a tree FMU starts from rest: its inflow comes from the master at run time, so it has no
    # mean inflow to start from (and a co-simulation must not depend on a guessed one)
    m.run.initial = "rest"
    ext = {p.name: p for p in ports}
    for port in m.ports:
        if port.name not in ext:
            continue
        if port.kind == "windkessel":
            port.kind = "thevenin"
            port.P_src = port.initial_capacitor_pressure
            port.valve = False
        elif port.kind in ("flow", "pressure"):
            port.waveform = None
    return m
