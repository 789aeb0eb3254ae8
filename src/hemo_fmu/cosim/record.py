"""What a co-simulation records (results.csv's columns) and what its figures call them.

By default: every connected output (the master reads them anyway), the master annotation's
``Record`` extras, and every probe output of a tree FMU (``<probe>.P`` and ``<probe>.Q``,
the variables the tree FMU describes as "pressure at probe ..." / "flow at probe ...").
``record`` (``hemo-fmu cosim --record PATTERN[,PATTERN...]``, ``run_cosim(record=[...])``)
chooses instead: glob patterns over ``<component>.<variable>`` (``tree.*``, ``*.P``,
``heart.P_lv``) matched against every output of every FMU and the default set; a pattern
that matches nothing is refused before anything runs, with what could be recorded.
"""
from __future__ import annotations

import copy
import fnmatch
import json
import re
import zipfile

from .errors import MasterSettingsError

# tree_unit's descriptions: "pressure at probe 'v1' (end of step)" (the name as Python's repr)
PROBE_OUTPUT = re.compile(r"(pressure|flow) at probe (?P<q>['\"])(?P<probe>.+?)(?P=q)")
NUMERIC = ("Real", "Integer", "Boolean")


def _outputs(vsys):
    """(component, variable, fmpy variable) of every numeric output, component by component."""
    for comp in vsys.system.components:
        for name, var in vsys.variables[comp.name].items():
            if var.causality == "output" and var.type in NUMERIC:
                yield comp.name, name, var


def probe_outputs(vsys) -> list:
    """``<component>.<probe>.P`` / ``.Q`` of every tree FMU's probes, in the FMUs' order."""
    return [f"{c}.{n}" for c, n, var in _outputs(vsys) if PROBE_OUTPUT.match(var.description or "")]


def default_recording(vsys) -> list:
    """The connected outputs, the Record extras and the probe outputs (each once, in order)."""
    names = [c.start for c in vsys.system.connections] + list(vsys.system.master.record)
    names += probe_outputs(vsys)
    return list(dict.fromkeys(names))


def parse_patterns(text) -> list:
    """``--record`` as given: comma-separated patterns (the option may be repeated)."""
    items = text if isinstance(text, (list, tuple)) else [text]
    return [p.strip() for item in items for p in str(item).split(",") if p.strip()]


def choose_recording(vsys, record=None, source=None) -> list:
    """The signals to record: the default set, or those matching the ``record`` patterns
    (among every output and the default set), in the default set's order then the FMUs'."""
    default = default_recording(vsys)
    if record is None:
        return default
    patterns = parse_patterns(record)
    where = str(source or vsys.system.source or vsys.system.name)
    if not patterns:
        raise MasterSettingsError(where, "--record", "names no variable",
                                  "give <component>.<variable> patterns, e.g. --record 'tree.*'")
    candidates = list(dict.fromkeys(default + [f"{c}.{n}" for c, n, _ in _outputs(vsys)]))
    chosen = []
    for pattern in patterns:
        hits = [n for n in candidates if fnmatch.fnmatchcase(n, pattern)]
        if not hits:
            shown = ", ".join(candidates[:12]) + (", ..." if len(candidates) > 12 else "")
            raise MasterSettingsError(where, "--record", f"{pattern!r} matches no output of the system",
                                      f"use <component>.<variable> patterns over: {shown}")
        chosen += hits
    chosen = set(chosen)
    return [n for n in candidates if n in chosen]


def with_recording(vsys, names):
    """A copy of ``vsys`` whose master also reads ``names`` (the caller's system untouched)."""
    from .validate import ValidatedSystem
    system = copy.copy(vsys.system)
    system.master = copy.copy(system.master)
    connected = {c.start for c in system.connections}
    system.master.record = list(dict.fromkeys(list(system.master.record) +
                                              [n for n in names if n not in connected]))
    return ValidatedSystem(system=system, descriptions=vsys.descriptions, variables=vsys.variables,
                           inputs=vsys.inputs, order=vsys.order)


# ---------------------------------------------------------------------- labels
def probe_names(vsys) -> dict:
    """{component: {signal: probe name}} of the tree FMUs' probe outputs."""
    by_comp = {}
    for c, n, var in _outputs(vsys):
        m = PROBE_OUTPUT.match(var.description or "")
        if m:
            by_comp.setdefault(c, {})[f"{c}.{n}"] = m.group("probe")
    return by_comp


def signal_labels(vsys, models=None) -> dict:
    """{signal: label} for the probe outputs: ``tree.v23.P`` -> ``l_mca`` when the tree's
    Model is known and has exactly the FMU's probes (``models``: {component: Model}, the
    command line's from the scenario of the FMU's model name, systems/probe_models.py; else
    the FMU's resources/hemo_fmu/model.json, a pythonfmu tree's); else the probe's name."""
    from ..labels import probe_labels  # (no matplotlib: cosim without --plot imports none)
    labels = {}
    for comp, probes in probe_names(vsys).items():
        names = {}
        for model in ((models or {}).get(comp), _fmu_model(vsys, comp)):
            if model is not None and {p.name for p in model.probes} == set(probes.values()):
                names = probe_labels(model)
                break
        labels.update({signal: names.get(probe, probe) for signal, probe in probes.items()})
    return labels


def _fmu_model(vsys, comp):
    """The Model a tree FMU carries (pythonfmu: resources/hemo_fmu/model.json), or None."""
    try:
        with zipfile.ZipFile(vsys.system.component(comp).path) as z:
            inner = "resources/hemo_fmu/model.json"
            if inner not in z.namelist():
                return None
            from ..model import Model
            return Model.from_dict(json.loads(z.read(inner)))
    except Exception:  # a figure's names are not worth a failed run: the probe's name then
        return None
