"""SSP 1.0 system files: read and write ``.ssd`` (and ``.ssv`` parameter sets) with xml.etree.

What is read (everything else of SSP 1.0 is either ignored, as annotations of
other tools are, or refused with a named error: nested systems, system-level
connectors, non-FMU components):

* ``ssd:SystemStructureDescription`` ``name`` / ``ssd:System`` ``name``;
* ``ssd:Elements/ssd:Component``: ``name``, ``source`` (FMU path relative to
  the .ssd), ``type`` (``application/x-fmu-sharedlibrary``),
  ``ssd:Connectors/ssd:Connector`` (``name``, ``kind``, one of ``ssc:Real``
  [``unit``], ``ssc:Integer``, ``ssc:Boolean``, ``ssc:String``) and
  ``ssd:ParameterBindings/ssd:ParameterBinding`` (``source`` = an .ssv file,
  or inline ``ssd:ParameterValues/ssv:ParameterSet``; optional ``prefix``);
* ``ssd:Connections/ssd:Connection`` (``startElement``/``startConnector`` ->
  ``endElement``/``endConnector``); a connection may carry the toolkit's
  annotation ``<hemo:Connection extrapolate="false"/>``;
* ``ssd:DefaultExperiment`` (``startTime``, ``stopTime``) with the master
  settings in the toolkit's own annotation (``MASTER_ANNOTATION``), see
  ``MasterSettings``.  The writer also adds the Open Simulation Platform's
  ``osp:FixedStepAlgorithm`` annotation so that libcosim picks the same step.

The writer uses the prefixes ``ssd``, ``ssc``, ``ssv``, ``osp`` and ``hemo``
literally (libcosim's parser matches the prefixed names) and writes one
ParameterBinding per component (libcosim applies only the first).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from ..units import BASE_UNITS
from .errors import MasterSettingsError, MissingParameterSetError, SSDSyntaxError, TypeMismatchError

NS_SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
NS_SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
NS_SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
NS_OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
NS_HEMO = "urn:hemo-fmu:ssp:master:1"
MASTER_ANNOTATION = "org.hemo-fmu.master"
OSP_ANNOTATION = "com.opensimulationplatform"
FMU_TYPE = "application/x-fmu-sharedlibrary"

for _prefix, _uri in (("ssd", NS_SSD), ("ssc", NS_SSC), ("ssv", NS_SSV), ("osp", NS_OSP),
                      ("hemo", NS_HEMO)):
    ET.register_namespace(_prefix, _uri)

CONNECTOR_KINDS = ("input", "output", "parameter", "calculatedParameter", "inout")
TYPES = ("Real", "Integer", "Boolean", "String")
ALGORITHMS = ("jacobi", "gauss-seidel")
EXTRAPOLATIONS = ("none", "linear")
HOLDS = ("end", "mean")
START_INPUTS = ("outputs", "zero")


def _q(ns, tag):
    return f"{{{ns}}}{tag}"


# ---------------------------------------------------------------------- data
@dataclass
class Connector:
    name: str
    kind: str  # input | output | parameter | calculatedParameter | inout
    type: str  # Real | Integer | Boolean | String
    unit: str | None = None


@dataclass
class Parameter:
    """One value of a parameter set (applied before initialization; may target an input)."""
    name: str
    type: str
    value: float | int | bool | str
    unit: str | None = None


@dataclass
class ParameterBinding:
    """Inline values, or ``source`` = an .ssv file (relative to the .ssd); ``prefix`` is prepended."""
    parameters: list = field(default_factory=list)
    source: str | None = None
    prefix: str = ""
    name: str = "parameters"


@dataclass
class Component:
    name: str
    source: str  # as written in the .ssd (relative to it)
    connectors: list = field(default_factory=list)
    bindings: list = field(default_factory=list)
    path: Path | None = None  # resolved FMU path
    description: str | None = None

    def connector(self, name) -> Connector | None:
        for c in self.connectors:
            if c.name == name:
                return c
        return None

    def parameter_values(self) -> list:
        """All bound values in binding order (later ones win), with the binding's prefix applied."""
        out = []
        for b in self.bindings:
            out += [Parameter(b.prefix + p.name, p.type, p.value, p.unit) for p in b.parameters]
        return out


