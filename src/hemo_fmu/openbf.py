"""Read an openBF YAML model (github.com/INSIGNEO/openBF) into a Model, as it is.

``load_openbf(path)`` maps every openBF key below onto the toolkit's Model, so
``hemo-fmu run model.yaml`` runs an openBF model with its inlet file unchanged.
A key this reader does not know is a ScenarioError that names it: nothing is
silently ignored.  References are to openBF's sources (src/vessel.jl,
src/boundary_conditions.jl, src/simulation.jl of openBF 2.x; src/initialise.jl
of openBF 1.x for the two-element Windkessel) and to its docs/config.md.

Top level
    project_name            Model.name; also names the default inlet file
    inlet_file              inflow Q(t) [m^3/s] over one period, two columns; default
                            ``<project_name>_inlet.dat``; looked up beside the YAML, then in
                            the working directory (openBF looks in both). The period is the
                            file's last time (openBF: ``cardiac_period = input_data[end, 1]``).
                            Times that step back (digitised files) are read as openBF reads
                            them (``hemo_fmu.waveforms.openbf_lookup_table``).
                            The inlet is the proximal end of the one vessel with ``sn = 1``
                            (openBF: "the inlet vessel is the one whose sn node is 1").
    write_results           subset of P, Q, u, A -> Model.write_results (what to write)
    allow_unphysical        (hemo-fmu's, not openBF's) true: run values far outside physiology
                            (EXPECTED below; e.g. R0 = 0.86 is a radius in cm, refused
                            without it) and a network whose inflow has no outlet
blood
    rho, mu                 Blood (kg/m^3, Pa s)
solver
    Ccfl                    openBF's Courant number, kept up to the measured stability limit
                            of the default integrator (MUSCL-Hancock: 0.9, see
                            hemo_fmu.integrators): ``cfl = min(Ccfl, limit)``.  Ccfl must be
                            in (0, 1].
    cycles                  RunControls.max_cycles
    jump                    time points saved per cycle -> output_dt = period / jump
                            (default 100, as openBF)
    convergence_tolerance   RunControls.tolerance_mmHg.  Ours is the maximum over the probes
                            of the cycle-to-cycle RMSE of pressure; openBF takes
                            sqrt(mean(P - P_prev)^2) at each vessel's midpoint, which is
                            |mean difference| and never larger, so ours is the stricter test.
network (one entry per vessel)
    label                   Vessel.name (unique); a midpoint probe of the same name
    sn, tn                  node ids: a node where several vessel ends meet becomes one
                            general junction (distal ends of vessels with tn = node,
                            proximal ends of vessels with sn = node); a tn that no other
                            vessel touches is an outlet; sn = 1 is the inlet
    L                       Vessel.length [m]
    E                       Young's modulus [Pa]; beta = sqrt(pi) h0 E / (A0 (1 - 0.5^2))
                            (openBF: ``beta = sqrt(pi/A0) h0 E / (1 - sigma^2)``, sigma = 0.5,
                            for its law P = Pext + beta (sqrt(A/A0) - 1): the same law)
    R0 | Rp, Rd             lumen radius [m], constant or linearly tapered from Rp at sn
                            to Rd at tn (Rd defaults to Rp, as openBF)
    h0                      wall thickness [m]; when missing, openBF's rule (Avolio 1980)
                            h0(R0) = R0 (a exp(b R0) + c exp(d R0)), a = 0.2802,
                            b = -505.3 m^-1, c = 0.1324, d = -11.14 m^-1, evaluated along
                            the vessel with the local radius (openBF src/vessel.jl)
    M                       cells: openBF's rule max(M, 5, ceil(L / 1 mm)) (src/vessel.jl
                            ``mesh``), so no cell is longer than 1 mm
    gamma_profile           velocity profile: K_R = 2 pi (gamma + 2) mu / rho; default 2,
    "gamma profile"         as openBF 2.x's code.  Both spellings are read ("gamma profile"
                            is what openBF's bundled circle_of_willis.yaml writes; openBF
                            2.x itself only reads "gamma_profile"); giving both is an error.
    Pext                    external pressure [Pa] -> Vessel.p0
    visco-elastic           true: a Kelvin-Voigt wall with openBF's coefficient
                            Gamma(R0) = b1 / (2 R0) + b0 [Pa s m], b0 = 0.6, b1 = 0.00150,
                            R0 the local radius in m (openBF src/vessel.jl; its diffusion
                            coefficient C_v = Gamma / (rho sqrt(A0)) is ours at A = A0).
                            Solved with openBF 2.8's own operator (viscous_term = "openbf",
                            native/core/viscous.c: openbf_viscous_vessel): after each step,
                            (I - a L) Q1 = (I + a L) Q0 with a = C_v dt / dz^2 per cell and
                            zero-gradient end rows (docs/method.md says how it relates to the
                            Kelvin-Voigt term); it adds nothing to the junction and outlet laws
    to_save                 false: no probe for this vessel (openBF: do not save it)
  outlet vessels only (tn is an outlet node); on any other vessel they are an error
  (except inlet_impedance_matching: false, openBF's default, accepted anywhere):
    Rt                      reflection coefficient in [-1, 1] when R1 is 0 or missing
                            (openBF: ``R1 == 0`` -> reflection; Rt defaults to 0, absorbing)
    R1, R2, Cc              3-element Windkessel: series R1, peripheral R2, compliance Cc
    R1, Cc (no R2)          openBF's two-element form: R1 is the TOTAL peripheral resistance;
                            the series element is the outlet's characteristic impedance
                            Z0 = rho c0 / A0 and R2 = R1 - Z0 (openBF 1.x
                            ``computeWindkesselInletImpedance``; openBF 2.x computes the same
                            R2 = R1 - Z0 but keeps R1 itself in series, which would make the
                            total 2 R1 - Z0 and contradict its docs' "R1 peripheral
                            resistance"; we follow the documented meaning, which is also
                            the review's reading of the same model's table)
    inlet_impedance_matching  false: R1 as given.  true: R1 = Z0 at the rest area and
                            R2 = R1 + R2 - Z0 (total kept).  openBF re-matches R1 to the
                            current area every step; here it is matched once, at rest
                            (a difference of order (A - A0)/A0 in R1).
    Pout                    Windkessel outflow pressure [Pa] (capacitor starts at 0, as openBF)
    outlet                  openBF 1.x's declaration "wk3" | "wk2" | "reflection": checked
                            against the parameters given (wk2/wk3 need R1 and Cc, wk2 takes
                            no R2, reflection must not give R1); openBF 2.x ignores it. "wk3"
                            without R2 (as circle_of_willis.yaml writes) is the two-element
                            form above
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from .checks import check_model, check_table, check_value, check_vessel, check_waveform
from .errors import ScenarioError
from .model import (DISTAL, PROXIMAL, Blood, Junction, Model, Port, Probe, RunControls, Vessel,
                    Waveform)
from .physics import characteristic_impedance
from .profiles import (Linear, OpenBFWallThickness, OpenBFWallViscosity, RadiusArea, WallStiffness,
                       openbf_wall_thickness, openbf_wall_viscosity)  # noqa: F401 (openBF's rules)
from .integrators import DEFAULT_INTEGRATOR, INTEGRATORS
from .reader import Reader
# openbf_lookup_table belongs to this reader's interface too (how openBF reads its inlet files)
from .waveforms import openbf_lookup_table, read_waveform_table  # noqa: F401

_TOP_KEYS = {"project_name", "inlet_file", "write_results", "blood", "solver", "network",
             "allow_unphysical"}
_BLOOD_KEYS = {"rho", "mu"}
_SOLVER_KEYS = {"Ccfl", "cycles", "jump", "convergence_tolerance"}
_OUTLET_KEYS = ("Rt", "R1", "R2", "Cc", "Pout", "inlet_impedance_matching", "outlet")
_VESSEL_KEYS = {"label", "sn", "tn", "L", "E", "R0", "Rp", "Rd", "h0", "M", "gamma_profile",
                "gamma profile", "Pext", "to_save", "visco-elastic", *_OUTLET_KEYS}
_RESULTS = ("P", "Q", "u", "A")
SIGMA = 0.5  # openBF's Poisson ratio
# The quantity of each number of a network entry (its range: checks.RANGES); a value orders
# of magnitude outside is refused with the likely unit named (R0 = 0.86: in cm?).  The inlet
# file's period and peak flow are checked as "period" and "flow".
EXPECTED = {"L": "length", "E": "E", "R0": "radius", "Rp": "radius", "Rd": "radius",
            "h0": "thickness", "Pext": "pressure", "R1": "resistance", "R2": "resistance",
            "Cc": "compliance", "Pout": "pressure"}
ESCAPE = "set allow_unphysical: true at the top level of the YAML"
INLET_NODE = 1


def openbf_cells(L, M=None):
    """openBF's mesh rule: max(M, 5, ceil(L / 1 mm)) cells (M defaults to 5)."""
    return max(5 if M is None else M, 5, math.ceil(L * 1e3))


