"""Native FMUs: the C core and the FMI layer of native/fmi as the FMU's binaries, no Python
on the host.

An FMU is a zip of ``modelDescription.xml``, ``binaries/<platform>/<modelIdentifier>``
(one library per platform, the same for every FMU: what it runs is in the unit file),
``resources/unit.bin`` (hemo_fmu.fmu.unit_file: the unit's arrays and variable table),
``sources/`` (the C sources, so a user can build for a platform we do not),
``documentation/index.html`` and ``model.png``.  The bytes depend only on the inputs and
the tool version: fixed zip timestamps and order, and a GUID derived from the content.
"""
from __future__ import annotations

import hashlib
import html
import io
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..units import BASE_UNITS, DISPLAY_UNITS
from . import unit_file
from .native_vars import TIME, NativeVar, variable_sections

# FMI 3.0 platform tuple -> (FMI 2.0 platform folder or None, library suffix)
PLATFORMS = {
    "x86_64-linux": ("linux64", ".so"),
    "x86_64-windows": ("win64", ".dll"),
    "x86_64-darwin": ("darwin64", ".dylib"),
    "aarch64-darwin": (None, ".dylib"),
    "aarch64-linux": (None, ".so"),
}
BINARY_DIR = Path(__file__).with_name("binaries")  # <platform tuple>/hemo_fmu<suffix>
LIBRARY_STEM = "hemo_fmu"
# where the C sources are: copied into the installed package by setup.py, else the checkout's
PACKAGED_SOURCES = Path(__file__).with_name("sources")
CHECKOUT_NATIVE = Path(__file__).resolve().parents[3] / "native"
SOURCE_DIRS = ("core", "fmi", "fmi/headers")
SOURCE_EXTRA = ("fmi2_python/resource_uri.c", "fmi2_python/resource_uri.h")
UNITY_SOURCE = "fmi/hemo_fmu.c"
LOG_CATEGORIES = (
    ("logEvents", "what the FMU does: instantiate, initialise"),
    ("logStatusWarning", "messages at warning status"),
    ("logStatusDiscard", "a step discarded: a shorter one can succeed"),
    ("logStatusError", "a call refused or failed, with the reason and the fix"),
    ("logStatusFatal", "the instance cannot go on"),
    ("logAll", "all of the above"),
)
_FIXED_TIME = (1980, 1, 1, 0, 0, 0)


class NativeBuildError(RuntimeError):
    """A native FMU cannot be built here (a binary or a source file missing)."""


@dataclass
class NativeUnit:
    """What an FMU of one unit holds, whatever its kind."""
    identifier: str  # the model identifier
    kind: str  # the unit file's kind: tree, heart, windkessel, venous_return
    model_name: str
    description: str
    variables: list[NativeVar]
    sections: dict  # the unit's own unit-file sections
    default_experiment: dict = field(default_factory=lambda: {"startTime": 0.0, "stopTime": 1.0,
                                                               "stepSize": 1.0e-3})
    documentation: str = ""  # an HTML paragraph on what the unit is
    fmi3_variables: list[NativeVar] = field(default_factory=list)  # arrays: FMI 3.0 only
    terminals: dict = field(default_factory=dict)  # {terminal: [member variable names]}

    def variables_of(self, fmi: int) -> list[NativeVar]:
        """The FMU's variables (value reference = position): FMI 3.0 adds its independent
        time and the array variables after the others."""
        return list(self.variables) if fmi == 2 else [*self.variables, TIME, *self.fmi3_variables]


# ---------------------------------------------------------------------- binaries and sources
def binaries() -> dict:
    """{platform tuple: library bytes} of the shipped native binaries (the host's at least)."""
    found = {}
    for platform, (_, suffix) in PLATFORMS.items():
        path = BINARY_DIR / platform / f"{LIBRARY_STEM}{suffix}"
        if path.is_file():
            found[platform] = path.read_bytes()
    if "x86_64-linux" not in found and "x86_64-windows" not in found:
        raise NativeBuildError(
            f"no native FMU binary in {BINARY_DIR} (expected x86_64-linux/{LIBRARY_STEM}.so). "
            "Fix: run native/build_binaries.py, or reinstall hemo-fmu")
    return found


