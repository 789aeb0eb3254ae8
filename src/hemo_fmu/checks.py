"""``check_model``: is a Model one that hemo-fmu can run?  One function for every reader.

A reader (TOML scenario, openBF YAML) builds a Model and calls ``check_model`` last; the
checks, in this order, each a named ScenarioError ("where: what. Fix: how"):

1. every vessel's rest area A0 and stiffness beta are finite and positive along it
   (``check_vessel``, which a reader also calls as soon as it has read a vessel, before it
   derives anything from it);
2. every vessel end has exactly one law: a port, a junction or a stenosis, never two;
3. the vessels form one connected network (through junctions and stenoses);
4. the network has an inlet: a flow, pressure or Thevenin port;
5. every name (scenario, vessels, ports, probes, junctions) is safe as a file name, a CSV
   header and in "vessel:end", and unique within its kind.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ScenarioError
from .model import DISTAL, PROXIMAL, Model
from .reader import check_name, check_unique


def check_model(source, model: Model, allow_unphysical=False, how=None) -> Model:
    """Raise a named ScenarioError for the first problem of ``model`` (read from ``source``,
    the file named in the message); return the model when it has none.  ``allow_unphysical``
    (the file's escape, said by ``how``) lets a network without an outlet run."""
    for k, vessel in enumerate(model.vessels):
        check_vessel(source, k, vessel)
    _check_ends(source, model)
    if not allow_unphysical:
        _check_outlet(source, model, how or TOML_ESCAPE)
    _check_names(source, model)
    return model


def check_vessel(source, k, v):
    """The rest area and the stiffness of vessel ``k`` are finite and positive along it (what
    a reader needs before it derives values from the vessel, e.g. a Windkessel's default R1)."""
    z = np.linspace(0.0, v.length, 5)
    if np.any(~np.isfinite(v.A0_at(z))) or np.any(v.A0_at(z) <= 0):
        raise ScenarioError(source, f"vessels[{k}].A0", "the rest area is not positive along the vessel",
                            "give positive areas/radii (m^2 / m)")
    if np.any(~np.isfinite(v.beta_at(z))) or np.any(v.beta_at(z) <= 0):
        raise ScenarioError(source, f"vessels[{k}].beta", "beta is not positive along the vessel",
                            "give a positive beta [Pa/m] or positive E [Pa] and h [m]")


def _check_ends(source, model):
    """Every end has exactly one law (a port, a junction or a stenosis); the network is
    connected and has an inlet."""
    owner = {}
    claims = [("ports", k, f"port {p.name!r}", [(p.vessel, p.end)], "at") for k, p in enumerate(model.ports)]
    claims += [("junctions", k, f"junction {j.name!r}", j.ends, "ends") for k, j in enumerate(model.junctions)]
    claims += [("stenoses", k, f"stenosis {st.name!r}", st.ends, "ends") for k, st in enumerate(model.stenoses)]
    for table, k, label, ends, key_name in claims:
        for key in ends:
            key = tuple(key)
            if key in owner:
                raise ScenarioError(source, f"{table}[{k}].{key_name}",
                                    f"{key[0]}:{key[1]} already used by {owner[key]}",
                                    "give each vessel end one port, one junction or one stenosis")
            owner[key] = label
    for k, v in enumerate(model.vessels):
        for end in (PROXIMAL, DISTAL):
            if (v.name, end) not in owner:
                raise ScenarioError(source, f"vessels[{k}] ({v.name}:{end})",
                                    "this vessel end has neither a port nor a junction",
                                    f'add a [[ports]] entry with at = "{v.name}:{end}" or list it in a junction or stenosis')
    _check_connected(source, model)
    driven = [p for p in model.ports if p.kind in ("flow", "pressure", "thevenin")]
    if not driven:
        raise ScenarioError(source, "ports", "the network has no inlet (no flow, pressure or Thevenin port)",
                            "add a port of type flow, pressure or thevenin")


def _closed(port):
    """A port that passes no flow: a reflection with Rt = 1 (a wall) or a flow of zero."""
    if port.external:
        return False
    if port.kind == "reflective":
        return port.Rt >= 1.0
    if port.kind == "flow":
        wf = port.waveform
        if wf is None:
            return port.value == 0.0
        return wf.scale == 0.0 or (wf.values is not None and not np.any(wf.values)) or (
            wf.kind != "table" and wf.amplitude == 0.0)
    return False


def _sustained(port):
    """An inflow that keeps adding volume: not a single pulse (a half-sine without period,
    the review's closed-vessel examples) nor a table of zero mean."""
    wf = port.waveform
    if wf is None or wf.kind == "constant":
        return True
    if wf.kind == "half_sine":
        return wf.period > 0.0
    values = np.asarray(wf.values, dtype=float)
    return abs(float(np.mean(values))) > 1e-3 * float(np.max(np.abs(values)))


def _check_outlet(source, model, how):
    """Inflow needs a way out: a network fed by one sustained flow whose every other end is
    closed only fills (its pressure climbs without bound, cycle after cycle).  Two or more
    prescribed flows are the user's balance to keep."""
    open_ports = [p for p in model.ports if not _closed(p)]
    if len(open_ports) == 1 and open_ports[0].kind == "flow" and _sustained(open_ports[0]):
        inlet = open_ports[0]
        raise ScenarioError(source, "ports", f"the inflow at port {inlet.name!r} has no outlet (every "
                            "other end is closed: a wall Rt = 1 or a zero flow), so the network "
                            "only fills", f"give an outlet (a windkessel, pressure or thevenin port, or "
                            f"a reflective one with Rt < 1), or {how} if it is meant")


def _check_connected(source, model):
    names = [v.name for v in model.vessels]
    parent = {n: n for n in names}

    def find(n):
        while parent[n] != n:
            parent[n] = parent[parent[n]]
            n = parent[n]
        return n

    for j in list(model.junctions) + list(model.stenoses):
        first = j.ends[0][0]
        for vessel, _ in j.ends[1:]:
            parent[find(vessel)] = find(first)
    groups = {}
    for n in names:
        groups.setdefault(find(n), []).append(n)
    if len(groups) > 1:
        pieces = sorted(groups.values(), key=len)
        raise ScenarioError(source, "junctions", f"the network is disconnected: {pieces[0]} is not "
                            f"joined to {pieces[-1][0]!r}", "join every piece through junctions or run them as separate scenarios")


def _check_names(source, model):
    """Every name of ``model`` is safe (check_name) and unique within its kind."""
    check_name(source, "scenario.name", model.name, colon=False)
    for what, items, colon in (("vessels", model.vessels, False), ("ports", model.ports, True),
                               ("probes", model.probes, False), ("junctions", model.junctions, True)):
        for k, item in enumerate(items):
            check_name(source, f"{what}[{k}].name", item.name, colon)
        check_unique(source, what, [item.name for item in items])


# ---- plausibility: values orders of magnitude outside physiology are unit mistakes ----
#
# A reader states, in one table, which quantity each of its keys is; RANGES below says what
# a value of that quantity may be.  The bounds are wide on purpose (a factor of 3 to 10
# beyond the largest and smallest vessels, walls, outlets and hearts in the literature): a
# value outside them is a unit slip (a radius in cm is 100 times too large), not a patient.
# ``allow_unphysical = true`` in the file turns the refusal off for a deliberate experiment
# (``how`` below: where a reader's file says so).
TOML_ESCAPE = "set allow_unphysical = true under [scenario]"

@dataclass(frozen=True)
class Range:
    """The values [SI ``unit``] a quantity may take, ``low`` to ``high`` (of |value| when
    ``signed``), its ``typical`` value, and the units it is likely to have been written in by
    mistake: (unit, factor to SI)."""
    low: float
    typical: float
    high: float
    unit: str
    mistakes: tuple = ()
    signed: bool = False


MMHG_S_PER_ML = 133.322 / 1e-6  # Pa s m^-3
ML_PER_MMHG = 1e-6 / 133.322  # m^3/Pa
RANGES = {
    "radius": Range(1e-5, 5e-3, 0.05, "m", (("cm", 1e-2), ("mm", 1e-3))),
    "area": Range(3e-10, 3e-5, 8e-3, "m^2", (("cm^2", 1e-4), ("mm^2", 1e-6))),
    "length": Range(1e-4, 0.1, 3.0, "m", (("cm", 1e-2), ("mm", 1e-3))),
    "E": Range(1e3, 5e5, 1e9, "Pa", (("kPa", 1e3), ("MPa", 1e6))),
    "thickness": Range(1e-6, 5e-4, 0.01, "m", (("cm", 1e-2), ("mm", 1e-3))),
    "beta": Range(1e3, 1e7, 1e12, "Pa/m"),
    "period": Range(0.01, 1.0, 60.0, "s", (("ms", 1e-3),)),
    "resistance": Range(1e5, 1e9, 1e14, "Pa s m^-3",
                        (("mmHg s/mL", MMHG_S_PER_ML), ("dyn s cm^-5", 1e5))),
    "elastance": Range(1e5, 3e8, 1e11, "Pa/m^3", (("mmHg/mL", MMHG_S_PER_ML),)),
    "compliance": Range(1e-15, 1e-9, 1e-5, "m^3/Pa", (("mL/mmHg", ML_PER_MMHG), ("cm^5/dyn", 1e-5))),
    "flow": Range(0.0, 1e-4, 2e-3, "m^3/s", (("mL/s", 1e-6), ("L/min", 1e-3 / 60)), signed=True),
    "pressure": Range(0.0, 1.3e4, 1e5, "Pa", (("dyn/cm^2", 0.1),), signed=True),
}


def implausible(value, quantity):
    """None when ``value`` [SI] is a plausible ``quantity`` (or 0, or not a number: the
    typed reader owns those), else what is wrong with it and the likely unit mistake."""
    rng = RANGES[quantity]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    size = abs(value) if rng.signed else value
    if value == 0 or size < 0 or rng.low <= size <= rng.high:
        return None
    side = "below" if size < rng.low else "above"
    span = f"at most {rng.high:g}" if rng.low == 0 else f"{rng.low:g} to {rng.high:g}"
    problem = f"{value:g} {rng.unit} is far {side} the plausible {span} {rng.unit}"
    # a unit that brings the value into range, from the side it is off (a value too large
    # was written in a smaller unit), nearest the typical value
    fits = [(abs(math.log(size * f / rng.typical)), unit, f) for unit, f in rng.mistakes
            if rng.low <= size * f <= rng.high and (f < 1) == (size > rng.high)]
    if fits:
        _, unit, f = min(fits)
        problem += f": is this in {unit}? ({value:g} {unit} = {value * f:.4g} {rng.unit})"
    return problem


def check_value(source, field, value, quantity, allow, how=TOML_ESCAPE):
    """Refuse an implausible ``value`` (see ``implausible``) at ``field`` unless ``allow``."""
    problem = None if allow else implausible(value, quantity)
    if problem:
        raise ScenarioError(source, field, problem,
                            f"give it in {RANGES[quantity].unit}, or {how} if the value is meant")


def check_table(source, where, table, expected, allow, how=TOML_ESCAPE):
    """Every key of ``table`` that ``expected`` maps to a quantity (``<key>_proximal`` and
    ``<key>_distal`` too) holds a plausible value (``check_value``)."""
    if allow or not isinstance(table, dict):
        return
    for key, value in table.items():
        base = key.removesuffix("_proximal").removesuffix("_distal") if isinstance(key, str) else key
        if base in expected:
            check_value(source, f"{where}.{key}" if where else str(key), value, expected[base],
                        allow, how)


def check_waveform(source, field, waveform, quantity, allow, how=TOML_ESCAPE):
    """The largest |value| of a port's waveform (scaled) is a plausible ``quantity``."""
    if allow or waveform is None:
        return
    if waveform.kind == "table":
        peak = float(np.max(np.abs(waveform.values))) * abs(waveform.scale)
    else:
        peak = abs(waveform.amplitude * waveform.scale)
    problem = implausible(peak, quantity)
    if problem:
        raise ScenarioError(source, field, f"its peak {problem}", f"give the waveform in "
                            f"{RANGES[quantity].unit}, or {how} if it is meant")



# Results: a pressure beyond this is no circulation (the highest measured arterial
# pressures are ~ 300 mmHg); a run that reaches it ran, but on inputs to check.
PLAUSIBLE_P_MAX_MMHG = 1000.0


def pressure_warning(peaks_mmHg: dict):
    """None when every |P| [mmHg] in ``peaks_mmHg`` (name -> the largest |P| recorded
    there) is plausible, else what to say: the worst place and its value."""
    finite = {k: v for k, v in peaks_mmHg.items() if v == v}
    worst = max(finite, key=finite.get, default=None)
    if worst is None or finite[worst] <= PLAUSIBLE_P_MAX_MMHG:
        return None
    return (f"|P| reaches {finite[worst]:.4g} mmHg at {worst!r}, far outside physiology "
            f"(> {PLAUSIBLE_P_MAX_MMHG:g} mmHg): check the units of the inputs")
