"""Read and validate a TOML scenario into a Model (all values in SI units).

The format is documented in README.md ("Scenario format").  Every problem is a
ScenarioError naming the file, the field and the fix, raised before anything
runs or is written.  Unknown keys are errors too: a misspelt ``R2`` must not
silently become a default.  The typed reader is reader.py, the waveforms
waveforms.py, the checks of the whole model checks.py (shared with the openBF
reader); ``hemo_fmu.load.load_model`` picks this reader or openBF's by the file.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .checks import check_model, check_table, check_value, check_vessel, check_waveform
from .errors import ScenarioError
from .model import (DISTAL, PROXIMAL, Blood, Junction, Model, Port, Probe, RunControls,
                    VISCOUS_TERMS, Stenosis, Vessel)
from .stenosis import KU_DEFAULT
from .physics import (OLUFSEN_K1, OLUFSEN_K2, OLUFSEN_K3, POWER_P_COLLAPSE, TUBE_LAWS,
                      characteristic_impedance, olufsen_stiffness)
from .profiles import Linear, RadiusArea, WallStiffness, WallViscosity
from .integrators import DEFAULT_INTEGRATOR, INTEGRATORS, cfl_fix, cfl_problem
from .reader import Reader as _Reader
from .reader import check_name, check_unique, read_toml, table_array
from .steady import INITIAL_STATES
from .waveforms import WAVEFORM_FIX, load_waveform

PORT_TYPES = ("flow", "pressure", "reflective", "thevenin", "windkessel")
_TOP_KEYS = {"scenario", "blood", "run", "vessels", "ports", "junctions", "probes", "output",
             "stenoses"}
_STENOSIS_KEYS = {"name", "ends", "length", "area_ratio", "A_s", "Kv", "Kt", "Ku", "description"}
_VESSEL_KEYS = {"name", "length", "A0", "radius", "A0_proximal", "A0_distal", "radius_proximal",
                "radius_distal", "beta", "beta_proximal", "beta_distal", "E", "E_proximal",
                "E_distal", "h", "h_proximal", "h_distal", "nu", "gamma", "cells", "cell_size",
                "P_ext", "P_d", "A_d", "description", "start_node", "end_node",
                "Gamma", "Gamma_proximal", "Gamma_distal", "phi", "phi_proximal", "phi_distal",
                "law", "k1", "k2", "k3", "P_collapse", "viscous_term"}
_PORT_KEYS = {"name", "at", "type", "waveform", "value", "R", "P_src", "valve", "open", "Rt",
              "R1", "R2", "R_total", "C", "P_out", "P_C0", "external", "description"}
DEFAULT_CELL_SIZE = 1.0e-3  # m

# The quantity of each number this reader expects (its range: checks.RANGES), per table;
# <key>_proximal / <key>_distal are their key's.  A value orders of magnitude outside is
# refused with the likely unit named, unless [scenario] allow_unphysical = true.
EXPECTED = {
    "vessels": {"length": "length", "radius": "radius", "A0": "area", "A_d": "area",
                "E": "E", "h": "thickness", "beta": "beta", "P_ext": "pressure",
                "P_d": "pressure"},
    "ports": {"R": "resistance", "R1": "resistance", "R2": "resistance",
              "R_total": "resistance", "C": "compliance", "P_src": "pressure",
              "P_out": "pressure", "P_C0": "pressure"},
    "stenoses": {"length": "length", "A_s": "area"},
    "run": {"period": "period"},
    "waveform": {"period": "period"},
}
# the waveform of a port: what its values are
WAVEFORM_QUANTITY = {"flow": "flow", "pressure": "pressure"}


def _pair(r, key, positive=True, unit=""):
    """A value given once (uniform) or as <key>_proximal / <key>_distal (tapered)."""
    if r.has(key):
        value = r.number(key, positive=positive, unit=unit)
        return value, value
    if r.has(f"{key}_proximal") or r.has(f"{key}_distal"):
        return (r.number(f"{key}_proximal", positive=positive, unit=unit),
                r.number(f"{key}_distal", positive=positive, unit=unit))
    return None


def _read_vessel(source, table, k, blood, allow):
    r = _Reader(source, table, f"vessels[{k}]", _VESSEL_KEYS)
    check_table(source, r.path, table, EXPECTED["vessels"], allow)
    name = r.string("name")
    length = r.number("length", positive=True, unit="m")
    if r.has("A_d") and (r.has("A0") or r.has("radius")):
        r.fail("A_d", "A_d and A0/radius both given", "give the reference state (P_d, A_d) or A0, not both")
    areas = _pair(r, "A0", unit="m^2")
    radii = _pair(r, "radius", unit="m")
    if areas and radii:
        r.fail("radius", "both A0 and radius given", "give the area A0 [m^2] or the radius [m], not both")
    if r.has("A_d"):
        A0 = Linear.uniform(r.number("A_d", positive=True, unit="m^2"))
    elif areas:
        A0 = Linear(*areas)
    elif radii:
        A0 = RadiusArea(Linear(*radii))
    else:
        r.fail("A0", "missing", "give A0 [m^2] or radius [m] (or their _proximal/_distal pairs)")
    law = r.string("law", default="elastic", choices=TUBE_LAWS)
    _check_law_keys(r, law)
    if law == "olufsen":
        k1 = r.number("k1", default=OLUFSEN_K1, unit="Pa")
        k2 = r.number("k2", default=OLUFSEN_K2, unit="1/m")
        k3 = r.number("k3", default=OLUFSEN_K3, unit="Pa")
        beta = _olufsen_equivalent_beta(r, A0, k1, k2, k3, blood)
    else:
        k1, k2, k3 = OLUFSEN_K1, OLUFSEN_K2, OLUFSEN_K3
        beta = _stiffness(r, A0)
    if law != "elastic":
        _check_uniform(r, law, A0, beta)
    if r.has("cells") and r.has("cell_size"):
        r.fail("cells", "cells and cell_size both given", "give the cell count or the cell size, not both")
    if r.has("cells"):
        n = r.table["cells"]
        if not isinstance(n, int) or n < 2:
            r.fail("cells", f"{n!r} is not an integer >= 2", "give at least 2 cells")
    else:
        dz = r.number("cell_size", default=DEFAULT_CELL_SIZE, positive=True, unit="m")
        n = max(2, int(round(length / dz)))
    gamma = r.number("gamma", default=2.0, nonnegative=True)
    p0 = r.number("P_ext", default=0.0, unit="Pa") + r.number("P_d", default=0.0, unit="Pa")
    P_collapse = r.number("P_collapse", default=POWER_P_COLLAPSE, unit="Pa")
    if law == "power" and not P_collapse < p0:
        r.fail("P_collapse", f"{P_collapse:g} Pa is not below P_ext + P_d = {p0:g} Pa (the "
               "pressure at the reference area)", "give a collapse pressure below P_ext + P_d "
               f"(Nektar++'s default is {POWER_P_COLLAPSE:.6g} Pa = -10 mmHg)")
    Gamma = _wall_viscosity(r)
    viscous_term = r.string("viscous_term", default="kelvin_voigt", choices=VISCOUS_TERMS)
    if viscous_term != "kelvin_voigt" and Gamma is None:
        r.fail("viscous_term", f"{viscous_term!r} given for an elastic wall (no Gamma or phi)",
               "give the wall's Gamma [Pa s m] (or phi and h), or remove viscous_term")
    return Vessel(name=name, length=length, n_cells=n, A0=A0, beta=beta, gamma=gamma, p0=p0,
                  Gamma=Gamma, law=law, k1=k1, k2=k2, k3=k3, P_collapse=P_collapse,
                  viscous_term=viscous_term)


def _stiffness(r, A0):
    """The elastic stiffness beta [Pa/m]: beta directly, or the wall E, h, nu."""
    betas = _pair(r, "beta", unit="Pa/m")
    if betas:
        if r.has("E") or (r.has("h") and not _pair_given(r, "phi")):
            r.fail("beta", "beta and E/h both given", "give beta [Pa/m] or the wall (E [Pa], h [m], nu)")
        return Linear(*betas)
    Es = _pair(r, "E", unit="Pa")
    hs = _pair(r, "h", unit="m")
    if not Es or not hs:
        r.fail("beta", "missing", "give beta [Pa/m], or E [Pa] and h [m] (nu defaults to 0.5)")
    nu = r.number("nu", default=0.5)
    if not 0.0 <= nu < 1.0:
        r.fail("nu", f"{nu} is outside [0, 1)", "give a Poisson ratio in [0, 1), usually 0.5")
    return WallStiffness(E=Linear(*Es), h=Linear(*hs), A0=A0, nu=nu)


def _check_law_keys(r, law):
    """Each law's own keys only: k1..k3 belong to olufsen, P_collapse to power, and the
    olufsen law's stiffness is its k's, not beta or the wall E/nu."""
    for key in ("k1", "k2", "k3"):
        if r.has(key) and law != "olufsen":
            r.fail(key, f"given with law = {law!r} (Olufsen's stiffness constant)",
                   f"set law = \"olufsen\", or remove {key}")
    if r.has("P_collapse") and law != "power":
        r.fail("P_collapse", f"given with law = {law!r} (the power law's collapse pressure)",
               "set law = \"power\", or remove P_collapse")
    if law == "olufsen":
        for key in ("beta", "beta_proximal", "beta_distal", "E", "E_proximal", "E_distal",
                    "nu"):
            if r.has(key):
                r.fail(key, "given with law = \"olufsen\" (its stiffness is "
                       "Eh/r0 = k1 exp(k2 r0) + k3)", f"remove {key}, or set law = \"elastic\"")
        if _pair_given(r, "h") and not _pair_given(r, "phi"):
            r.fail("h", "given with law = \"olufsen\" (its stiffness is Eh/r0 = k1 exp(k2 r0) "
                   "+ k3)", "remove h (it is needed only with phi), or set law = \"elastic\"")


def _olufsen_equivalent_beta(r, A0, k1, k2, k3, blood):
    """The elastic beta [Pa/m] with the olufsen law's rest wave speed (the law itself does
    not use beta; studies and FMU parameters that scale beta leave an olufsen vessel as it
    is), after checking that the k's give a positive stiffness."""
    a0 = float(A0.at(np.array([0.0]))[0])
    eh_r0 = float(olufsen_stiffness(math.sqrt(a0 / math.pi), k1, k2, k3))
    if not eh_r0 > 0.0:
        r.fail("k1", f"Olufsen's stiffness Eh/r0 = k1 exp(k2 r0) + k3 = {eh_r0:.4g} Pa is not "
               "positive at this radius", "give k1, k3 [Pa] and k2 [1/m] with a positive "
               f"stiffness (Olufsen's: k1 = {OLUFSEN_K1:g}, k2 = {OLUFSEN_K2:g}, k3 = {OLUFSEN_K3:g})")
    c0_sq = 2.0 / 3.0 * eh_r0 / blood.rho
    return Linear.uniform(2.0 * blood.rho * c0_sq / math.sqrt(a0))