def source_files() -> list[tuple[str, bytes]]:
    """[(path under sources/, bytes)]: every C file the unity build hemo_fmu.c includes."""
    root = PACKAGED_SOURCES if PACKAGED_SOURCES.is_dir() else CHECKOUT_NATIVE
    files = []
    for folder in SOURCE_DIRS:
        for path in sorted((root / folder).glob("*.[ch]")):
            files.append((f"{folder}/{path.name}", path.read_bytes()))
    for rel in SOURCE_EXTRA:
        files.append((rel, (root / rel).read_bytes()))
    if not any(rel == UNITY_SOURCE for rel, _ in files):
        raise NativeBuildError(f"the FMU's C sources are not in {root}. Fix: reinstall hemo-fmu")
    return sorted(files)


# ---------------------------------------------------------------------- model description
def _number(value) -> str:
    return repr(float(value))


def _real_attributes(v: NativeVar, with_start: bool) -> dict:
    attrs = {}
    if v.si_unit:
        attrs["unit"] = v.si_unit
        if v.si_unit in DISPLAY_UNITS:
            attrs["displayUnit"] = DISPLAY_UNITS[v.si_unit][0][0]
    if with_start:
        attrs["start"] = _number(v.start)
    if v.min is not None:
        attrs["min"] = _number(v.min)
    if v.max is not None:
        attrs["max"] = _number(v.max)
    if v.nominal is not None:
        attrs["nominal"] = _number(v.nominal)
    return attrs


def _initial(v: NativeVar) -> str | None:
    if v.causality == "output":
        return "calculated"
    return None  # parameters and inputs: exact (FMI 2.0's default for them)


def model_description_fmi2(unit: NativeUnit, guid: str) -> bytes:
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": unit.model_name, "guid": guid,
        "description": unit.description, "author": "hemo-fmu", "version": __version__,
        "license": "Apache-2.0", "generationTool": f"hemo-fmu {__version__}",
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0"})
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": unit.identifier, "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"})
    sources = ET.SubElement(cs, "SourceFiles")
    ET.SubElement(sources, "File", {"name": UNITY_SOURCE})
    _unit_definitions(root, unit.variables)
    cats = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", {"name": name, "description": text})
    ET.SubElement(root, "DefaultExperiment", {k: _number(v) for k, v in unit.default_experiment.items()})
    mv = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(unit.variables):
        attrs = {"name": v.name, "valueReference": str(vr), "description": v.description,
                 "causality": v.causality, "variability": v.variability}
        initial = _initial(v)
        if initial:
            attrs["initial"] = initial
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        with_start = initial != "calculated"
        if v.type == "real":
            ET.SubElement(sv, "Real", _real_attributes(v, with_start))
        elif v.type == "int":
            a = {"start": str(int(v.start))} if with_start else {}
            if v.min is not None:
                a["min"] = str(int(v.min))
            if v.max is not None:
                a["max"] = str(int(v.max))
            ET.SubElement(sv, "Integer", a)
        else:
            ET.SubElement(sv, "Boolean", {"start": "true" if v.start else "false"} if with_start else {})
    ms = ET.SubElement(root, "ModelStructure")
    outputs = [k for k, v in enumerate(unit.variables) if v.causality == "output"]
    if outputs:
        out_el = ET.SubElement(ms, "Outputs")
        # an output depends on an input within a step only where it follows it at once (the
        # heart's valve state, the Windkessel's inlet pressure); the rest act over the next
        # step, so a master sees no algebraic loop that is not there
        index = {v.name: k for k, v in enumerate(unit.variables)}
        for k in outputs:
            deps = [index[n] + 1 for n in unit.variables[k].depends_on]
            attrs = {"index": str(k + 1), "dependencies": " ".join(map(str, deps))}
            if deps:
                attrs["dependenciesKind"] = " ".join("dependent" for _ in deps)
            ET.SubElement(out_el, "Unknown", attrs)
        init_el = ET.SubElement(ms, "InitialUnknowns")
        # the initial outputs follow from the parameters (and start values) only
        knowns = [k for k, v in enumerate(unit.variables)
                  if v.causality == "parameter" and v.variability in ("fixed", "tunable")]
        for k in outputs:
            ET.SubElement(init_el, "Unknown", {
                "index": str(k + 1), "dependencies": " ".join(str(j + 1) for j in knowns),
                "dependenciesKind": " ".join("dependent" for _ in knowns)})
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