_YAML12_FLOAT = re.compile(r"""^[-+]?(?:[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                                 |[0-9][0-9_]*[eE][-+]?[0-9]+
                                 |\.[0-9_]+(?:[eE][-+]?[0-9]+)?)$""", re.X)
_LOADER = None


def _loader():
    """A safe YAML loader that reads numbers as YAML 1.2 (and openBF's YAML.jl) do.

    PyYAML follows YAML 1.1, where ``700.0e3`` or ``1.8697e9`` (no sign in the
    exponent) are strings; openBF's own model files write numbers that way.
    """
    global _LOADER
    if _LOADER is None:
        import yaml

        class Loader(yaml.SafeLoader):
            pass

        Loader.add_implicit_resolver("tag:yaml.org,2002:float", _YAML12_FLOAT, list("-+0123456789."))
        Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping_without_duplicates)
        _LOADER = Loader
    return _LOADER


class DuplicateKeyError(Exception):
    """A YAML mapping that gives one key twice (PyYAML would silently keep the last)."""

    def __init__(self, key, line):
        super().__init__(key, line)
        self.key, self.line = key, line


def _mapping_without_duplicates(loader, node):
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        if key in seen:
            raise DuplicateKeyError(key, key_node.start_mark.line + 1)
        seen.add(key)
    return loader.construct_mapping(node, deep=True)


