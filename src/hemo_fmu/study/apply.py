"""Apply a sample's parameter values to a copy of the base Model.

Every vessel parameter is a scale factor s > 0 of the base (the scenario as
written); port parameters are scale factors (mode "scale") or SI values (mode
"value").  The base Model is never modified: each sample works on a deep copy.

What each type means (A0(z), beta(z) are the base vessel's rest area and
stiffness along it; tapering is kept):

* ``stiffness`` (alias ``beta``, ``E``): beta(z) -> s beta(z).  beta =
  sqrt(pi) h E / (A0 (1 - nu^2)) is linear in E, so scaling E by s and scaling
  beta by s are the same change; the wave speed c0 scales by sqrt(s).
* ``radius``: the lumen radius r(z) -> s r(z), so A0(z) -> s^2 A0(z).  What
  the wall does is chosen by ``keep``:
    - ``"E_h"`` (default): the wall material and thickness are kept (E, h
      fixed), so beta, which is inversely proportional to A0, becomes
      beta / s^2 and c0 ~ s^(-1/2) (Moens-Korteweg: c^2 = E h / (2 rho r)).
      This is what the scenario would give if its radius were multiplied by s
      with the same E and h.
    - ``"beta"``: beta(z) is kept (scenarios that give beta directly); c0 ~ s^(1/2).
    - ``"E_h_over_r"``: E and the wall-thickness ratio h/r are kept, so
      beta -> beta / s and c0 is unchanged.
* ``length``: L -> s L with the shape stretched (A0(z) -> A0(z/s), beta
  likewise), the cell size kept (n_cells -> max(2, round(s n_cells))) and the
  probes on the vessel kept at their fractional position.
* ``R1``, ``R2``, ``C`` (Windkessel ports), ``R_total`` (Windkessel: R1 + R2
  -> s (R1 + R2) with R1 kept, i.e. R2 = s (R1 + R2) - R1, the scenario's
  R_total rule), ``Rt`` (reflective ports: the reflection coefficient).
  Port values are taken as the base Model holds them: a Windkessel R1 that
  defaulted to the characteristic impedance of the base vessel is not
  recomputed when the vessel's stiffness or radius changes.
* ``Gamma``: the Kelvin-Voigt wall coefficient [Pa s m] of the vessels: mode "value"
  (default) sets a uniform Gamma (0 = elastic), mode "scale" multiplies the base's
  Gamma(z) (an elastic base vessel cannot be scaled).
* ``stenosis``: the throat area ratio A_s / A0 of the ``stenoses`` (default all): mode
  "value" (default) sets it, in (0, 1]; mode "scale" multiplies the base's.  Kv follows
  the new area by Young-Tsai's rule unless the scenario gave Kv.
* ``inflow``: the waveform scale of flow ports (default: every flow port) ->
  s times the base scale (a port set by value gets its value scaled).

``[run] cell_size`` in the study re-meshes every vessel uniformly (n_cells =
max(2, round(L / cell_size)), the scenario's rule) before the parameters are
applied.
"""
from __future__ import annotations

import copy
import fnmatch
import math


from ..profiles import Linear
from .spec import HEART_PREFIX, ParameterError, StudyError

_WINDKESSEL_TYPES = ("R1", "R2", "R_total", "C")


def match_names(patterns, names):
    """Names matching any of the glob patterns, in model order."""
    return [n for n in names if any(fnmatch.fnmatchcase(n, p) for p in patterns)]


def resolve_targets(study, model):
    """For each parameter, the vessel or port names it acts on; StudyError when none or wrong kind."""
    vessel_names = [v.name for v in model.vessels]
    ports = {p.name: p for p in model.ports}
    targets = {}
    for p in study.parameters:
        src, fld = study.source, p.field
        if p.type.startswith(HEART_PREFIX):
            raise StudyError(src, f"{fld}.type", f"{p.type!r} is a heart parameter and the base "
                             f"{study.base.name} is a network scenario without a heart model",
                             "vary heart parameters in a study whose base is an SSP system "
                             "(co-simulation), or remove this parameter")
        if p.vessels is not None or p.group is not None:
            patterns = p.vessels if p.vessels is not None else study.groups[p.group]
            names = match_names(patterns, vessel_names)
            if not names:
                raise StudyError(src, f"{fld}.{'vessels' if p.vessels is not None else 'group'}",
                                 f"{patterns} matches no vessel of {study.base.name}",
                                 f"use names (or glob patterns) of: {', '.join(vessel_names)}")
            targets[p.name] = names
            continue
        if p.type == "stenosis":
            stenoses = [st.name for st in model.stenoses]
            names = match_names(p.stenoses, stenoses)
            if not names:
                raise StudyError(src, f"{fld}.stenoses", f"{p.stenoses} matches no stenosis of "
                                 f"{study.base.name}", f"use names of: {', '.join(stenoses) or 'the base has none'}")
            targets[p.name] = names
            continue
        if p.type == "inflow":
            wanted = "flow"
            default = [n for n, port in ports.items() if port.kind == "flow"]
        elif p.type == "Rt":
            wanted = "reflective"
            default = [n for n, port in ports.items() if port.kind == "reflective"]
        else:
            wanted = "windkessel"
            default = [n for n, port in ports.items() if port.kind == "windkessel"]
        names = match_names(p.ports, list(ports)) if p.ports is not None else default
        if not names:
            raise StudyError(src, f"{fld}.ports", f"no {wanted} port of {study.base.name} matches"
                             + (f" {p.ports}" if p.ports else ""),
                             f"give ports = [...] of type {wanted}: "
                             f"{', '.join(default) or 'the base has none'}")
        wrong = [n for n in names if ports[n].kind != wanted and not (p.type == "inflow" and ports[n].kind == "pressure")]
        if wrong:
            raise StudyError(src, f"{fld}.ports", f"port {wrong[0]!r} is of type {ports[wrong[0]].kind}, "
                             f"{p.type} applies to {wanted} ports", f"choose among: {', '.join(default)}")
        targets[p.name] = names
    return targets


