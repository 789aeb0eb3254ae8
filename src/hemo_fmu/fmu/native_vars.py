"""A native FMU's variables: one table that gives the model description, the unit file's
``var_*`` sections (what native/fmi/instance.c checks and tree.c / lumped.c act on) and
the FMU's documentation."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..units import si_unit

CAUSALITIES = ("parameter", "input", "output", "local", "independent")
VARIABILITIES = ("fixed", "tunable", "continuous", "discrete", "constant")
TYPES = ("real", "int", "bool")
# a typical magnitude per unit (FMI's nominal): tools scale tolerances and plots by it
NOMINAL = {"Pa": 1.0e4, "m3/s": 1.0e-5, "m3": 1.0e-5, "Pa.s/m3": 1.0e8, "m3/Pa": 1.0e-10,
           "Pa/m3": 1.0e8, "Pa.s.m": 1.0e3, "kg/m3": 1.0e3, "Pa.s": 1.0e-3, "s": 1.0}


@dataclass
class NativeVar:
    name: str  # the FMI name
    causality: str  # CAUSALITIES
    variability: str  # VARIABILITIES
    type: str  # TYPES
    unit: str
    description: str
    start: float = 0.0
    target: str = ""  # what the unit does with it (native/fmi/tree.c, lumped.c)
    index: int = -1  # the end, probe, vessel, stenosis or inlet it belongs to
    count: int = 1  # elements: an array variable (FMI 3.0 only) has more than one
    min: float | None = None
    max: float | None = None
    min_exclusive: bool = False
    max_exclusive: bool = False
    depends_on: list = field(default_factory=list)  # inputs an output follows at once

    @property
    def si_unit(self) -> str:
        return si_unit(self.unit) if self.unit else ""

    @property
    def nominal(self) -> float | None:
        return NOMINAL.get(self.si_unit) if self.type == "real" else None


TIME = NativeVar("time", "independent", "continuous", "real", "s", "simulation time", target="time")


def variable_sections(variables: list[NativeVar]) -> dict:
    """The unit file's var_* sections (value reference k = position k)."""
    def code(table, value):
        return table.index(value)

    for v in variables:
        if "\n" in v.name or "\n" in v.target:
            raise ValueError(f"variable name {v.name!r} holds a line break")
    nan = math.nan
    return {
        "var_type": np.array([code(TYPES, v.type) for v in variables], dtype=np.int64),
        "var_causality": np.array([code(CAUSALITIES, v.causality) for v in variables], dtype=np.int64),
        "var_variability": np.array([code(VARIABILITIES, v.variability) for v in variables],
                                    dtype=np.int64),
        "var_flags": np.array([int(v.min_exclusive) | 2 * int(v.max_exclusive) for v in variables],
                              dtype=np.int64),
        "var_index": np.array([v.index for v in variables], dtype=np.int64),
        "var_count": np.array([v.count for v in variables], dtype=np.int64),
        "var_start": np.array([float(v.start) for v in variables], dtype=float),
        "var_min": np.array([nan if v.min is None else float(v.min) for v in variables], dtype=float),
        "var_max": np.array([nan if v.max is None else float(v.max) for v in variables], dtype=float),
        "var_names": "\n".join(v.name for v in variables),
        "var_targets": "\n".join(v.target for v in variables),
    }
