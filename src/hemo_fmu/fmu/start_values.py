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
UNIT_ENTRY = "resources/unit.bin"  # a native FMU's unit file (hemo_fmu.fmu.unit_file)
_SETTABLE = ("parameter", "input")


def with_start_values(fmu_path, values: dict, out_path) -> Path:
    """Write to ``out_path`` a copy of the hemo-fmu FMU ``fmu_path`` whose start values are
    ``values`` ({variable name: value}, parameters and inputs only).  Raises ValueError naming
    the FMU and the variable for a name it does not have, one that is not a parameter or
    input, or a value of the wrong type."""
    fmu_path, out_path = Path(fmu_path), Path(out_path)
    with zipfile.ZipFile(fmu_path) as old:
        names = old.namelist()
        if UNIT_ENTRY in names:
            return _native_with_start_values(old, fmu_path, values, out_path)
        if CONFIG_ENTRY not in names:
            raise ValueError(f"{fmu_path}: no {CONFIG_ENTRY}: not an FMU hemo-fmu built. Fix: "
                             "build it with hemo-fmu build")
        description = _described(old.read(MODEL_DESCRIPTION), values, fmu_path)
        config = json.loads(old.read(CONFIG_ENTRY))
        config[START_VALUES_KEY] = {**config.get(START_VALUES_KEY, {}), **values}
        return _rewritten(old, out_path, {MODEL_DESCRIPTION: description,
                                          CONFIG_ENTRY: json.dumps(config, indent=1, sort_keys=True)})


def _rewritten(old: zipfile.ZipFile, out_path: Path, replaced: dict) -> Path:
    """out_path: a copy of the archive ``old`` with the entries of ``replaced`` ({name: new
    content}), written under a temporary name and renamed."""
    fd, tmp = tempfile.mkstemp(suffix=".fmu.tmp", dir=out_path.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as new:
            for info in old.infolist():
                new.writestr(info, replaced[info.filename] if info.filename in replaced
                             else old.read(info))
        os.replace(tmp, out_path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return out_path


def _native_with_start_values(old: zipfile.ZipFile, fmu_path, values: dict, out_path) -> Path:
    """A native FMU's copy: the start values in its unit file (what the binary starts from)
    and its model description, under a new content GUID (the copy is another FMU)."""
    from . import unit_file
    from .native_build import content_guid
    from .native_vars import CAUSALITIES, TYPES
    sections = unit_file.decode(old.read(UNIT_ENTRY))
    index = {n: k for k, n in enumerate(sections["var_names"].split("\n"))}
    tags = {"real": "Real", "int": "Integer", "bool": "Boolean"}
    start = sections["var_start"]
    for name, value in values.items():
        k = index.get(name)
        causality = None if k is None else CAUSALITIES[sections["var_causality"][k]]
        if k is None or causality not in _SETTABLE:
            what = "has no variable" if k is None else f"has {name!r} as {causality}, not"
            raise ValueError(f"{fmu_path}: {MODEL_DESCRIPTION} {what} {name!r} as a parameter or "
                             "input. Fix: give start values only for its parameters and inputs")
        tag = tags[TYPES[sections["var_type"][k]]]
        _start_text(tag, value, fmu_path, name)  # the type check
        lo, hi = sections["var_min"][k], sections["var_max"][k]
        if (not math.isnan(lo) and value < lo) or (not math.isnan(hi) and value > hi):
            raise ValueError(f"{fmu_path}: {name} = {value!r} is outside its range [{lo:g}, "
                             f"{hi:g}]. Fix: give a start value in the range")
        start[k] = float(value)
    guid = content_guid(sections["guid"].encode(), json.dumps(values, sort_keys=True).encode())
    sections["guid"] = guid
    root = ET.fromstring(old.read(MODEL_DESCRIPTION))
    root.set("guid" if root.get("fmiVersion", "").startswith("2") else "instantiationToken", guid)
    for el in root.iter():
        if el.get("name") in values and el.get("valueReference") is not None:
            typed = next(iter(el)) if el.tag == "ScalarVariable" else el
            typed.set("start", _start_text(tags[TYPES[sections["var_type"][index[el.get("name")]]]],
                                           values[el.get("name")], fmu_path, el.get("name")))
    description = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    return _rewritten(old, out_path, {MODEL_DESCRIPTION: description,
                                      UNIT_ENTRY: unit_file.encode(sections)})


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