def _check_uniform(r, law, A0, beta):
    """A vessel with the olufsen or power law is uniform: the well-balanced taper source is
    written for the elastic law."""
    fix = ("give one A0/radius and stiffness (a uniform vessel), split the taper into "
           "uniform vessels, or use law = \"elastic\"")
    if not A0.is_uniform():
        key = next(k for k in ("A0_proximal", "radius_proximal", "A0_distal", "radius_distal")
                   if r.has(k))
        r.fail(key, f"a tapered vessel with law = {law!r} is not supported", fix)
    if not beta.is_uniform():
        key = next(k for k in ("beta_proximal", "beta_distal", "E_proximal", "E_distal",
                               "h_proximal", "h_distal") if r.has(k))
        r.fail(key, f"a tapered wall with law = {law!r} is not supported", fix)


def _pair_given(r, key):
    return any(r.has(k) for k in (key, f"{key}_proximal", f"{key}_distal"))


def _wall_viscosity(r):
    """The Gamma [Pa s m] profile of a Kelvin-Voigt wall (Gamma, or phi with h), or None (elastic)."""
    gammas = _pair(r, "Gamma", positive=False, unit="Pa s m")
    if gammas and _pair_given(r, "phi"):
        r.fail("Gamma", "Gamma and phi both given",
               "give Gamma [Pa s m] or the wall viscosity phi [Pa s] with h [m], not both")
    if gammas:
        if min(gammas) < 0.0:
            r.fail("Gamma", f"{min(gammas)} must be >= 0", "give a non-negative Gamma [Pa s m]")
        return Linear(*gammas) if max(gammas) > 0.0 else None
    phis = _pair(r, "phi", positive=False, unit="Pa s")
    if not phis:
        return None
    if min(phis) < 0.0:
        r.fail("phi", f"{min(phis)} must be >= 0", "give a non-negative wall viscosity phi [Pa s]")
    hs = _pair(r, "h", unit="m")
    if not hs:
        r.fail("h", "missing (phi needs the wall thickness)",
               "give h [m], or Gamma [Pa s m] instead of phi")
    return WallViscosity(phi=Linear(*phis), h=Linear(*hs))


