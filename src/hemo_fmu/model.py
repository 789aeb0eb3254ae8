"""The plain model: what a scenario describes, in SI units, before any array exists.

Scenario readers (scenario.py for TOML, openbf.py for openBF YAML) produce a
``Model``; network.py lays it out on the flat arrays the kernel steps.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

PROXIMAL, DISTAL = "proximal", "distal"


@dataclass
class Blood:
    rho: float = 1060.0  # kg/m^3
    mu: float = 4.0e-3  # Pa s


@dataclass
class Vessel:
    """A vessel whose rest area A0 and stiffness beta may vary linearly along it (tapering).

    ``A0`` and ``beta`` are callables of z in [0, length] (m) returning m^2 and
    Pa/m; ``p0`` = P_ext + P_d is the pressure at which A = A0.
    """
    name: str
    length: float
    n_cells: int
    A0: callable
    beta: callable
    gamma: float = 2.0
    p0: float = 0.0
    # Kelvin-Voigt wall: z -> Gamma [Pa s m] in P = P_e + (Gamma / (A0 sqrt(A))) dA/dt;
    # None (or 0 everywhere) is a purely elastic wall
    Gamma: callable = None

    def is_viscoelastic(self) -> bool:
        if self.Gamma is None:
            return False
        return bool(np.any(self.Gamma(np.linspace(0.0, self.length, 5)) != 0.0))

    def is_tapered(self) -> bool:
        z = np.array([0.0, self.length])
        return bool(np.any(np.diff(self.A0(z)) != 0.0) or np.any(np.diff(self.beta(z)) != 0.0))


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


@dataclass
class Junction:
    name: str
    ends: list  # [(vessel name, PROXIMAL|DISTAL), ...]


@dataclass
class Stenosis:
    """A Young-Tsai stenosis between two vessel ends (see stenosis.py).

    ``ends`` = [upstream, downstream]; ``A0`` [m^2] is the unobstructed area (the
    upstream end's rest area), ``A_s`` the throat area, ``length`` L_s [m]; ``Kv`` None
    means Young-Tsai's default 32 (L_s / D0) (A0 / A_s)^2.
    """
    name: str
    ends: list
    length: float
    A0: float
    A_s: float
    Kv: float | None = None
    Kt: float = 1.52

    @property
    def area_ratio(self) -> float:
        return self.A_s / self.A0


@dataclass
class Probe:
    name: str
    vessel: str
    position: float  # m from the proximal end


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
