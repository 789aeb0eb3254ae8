"""Copies of built FMUs with other start values, for masters that apply no parameter bindings.

fmpy's ``simulate_ssp`` applies none of an .ssp archive's parameter bindings (only a
parameter set its caller passes), so the archive carries one FMU per component whose own
start values are the component's bound values (``with_start_values``).  The values go
into two places that must agree: the model description's ``start`` attributes (what a
master reads) and ``resources/hemo_fmu/unit.json`` under ``start_values``, which the
slave sets through the variables' own setters when it is instantiated
(``slaves.UnitAdapter.apply_start_values``), so the FMU starts at the values it declares.
"""
from __future__ import annotations

import json
import math
import os
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from .slaves import CONFIG_FILE, RESOURCE_DIR, START_VALUES_KEY

MODEL_DESCRIPTION = "modelDescription.xml"
CONFIG_ENTRY = f"resources/{RESOURCE_DIR}/{CONFIG_FILE}"
_SETTABLE = ("parameter", "input")


def with_start_values(fmu_path, values: dict, out_path) -> Path:
    """Write to ``out_path`` a copy of the hemo-fmu FMU ``fmu_path`` whose start values are
    ``values`` ({variable name: value}, parameters and inputs only).  Raises ValueError naming
    the FMU and the variable for a name it does not have, one that is not a parameter or
    input, or a value of the wrong type."""
    fmu_path, out_path = Path(fmu_path), Path(out_path)
    with zipfile.ZipFile(fmu_path) as old:
        names = old.namelist()
        if CONFIG_ENTRY not in names:
            raise ValueError(f"{fmu_path}: no {CONFIG_ENTRY}: not an FMU hemo-fmu built. Fix: "
                             "build it with hemo-fmu build")
        description = _described(old.read(MODEL_DESCRIPTION), values, fmu_path)
        config = json.loads(old.read(CONFIG_ENTRY))
        config[START_VALUES_KEY] = {**config.get(START_VALUES_KEY, {}), **values}
        fd, tmp = tempfile.mkstemp(suffix=".fmu.tmp", dir=out_path.parent)
        os.close(fd)
        try:
            with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as new:
                for info in old.infolist():
                    if info.filename == MODEL_DESCRIPTION:
                        new.writestr(info, description)
                    elif info.filename == CONFIG_ENTRY:
                        new.writestr(info, json.dumps(config, indent=1, sort_keys=True))
                    else:
                        new.writestr(info, old.read(info))
            os.replace(tmp, out_path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    return out_path


def _described(xml: bytes, values: dict, fmu_path) -> bytes:
    """The model description with the ``start`` attributes of ``values`` replaced."""
    root = ET.fromstring(xml)
    variables = {sv.get("name"): sv for sv in root.iter("ScalarVariable")}
    for name, value in values.items():
        sv = variables.get(name)
        if sv is None or sv.get("causality") not in _SETTABLE:
            what = "has no variable" if sv is None else f"has {name!r} as {sv.get('causality')}, not"
            raise ValueError(f"{fmu_path}: {MODEL_DESCRIPTION} {what} {name!r} as a parameter or "
                             "input. Fix: give start values only for its parameters and inputs")
        typed = next(iter(sv))
        typed.set("start", _start_text(typed.tag, value, fmu_path, name))
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _start_text(tag, value, fmu_path, name) -> str:
    if tag == "Boolean" and isinstance(value, bool):
        return "true" if value else "false"
    if tag == "Integer" and isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    if tag == "Real" and isinstance(value, (int, float)) and not isinstance(value, bool) \
            and math.isfinite(value):
        return repr(float(value))  # exact: repr round-trips a double
    raise ValueError(f"{fmu_path}: {name} is {tag}; {value!r} is not a finite {tag} value. "
                     f"Fix: give a {tag} start value")


__all__ = ["with_start_values"]
