"""Check a system against its FMUs before anything runs: every problem is a named SSPError.

``load_system(path)`` reads the .ssd (ssp.read_ssd), opens every FMU's
modelDescription.xml with fmpy and checks, in this order:

1. every component's FMU exists and is an FMI 2.0 co-simulation FMU (MissingFMUError,
   CapabilityError);
2. every declared connector exists in its FMU (UnknownConnectorError) with the same type
   (TypeMismatchError) and a compatible causality (ConnectorKindError);
3. every connection joins two known components (UnknownComponentError) through declared
   connectors (UnknownConnectorError), output -> input (ConnectorKindError), of one type and
   unit (TypeMismatchError); no input is fed twice (DuplicateConnectionError);
4. every parameter binding names a settable variable (UnknownParameterError) with a value of
   its type (TypeMismatchError);
5. every FMU input that no connection feeds has a start value, from the FMU or from a
   binding (UnconnectedInputError);
6. the master settings fit the system: order, recorded variables, output interval, and the
   state rollback that iteration needs (MasterSettingsError, UnknownComponentError,
   UnknownConnectorError, CapabilityError).
"""
from __future__ import annotations

import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from .errors import (CapabilityError, ConnectorKindError, DuplicateConnectionError,
                     MasterSettingsError, MissingFMUError, TypeMismatchError,
                     UnconnectedInputError, UnknownComponentError, UnknownConnectorError,
                     SSPError, UnknownParameterError)
from .ssp import System, read_ssd

# SSP connector kind -> FMI 2.0 causalities it may stand for
_KIND_CAUSALITY = {
    "input": ("input",),
    "output": ("output",),
    "parameter": ("parameter",),
    "calculatedParameter": ("calculatedParameter",),
    "inout": (),
}


@dataclass
class ValidatedSystem:
    """A system whose FMUs were opened and checked; what the master runs."""
    system: System
    descriptions: dict  # component name -> fmpy ModelDescription
    variables: dict  # component name -> {variable name: fmpy ModelVariable}
    inputs: dict = field(default_factory=dict)  # "comp.var" (input) -> Connection feeding it
    order: list = field(default_factory=list)  # component names in stepping order


def _fmi_type(var) -> str:
    return var.type  # fmpy: 'Real' | 'Integer' | 'Boolean' | 'String' | 'Enumeration'


def load_system(path) -> ValidatedSystem:
    """Read and check an .ssd; raise the first problem as a named SSPError."""
    return validate(read_ssd(path))


def _check_component_name(src, where, name):
    """Component names head the results.csv columns ("<component>.<variable>") and the FMU
    log files: no dot (it would split the column name), comma, quote, slash or control
    character, and not empty."""
    bad = sorted({c for c in name if c in '.,"\'/\\' or ord(c) < 32})
    if not name.strip() or bad:
        raise SSPError(src, where, "the name is empty" if not name.strip() else
                       f"the name contains {', '.join(repr(c) for c in bad)}",
                       "name components with letters, digits, '_' or '-' (results.csv columns are "
                       "<component>.<variable>)")


# An FMU is extracted whole before it is loaded (and its modelDescription.xml read before
# that): the sizes its archive declares are bounded first.  A zip's declared size is what
# extraction writes (Python's zipfile stops there), so a 3 MB archive that unpacks to 3 GB is
# refused here.  Our FMUs unpack to a few MB; vendors' FMUs with large binaries stay far below.
MAX_FMU_UNPACKED_BYTES = 2**30
MAX_FMU_MEMBERS = 100_000