_FMI3_TYPES = {"real": "Float64", "int": "Int32", "bool": "Boolean"}


def model_description_fmi3(unit: NativeUnit, token: str) -> bytes:
    variables = unit.variables_of(3)
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": unit.model_name, "instantiationToken": token,
        "description": unit.description, "author": "hemo-fmu", "version": __version__,
        "license": "Apache-2.0", "generationTool": f"hemo-fmu {__version__}",
        "variableNamingConvention": "structured"})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": unit.identifier, "needsExecutionTool": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canGetAndSetFMUState": "true",
        "canSerializeFMUState": "true", "providesDirectionalDerivatives": "false",
        "providesAdjointDerivatives": "false", "providesPerElementDependencies": "false",
        "canHandleVariableCommunicationStepSize": "true", "maxOutputDerivativeOrder": "0",
        "providesIntermediateUpdate": "false", "mightReturnEarlyFromDoStep": "false",
        "canReturnEarlyAfterIntermediateUpdate": "false", "hasEventMode": "false",
        "providesEvaluateDiscreteStates": "false"})
    _unit_definitions(root, variables)
    cats = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", {"name": name, "description": text})
    ET.SubElement(root, "DefaultExperiment", {k: _number(v) for k, v in unit.default_experiment.items()})
    mv = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(variables):
        attrs = {"name": v.name, "valueReference": str(vr), "description": v.description,
                 "causality": v.causality, "variability": v.variability}
        initial = _initial(v)
        if initial:
            attrs["initial"] = initial
        with_start = initial != "calculated" and v.causality != "independent"
        if v.type == "real":
            attrs.update(_real_attributes(v, with_start))
        elif v.type == "int":
            if with_start:
                attrs["start"] = str(int(v.start))
            if v.min is not None:
                attrs["min"] = str(int(v.min))
            if v.max is not None:
                attrs["max"] = str(int(v.max))
        elif with_start:
            attrs["start"] = "true" if v.start else "false"
        el = ET.SubElement(mv, _FMI3_TYPES[v.type], attrs)
        if v.count > 1:
            ET.SubElement(el, "Dimension", {"start": str(v.count)})
    ms = ET.SubElement(root, "ModelStructure")
    outputs = [k for k, v in enumerate(variables) if v.causality == "output"]
    knowns = [k for k, v in enumerate(variables)
              if v.causality == "parameter" and v.variability in ("fixed", "tunable")]
    index = {v.name: k for k, v in enumerate(variables)}
    for k in outputs:  # as in FMI 2.0: only the outputs that follow an input at once
        deps = [index[n] for n in variables[k].depends_on]
        attrs = {"valueReference": str(k), "dependencies": " ".join(map(str, deps))}
        if deps:
            attrs["dependenciesKind"] = " ".join("dependent" for _ in deps)
        ET.SubElement(ms, "Output", attrs)
    for k in outputs:
        ET.SubElement(ms, "InitialUnknown", {
            "valueReference": str(k), "dependencies": " ".join(str(j) for j in knowns),
            "dependenciesKind": " ".join("dependent" for _ in knowns)})
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def build_description_fmi3() -> bytes:
    """sources/buildDescription.xml: one unity source, C11, the include folders."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    conf = ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": "*",
                                                      "description": "any model identifier"})
    fs = ET.SubElement(conf, "SourceFileSet", {"language": "C99", "compiler": "cc",
                                               "compilerOptions": "-std=c11 -O2"})
    ET.SubElement(fs, "SourceFile", {"name": UNITY_SOURCE})
    ET.SubElement(fs, "IncludeDirectory", {"name": "fmi/headers"})
    ET.SubElement(conf, "Library", {"name": "m", "description": "libm (not on Windows)"})
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def terminals_fmi3(unit: NativeUnit) -> bytes:
    """terminalsAndIcons/terminalsAndIcons.xml: each port's variables as one terminal."""
    root = ET.Element("fmiTerminalsAndIcons", {"fmiVersion": "3.0"})
    terms = ET.SubElement(root, "Terminals")
    for name, members in unit.terminals.items():
        t = ET.SubElement(terms, "Terminal", {"name": name, "matchingRule": "bus",
                                              "description": f"the variables of port {name}"})
        for variable in members:
            ET.SubElement(t, "TerminalMemberVariable", {
                "variableName": variable, "memberName": variable.rpartition(".")[2],
                "variableKind": "signal"})
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def _unit_definitions(root, variables):
    used = sorted({v.si_unit for v in variables if v.type == "real" and v.si_unit})
    if not used:
        return
    defs = ET.SubElement(root, "UnitDefinitions")
    for name in used:
        el = ET.SubElement(defs, "Unit", {"name": name})
        ET.SubElement(el, "BaseUnit", {k: str(v) for k, v in BASE_UNITS[name].items()})
        for display, factor in DISPLAY_UNITS.get(name, []):
            ET.SubElement(el, "DisplayUnit", {"name": display, "factor": repr(factor)})