@dataclass
class Connection:
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str
    extrapolate: bool = True  # the toolkit's per-connection annotation

    @property
    def start(self):
        return f"{self.start_element}.{self.start_connector}"

    @property
    def end(self):
        return f"{self.end_element}.{self.end_connector}"


@dataclass
class MasterSettings:
    """The master's settings: ``<hemo:Master>`` in the DefaultExperiment annotation.

    * ``step_size`` [s]: the fixed macro step (communication interval);
    * ``algorithm``: ``jacobi`` (every unit steps from the values at t) or
      ``gauss-seidel`` (units step one after another in ``order``, each with
      the outputs the units before it produced over the same step);
    * ``order``: component names for Gauss-Seidel (all components, once);
    * ``extrapolation``: ``none`` (inputs held at the last exchanged value) or
      ``linear`` (an input whose source has not yet stepped is held at the
      mean over the coming step of the line through the last two values,
      y_k + (y_k - y_(k-1))/2); connections annotated ``extrapolate="false"``
      are never extrapolated;
    * ``iterate``: repeat each macro step, rolling every FMU back with
      fmi2GetFMUstate/fmi2SetFMUstate, until the inputs that came from units
      not yet stepped agree with what those units produced:
      |u_new - u_used| <= ``absolute_tolerance`` + ``tolerance`` * max(|u_new|, s)
      with s the largest |value| the signal had so far (default tolerance 1e-4:
      at a 5 ms step on the aortic bifurcation 1e-6 takes 5.5 passes a step
      instead of 3.5 for the same result to 0.01 mmHg); at most
      ``max_iterations`` passes (a step that does not converge is counted and
      reported in summary.json, not an error);
    * ``hold``: what an iterated input holds over the step: ``end`` (the
      source's value at t+h) or ``mean`` ((y(t) + y(t+h)) / 2);
    * ``output_interval`` [s]: results.csv gets a row every this long (a
      multiple of the step; default every step);
    * ``period`` [s]: optional; summary.json then reports each signal's
      min/max/mean over the last full period;
    * ``record``: extra outputs (``<component>.<variable>``) written to
      results.csv besides every connected output;
    * ``start_inputs``: what the connected inputs hold over the first step:
      ``outputs`` (their sources' outputs after initialisation, the default) or
      ``zero`` (0 and false, whatever the sources say: what fmpy's simulate_ssp
      does, so that its runs can be reproduced; fmus/README.md).
    """
    step_size: float = 1.0e-3
    algorithm: str = "gauss-seidel"
    order: list | None = None
    extrapolation: str = "none"
    iterate: bool = False
    tolerance: float = 1.0e-4
    absolute_tolerance: float = 0.0
    max_iterations: int = 20
    hold: str = "mean"
    output_interval: float | None = None
    period: float | None = None
    record: list = field(default_factory=list)
    start_inputs: str = "outputs"


@dataclass
class System:
    name: str
    components: list = field(default_factory=list)
    connections: list = field(default_factory=list)
    start_time: float = 0.0
    stop_time: float = 1.0
    master: MasterSettings = field(default_factory=MasterSettings)
    description: str | None = None
    source: Path | None = None  # the .ssd read (None when built in Python)

    def component(self, name) -> Component | None:
        for c in self.components:
            if c.name == name:
                return c
        return None