def apply_run_overrides(model, run):
    """A copy of the model with the study's [run] overrides (and re-meshing) applied."""
    model = copy.deepcopy(model)
    ctl = model.run
    if "max_cycles" in run:
        ctl.max_cycles = int(run["max_cycles"])
    if "tolerance" in run:
        ctl.tolerance_mmHg = float(run["tolerance"])
    if "cfl" in run:
        ctl.cfl = float(run["cfl"])
    if "output_dt" in run:
        ctl.output_dt = float(run["output_dt"])
    if "initial" in run:
        ctl.initial = run["initial"]
    if "cell_size" in run:
        for v in model.vessels:
            v.n_cells = max(2, int(round(v.length / run["cell_size"])))
    return model


def _check_scale(name, s):
    if not (math.isfinite(s) and s > 0.0):
        raise ParameterError(f"{name} = {s!r}: a scale factor must be a finite number > 0")


def apply_parameters(model, study, targets, values):
    """A copy of ``model`` with the sample's ``values`` {parameter name: value} applied."""
    model = copy.deepcopy(model)
    vessels = {v.name: v for v in model.vessels}
    ports = {p.name: p for p in model.ports}
    for p in study.parameters:
        s = float(values[p.name])
        if p.type in ("stiffness", "radius", "length") or p.mode == "scale" or p.type == "inflow":
            _check_scale(p.name, s)
        elif not math.isfinite(s):
            raise ParameterError(f"{p.name} = {s!r} is not a finite number")
        for target in targets[p.name]:
            if p.type == "Gamma":
                _apply_wall_viscosity(vessels[target], p, s)
            elif p.type == "stenosis":
                _apply_stenosis(next(st for st in model.stenoses if st.name == target), p, s)
            elif p.type == "stiffness":
                v = vessels[target]
                v.beta = v.beta.scaled(s)
            elif p.type == "radius":
                v = vessels[target]
                # beta keeps the base lumen it was computed with: the wall change is the
                # explicit factor of the keep rule, whatever the scenario's wall description
                v.A0 = v.A0.scaled(s * s)
                wall = {"E_h": 1.0 / (s * s), "beta": 1.0, "E_h_over_r": 1.0 / s}[p.keep]
                if wall != 1.0:
                    v.beta = v.beta.scaled(wall)
            elif p.type == "length":
                v = vessels[target]
                # profiles live on the fractional position z / L: stretching is the new length
                v.length *= s
                v.n_cells = max(2, int(round(v.n_cells * s)))
                for probe in model.probes:
                    if probe.vessel == target:
                        probe.position *= s
            elif p.type == "inflow":
                port = ports[target]
                if port.waveform is not None:
                    port.waveform.scale *= s
                else:
                    port.value *= s
            else:
                _apply_port(ports[target], p, s)
    return model


def _apply_wall_viscosity(vessel, p, s):
    if p.mode == "value":
        if s < 0.0:
            raise ParameterError(f"{p.name} = {s!r}: Gamma must be >= 0 Pa s m")
        vessel.Gamma = Linear.uniform(s) if s > 0.0 else None
        return
    if vessel.Gamma is None:
        raise ParameterError(f"{p.name}: vessel {vessel.name!r} has an elastic wall (no Gamma) to "
                             'scale; use mode = "value" to give Gamma in Pa s m')
    vessel.Gamma = vessel.Gamma.scaled(s)


def _apply_stenosis(stenosis, p, s):
    ratio = stenosis.area_ratio * s if p.mode == "scale" else s
    if not 0.0 < ratio <= 1.0:
        raise ParameterError(f"{p.name}: stenosis {stenosis.name!r} gets A_s / A0 = {ratio:.4g}, "
                             "outside (0, 1]")
    stenosis.A_s = ratio * stenosis.A0


def _apply_port(port, p, s):
    scale = p.mode == "scale"
    if p.type == "R1":
        port.R = port.R * s if scale else s
    elif p.type == "R2":
        port.R2 = port.R2 * s if scale else s
    elif p.type == "C":
        port.C = port.C * s if scale else s
    elif p.type == "R_total":
        total = (port.R + port.R2) * s if scale else s
        port.R2 = total - port.R
    elif p.type == "Rt":
        port.Rt = port.Rt * s if scale else s
    if p.type in _WINDKESSEL_TYPES:
        if not (port.R >= 0.0 and port.R2 > 0.0 and port.C > 0.0):
            raise ParameterError(f"{p.name}: port {port.name!r} gets R1 = {port.R:.4g}, R2 = {port.R2:.4g}, "
                                 f"C = {port.C:.4g}; a Windkessel needs R1 >= 0, R2 > 0, C > 0")
    elif not -1.0 <= port.Rt <= 1.0:
        raise ParameterError(f"{p.name}: port {port.name!r} gets Rt = {port.Rt:.4g}, outside [-1, 1]")