def read_yaml(path):
    """The YAML document at ``path`` as Python data (numbers read as YAML 1.2 does)."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ScenarioError(str(path), "file", "does not exist", "give the path of an openBF .yaml model")
    try:
        return yaml.load(path.read_text(encoding="utf-8"), Loader=_loader())
    except DuplicateKeyError as exc:
        raise ScenarioError(str(path), f"line {exc.line}", f"key {exc.key!r} is given twice in one mapping",
                            "keep one of them (YAML readers disagree about which one counts)") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(str(path), "file", f"is not UTF-8 text (offset {exc.start})",
                            "save the file as UTF-8") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(str(path), "file", f"is not valid YAML ({exc})", "fix the YAML syntax") from None
    except RecursionError:  # PyYAML recurses once per nested sequence or mapping
        raise ScenarioError(str(path), "file", "is nested too deeply to read",
                            "flatten its nested sequences or mappings") from None


class _Table(Reader):
    """The typed reader (hemo_fmu.reader) for one YAML mapping: errors name the file and the
    key, and an unknown key is an openBF key this import does not support."""

    def __init__(self, source, table, path, allowed, what):
        self.source, self.table, self.path, self.error = source, table, path, ScenarioError
        if not isinstance(table, dict):
            raise ScenarioError(source, path or "file", f"{table!r} is not a mapping",
                                f"write {what} as a YAML mapping of key: value")
        unknown = sorted(set(table) - allowed, key=str)
        if unknown:
            self.fail(unknown[0], f"openBF key {unknown[0]!r} is not supported by hemo-fmu's openBF import",
                      f"remove it or convert the model to a TOML scenario; supported {what} keys: "
                      f"{', '.join(sorted(allowed))}")

    def fail(self, key, problem, fix):
        super().fail(str(key), problem, fix)  # YAML keys may be numbers

    def integer(self, key, default=None, minimum=None):
        if key not in self.table:
            if default is None:
                self.fail(key, "missing", f"give {key} as an integer")
            return default
        value = self.table[key]
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(key, f"{value!r} is not an integer", f"give {key} as an integer")
        if minimum is not None and value < minimum:
            self.fail(key, f"{value} is below {minimum}", f"give {key} >= {minimum}")
        return value



def _find_inlet_file(source, base_dir, name, field):
    for candidate in (Path(base_dir) / name, Path.cwd() / name):
        if candidate.is_file():
            return candidate.resolve()
    raise ScenarioError(source, field, f"inlet file {name!r} not found beside the model ({base_dir}) "
                        "or in the working directory",
                        "put the inlet file (t [s], Q [m^3/s]) beside the YAML or set inlet_file")


def _vessel(source, k, r, blood):
    """A Vessel from one openBF network entry (r is its _Table)."""
    name = r.string("label")
    L = r.number("L", positive=True, unit="m")
    E = r.number("E", positive=True, unit="Pa")
    if r.has("R0") and (r.has("Rp") or r.has("Rd")):
        r.fail("R0", "R0 and Rp/Rd both given", "give R0 (constant radius) or Rp and Rd (tapered)")
    if r.has("R0"):
        Rp = Rd = r.number("R0", positive=True, unit="m")
    elif r.has("Rp"):
        Rp = r.number("Rp", positive=True, unit="m")
        Rd = r.number("Rd", default=Rp, positive=True, unit="m")
    else:
        r.fail("R0", "missing", "give the lumen radius R0 [m], or Rp and Rd for a tapered vessel")
    radius = Linear(Rp, Rd)
    A0 = RadiusArea(radius)
    if r.has("h0"):
        h = Linear.uniform(r.number("h0", positive=True, unit="m"))
    else:
        h = OpenBFWallThickness(radius)
    beta = WallStiffness(E=Linear.uniform(E), h=h, A0=A0, nu=SIGMA)
    M = r.integer("M", default=0, minimum=1) if r.has("M") else None
    if r.has("gamma_profile") and r.has("gamma profile"):
        r.fail("gamma profile", "both 'gamma_profile' and 'gamma profile' given", "keep one of them")
    gkey = "gamma profile" if r.has("gamma profile") else "gamma_profile"
    gamma = r.number(gkey, default=2.0, nonnegative=True)
    p0 = r.number("Pext", default=0.0, unit="Pa")
    Gamma = OpenBFWallViscosity(radius) if r.boolean("visco-elastic", False) else None
    return Vessel(name=name, length=L, n_cells=openbf_cells(L, M), A0=A0, beta=beta, gamma=gamma,
                  p0=p0, Gamma=Gamma, viscous_term="openbf")


def _is_default_false(r, key):
    """``inlet_impedance_matching: false`` is openBF's default, a no-op on any vessel."""
    return key == "inlet_impedance_matching" and r.table[key] is False