# ---------------------------------------------------------------------- reading
class _Ctx:
    def __init__(self, source):
        self.source = str(source)

    def fail(self, where, problem, fix, cls=SSDSyntaxError):
        raise cls(self.source, where, problem, fix)

    def attr(self, el, key, where, default=None, required=True):
        value = el.get(key)
        if value is None:
            if required and default is None:
                self.fail(where, f"attribute {key!r} is missing", f"add {key}=\"...\" to the element")
            return default
        return value

    def number(self, el, key, where, default=None, positive=False, cls=SSDSyntaxError):
        text = el.get(key)
        if text is None:
            if default is None:
                self.fail(where, f"attribute {key!r} is missing", f"add {key}=\"<number>\"", cls)
            return default
        try:
            value = float(text)
        except ValueError:
            self.fail(where, f"{key}={text!r} is not a number", f"write {key} as a decimal number", cls)
        if not math.isfinite(value) or (positive and value <= 0):
            self.fail(where, f"{key}={text!r} must be a {'positive ' if positive else ''}finite number",
                      f"give {key} as a {'positive ' if positive else ''}number", cls)
        return value


def _parse_xml(path, ctx, what):
    from ..filetypes import input_problem
    problem = input_problem(path)
    if problem is not None:  # a FIFO would block the parser, a huge file fill the memory
        ctx.fail("file", problem, f"give the path of an {what} (a regular file)")
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        ctx.fail("file", f"is not well-formed XML ({exc})", f"fix the XML syntax of the {what}")


def _type_of(el, ctx, where, ns=NS_SSC):
    """The type child (ssc:Real / ... or ssv:Real / ...) of a connector or parameter."""
    for t in TYPES:
        child = el.find(_q(ns, t))
        if child is not None:
            return t, child
    for t in ("Enumeration", "Binary"):
        if el.find(_q(ns, t)) is not None:
            ctx.fail(where, f"type {t} is not supported", "use Real, Integer, Boolean or String",
                     cls=TypeMismatchError)
    return None, None


def _parse_value(text, type_, ctx, where):
    try:
        if type_ == "Real":
            value = float(text)
            if not math.isfinite(value):
                raise ValueError
            return value
        if type_ == "Integer":
            return int(text)
        if type_ == "Boolean":
            if text in ("true", "1"):
                return True
            if text in ("false", "0"):
                return False
            raise ValueError
        return text
    except (TypeError, ValueError):
        ctx.fail(where, f"value {text!r} is not a valid {type_}",
                 f"write a {type_} value" + (' ("true" or "false")' if type_ == "Boolean" else ""),
                 cls=TypeMismatchError)


def _read_parameter_set(el, ctx, where):
    if el is None or el.tag != _q(NS_SSV, "ParameterSet"):
        ctx.fail(where, "no ssv:ParameterSet", "write <ssv:ParameterSet version=\"1.0\" name=\"...\">")
    params_el = el.find(_q(NS_SSV, "Parameters"))
    out = []
    if params_el is None:
        return el.get("name", "parameters"), out
    for k, p in enumerate(params_el.findall(_q(NS_SSV, "Parameter"))):
        pw = f"{where}/Parameter[{k}]"
        name = ctx.attr(p, "name", pw)
        type_, child = _type_of(p, ctx, f"{pw} ({name})", ns=NS_SSV)
        if type_ is None:
            ctx.fail(f"{pw} ({name})", "no value element", 'add e.g. <ssv:Real value="1.0"/>')
        value = _parse_value(ctx.attr(child, "value", f"{pw} ({name})"), type_, ctx, f"{pw} ({name})")
        out.append(Parameter(name, type_, value, child.get("unit")))
    return el.get("name", "parameters"), out


def read_ssv(path) -> tuple:
    """(name, [Parameter]) of an SSP 1.0 parameter set file."""
    path = Path(path)
    ctx = _Ctx(path)
    if not path.exists():
        raise MissingParameterSetError(path, "file", "does not exist", "give the path of an .ssv file")
    return _read_parameter_set(_parse_xml(path, ctx, ".ssv file"), ctx, "ssv:ParameterSet")