def _split_end(r, key, vessels):
    text = r.string(key)
    vessel, _, end = text.partition(":")
    if vessel not in vessels:
        r.fail(key, f"unknown vessel {vessel!r}", f"use one of: {', '.join(vessels)}")
    if end not in (PROXIMAL, DISTAL):
        r.fail(key, f"{text!r} does not name an end", f'write "{vessel}:proximal" or "{vessel}:distal"')
    return vessel, end


def _read_port(source, table, k, vessels, base_dir, blood, allow):
    r = _Reader(source, table, f"ports[{k}]", _PORT_KEYS)
    check_table(source, r.path, table, EXPECTED["ports"], allow)
    name = r.string("name")
    vessel, end = _split_end(r, "at", vessels)
    kind = r.string("type", choices=PORT_TYPES)
    port = Port(name=name, vessel=vessel, end=end, kind=kind,
                external=r.boolean("external", False), open=r.boolean("open", True))
    if kind in ("flow", "pressure"):
        if r.has("waveform"):
            check_table(source, f"ports[{k}].waveform", r.table["waveform"], EXPECTED["waveform"], allow)
            port.waveform = load_waveform(source, r.table["waveform"], f"ports[{k}].waveform", base_dir)
            check_waveform(source, f"ports[{k}].waveform", port.waveform, WAVEFORM_QUANTITY[kind], allow)
        elif r.has("value") or port.external:
            port.value = r.number("value", default=0.0)
            check_value(source, f"ports[{k}].value", port.value, WAVEFORM_QUANTITY[kind], allow)
        else:
            r.fail("waveform", "missing", f"{WAVEFORM_FIX}, or value = ... (a constant)")
    elif kind == "reflective":
        port.Rt = r.number("Rt")
        if not -1.0 <= port.Rt <= 1.0:
            r.fail("Rt", f"{port.Rt} is outside [-1, 1]", "give a reflection coefficient in [-1, 1] (0 = non-reflecting)")
    elif kind == "thevenin":
        port.R = r.number("R", nonnegative=True, unit="Pa s m^-3")
        port.P_src = r.number("P_src", default=0.0, unit="Pa")
        port.valve = r.boolean("valve", False)
    else:
        vessel_obj = vessels[vessel]
        z = np.array([0.0 if end == PROXIMAL else vessel_obj.length])
        z0 = characteristic_impedance(float(vessel_obj.A0_at(z)[0]), float(vessel_obj.beta_at(z)[0]), blood.rho)
        port.R = r.number("R1", default=z0, nonnegative=True, unit="Pa s m^-3")
        if r.has("R_total") and r.has("R2"):
            r.fail("R_total", "R_total and R2 both given", "give R2, or R_total (then R2 = R_total - R1)")
        if r.has("R_total"):
            port.R2 = r.number("R_total", positive=True, unit="Pa s m^-3") - port.R
            if port.R2 <= 0:
                r.fail("R_total", f"R_total <= R1 = {port.R:.4g}", "give a total resistance larger than R1")
        else:
            port.R2 = r.number("R2", positive=True, unit="Pa s m^-3")
        port.C = r.number("C", positive=True, unit="m^3/Pa")
        port.P_out = r.number("P_out", default=0.0, unit="Pa")
        port.P_C0 = r.number("P_C0", default=port.P_out, unit="Pa")
    return port