def check_archive(src, where, path):
    """Refuse an FMU whose extraction would write more than MAX_FMU_UNPACKED_BYTES (or hold
    more than MAX_FMU_MEMBERS files); a damaged archive is named too."""
    try:
        with zipfile.ZipFile(path) as z:
            infos = z.infolist()
    except (OSError, zipfile.BadZipFile) as exc:
        raise MissingFMUError(src, where, f"{path} is not a readable zip archive ({exc})",
                              "rebuild or re-download the FMU") from None
    total = sum(i.file_size for i in infos)
    if total > MAX_FMU_UNPACKED_BYTES or len(infos) > MAX_FMU_MEMBERS:
        biggest = max(infos, key=lambda i: i.file_size)
        raise CapabilityError(src, where, f"{path} would unpack to {total / 2**30:.3g} GiB in "
                              f"{len(infos)} files ({biggest.filename!r} alone "
                              f"{biggest.file_size / 2**30:.3g} GiB), above the limit of "
                              f"{MAX_FMU_UNPACKED_BYTES / 2**30:.3g} GiB and {MAX_FMU_MEMBERS} files",
                              "use an FMU of sane size (a damaged or hostile archive is refused)")
    return total


def _check_binary(src, where, path, identifier):
    """The FMU holds a whole binary for this platform and processor (else loading it fails
    with a raw OSError, or a truncated one faults the process when a missing page is read)."""
    import fmpy

    from .binary import binary_problem
    wanted = f"binaries/{fmpy.platform}/{identifier}{fmpy.sharedLibraryExtension}"
    with zipfile.ZipFile(path) as z:
        if wanted not in z.namelist():
            have = sorted({n.split("/")[1] for n in z.namelist() if n.startswith("binaries/") and n.count("/") >= 2})
            raise CapabilityError(src, where, f"{path} has no binary for this platform ({wanted}; it has: "
                                  f"{', '.join(have) or 'no binaries'})",
                                  "use an FMU built for this platform (hemo-fmu build rebuilds ours)")
        problem = binary_problem(z.read(wanted))
    if problem:
        raise CapabilityError(src, where, f"{path}: its binary {wanted} cannot be loaded: {problem}",
                              "rebuild or re-download the FMU (hemo-fmu build rebuilds ours)")