def _outlet_port(source, r, vessel, blood):
    """The outlet law of a terminal vessel, with openBF's semantics (see the module doc)."""
    declared = r.string("outlet", default="") if r.has("outlet") else None
    if declared is not None and declared not in ("wk3", "wk2", "reflection"):
        r.fail("outlet", f"{declared!r} is not an openBF outlet", 'use "wk3", "wk2" or "reflection"')
    R1 = r.number("R1", default=0.0, nonnegative=True, unit="Pa s m^-3")
    name = f"{vessel.name}:outlet"
    if R1 == 0.0:
        if declared in ("wk3", "wk2"):
            r.fail("R1", f"outlet: {declared} but no R1", "give R1 and Cc (and R2 for wk3)")
        for key in ("R2", "Cc", "Pout", "inlet_impedance_matching"):
            if r.has(key) and not _is_default_false(r, key):
                r.fail(key, f"{key} given for a reflecting outlet (R1 is 0 or missing)",
                       "give R1 (and Cc) for a Windkessel, or only Rt for a reflection")
        Rt = r.number("Rt", default=0.0)
        if not -1.0 <= Rt <= 1.0:
            r.fail("Rt", f"{Rt} is outside [-1, 1]", "give a reflection coefficient in [-1, 1]")
        return Port(name=name, vessel=vessel.name, end=DISTAL, kind="reflective", Rt=Rt)
    if declared == "reflection":
        r.fail("outlet", "outlet: reflection but R1 is given", "remove R1/R2/Cc or declare wk3")
    if r.has("Rt"):
        r.fail("Rt", "Rt given for a Windkessel outlet (R1 > 0)", "give Rt or R1/R2/Cc, not both")
    if declared == "wk2" and r.has("R2"):
        r.fail("R2", "outlet: wk2 takes R1 (total) and Cc only", "remove R2, or declare outlet: wk3")
    C = r.number("Cc", positive=True, unit="m^3/Pa")
    z = np.array([vessel.length])
    Z0 = characteristic_impedance(float(vessel.A0_at(z)[0]), float(vessel.beta_at(z)[0]), blood.rho)
    match = r.boolean("inlet_impedance_matching", False)
    if r.has("R2"):
        R2 = r.number("R2", positive=True, unit="Pa s m^-3")
        if match:
            total = R1 + R2
            R1, R2 = Z0, total - Z0
    else:
        # openBF's two-element form: R1 is the total peripheral resistance
        total = R1
        R1, R2 = Z0, total - Z0
    if R2 <= 0.0:
        r.fail("R2" if r.has("R2") else "R1",
               f"the total peripheral resistance {R1 + R2:.4g} Pa s m^-3 does not exceed the outlet's "
               f"characteristic impedance rho c0 / A0 = {Z0:.4g}",
               "give a larger peripheral resistance")
    P_out = r.number("Pout", default=0.0, unit="Pa")
    return Port(name=name, vessel=vessel.name, end=DISTAL, kind="windkessel", R=R1, R2=R2, C=C,
                P_out=P_out, P_C0=0.0)