# ---------------------------------------------------------------------- documentation
def documentation_html(unit: NativeUnit, fmi: int = 2) -> bytes:
    rows = "\n".join(
        f"<tr><td><code>{html.escape(v.name)}</code></td><td>{v.causality}</td>"
        f"<td>{v.variability}</td><td>{html.escape(v.si_unit)}</td>"
        f"<td>{html.escape(_range_text(v))}</td><td>{html.escape(v.description)}</td></tr>"
        for v in unit.variables_of(fmi))
    platforms = ", ".join(sorted(binaries()))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(unit.identifier)}</title></head>
<body>
<h1>{html.escape(unit.model_name)} ({html.escape(unit.identifier)})</h1>
<p>{html.escape(unit.description)}</p>
{unit.documentation}
<p>FMI {fmi}.0 co-simulation, built by hemo-fmu {__version__}. Binaries: {platforms}; the C
sources are in <code>sources/</code> (compile <code>{UNITY_SOURCE}</code> as a shared library,
for example <code>cc -std=c11 -O2 -shared -fPIC -fvisibility=hidden {UNITY_SOURCE} -lm
-lpthread</code>). Nothing else is needed on the host.</p>
<h2>Variables</h2>
<table border="1">
<tr><th>name</th><th>causality</th><th>variability</th><th>unit</th><th>range</th><th>meaning</th></tr>
{rows}
</table>
</body></html>
""".encode()


def _range_text(v: NativeVar) -> str:
    if v.min is None and v.max is None:
        return ""
    lo = "-inf" if v.min is None else f"{v.min:g}"
    hi = "inf" if v.max is None else f"{v.max:g}"
    return f"{'(' if v.min_exclusive else '['}{lo}, {hi}{')' if v.max_exclusive else ']'}"


def model_png(unit: NativeUnit) -> bytes:
    """The FMU's icon: the unit's kind and name on a plain tile (deterministic bytes)."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    fig = Figure(figsize=(1.28, 1.28), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    colour = {"tree": "#b22222", "heart": "#8b0000", "windkessel": "#1f4e79",
              "venous_return": "#2e5d34"}.get(unit.kind, "#444444")
    ax.add_patch(matplotlib.patches.FancyBboxPatch((0.06, 0.06), 0.88, 0.88,
                                                   boxstyle="round,pad=0.02", color=colour))
    ax.text(0.5, 0.62, unit.kind.replace("_", "\n"), ha="center", va="center", color="white",
            fontsize=12, weight="bold")
    ax.text(0.5, 0.25, "hemo-fmu", ha="center", va="center", color="white", fontsize=8)
    out = io.BytesIO()
    fig.savefig(out, format="png", metadata={"Software": None})
    return out.getvalue()