def read_ssd(path) -> System:
    """Read an SSP 1.0 .ssd into a ``System`` (syntax only; see validate.load_system for the checks)."""
    path = Path(path)
    ctx = _Ctx(path)
    if not path.exists():
        raise SSDSyntaxError(path, "file", "does not exist", "give the path of a system .ssd file")
    root = _parse_xml(path, ctx, ".ssd file")
    if root.tag != _q(NS_SSD, "SystemStructureDescription"):
        ctx.fail("root", f"the root element is {root.tag!r}, not ssd:SystemStructureDescription",
                 f"write an SSP 1.0 system structure description (namespace {NS_SSD})")
    version = root.get("version", "1.0")
    if not version.startswith("1."):
        ctx.fail("SystemStructureDescription.version", f"version {version!r} is not SSP 1.x",
                 'write version="1.0"')
    sys_el = root.find(_q(NS_SSD, "System"))
    if sys_el is None:
        ctx.fail("ssd:System", "missing", "add one <ssd:System name=\"...\"> element")
    system = System(name=root.get("name") or sys_el.get("name") or path.stem,
                    description=sys_el.get("description"), source=path)
    if sys_el.find(_q(NS_SSD, "Connectors")) is not None and \
            len(sys_el.find(_q(NS_SSD, "Connectors"))):
        ctx.fail("System/Connectors", "system-level connectors are not supported",
                 "connect the components to each other directly")
    elements = sys_el.find(_q(NS_SSD, "Elements"))
    if elements is None or not len(elements):
        ctx.fail("System/Elements", "the system has no components", "add <ssd:Component> elements")
    names = set()
    for k, el in enumerate(elements):
        where = f"Elements[{k}]"
        if el.tag == _q(NS_SSD, "System"):
            ctx.fail(where, "nested systems are not supported", "flatten the system into one ssd:System")
        if el.tag != _q(NS_SSD, "Component"):
            ctx.fail(where, f"element {el.tag!r} is not supported", "use ssd:Component elements")
        system.components.append(_read_component(el, ctx, where, path.parent))
        name = system.components[-1].name
        if name in names:
            ctx.fail(f"{where} ({name})", f"the component name {name!r} is used twice",
                     "give every component a unique name")
        names.add(name)
    conns = sys_el.find(_q(NS_SSD, "Connections"))
    for k, el in enumerate(conns if conns is not None else []):
        if el.tag != _q(NS_SSD, "Connection"):
            continue
        where = f"Connections[{k}]"
        start_el, end_el = el.get("startElement"), el.get("endElement")
        if start_el is None or end_el is None:
            ctx.fail(where, "a connection to a system-level connector (no startElement/endElement)",
                     "connect two components: give startElement and endElement")
        conn = Connection(start_el, ctx.attr(el, "startConnector", where), end_el,
                          ctx.attr(el, "endConnector", where))
        if el.find(_q(NS_SSC, "LinearTransformation")) is not None or \
                el.find(_q(NS_SSC, "MapTransformation")) is not None:
            ctx.fail(f"{where} ({conn.start} -> {conn.end})", "connection transformations are not supported",
                     "connect variables of the same unit without a transformation")
        for ann in _annotations(el, MASTER_ANNOTATION):
            c = ann.find(_q(NS_HEMO, "Connection"))
            if c is not None and c.get("extrapolate") is not None:
                conn.extrapolate = _bool_attr(c, "extrapolate", ctx, where)
        system.connections.append(conn)
    _read_default_experiment(root, system, ctx)
    return system


def _annotations(el, type_):
    anns = el.find(_q(NS_SSD, "Annotations"))
    if anns is None:
        return []
    return [a for a in anns.findall(_q(NS_SSC, "Annotation")) if a.get("type") == type_]