MAX_LABEL = 60  # characters of a probe's label (one legend line)


def _read_probe(source, table, k, vessels):
    r = _Reader(source, table, f"probes[{k}]", {"name", "vessel", "position", "fraction", "label"})
    name = r.string("name")
    label = None
    if r.has("label"):  # what the figures call the probe (default: hemo_fmu.labels)
        label = r.string("label")
        if not label.strip() or len(label) > MAX_LABEL or any(ord(c) < 32 for c in label):
            r.fail("label", f"{label!r} is not a label for a figure",
                   f"give a short line of text (1 to {MAX_LABEL} characters), e.g. label = \"L. MCA\"")
    vessel = r.string("vessel")
    if vessel not in vessels:
        r.fail("vessel", f"unknown vessel {vessel!r}", f"use one of: {', '.join(vessels)}")
    length = vessels[vessel].length
    if r.has("fraction") and r.has("position"):
        r.fail("fraction", "position and fraction both given (one would be ignored)",
               "give the position [m] from the proximal end or the fraction of the length, not both")
    if r.has("fraction"):
        z = r.number("fraction") * length
    else:
        z = r.number("position", unit="m")
    if not -1e-12 <= z <= length * (1 + 1e-12):
        r.fail("position", f"{z} m is outside the vessel (length {length} m)",
               f"give a position in [0, {length}] m from the proximal end")
    return Probe(name=name, vessel=vessel, position=min(max(z, 0.0), length), label=label)