# ---------------------------------------------------------------------- the archive
def content_guid(*parts: bytes) -> str:
    """A GUID from the content (SHA-256 of the parts): the same FMU gives the same GUID, and
    no build machine's address or clock goes into it."""
    h = hashlib.sha256()
    for p in parts:
        h.update(hashlib.sha256(p).digest())
    x = h.hexdigest()
    return "{" + f"{x[:8]}-{x[8:12]}-5{x[13:16]}-a{x[17:20]}-{x[20:32]}" + "}"


def _entry(name: str, mode: int) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name, date_time=_FIXED_TIME)
    info.external_attr = (0o100000 | mode) << 16
    info.compress_type = zipfile.ZIP_DEFLATED
    info.create_system = 3
    return info


def archive(unit: NativeUnit, fmi: int = 2) -> bytes:
    """The FMU's bytes (FMI 2.0 or 3.0)."""
    if fmi not in (2, 3):
        raise ValueError(f"fmi = {fmi!r}: give 2 or 3")
    libs = binaries()
    sources = source_files()
    describe = model_description_fmi2 if fmi == 2 else model_description_fmi3
    body = dict(unit.sections)
    body.update(variable_sections(unit.variables_of(fmi)))
    body.update(kind=unit.kind, model_identifier=unit.identifier)
    draft = unit_file.encode(dict(body, guid=""))
    guid = content_guid(__version__.encode(), draft, describe(unit, "{}"),
                        *[p.encode() + b"\0" + b for p, b in sorted(libs.items())],
                        *[r.encode() + b"\0" + b for r, b in sources])
    files = {"modelDescription.xml": (describe(unit, guid), 0o644),
             "resources/unit.bin": (unit_file.encode(dict(body, guid=guid)), 0o644),
             "documentation/index.html": (documentation_html(unit, fmi), 0o644)}
    if fmi == 2:
        files["model.png"] = (model_png(unit), 0o644)
    else:
        files["terminalsAndIcons/icon.png"] = (model_png(unit), 0o644)
        files["sources/buildDescription.xml"] = (build_description_fmi3(), 0o644)
        if unit.terminals:
            files["terminalsAndIcons/terminalsAndIcons.xml"] = (terminals_fmi3(unit), 0o644)
    for platform, data in libs.items():
        fmi2_dir, suffix = PLATFORMS[platform]
        folder = fmi2_dir if fmi == 2 else platform
        if folder:
            files[f"binaries/{folder}/{unit.identifier}{suffix}"] = (data, 0o755)
    for rel, data in sources:
        files[f"sources/{rel}"] = (data, 0o644)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as z:
        for name in sorted(files):
            data, mode = files[name]
            z.writestr(_entry(name, mode), data, compress_type=zipfile.ZIP_DEFLATED,
                       compresslevel=9)
    return out.getvalue()


def write_native_fmu(unit: NativeUnit, out_path, fmi: int = 2) -> Path:
    """Write the FMU (FMI 2.0 or 3.0) to out_path: atomically, recorded, never over a file
    hemo-fmu did not write (hemo_fmu.outputs)."""
    from ..outputs import check_output_file, write_output_file
    out_path = check_output_file(out_path, ".fmu", option="FMU path").resolve()
    data = archive(unit, fmi)
    write_output_file(out_path, "fmu", data=data)
    return out_path