def load_openbf(path) -> Model:
    """Read an openBF YAML model (and its inlet file) into a validated Model (SI units)."""
    path = Path(path)
    source = str(path)
    data = read_yaml(path)
    top = _Table(source, data, "", _TOP_KEYS, "top-level")
    project = top.string("project_name")
    write_results = data.get("write_results", ["P"])
    if not isinstance(write_results, list) or not all(q in _RESULTS for q in write_results):
        top.fail("write_results", f"{write_results!r} is not a list of P, Q, u, A",
                 'write e.g. write_results: ["P", "Q"]')
    b = _Table(source, data.get("blood"), "blood", _BLOOD_KEYS, "blood")
    blood = Blood(rho=b.number("rho", positive=True, unit="kg/m^3"),
                  mu=b.number("mu", nonnegative=True, unit="Pa s"))
    s = _Table(source, data.get("solver"), "solver", _SOLVER_KEYS, "solver")
    Ccfl = s.number("Ccfl", positive=True)
    if Ccfl > 1.0:
        s.fail("Ccfl", f"{Ccfl} is above 1", "give a Courant number in (0, 1]")
    cycles = s.integer("cycles", minimum=1)
    jump = s.integer("jump", default=100, minimum=2)
    tolerance = s.number("convergence_tolerance", positive=True, unit="mmHg")

    inlet_name = top.string("inlet_file", default=f"{project}_inlet.dat")
    inlet_path = _find_inlet_file(source, path.parent, inlet_name,
                                  "inlet_file" if top.has("inlet_file") else "inlet_file (default)")
    t, q = read_waveform_table(inlet_path, source, "inlet_file", openbf_lookup=True)
    period = float(t[-1])
    waveform = Waveform("table", times=t, values=q, period=period, source=str(inlet_path))
    allow = top.boolean("allow_unphysical", False)
    check_value(source, f"inlet_file ({inlet_name}): its period (last time)", period, "period",
                allow, ESCAPE)
    check_waveform(source, f"inlet_file ({inlet_name})", waveform, "flow", allow, ESCAPE)

    entries = data.get("network")
    if not isinstance(entries, list) or not entries:
        top.fail("network", "missing or empty", "list the vessels under network:")
    vessels, tables, nodes = [], [], []
    for k, entry in enumerate(entries):
        label = entry.get("label", k) if isinstance(entry, dict) else k
        r = _Table(source, entry, f"network[{k}] ({label})", _VESSEL_KEYS, "vessel")
        check_table(source, r.path, entry, EXPECTED, allow, ESCAPE)
        v = _vessel(source, k, r, blood)
        if any(v.name == w.name for w in vessels):
            r.fail("label", f"{v.name!r} is used twice", "give each vessel a unique label")
        sn, tn = r.integer("sn"), r.integer("tn")
        if sn == tn:
            r.fail("tn", f"sn = tn = {sn}", "give the vessel two different nodes")
        check_vessel(source, k, v)  # before its outlet derives R1 = Z0 from it
        vessels.append(v)
        tables.append(r)
        nodes.append((sn, tn))

    # the graph: which vessel ends meet at each node
    at_node = {}
    for v, (sn, tn) in zip(vessels, nodes):
        at_node.setdefault(tn, []).append((v.name, DISTAL))
        at_node.setdefault(sn, []).append((v.name, PROXIMAL))
    starts = [v for v, (sn, _) in zip(vessels, nodes) if sn == INLET_NODE]
    if len(starts) != 1 or len(at_node.get(INLET_NODE, [])) != 1:
        top.fail("network", f"node {INLET_NODE} joins {len(at_node.get(INLET_NODE, []))} vessel ends",
                 f"openBF's inlet is node {INLET_NODE}: let exactly one vessel start there (sn: 1) "
                 "and none end there")
    ports = [Port(name="inlet", vessel=starts[0].name, end=PROXIMAL, kind="flow", waveform=waveform)]
    junctions, outlet_vessels = [], set()
    for node in sorted(at_node):
        ends = at_node[node]
        if node == INLET_NODE:
            continue
        if len(ends) == 1:
            vname, end = ends[0]
            if end == PROXIMAL:
                k = [v.name for v in vessels].index(vname)
                tables[k].fail("sn", f"node {node} starts vessel {vname!r} but no vessel ends there",
                               f"openBF has one inlet, at node {INLET_NODE}: connect node {node} "
                               "to the network")
            outlet_vessels.add(vname)
        else:
            junctions.append(Junction(name=f"node {node}", ends=ends))
    for k, (v, r) in enumerate(zip(vessels, tables)):
        if v.name in outlet_vessels:
            ports.append(_outlet_port(source, r, v, blood))
        else:
            for key in _OUTLET_KEYS:
                if r.has(key) and not _is_default_false(r, key):
                    r.fail(key, f"outlet parameter {key!r} on a vessel whose tn ({nodes[k][1]}) "
                           "is not an outlet", "remove it, or make tn a node no other vessel uses")
    probes = [Probe(name=v.name, vessel=v.name, position=0.5 * v.length)
              for v, r in zip(vessels, tables) if r.boolean("to_save", True)]
    run = RunControls(period=period, max_cycles=cycles, tolerance_mmHg=tolerance,
                      cfl=min(Ccfl, INTEGRATORS[DEFAULT_INTEGRATOR].cfl_limit),
                      integrator=DEFAULT_INTEGRATOR, output_dt=period / jump)
    model = Model(name=project, blood=blood, vessels=vessels, ports=ports, junctions=junctions,
                  probes=probes, run=run, source=path, plot_vessel=vessels[0].name,
                  write_results=list(write_results))
    return check_model(source, model, allow, ESCAPE)