def _read_run(source, table, allow):
    r = _Reader(source, table, "run", {"period", "max_cycles", "cycles", "tolerance", "cfl",
                                        "output_dt", "end_time", "integrator", "threads",
                                        "initial"})
    check_table(source, "run", table, EXPECTED["run"], allow)
    name = r.string("integrator", default=DEFAULT_INTEGRATOR, choices=sorted(INTEGRATORS))
    cfl = r.number("cfl", default=INTEGRATORS[name].default_cfl, positive=True)
    problem = cfl_problem(name, cfl)
    if problem:
        r.fail("cfl", problem, cfl_fix(name))
    threads = r.table.get("threads", 1)
    if not isinstance(threads, int) or isinstance(threads, bool) or not 1 <= threads <= 256:
        r.fail("threads", f"{threads!r} is not an integer in 1..256",
               "give the number of threads that advance the vessels, e.g. 2")
    ctl = RunControls(cfl=cfl, integrator=name, threads=threads,
                      output_dt=r.number("output_dt", default=1e-3, positive=True, unit="s"),
                      tolerance_mmHg=r.number("tolerance", default=1.0, positive=True, unit="mmHg"))
    if r.has("end_time"):
        ctl.end_time = r.number("end_time", positive=True, unit="s")
        ctl.period = r.number("period", default=ctl.end_time, positive=True, unit="s")
    else:
        ctl.period = r.number("period", positive=True, unit="s")
    key = "max_cycles" if r.has("max_cycles") else "cycles"
    n = r.table.get(key, 20)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        r.fail(key, f"{n!r} is not a positive integer", "give the maximum number of cycles, e.g. 20")
    ctl.max_cycles = n
    if r.has("initial"):
        ctl.initial = r.string("initial", choices=INITIAL_STATES)
    return ctl