def _bool_attr(el, key, ctx, where, cls=SSDSyntaxError):
    text = el.get(key)
    if text in ("true", "1"):
        return True
    if text in ("false", "0"):
        return False
    ctx.fail(where, f"{key}={text!r} is not a boolean", f'write {key}="true" or "false"', cls)


def _read_component(el, ctx, where, base_dir):
    name = ctx.attr(el, "name", where)
    where = f"{where} ({name})"
    type_ = el.get("type", FMU_TYPE)
    if type_ != FMU_TYPE:
        ctx.fail(where, f"component type {type_!r} is not supported",
                 f'only FMUs: type="{FMU_TYPE}" (or leave type out)')
    source = ctx.attr(el, "source", where)
    comp = Component(name=name, source=source, path=(base_dir / source), description=el.get("description"))
    conns = el.find(_q(NS_SSD, "Connectors"))
    seen = set()
    for k, c in enumerate(conns if conns is not None else []):
        if c.tag != _q(NS_SSD, "Connector"):
            continue
        cw = f"{where}/Connectors[{k}]"
        cname = ctx.attr(c, "name", cw)
        kind = ctx.attr(c, "kind", f"{cw} ({cname})")
        if kind not in CONNECTOR_KINDS:
            ctx.fail(f"{cw} ({cname})", f"kind {kind!r} is not an SSP connector kind",
                     f"use one of: {', '.join(CONNECTOR_KINDS)}")
        t, child = _type_of(c, ctx, f"{cw} ({cname})")
        if t is None:
            ctx.fail(f"{cw} ({cname})", "no type element", 'add e.g. <ssc:Real unit="Pa"/>')
        if cname in seen:
            ctx.fail(f"{cw} ({cname})", "connector declared twice", "declare each connector once")
        seen.add(cname)
        comp.connectors.append(Connector(cname, kind, t, child.get("unit")))
    binds = el.find(_q(NS_SSD, "ParameterBindings"))
    for k, b in enumerate(binds if binds is not None else []):
        if b.tag != _q(NS_SSD, "ParameterBinding"):
            continue
        bw = f"{where}/ParameterBindings[{k}]"
        prefix = b.get("prefix", "")
        src = b.get("source")
        if src is not None:
            ssv = base_dir / src
            if not ssv.exists():
                raise MissingParameterSetError(ctx.source, bw, f"parameter set file {ssv} does not exist",
                                               "give the .ssv path relative to the .ssd, or write the values inline")
            sctx = _Ctx(ssv)
            pname, params = _read_parameter_set(_parse_xml(ssv, sctx, ".ssv file"), sctx, "ssv:ParameterSet")
            comp.bindings.append(ParameterBinding(params, source=src, prefix=prefix, name=pname))
        else:
            values = b.find(_q(NS_SSD, "ParameterValues"))
            if values is None:
                ctx.fail(bw, "neither a source nor inline ssd:ParameterValues",
                         'add source="file.ssv" or <ssd:ParameterValues><ssv:ParameterSet ...>')
            pname, params = _read_parameter_set(values.find(_q(NS_SSV, "ParameterSet")), ctx, bw)
            comp.bindings.append(ParameterBinding(params, prefix=prefix, name=pname))
    return comp


