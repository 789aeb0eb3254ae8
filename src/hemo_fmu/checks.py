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

import numpy as np

from .errors import ScenarioError
from .model import DISTAL, PROXIMAL, Model
from .reader import check_name, check_unique


def check_model(source, model: Model) -> Model:
    """Raise a named ScenarioError for the first problem of ``model`` (read from ``source``,
    the file named in the message); return the model when it has none."""
    for k, vessel in enumerate(model.vessels):
        check_vessel(source, k, vessel)
    _check_ends(source, model)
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