def _read_junction(source, table, k, vessels):
    r = _Reader(source, table, f"junctions[{k}]", {"name", "ends", "description"})
    name = r.string("name", default=f"junction_{k}")
    ends = table.get("ends")
    if not isinstance(ends, list) or len(ends) < 2:
        r.fail("ends", f"{ends!r} is not a list of at least two ends", 'write ends = ["a:distal", "b:proximal"]')
    parsed = []
    for m, text in enumerate(ends):
        sub = _Reader(source, {"end": text}, f"junctions[{k}].ends[{m}]", {"end"})
        parsed.append(_split_end(sub, "end", vessels))
    if len(set(parsed)) != len(parsed):
        r.fail("ends", "an end is listed twice", "list each vessel end once")
    return Junction(name=name, ends=parsed)


def _read_stenosis(source, table, k, vessels, allow):
    """A [[stenoses]] entry: two ends (upstream first), length, area_ratio or A_s, Kv, Kt."""
    r = _Reader(source, table, f"stenoses[{k}]", _STENOSIS_KEYS)
    check_table(source, r.path, table, EXPECTED["stenoses"], allow)
    name = r.string("name", default=f"stenosis_{k}")
    ends = table.get("ends")
    if not isinstance(ends, list) or len(ends) != 2:
        r.fail("ends", f"{ends!r} is not a list of two ends",
               'write ends = ["upstream:distal", "downstream:proximal"]')
    parsed = [_split_end(_Reader(source, {"end": text}, f"stenoses[{k}].ends[{m}]", {"end"}),
                         "end", vessels) for m, text in enumerate(ends)]
    if parsed[0] == parsed[1]:
        r.fail("ends", "the same end is listed twice", "give two different vessel ends")
    vessel, end = parsed[0]
    z = np.array([0.0 if end == PROXIMAL else vessels[vessel].length])
    A0 = float(vessels[vessel].A0_at(z)[0])
    if r.has("area_ratio") and r.has("A_s"):
        r.fail("A_s", "area_ratio and A_s both given", "give the throat area A_s [m^2] or area_ratio = A_s / A0")
    if r.has("A_s"):
        A_s = r.number("A_s", positive=True, unit="m^2")
    else:
        A_s = r.number("area_ratio", positive=True, unit="A_s / A0, e.g. 0.25 for a 75 % reduction") * A0
    if A_s > A0:
        key = "A_s" if r.has("A_s") else "area_ratio"
        r.fail(key, f"the throat area {A_s:.4g} m^2 exceeds the vessel's rest area {A0:.4g} m^2",
               "give A_s <= A0 (area_ratio in (0, 1])")
    Kv = r.number("Kv", positive=True) if r.has("Kv") else None
    return Stenosis(name=name, ends=parsed, length=r.number("length", positive=True, unit="m"),
                    A0=A0, A_s=A_s, Kv=Kv, Kt=r.number("Kt", default=1.52, nonnegative=True),
                    Ku=r.number("Ku", default=KU_DEFAULT, nonnegative=True))


def junctions_from_nodes(source, vessel_tables, names):
    """The node-based graph form: vessels with ``start_node`` / ``end_node`` ids.

    Every node id where two or more vessel ends meet becomes one junction named
    ``node <id>`` (distal ends of the vessels ending there, proximal ends of
    those starting there); a node with a single end is left to a [[ports]] entry.
    Vessels without node ids take no part (their ends go in [[junctions]]/[[ports]]).
    """
    at_node = {}
    for k, (table, name) in enumerate(zip(vessel_tables, names)):
        for key, end in (("start_node", PROXIMAL), ("end_node", DISTAL)):
            if key not in table:
                continue
            node = table[key]
            if isinstance(node, bool) or not isinstance(node, (int, str)):
                raise ScenarioError(source, f"vessels[{k}].{key}", f"{node!r} is not a node id",
                                    f"give {key} as an integer or a string")
            at_node.setdefault(node, []).append((name, end))
    return [Junction(name=f"node {node}", ends=ends) for node, ends in at_node.items() if len(ends) > 1]


