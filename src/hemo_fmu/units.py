"""The SI units the toolkit's FMUs and systems declare, as exponents of the SI base units.

One table serves the FMUs' modelDescription.xml (``UnitDefinitions``) and the SSP
files (``ssd:Units``).  Names follow FMI's convention (``Pa.s/m3``: a dot multiplies);
``display`` lists the clinical units a tool may show instead (value_display =
factor * value_SI, FMI 2.0 DisplayUnit semantics).
"""
from __future__ import annotations

# The unit constants of the whole toolkit (SI inside; these convert at the edges only).
MMHG = 133.322387415  # Pa per mmHg
ML = 1.0e-6  # m^3 per mL
MMHG_PER_ML = MMHG / ML  # Pa/m^3 per mmHg/mL (elastance)
MMHG_S_PER_ML = MMHG / ML  # Pa s m^-3 per mmHg s/mL (resistance)
ML_PER_MMHG = ML / MMHG  # m^3/Pa per mL/mmHg (compliance)
L_PER_MIN = 1.0e-3 / 60.0  # m^3/s per L/min

# name -> exponents of kg, m, s (absent = 0)
BASE_UNITS = {
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "m3/s": {"m": 3, "s": -1},
    "m3": {"m": 3},
    "Pa.s/m3": {"kg": 1, "m": -4, "s": -1},
    "m3/Pa": {"kg": -1, "m": 4, "s": 2},
    "Pa/m3": {"kg": 1, "m": -4, "s": -2},
    "1/m3": {"m": -3},
    "s": {"s": 1},
    "m": {"m": 1},
    "m2": {"m": 2},
    "kg/m3": {"kg": 1, "m": -3},
    "Pa.s": {"kg": 1, "m": -1, "s": -1},
    "Pa.s.m": {"kg": 1, "s": -1},  # the Kelvin-Voigt wall coefficient Gamma
    "1": {},
}

# unit -> [(display unit, factor)]: value in the display unit = factor * value in the unit
DISPLAY_UNITS = {
    "Pa": [("mmHg", 1.0 / MMHG)],
    "m3/s": [("mL/s", 1.0 / ML)],
    "m3": [("mL", 1.0 / ML)],
    "Pa.s/m3": [("mmHg.s/mL", ML / MMHG)],
    "m3/Pa": [("mL/mmHg", MMHG / ML)],
    "Pa/m3": [("mmHg/mL", ML / MMHG)],
}

# spellings used in older text -> the table's name
_ALIASES = {"Pa s m^-3": "Pa.s/m3", "Pa s": "Pa.s", "m^3/s": "m3/s", "m^3": "m3",
            "Pa s m": "Pa.s.m"}


def si_unit(name: str) -> str:
    """The table's name of a unit (``Pa s m^-3`` -> ``Pa.s/m3``); KeyError for an unknown unit."""
    name = _ALIASES.get(name, name)
    if name not in BASE_UNITS:
        raise KeyError(f"unit {name!r} is not in hemo_fmu.units.BASE_UNITS; known: {sorted(BASE_UNITS)}")
    return name


__all__ = ["BASE_UNITS", "DISPLAY_UNITS", "si_unit", "ML", "MMHG"]
