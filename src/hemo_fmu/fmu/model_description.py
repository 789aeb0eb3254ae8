"""What pythonfmu's model description lacks: the variables' units.

pythonfmu 0.7.0's ``Real`` has no ``unit`` attribute, so the generated slave
class passes the ``fmiModelDescription`` element pythonfmu builds (at build
time, in ``to_xml``) through ``declare_units``.  Element order follows the FMI
2.0 schema: UnitDefinitions come right after CoSimulation.
"""
from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

from ..units import BASE_UNITS, DISPLAY_UNITS

# a pressure is shown in mmHg by tools that honour displayUnit
_DISPLAY_UNIT_OF = {"Pa": "mmHg"}


def declare_units(root: Element, units: dict) -> Element:
    """Give every Real variable named in ``units`` ({name: SI unit}) its ``unit`` (and a
    display unit for pressures) and add the UnitDefinitions they use; returns ``root``."""
    used = set()
    for var in root.iter("ScalarVariable"):
        real = var.find("Real")
        name = var.get("name")
        if real is None:
            continue
        if name not in units:
            raise ValueError(f"modelDescription: Real variable {name!r} has no unit. Fix: pass "
                             "unit= when the adapter registers it")
        unit = units[name]
        real.set("unit", unit)
        if unit in _DISPLAY_UNIT_OF:
            real.set("displayUnit", _DISPLAY_UNIT_OF[unit])
        used.add(unit)
    definitions = Element("UnitDefinitions")
    for unit in sorted(used):
        el = SubElement(definitions, "Unit", {"name": unit})
        SubElement(el, "BaseUnit", {k: str(v) for k, v in BASE_UNITS[unit].items()})
        for display, factor in DISPLAY_UNITS.get(unit, []):
            SubElement(el, "DisplayUnit", {"name": display, "factor": repr(factor)})
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, definitions)
    return root


__all__ = ["declare_units"]