def _read_plot_probes(out, probe_names):
    """[output] plot_probes: the probes probes.png draws (a readable few of many)."""
    if not out.has("plot_probes"):
        return None
    names = out.table["plot_probes"]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        out.fail("plot_probes", f"{names!r} is not a list of probe names", 'write e.g. plot_probes = ["v1", "v9"]')
    for n in names:
        if n not in probe_names:
            out.fail("plot_probes", f"unknown probe {n!r}", f"use probes of the scenario: {', '.join(probe_names[:10])}")
    if len(set(names)) != len(names):
        out.fail("plot_probes", "names a probe twice", "list each probe once")
    return list(names)


def load_scenario(path) -> Model:
    """Read a TOML scenario file (all values SI) into a validated Model: a path, or the name
    of a bundled scenario (``load_scenario("cca")``; a file of that name here wins), as
    ``hemo-fmu run`` takes them."""
    from .paths import resolve_input
    path = resolve_input(path, (".toml",))
    return model_from_dict(read_toml(path), str(path), path.parent)


def model_from_dict(data, source="<scenario>", base_dir=".") -> Model:
    top = _Reader(source, data, "", _TOP_KEYS)
    head = _Reader(source, data.get("scenario", {}), "scenario",
                   {"name", "units", "description", "allow_unphysical"})
    # a deliberate experiment outside physiology (checks.RANGES, a network without outlet)
    allow = head.boolean("allow_unphysical", False)
    units = head.string("units", default="SI")
    if units != "SI":
        head.fail("units", f"{units!r} is not supported", 'convert the values to SI and write units = "SI"')
    blood_r = _Reader(source, data.get("blood", {}), "blood", {"rho", "mu"})
    blood = Blood(rho=blood_r.number("rho", default=1060.0, positive=True, unit="kg/m^3"),
                  mu=blood_r.number("mu", default=4.0e-3, nonnegative=True, unit="Pa s"))
    for key in ("vessels", "ports", "junctions", "probes"):
        table_array(top, data, key)
    vessel_tables = data.get("vessels", [])
    if not vessel_tables:
        top.fail("vessels", "no vessels", "add at least one [[vessels]] table")
    vessels = {}
    for k, table in enumerate(vessel_tables):
        v = _read_vessel(source, table, k, blood, allow)
        check_name(source, f"vessels[{k}].name", v.name, colon=False)
        if v.name in vessels:
            raise ScenarioError(source, f"vessels[{k}].name", f"{v.name!r} is used twice", "give each vessel a unique name")
        check_vessel(source, k, v)  # before ports derive values from it (R1 = Z0)
        vessels[v.name] = v
    ports = [_read_port(source, t, k, vessels, base_dir, blood, allow)
             for k, t in enumerate(data.get("ports", []))]
    check_unique(source, "ports", [p.name for p in ports])
    junctions = [_read_junction(source, t, k, vessels) for k, t in enumerate(data.get("junctions", []))]
    junctions += junctions_from_nodes(source, vessel_tables, list(vessels))
    stenoses = [_read_stenosis(source, t, k, vessels, allow) for k, t in enumerate(data.get("stenoses", []))]
    check_unique(source, "stenoses", [s.name for s in stenoses])
    probes = [_read_probe(source, t, k, vessels) for k, t in enumerate(data.get("probes", []))]
    check_unique(source, "probes", [p.name for p in probes])
    run = _read_run(source, data.get("run", {}), allow)
    out = _Reader(source, data.get("output", {}), "output", {"plot_vessel", "plot_probes"})
    plot_vessel = out.string("plot_vessel", default=next(iter(vessels)))
    if plot_vessel not in vessels:
        out.fail("plot_vessel", f"unknown vessel {plot_vessel!r}", f"use one of: {', '.join(vessels)}")
    plot_probes = _read_plot_probes(out, [p.name for p in probes])
    model = Model(name=head.string("name", default=Path(source).stem), blood=blood,
                  vessels=list(vessels.values()), ports=ports, junctions=junctions, probes=probes,
                  stenoses=stenoses,
                  run=run, source=Path(source), plot_vessel=plot_vessel, plot_probes=plot_probes)
    return check_model(source, model, allow)