def validate(system: System) -> ValidatedSystem:
    from fmpy import read_model_description

    src = system.source or f"<system {system.name}>"
    descriptions, variables = {}, {}
    # 1. the FMUs
    for comp in system.components:
        where = f"component {comp.name!r}"
        _check_component_name(src, where, comp.name)
        path = Path(comp.path) if comp.path is not None else Path(comp.source)
        if not path.is_file():
            raise MissingFMUError(src, where, f"FMU file {path} does not exist (source={comp.source!r})",
                                  "build it (hemo-fmu build --all, or hemo-fmu build SCENARIO -o PATH) "
                                  "or correct the source path, which is relative to the .ssd")
        if not zipfile.is_zipfile(path):
            raise MissingFMUError(src, where, f"{path} is not an FMU (not a zip archive)",
                                  "point source at an FMI 2.0 .fmu file")
        check_archive(src, where, path)
        try:
            md = read_model_description(str(path), validate=False)
        except Exception as exc:  # fmpy raises plain Exceptions for unreadable descriptions
            raise MissingFMUError(src, where, f"{path} has no readable modelDescription.xml ({exc})",
                                  "rebuild the FMU") from None
        if md.fmiVersion != "2.0":
            raise CapabilityError(src, where, f"{path} is an FMI {md.fmiVersion} FMU",
                                  "use an FMI 2.0 co-simulation FMU")
        if md.coSimulation is None:
            raise CapabilityError(src, where, f"{path} is not a co-simulation FMU",
                                  "export the model for FMI 2.0 co-simulation")
        _check_binary(src, where, path, md.coSimulation.modelIdentifier)
        descriptions[comp.name] = md
        variables[comp.name] = {v.name: v for v in md.modelVariables}
    # 2. declared connectors against the FMUs
    for comp in system.components:
        fvars = variables[comp.name]
        for c in comp.connectors:
            where = f"component {comp.name!r}, connector {c.name!r}"
            var = fvars.get(c.name)
            if var is None:
                raise UnknownConnectorError(src, where, f"the FMU {comp.source} has no variable {c.name!r}",
                                            f"use one of its variables: {_names(fvars)}")
            if _fmi_type(var) != c.type:
                raise TypeMismatchError(src, where, f"declared {c.type} but the FMU variable is {_fmi_type(var)}",
                                        f"declare <ssc:{_fmi_type(var)}/>")
            if var.causality not in _KIND_CAUSALITY[c.kind]:
                raise ConnectorKindError(src, where, f"declared kind {c.kind!r} but the FMU variable's "
                                         f"causality is {var.causality!r}",
                                         f'declare kind="{_kind_for(var.causality)}"')
    # 3. connections
    inputs = {}
    for k, conn in enumerate(system.connections):
        where = f"connection {k} ({conn.start} -> {conn.end})"
        ends = []
        for el, cn, side in ((conn.start_element, conn.start_connector, "start"),
                             (conn.end_element, conn.end_connector, "end")):
            comp = system.component(el)
            if comp is None:
                raise UnknownComponentError(src, where, f"no component named {el!r}",
                                            f"use one of: {', '.join(c.name for c in system.components)}")
            c = comp.connector(cn)
            if c is None:
                raise UnknownConnectorError(src, where, f"component {el!r} declares no connector {cn!r}",
                                            f"declare it in {el}'s ssd:Connectors or use one of: "
                                            f"{', '.join(x.name for x in comp.connectors) or '(none declared)'}")
            ends.append(c)
        a, b = ends
        if a.kind not in ("output", "calculatedParameter"):
            raise ConnectorKindError(src, where, f"the start {conn.start} is of kind {a.kind!r}",
                                     "a connection runs from an output to an input: swap start and end")
        if b.kind != "input":
            raise ConnectorKindError(src, where, f"the end {conn.end} is of kind {b.kind!r}",
                                     "a connection runs from an output to an input")
        if a.type != b.type:
            raise TypeMismatchError(src, where, f"{conn.start} is {a.type} but {conn.end} is {b.type}",
                                    "connect variables of the same type")
        if a.type == "String":
            raise TypeMismatchError(src, where, "String connections are not supported",
                                    "exchange Real, Integer or Boolean values")
        if a.unit and b.unit and a.unit != b.unit:
            raise TypeMismatchError(src, where, f"unit {a.unit!r} of {conn.start} differs from {b.unit!r} of {conn.end}",
                                    "connect variables in the same unit (the master does not convert)")
        if conn.end in inputs:
            raise DuplicateConnectionError(src, where, f"input {conn.end} is already fed by {inputs[conn.end].start}",
                                           "feed every input from exactly one output")
        inputs[conn.end] = conn
    # 4. parameter bindings
    bound = {}
    for comp in system.components:
        fvars = variables[comp.name]
        for p in comp.parameter_values():
            where = f"component {comp.name!r}, parameter {p.name!r}"
            var = fvars.get(p.name)
            if var is None:
                raise UnknownParameterError(src, where, f"the FMU {comp.source} has no variable {p.name!r}",
                                            f"use one of its parameters: {_names(fvars, ('parameter', 'input'))}")
            if var.causality not in ("parameter", "input") or var.variability == "constant":
                raise UnknownParameterError(src, where, f"{p.name!r} is a {var.variability} {var.causality} "
                                            "and cannot be set", "bind only parameters and inputs")
            if _fmi_type(var) != p.type:
                raise TypeMismatchError(src, where, f"the value is {p.type} but the FMU variable is {_fmi_type(var)}",
                                        f"write <ssv:{_fmi_type(var)} value=\"...\"/>")
            bound[f"{comp.name}.{p.name}"] = p.value
    # 5. unconnected inputs need a start value
    for comp in system.components:
        for var in descriptions[comp.name].modelVariables:
            if var.causality != "input":
                continue
            full = f"{comp.name}.{var.name}"
            if full in inputs or full in bound:
                continue
            if var.start is None:
                raise UnconnectedInputError(src, f"component {comp.name!r}, input {var.name!r}",
                                            "the input is not connected and has no start value",
                                            f"connect {full} to an output, or give it a value in a "
                                            "ParameterBinding of the component")
    # 6. master settings
    ms = system.master
    names = [c.name for c in system.components]
    if not (math.isfinite(ms.step_size) and ms.step_size > 0):
        raise MasterSettingsError(src, "master stepSize", f"{ms.step_size!r} is not a positive number",
                                  'give e.g. stepSize="1e-3"')
    span = system.stop_time - system.start_time
    if span < ms.step_size * (1 - 1e-9):
        raise MasterSettingsError(src, "DefaultExperiment", f"the run ({span} s) is shorter than one step "
                                  f"({ms.step_size} s)", "give a longer run or a smaller step")
    n = span / ms.step_size
    if abs(n - round(n)) > 1e-9 * max(1.0, n):
        raise MasterSettingsError(src, "DefaultExperiment", f"the run ({system.start_time} to "
                                  f"{system.stop_time} s) is not a whole number of steps of {ms.step_size} s",
                                  "give a stopTime that is startTime plus a multiple of stepSize")
    if ms.algorithm == "gauss-seidel" and ms.order:
        for n in ms.order:
            if n not in names:
                raise UnknownComponentError(src, "master Order", f"no component named {n!r}",
                                            f"use the names: {', '.join(names)}")
        dup = sorted({n for n in ms.order if ms.order.count(n) > 1})
        if dup:
            raise MasterSettingsError(src, "master Order", f"{dup} appear more than once",
                                      "list each component once")
        missing = [n for n in names if n not in ms.order]
        if missing:
            raise MasterSettingsError(src, "master Order", f"{missing} are not in the order",
                                      "list every component once")
        order = list(ms.order)
    else:
        order = names
    for r in ms.record:
        el, _, var = r.partition(".")
        if el not in variables:
            raise UnknownComponentError(src, f"master Record {r!r}", f"no component named {el!r}",
                                        f"write <component>.<variable> with a component of: {', '.join(names)}")
        if var not in variables[el]:
            raise UnknownConnectorError(src, f"master Record {r!r}", f"the FMU of {el!r} has no variable {var!r}",
                                        f"use one of: {_names(variables[el])}")
        if _fmi_type(variables[el][var]) not in ("Real", "Integer", "Boolean"):
            raise TypeMismatchError(src, f"master Record {r!r}", "only Real, Integer and Boolean values are recorded",
                                    "record a numeric variable")
    if ms.output_interval is not None:
        ratio = ms.output_interval / ms.step_size
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            raise MasterSettingsError(src, "master outputInterval",
                                      f"{ms.output_interval} s is not a multiple of the step {ms.step_size} s",
                                      "give a whole multiple of stepSize")
    if ms.iterate:
        for comp in system.components:
            cs = descriptions[comp.name].coSimulation
            if not cs.canGetAndSetFMUstate:
                raise CapabilityError(src, f"component {comp.name!r}",
                                      "iteration needs state rollback but the FMU does not declare "
                                      "canGetAndSetFMUstate", 'build the FMU with state handling or set iterate="false"')
    return ValidatedSystem(system=system, descriptions=descriptions, variables=variables,
                           inputs=inputs, order=order)


def _kind_for(causality):
    return {"input": "input", "output": "output", "parameter": "parameter",
            "calculatedParameter": "calculatedParameter"}.get(causality, "parameter")


def _names(fvars, causalities=None, limit=30):
    names = [n for n, v in fvars.items() if causalities is None or v.causality in causalities]
    text = ", ".join(names[:limit])
    return text + (", ..." if len(names) > limit else "") if names else "(none)"