def _read_default_experiment(root, system, ctx):
    de = root.find(_q(NS_SSD, "DefaultExperiment"))
    M = MasterSettingsError
    if de is None:
        ctx.fail("DefaultExperiment", "missing", 'add <ssd:DefaultExperiment startTime="0" stopTime="...">', M)
    system.start_time = ctx.number(de, "startTime", "DefaultExperiment", default=0.0, cls=M)
    system.stop_time = ctx.number(de, "stopTime", "DefaultExperiment", cls=M)
    if system.stop_time <= system.start_time:
        ctx.fail("DefaultExperiment", f"stopTime {system.stop_time} is not after startTime {system.start_time}",
                 "give a stopTime later than startTime", M)
    ms = MasterSettings()
    mine = _annotations(de, MASTER_ANNOTATION)
    osp = _annotations(de, OSP_ANNOTATION)
    m = mine[0].find(_q(NS_HEMO, "Master")) if mine else None
    where = "DefaultExperiment/Annotation[org.hemo-fmu.master]/hemo:Master"
    if m is None:
        # no settings of ours: take libcosim's step if there is one, else the defaults
        for ann in osp:
            fs = ann.find(f"{_q(NS_OSP, 'Algorithm')}/{_q(NS_OSP, 'FixedStepAlgorithm')}")
            if fs is not None:
                ms.step_size = ctx.number(fs, "baseStepSize", "osp:FixedStepAlgorithm", positive=True, cls=M)
        system.master = ms
        return
    ms.step_size = ctx.number(m, "stepSize", where, positive=True, cls=M)
    ms.algorithm = m.get("algorithm", ms.algorithm)
    if ms.algorithm not in ALGORITHMS:
        ctx.fail(where, f"algorithm={ms.algorithm!r} is not known", f"use one of: {', '.join(ALGORITHMS)}", M)
    ms.extrapolation = m.get("extrapolation", ms.extrapolation)
    if ms.extrapolation not in EXTRAPOLATIONS:
        ctx.fail(where, f"extrapolation={ms.extrapolation!r} is not known",
                 f"use one of: {', '.join(EXTRAPOLATIONS)}", M)
    if m.get("iterate") is not None:
        ms.iterate = _bool_attr(m, "iterate", ctx, where, M)
    ms.tolerance = ctx.number(m, "tolerance", where, default=ms.tolerance, cls=M)
    ms.absolute_tolerance = ctx.number(m, "absoluteTolerance", where, default=ms.absolute_tolerance, cls=M)
    if ms.tolerance < 0 or ms.absolute_tolerance < 0 or (ms.iterate and ms.tolerance == 0
                                                           and ms.absolute_tolerance == 0):
        ctx.fail(where, "tolerances must be >= 0 and not both 0 when iterating",
                 'give e.g. tolerance="1e-6"', M)
    n = m.get("maxIterations")
    if n is not None:
        try:
            ms.max_iterations = int(n)
        except ValueError:
            ms.max_iterations = 0
        if ms.max_iterations < 1:
            ctx.fail(where, f"maxIterations={n!r} is not a positive integer", 'give e.g. maxIterations="20"', M)
    ms.hold = m.get("hold", ms.hold)
    if ms.hold not in HOLDS:
        ctx.fail(where, f"hold={ms.hold!r} is not known", f"use one of: {', '.join(HOLDS)}", M)
    ms.start_inputs = m.get("startInputs", ms.start_inputs)
    if ms.start_inputs not in START_INPUTS:
        ctx.fail(where, f"startInputs={ms.start_inputs!r} is not known",
                 f"use one of: {', '.join(START_INPUTS)}", M)
    if m.get("outputInterval") is not None:
        ms.output_interval = ctx.number(m, "outputInterval", where, positive=True, cls=M)
    if m.get("period") is not None:
        ms.period = ctx.number(m, "period", where, positive=True, cls=M)
    order = m.find(_q(NS_HEMO, "Order"))
    if order is not None:
        steps = order.findall(_q(NS_HEMO, "Step"))
        ms.order = [ctx.attr(s, "component", f"{where}/Order/Step") for s in steps] if steps \
            else (order.text or "").split()
    ms.record = [ctx.attr(r, "variable", f"{where}/Record") for r in m.findall(_q(NS_HEMO, "Record"))]
    system.master = ms


# ---------------------------------------------------------------------- writing
# SI units the toolkit's FMUs use, as SSP unit definitions (exponents of kg, m, s): the
# FMUs' own table, plus an older spelling of the resistance unit that .ssd files may carry
UNIT_DEFINITIONS = {**BASE_UNITS, "Pa s m^-3": BASE_UNITS["Pa.s/m3"]}


