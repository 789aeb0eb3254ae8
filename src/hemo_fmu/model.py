"""The plain model: what a scenario describes, in SI units, before any array exists.

Scenario readers (scenario.py for TOML, openbf.py for openBF YAML) produce a
``Model``; network.py lays it out on the flat arrays the kernel steps.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from . import physics
from .profiles import Profile, profile_from_dict

PROXIMAL, DISTAL = "proximal", "distal"


@dataclass
class Blood:
    rho: float = 1060.0  # kg/m^3
    mu: float = 4.0e-3  # Pa s


@dataclass
class Vessel:
    """A vessel described by its parameters, each a profile along it (see profiles.py).

    ``A0`` [m^2] is the rest area, ``beta`` [Pa/m] the stiffness (a ``WallStiffness``
    profile keeps the scenario's E, h and nu), ``Gamma`` [Pa s m] the Kelvin-Voigt wall
    coefficient (None: purely elastic); ``viscous_term`` says how the wall's viscosity
    enters the momentum equation: "kelvin_voigt" (the physical term (A/rho) d/dx(Gamma /
    (A0 sqrt(A)) dQ/dx), Crank-Nicolson around each step; the default) or "openbf" (openBF
    2.8's operator, for its models: see docs/method.md); ``p0`` = P_ext + P_d is the
    pressure at which A = A0.  ``A0_at(z)``, ``beta_at(z)``, ``Gamma_at(z)`` evaluate them at z [m] from
    the proximal end.

    ``law`` is the tube law (physics.py): "elastic" (beta), "olufsen" (Olufsen's
    Eh/r0 = k1 exp(k2 r0) + k3 with k1, k3 [Pa], k2 [1/m]; ``beta`` then holds the elastic
    beta of the same rest wave speed, which the law does not use) or "power" (Nektar++'s
    power law: c0 from beta, collapsing towards ``P_collapse`` [Pa] < p0).  A vessel with
    the olufsen or power law is uniform (not tapered).
    """
    name: str
    length: float
    n_cells: int
    A0: Profile
    beta: Profile
    gamma: float = 2.0
    p0: float = 0.0
    Gamma: Profile | None = None
    law: str = "elastic"
    k1: float = physics.OLUFSEN_K1
    k2: float = physics.OLUFSEN_K2
    k3: float = physics.OLUFSEN_K3
    P_collapse: float = physics.POWER_P_COLLAPSE
    viscous_term: str = "kelvin_voigt"

    def A0_at(self, z):
        return self.A0.at(_fraction(z, self.length))

    def beta_at(self, z):
        return self.beta.at(_fraction(z, self.length))

    def Gamma_at(self, z):
        if self.Gamma is None:
            return np.zeros(np.shape(z))
        return self.Gamma.at(_fraction(z, self.length))

    def is_viscoelastic(self) -> bool:
        return self.Gamma is not None and bool(np.any(self.Gamma_at(np.linspace(0.0, self.length, 5)) != 0.0))

    def is_tapered(self) -> bool:
        return not (self.A0.is_uniform() and self.beta.is_uniform())

    def to_dict(self) -> dict:
        return {"name": self.name, "length": self.length, "n_cells": self.n_cells,
                "A0": self.A0.to_dict(), "beta": self.beta.to_dict(), "gamma": self.gamma,
                "p0": self.p0, "Gamma": None if self.Gamma is None else self.Gamma.to_dict(),
                "law": self.law, "k1": self.k1, "k2": self.k2, "k3": self.k3,
                "P_collapse": self.P_collapse, "viscous_term": self.viscous_term}

    @classmethod
    def from_dict(cls, d: dict) -> "Vessel":
        return cls(name=d["name"], length=d["length"], n_cells=d["n_cells"],
                   A0=profile_from_dict(d["A0"]), beta=profile_from_dict(d["beta"]),
                   gamma=d["gamma"], p0=d["p0"],
                   Gamma=None if d["Gamma"] is None else profile_from_dict(d["Gamma"]),
                   **{k: d[k] for k in _LAW_KEYS if k in d})


_LAW_KEYS = ("law", "k1", "k2", "k3", "P_collapse", "viscous_term")
VISCOUS_TERMS = ("kelvin_voigt", "openbf")


def _fraction(z, length):
    """Fractional position z / L along a vessel (profiles are defined on [0, 1])."""
    return np.asarray(z, dtype=float) / length


@dataclass
class Waveform:
    """Q(t) or P(t): a periodic table (t, value), the review's half-sine pulse, or a constant."""
    kind: str  # "table" | "half_sine" | "constant"
    times: np.ndarray | None = None
    values: np.ndarray | None = None
    period: float = 0.0  # s; 0 = not periodic
    scale: float = 1.0
    amplitude: float = 0.0
    duration: float = 0.0
    source: str = ""


@dataclass
class Port:
    """A vessel end with a boundary law (see ports.py for the laws)."""
    name: str
    vessel: str
    end: str  # PROXIMAL | DISTAL
    kind: str  # flow | pressure | reflective | thevenin | windkessel
    waveform: Waveform | None = None
    value: float = 0.0  # flow [m^3/s] / pressure [Pa] when no waveform (e.g. set by an FMU)
    R: float = 0.0  # Thevenin series resistance, Windkessel R1 [Pa s m^-3]
    P_src: float = 0.0  # Thevenin source pressure [Pa]
    valve: bool = False
    open: bool = True
    Rt: float = 0.0
    R2: float = 0.0
    C: float = 0.0
    P_out: float = 0.0
    P_C0: float | None = None  # initial capacitor pressure (default P_out)
    external: bool = False  # exposed as an FMU port

    @property
    def initial_capacitor_pressure(self) -> float:
        """P_C at the start [Pa]: P_C0 if given, else P_out (a capacitor at rest)."""
        return self.P_out if self.P_C0 is None else self.P_C0


@dataclass
class Junction:
    name: str
    ends: list  # [(vessel name, PROXIMAL|DISTAL), ...]


@dataclass
class Stenosis:
    """A Young-Tsai stenosis between two vessel ends (see stenosis.py).

    ``ends`` = [upstream, downstream]; ``A0`` [m^2] is the unobstructed area (the
    upstream end's rest area), ``A_s`` the throat area, ``length`` L_s [m]; ``Kv`` None
    means Young-Tsai's default 32 (L_s / D0) (A0 / A_s)^2; ``Ku`` the inertance
    coefficient (L = Ku rho L_s / A0; 0: quasi-steady).
    """
    name: str
    ends: list
    length: float
    A0: float
    A_s: float
    Kv: float | None = None
    Kt: float = 1.52
    Ku: float = 1.2

    @property
    def area_ratio(self) -> float:
        return self.A_s / self.A0


@dataclass
class Probe:
    name: str
    vessel: str
    position: float  # m from the proximal end
    label: str | None = None  # what the figures call it (None: hemo_fmu.labels chooses)


@dataclass
class RunControls:
    period: float = 1.0  # s
    max_cycles: int = 20
    tolerance_mmHg: float = 1.0  # cycle-to-cycle max RMSE of pressure
    cfl: float = 0.9  # Courant number; limits per integrator in hemo_fmu.integrators
    integrator: str = "hancock"  # "hancock" | "ab2" (hemo_fmu.integrators)
    threads: int = 1  # vessel groups advanced in parallel inside the kernel
    output_dt: float = 1.0e-3  # s between samples
    end_time: float | None = None  # a transient run of fixed length instead of cycles
    # the state a run starts from: "mean" (the steady state of the mean inflow, steady.py) or
    # "rest"; None chooses "mean" for a periodic run whose network has one, else "rest"
    initial: str | None = None


@dataclass
class Model:
    name: str
    blood: Blood
    vessels: list
    ports: list
    junctions: list = field(default_factory=list)
    probes: list = field(default_factory=list)
    stenoses: list = field(default_factory=list)
    run: RunControls = field(default_factory=RunControls)
    source: Path | None = None
    plot_vessel: str | None = None
    write_results: list | None = None  # quantities to write (openBF's write_results); None = all
    plot_probes: list | None = None  # probes drawn in probes.png ([output] plot_probes); None = a spread

    def vessel(self, name):
        for v in self.vessels:
            if v.name == name:
                return v
        raise KeyError(name)

    # ------------------------------------------------------------------ as data
    def to_dict(self) -> dict:
        """The whole model as JSON-safe data (``Model.from_dict`` reads it back exactly)."""
        return {"format": MODEL_FORMAT, "name": self.name, "blood": _plain(self.blood),
                "vessels": [v.to_dict() for v in self.vessels],
                "ports": [_port_dict(p) for p in self.ports],
                "junctions": [_plain(j) for j in self.junctions],
                # (a probe without a label is written as before: no "label" key)
                "probes": [{k: v for k, v in _plain(p).items() if k != "label" or v is not None}
                           for p in self.probes],
                "stenoses": [_plain(s) for s in self.stenoses],
                "run": _plain(self.run),
                "source": None if self.source is None else str(self.source),
                "plot_vessel": self.plot_vessel, "write_results": self.write_results,
                "plot_probes": self.plot_probes}

    @classmethod
    def from_dict(cls, d: dict) -> "Model":
        """The Model that ``to_dict`` wrote; ValueError names what does not fit."""
        if d.get("format") != MODEL_FORMAT:
            raise ValueError(f"model data of format {d.get('format')!r}, expected {MODEL_FORMAT!r}. "
                             "Fix: write it with this hemo-fmu version's Model.to_dict")
        try:
            return cls(name=d["name"], blood=Blood(**d["blood"]),
                       vessels=[Vessel.from_dict(v) for v in d["vessels"]],
                       ports=[_port_from_dict(p) for p in d["ports"]],
                       junctions=[Junction(j["name"], _end_tuples(j["ends"])) for j in d["junctions"]],
                       probes=[Probe(**p) for p in d["probes"]],
                       stenoses=[Stenosis(**{**s, "ends": _end_tuples(s["ends"])}) for s in d["stenoses"]],
                       run=RunControls(**d["run"]),
                       source=None if d["source"] is None else Path(d["source"]),
                       plot_vessel=d["plot_vessel"], write_results=d["write_results"],
                       plot_probes=d["plot_probes"])
        except (KeyError, TypeError) as exc:
            raise ValueError(f"model data does not fit the Model ({exc}). "
                             "Fix: write it with Model.to_dict") from None


MODEL_FORMAT = "hemo-fmu model 1"


def _plain(obj) -> dict:
    """A dataclass of plain values as a dict (tuples become lists, arrays lists of floats)."""
    out = {}
    for f in fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, np.ndarray):
            value = [float(x) for x in value]
        elif isinstance(value, (list, tuple)):
            value = [list(x) if isinstance(x, tuple) else x for x in value]
        out[f.name] = value
    return out


def _end_tuples(ends):
    return [tuple(e) for e in ends]


def _port_dict(port) -> dict:
    d = _plain(port)
    d["waveform"] = None if port.waveform is None else _plain(port.waveform)
    return d


def _port_from_dict(d) -> Port:
    wf = d["waveform"]
    if wf is not None:
        wf = Waveform(**{**wf, **{k: (None if wf[k] is None else np.array(wf[k], dtype=float))
                                  for k in ("times", "values")}})
    return Port(**{**d, "waveform": wf})