def _fmt(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _parameter_set_element(name, params, parent=None):
    attrs = {"version": "1.0", "name": name}
    ps = ET.Element(_q(NS_SSV, "ParameterSet"), attrs) if parent is None else \
        ET.SubElement(parent, _q(NS_SSV, "ParameterSet"), attrs)
    pl = ET.SubElement(ps, _q(NS_SSV, "Parameters"))
    for p in params:
        pe = ET.SubElement(pl, _q(NS_SSV, "Parameter"), {"name": p.name})
        attrs = {"value": _fmt(p.value)}
        if p.unit and p.type == "Real":
            attrs["unit"] = p.unit
        ET.SubElement(pe, _q(NS_SSV, p.type), attrs)
    return ps


def write_ssv(path, name, params):
    """Write an SSP 1.0 parameter set (.ssv)."""
    el = _parameter_set_element(name, params)
    _write_tree(el, path)


def _write_tree(el, path, comment=None):
    ET.indent(el, space="  ")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = ET.tostring(el, encoding="unicode", xml_declaration=False)
    head = '<?xml version="1.0" encoding="UTF-8"?>\n'
    if comment:
        head += "<!--\n" + "\n".join("  " + line if line else "" for line in
                                        comment.replace("--", "- -").splitlines()) + "\n-->\n"
    from ..manifest import atomic_write
    atomic_write(path, (head + data + "\n").encode())  # a full disk never leaves half a file


def system_to_element(system: System) -> ET.Element:
    root = ET.Element(_q(NS_SSD, "SystemStructureDescription"),
                      {"version": "1.0", "name": system.name, "generationTool": "hemo-fmu"})
    sys_attrs = {"name": system.name}
    if system.description:
        sys_attrs["description"] = system.description
    sys_el = ET.SubElement(root, _q(NS_SSD, "System"), sys_attrs)
    elements = ET.SubElement(sys_el, _q(NS_SSD, "Elements"))
    units_used = set()
    for comp in system.components:
        attrs = {"name": comp.name, "type": FMU_TYPE, "source": comp.source}
        if comp.description:
            attrs["description"] = comp.description
        ce = ET.SubElement(elements, _q(NS_SSD, "Component"), attrs)
        cons = ET.SubElement(ce, _q(NS_SSD, "Connectors"))
        for c in comp.connectors:
            cel = ET.SubElement(cons, _q(NS_SSD, "Connector"), {"name": c.name, "kind": c.kind})
            tattrs = {}
            if c.unit and c.type == "Real":
                tattrs["unit"] = c.unit
                units_used.add(c.unit)
            ET.SubElement(cel, _q(NS_SSC, c.type), tattrs)
        if comp.bindings:
            binds = ET.SubElement(ce, _q(NS_SSD, "ParameterBindings"))
            for b in comp.bindings:
                battrs = {}
                if b.prefix:
                    battrs["prefix"] = b.prefix
                if b.source:
                    battrs["source"] = b.source
                    ET.SubElement(binds, _q(NS_SSD, "ParameterBinding"), battrs)
                    continue
                be = ET.SubElement(binds, _q(NS_SSD, "ParameterBinding"), battrs)
                pv = ET.SubElement(be, _q(NS_SSD, "ParameterValues"))
                _parameter_set_element(b.name, b.parameters, pv)
                units_used.update(p.unit for p in b.parameters if p.unit and p.type == "Real")
    conns = ET.SubElement(sys_el, _q(NS_SSD, "Connections"))
    for c in system.connections:
        ce = ET.SubElement(conns, _q(NS_SSD, "Connection"), {
            "startElement": c.start_element, "startConnector": c.start_connector,
            "endElement": c.end_element, "endConnector": c.end_connector})
        if not c.extrapolate:
            anns = ET.SubElement(ce, _q(NS_SSD, "Annotations"))
            ann = ET.SubElement(anns, _q(NS_SSC, "Annotation"), {"type": MASTER_ANNOTATION})
            ET.SubElement(ann, _q(NS_HEMO, "Connection"), {"extrapolate": "false"})
    known = [u for u in sorted(units_used) if u in UNIT_DEFINITIONS]
    if known:
        units = ET.SubElement(root, _q(NS_SSD, "Units"))
        for u in known:
            ue = ET.SubElement(units, _q(NS_SSC, "Unit"), {"name": u})
            ET.SubElement(ue, _q(NS_SSC, "BaseUnit"), {k: str(v) for k, v in UNIT_DEFINITIONS[u].items()})
    de = ET.SubElement(root, _q(NS_SSD, "DefaultExperiment"),
                       {"startTime": _fmt(float(system.start_time)), "stopTime": _fmt(float(system.stop_time))})
    anns = ET.SubElement(de, _q(NS_SSD, "Annotations"))
    ms = system.master
    ann = ET.SubElement(anns, _q(NS_SSC, "Annotation"), {"type": MASTER_ANNOTATION})
    mattrs = {"version": "1", "stepSize": _fmt(float(ms.step_size)), "algorithm": ms.algorithm,
              "extrapolation": ms.extrapolation, "iterate": _fmt(bool(ms.iterate)),
              "tolerance": _fmt(float(ms.tolerance)), "absoluteTolerance": _fmt(float(ms.absolute_tolerance)),
              "maxIterations": str(int(ms.max_iterations)), "hold": ms.hold}
    if ms.output_interval is not None:
        mattrs["outputInterval"] = _fmt(float(ms.output_interval))
    if ms.period is not None:
        mattrs["period"] = _fmt(float(ms.period))
    if ms.start_inputs != "outputs":  # the default is not written: existing files stay as they are
        mattrs["startInputs"] = ms.start_inputs
    me = ET.SubElement(ann, _q(NS_HEMO, "Master"), mattrs)
    if ms.order:
        order = ET.SubElement(me, _q(NS_HEMO, "Order"))
        for name in ms.order:
            ET.SubElement(order, _q(NS_HEMO, "Step"), {"component": name})
    for var in ms.record:
        ET.SubElement(me, _q(NS_HEMO, "Record"), {"variable": var})
    osp = ET.SubElement(anns, _q(NS_SSC, "Annotation"), {"type": OSP_ANNOTATION})
    alg = ET.SubElement(osp, _q(NS_OSP, "Algorithm"))
    ET.SubElement(alg, _q(NS_OSP, "FixedStepAlgorithm"), {"baseStepSize": _fmt(float(ms.step_size))})
    return root


def check_experiment_settings(system: System, source):
    """The macro step is a finite positive time and the experiment ends after it starts:
    what ``read_ssd`` and the master require, so no .ssd is written that cosim refuses."""
    step = system.master.step_size
    if isinstance(step, bool) or not isinstance(step, (int, float)) or not math.isfinite(step) or step <= 0:
        raise MasterSettingsError(source, "step size", f"{step!r} is not a positive number of seconds",
                                  "give the macro step in s, e.g. 1e-3")
    start, stop = system.start_time, system.stop_time
    if not (math.isfinite(start) and math.isfinite(stop) and stop - start >= step):
        raise MasterSettingsError(source, "DefaultExperiment", f"it runs from {start!r} to {stop!r} s, "
                                  f"less than one step of {step:g} s", "give a stop time at least one step after the start")


def write_ssd(system: System, path, comment=None) -> Path:
    """Write ``system`` as an SSP 1.0 .ssd (component sources are written as given); ``comment``
    goes into an XML comment before the root element.  Settings cosim would refuse are an
    error here, before anything is written."""
    path = Path(path)
    check_experiment_settings(system, path)
    _write_tree(system_to_element(system), path, comment)
    return path
