"""The bundled co-simulation systems and ``write_ssp``, which writes their .ssd files.

Every system is heart -> tree -> Windkessels (-> venous return -> heart):

* ``heart_aortic_bifurcation``: heart FMU, the tree FMU of
  scenarios/fmu_aortic_bifurcation.toml, two Windkessel FMUs;
* ``heart_circle_of_willis``: heart FMU, the 33-vessel tree of
  scenarios/fmu_circle_of_willis.toml, 11 Windkessel FMUs (13 units);
* ``closed_loop``: heart_aortic_bifurcation plus the venous/pulmonary return
  FMU, which collects the Windkessels' venous outflow and feeds the heart's
  left-atrial pressure: the blood volume is fixed.

The Windkessel parameters come from the tree scenario's external Windkessel
ports (one source); the heart and venous return use their defaults unless the
system overrides them.  Component names: ``tree``, ``heart``, ``wk_<n>`` for
the tree port ``outlet_<n>`` (``wk_<port>`` for other names), ``venous``.

Coupling (fmus/README.md, "The port convention"): the heart exports its Thevenin
source (aorta.P_src = P_lv, aorta.R = R_av, aorta.open), each Windkessel its
(P_C, R1); the tree solves the ports implicitly and returns step-mean flows.
The master runs Gauss-Seidel in the order tree -> heart -> Windkessels ->
venous return, so every 0D unit integrates the volume the tree (or the unit
before it) passed over the same step: volume is conserved to round-off.  The
step-mean flow connections are marked ``extrapolate="false"`` (extrapolating
them would break that balance).
"""
from __future__ import annotations

import os
import shutil
import tempfile
import zipfile
from pathlib import Path

from ..cosim.ssp import (Component, Connection, Connector, MasterSettings, Parameter, ParameterBinding,
                  System, write_ssd, write_ssv)
from ..errors import ScenarioError
from ..lumped.heart import HeartParameters
from ..paths import fmus_dir, scenarios_dir, systems_dir
from ..scenario import load_scenario
from .registry import (BUNDLED_SYSTEMS, CLOSED_LOOP_HEART, CLOSED_LOOP_VENOUS,  # noqa: F401
                       CLOSED_LOOP_WINDKESSEL, BundledSystem, bundled_system)

# Every component's (single, inline) parameter binding is one ParameterSet of this name: libcosim
# applies the first binding of each component whatever its name, Ecos applies the sets of the one
# name given to its init (fmus/README.md, "Running the systems in other masters")
PARAMETER_SET = "initial"

# units of the connectors (the FMUs declare the same ones in their model descriptions)
PA, FLOW, RES, VOL = "Pa", "m3/s", "Pa.s/m3", "m3"


def default_fmu_dir() -> Path:
    return fmus_dir()


def fmu_files(bs: BundledSystem) -> dict:
    """FMU file names of a system's units: {role: file name}."""
    files = {"tree": Path(bs.tree_scenario).stem + ".fmu", "heart": "heart.fmu",
             "windkessel": "windkessel.fmu"}
    if bs.venous:
        files["venous"] = "venous_return.fmu"
    return files


def wk_component_name(port_name: str) -> str:
    return "wk_" + (port_name[len("outlet_"):] if port_name.startswith("outlet_") else port_name)


def build_fmus(bs: BundledSystem, fmu_dir, force=False, python=False) -> dict:
    """Build the FMUs a bundled system needs into fmu_dir (only the missing ones unless force);
    native ones unless ``python``."""
    from ..fmu import build_fmu, build_heart, build_venous_return, build_windkessel

    fmu_dir = Path(fmu_dir)
    files = fmu_files(bs)
    out = {}
    for role, fname in files.items():
        path = fmu_dir / fname
        if path.is_file() and not force:
            out[role] = path
            continue
        if role == "tree":
            out[role] = build_fmu(tree_scenario_path(bs), path, python=python)
        elif role == "heart":
            out[role] = build_heart(path, python=python)
        elif role == "windkessel":
            out[role] = build_windkessel(path, python=python)
        else:
            out[role] = build_venous_return(path, n_inlets=_n_windkessels(bs), python=python)
    return out


def tree_scenario_path(bs: BundledSystem) -> Path:
    """The tree scenario of a system: the checkout's scenarios/ (working in one: an edited
    scenario is what the system runs), else the copy installed with the package."""
    from ..paths import bundled_scenarios_dir
    path = scenarios_dir() / bs.tree_scenario
    return path if path.is_file() else bundled_scenarios_dir() / bs.tree_scenario


def n_windkessels(bs):
    model = load_scenario(tree_scenario_path(bs))
    return sum(1 for p in model.ports if p.external and p.kind == "windkessel")


_n_windkessels = n_windkessels


def windkessel_values(port, bs: BundledSystem) -> dict:
    """R1, R2, C, P_C0 of the Windkessel unit at a tree port (the scenario's, then the system's
    overrides)."""
    values = {"R1": float(port.R), "R2": float(port.R2), "C": float(port.C),
              "P_C0": float(port.initial_capacitor_pressure)}
    values.update({k: float(v) for k, v in bs.windkessel.items()})
    return values


def heart_parameters(bs: BundledSystem) -> HeartParameters:
    return HeartParameters(**{k: float(v) for k, v in bs.heart.items()})


def venous_parameters(bs: BundledSystem):
    from ..lumped.venous_return import VenousReturnParameters
    return VenousReturnParameters(**{k: float(v) for k, v in bs.venous_params.items()})


def make_system(bs: BundledSystem, fmu_sources: dict, cycles=None, **master) -> System:
    """The System of a bundled definition; ``fmu_sources``: {role: source path as written}."""
    model = load_scenario(tree_scenario_path(bs))
    inlet = next(p for p in model.ports if p.external and p.kind == "thevenin")
    wk_ports = [p for p in model.ports if p.external and p.kind == "windkessel"]
    tree_conn, heart_conn = [], []
    conns = []

    def link(a, av, b, bv, extrapolate=True):
        conns.append(Connection(a, av, b, bv, extrapolate=extrapolate))

    # heart <-> tree inlet
    ip = inlet.name
    link("heart", "aorta.P_src", "tree", f"{ip}.P_src")
    link("heart", "aorta.R", "tree", f"{ip}.R")
    link("heart", "aorta.open", "tree", f"{ip}.open")
    link("tree", f"{ip}.Q", "heart", "aorta.Q", extrapolate=False)
    link("tree", f"{ip}.P", "heart", "aorta.P")
    tree_conn += [Connector(f"{ip}.P_src", "input", "Real", PA), Connector(f"{ip}.R", "input", "Real", RES),
                  Connector(f"{ip}.open", "input", "Boolean"), Connector(f"{ip}.Q", "output", "Real", FLOW),
                  Connector(f"{ip}.P", "output", "Real", PA)]
    heart_conn += [Connector("aorta.P_src", "output", "Real", PA), Connector("aorta.R", "output", "Real", RES),
                   Connector("aorta.open", "output", "Boolean"), Connector("aorta.Q", "input", "Real", FLOW),
                   Connector("aorta.P", "input", "Real", PA)]
    components = []
    wk_comps = []
    for k, p in enumerate(wk_ports, start=1):
        n = wk_component_name(p.name)
        link(n, "inlet.P_src", "tree", f"{p.name}.P_src")
        link(n, "inlet.R", "tree", f"{p.name}.R")
        link("tree", f"{p.name}.Q", n, "inlet.Q", extrapolate=False)
        tree_conn += [Connector(f"{p.name}.P_src", "input", "Real", PA),
                      Connector(f"{p.name}.R", "input", "Real", RES),
                      Connector(f"{p.name}.Q", "output", "Real", FLOW),
                      Connector(f"{p.name}.P", "output", "Real", PA)]
        wcon = [Connector("inlet.P_src", "output", "Real", PA), Connector("inlet.R", "output", "Real", RES),
                Connector("inlet.Q", "input", "Real", FLOW), Connector("P_C", "output", "Real", PA),
                Connector("Q_ven", "output", "Real", FLOW), Connector("V_ven", "output", "Real", VOL),
                Connector("V_in", "output", "Real", VOL)]
        if bs.venous:
            link(n, "Q_ven", "venous", f"Q_in_{k}", extrapolate=False)
            link("venous", "P_sv", n, "P_out")
            wcon.append(Connector("P_out", "input", "Real", PA))
        wp = windkessel_values(p, bs)
        params = [Parameter("R1", "Real", wp["R1"], RES), Parameter("R2", "Real", wp["R2"], RES),
                  Parameter("C", "Real", wp["C"], "m3/Pa"), Parameter("P_C0", "Real", wp["P_C0"], PA)]
        wk_comps.append(Component(n, fmu_sources["windkessel"], wcon,
                                  [ParameterBinding(params, name=PARAMETER_SET)],
                                  description=f"3-element Windkessel at the tree port {p.name!r}"))
    tree_conn.append(Connector("V_vessels", "output", "Real", VOL))
    record = ["tree.V_vessels"]
    if bs.probes:
        port_names = {p.name for p in model.ports}
        for pr in model.probes:
            var = f"probe.{pr.name}" if pr.name in port_names else pr.name
            tree_conn.append(Connector(f"{var}.P", "output", "Real", PA))
            record.append(f"tree.{var}.P")
    heart_conn += [Connector("P_lv", "output", "Real", PA), Connector("V_lv", "output", "Real", VOL),
                   Connector("V_ao", "output", "Real", VOL), Connector("V_mv", "output", "Real", VOL),
                   Connector("Q_mv", "output", "Real", FLOW)]
    record += ["heart.P_lv", "heart.V_lv", "heart.V_ao", "heart.V_mv"]
    heart_params = [Parameter("period", "Real", bs.period, "s")]
    heart_params += [Parameter(k, "Real", float(v)) for k, v in bs.heart.items() if k != "period"]
    if bs.venous:
        heart_conn.append(Connector("P_la", "input", "Real", PA))
        link("heart", "Q_mv", "venous", "Q_mv", extrapolate=False)
        link("venous", "P_la", "heart", "P_la")
    else:
        record.append("heart.Q_mv")
    for w in wk_comps:
        record += [f"{w.name}.P_C", f"{w.name}.V_ven", f"{w.name}.Q_ven", f"{w.name}.V_in"]
    components.append(Component("tree", fmu_sources["tree"], tree_conn,
                                description=f"1D arterial tree of scenarios/{bs.tree_scenario}"))
    components.append(Component("heart", fmu_sources["heart"], heart_conn,
                                [ParameterBinding(heart_params, name=PARAMETER_SET)],
                                description="left heart: time-varying elastance ventricle, valves"))
    components += wk_comps
    order = ["tree", "heart"] + [w.name for w in wk_comps]
    if bs.venous:
        vcon = [Connector(f"Q_in_{k}", "input", "Real", FLOW) for k in range(1, len(wk_comps) + 1)]
        vcon += [Connector("Q_mv", "input", "Real", FLOW), Connector("P_sv", "output", "Real", PA),
                 Connector("P_la", "output", "Real", PA), Connector("P_rv", "output", "Real", PA),
                 Connector("P_pa", "output", "Real", PA), Connector("V_total", "output", "Real", VOL),
                 Connector("V_in", "output", "Real", VOL), Connector("V_out", "output", "Real", VOL)]
        vparams = [Parameter("period", "Real", bs.period, "s")]
        vparams += [Parameter(k, "Real", float(v)) for k, v in bs.venous_params.items() if k != "period"]
        components.append(Component("venous", fmu_sources["venous"], vcon,
                                    [ParameterBinding(vparams, name=PARAMETER_SET)],
                                    description="venous and pulmonary return (Smith et al. 2004)"))
        order.append("venous")
        record += ["venous.V_total", "venous.P_rv", "venous.P_pa", "venous.V_in", "venous.V_out"]
    # record only what no connection already records
    connected = {c.start for c in conns}
    record = [r for r in record if r not in connected]
    settings = dict(step_size=bs.step_size, algorithm="gauss-seidel", order=order, period=bs.period,
                    record=record)
    settings.update(master)
    n_cycles = bs.cycles if cycles is None else cycles
    return System(name=bs.name, components=components, connections=conns, start_time=0.0,
                  stop_time=n_cycles * bs.period, master=MasterSettings(**settings),
                  description=bs.description)


def write_ssp(system_name, out_path=None, fmu_dir=None, build=False, force_build=False, cycles=None,
              python=False,
              **master) -> Path:
    """Write the .ssd of a bundled system (default scenarios/<name>.ssd).

    FMU sources are written relative to the .ssd, pointing into ``fmu_dir`` (default the
    repository's fmus/).  ``build``: build the FMUs that are missing there first
    (``force_build``: rebuild all; native FMUs, or pythonfmu ones with ``python``).  The start value of every connected input is bound to
    its source's value after initialisation, read from those FMUs (so a master that does not
    propagate outputs before the first step starts where ours does).  ``cycles`` and
    ``master`` override the default experiment length and the master settings
    (MasterSettings fields, e.g. step_size=5e-4, algorithm="jacobi", iterate=True).
    """
    bs = bundled_system(system_name)
    out_path = Path(out_path) if out_path is not None else systems_dir() / f"{bs.name}.ssd"
    system, _ = _system_with_fmus(bs, out_path.resolve().parent, fmu_dir, build, force_build, python,
                                  cycles, master)
    comment = (f"{bs.name}: {bs.description}.\n"
               f"Written by hemo_fmu.systems.bundled.write_ssp (hemo-fmu ssp {bs.name}); do not edit by hand.\n"
               "The FMUs are build outputs (hemo-fmu build, all bundled FMUs) in the folder the sources\n"
               "point at; run the system with hemo-fmu cosim (README.md, Co-simulation).\n"
               "Master settings: the hemo:Master annotation of the DefaultExperiment (Gauss-Seidel\n"
               "in the order tree, heart, Windkessels, venous return); libcosim reads the\n"
               "osp:FixedStepAlgorithm annotation and runs the same FMUs as Jacobi.\n"
               f"Every component binds one parameter set named {PARAMETER_SET!r} (for Ecos: init it\n"
               "with that name); connected inputs start at their sources' initial values.")
    from ..outputs import write_output_file
    # atomic, recorded (.NAME.ssd.hemo-fmu), and refused over a file hemo-fmu did not write
    return write_output_file(out_path, "ssd", produce=lambda tmp: write_ssd(system, tmp, comment=comment))


def write_ssp_archive(system_name, out_path=None, fmu_dir=None, build=False, cycles=None,
                      python=False, **master) -> Path:
    """Write the SSP 1.0 archive of a bundled system (default <fmu_dir>/<name>.ssp): the system
    as SystemStructure.ssd, one FMU per component in resources/ (``<component>.fmu``, whose
    start values are the component's bound values, for masters that apply no bindings, e.g.
    fmpy's simulate_ssp), and resources/<name>.ssv, the same values as one parameter set with
    names ``<component>.<variable>``.  Arguments as for ``write_ssp``."""
    from ..fmu.start_values import with_start_values

    bs = bundled_system(system_name)
    fmu_dir = Path(fmu_dir) if fmu_dir is not None else default_fmu_dir()
    out_path = Path(out_path) if out_path is not None else fmu_dir / f"{bs.name}.ssp"
    system, paths = _system_with_fmus(bs, None, fmu_dir, build, False, python, cycles, master)
    for c in system.components:
        c.source = f"resources/{c.name}.fmu"
    flat = [Parameter(f"{c.name}.{p.name}", p.type, p.value, p.unit)
            for c in system.components for p in c.parameter_values()]
    with tempfile.TemporaryDirectory(prefix="hemo_fmu_ssp_") as tmp:
        ssd = write_ssd(system, Path(tmp) / "SystemStructure.ssd",
                        comment=f"{bs.name}: {bs.description}. Written by hemo-fmu ssp {bs.name}.")
        ssv = Path(tmp) / f"{bs.name}.ssv"
        write_ssv(ssv, PARAMETER_SET, flat)
        for c in system.components:
            values = {p.name: p.value for p in c.parameter_values()}
            with_start_values(paths[_role(c.name)], values, Path(tmp) / f"{c.name}.fmu")

        def archive(partial):
            with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
                zf.write(ssd, "SystemStructure.ssd")
                zf.write(ssv, f"resources/{bs.name}.ssv")
                for c in system.components:
                    zf.write(Path(tmp) / f"{c.name}.fmu", c.source)

        from ..outputs import write_output_file
        # atomic and recorded, as the .ssd: a full disk leaves the old archive, never half of one
        write_output_file(out_path, "ssp", produce=archive)
    return out_path


def _system_with_fmus(bs, ssd_dir, fmu_dir, build, force_build, python, cycles, master):
    """The System (sources relative to ``ssd_dir``, or ``resources/<file>`` inside an archive
    when None) with the connected inputs' start values read from the FMUs; and the FMU paths."""
    fmu_dir = Path(fmu_dir) if fmu_dir is not None else default_fmu_dir()
    if build or force_build:
        build_fmus(bs, fmu_dir, force=force_build, python=python)
    paths = {role: (fmu_dir / fname).resolve() for role, fname in fmu_files(bs).items()}
    return system_with_fmu_paths(bs, ssd_dir, paths, cycles, master), paths


def system_with_fmu_paths(bs, ssd_dir, paths: dict, cycles=None, master=None) -> System:
    """The System of ``bs`` whose FMUs are ``paths`` ({role: file}; sources written relative
    to ``ssd_dir``, or ``resources/<file>`` when None), the connected inputs' start values
    read from those FMUs."""
    master = master or {}
    missing = [str(p) for p in paths.values() if not Path(p).is_file()]
    if missing:
        raise ScenarioError(missing[0], "file", "missing: the system's start values are read from "
                            "its FMUs", "build them first (hemo-fmu build --all, or hemo-fmu ssp --build)")
    sources = {role: (Path(os.path.relpath(p, ssd_dir)).as_posix() if ssd_dir is not None
                      else f"resources/{p.name}") for role, p in paths.items()}
    system = make_system(bs, sources, cycles=cycles, **master)
    bind_input_start_values(system, {c.name: paths[_role(c.name)] for c in system.components})
    return system


def _role(component_name):
    return "windkessel" if component_name.startswith("wk_") else component_name


def bind_input_start_values(system: System, fmu_paths: dict):
    """Add to every component's parameter set the start value of each connected input: its
    source's output after initialisation (instantiated with the bound values, repeated until
    no start value changes, as a master propagates them)."""
    starts = {}
    for _ in range(len(system.components) + 1):
        outputs = {}
        for comp in system.components:
            values = {p.name: p.value for p in comp.parameter_values()}
            values.update({name: v for (c, name), v in starts.items() if c == comp.name})
            wanted = [c.start_connector for c in system.connections if c.start_element == comp.name]
            outputs.update({(comp.name, n): v for n, v in
                            zip(wanted, initial_outputs(fmu_paths[comp.name], comp.name, values, wanted))})
        new = {(c.end_element, c.end_connector): outputs[(c.start_element, c.start_connector)]
               for c in system.connections}
        if new == starts:
            break
        starts = new
    for comp in system.components:
        params = []
        for (c, name), v in sorted(starts.items()):
            if c != comp.name:
                continue
            con = comp.connector(name)
            value = bool(v) if con.type == "Boolean" else float(v)
            params.append(Parameter(name, con.type, value, con.unit))
        if comp.bindings:
            comp.bindings[0].parameters += params
        else:
            comp.bindings.append(ParameterBinding(params, name=PARAMETER_SET))


def initial_outputs(fmu_path, instance_name, values: dict, names: list) -> list:
    """The values of ``names`` after initialisation of the FMU ``fmu_path`` with ``values``
    set by name in initialisation mode (Boolean variables as booleans, the rest as Reals)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu_path))
    variables = {v.name: v for v in md.modelVariables}
    unzipped = extract(str(fmu_path))
    try:
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
        fmu.instantiate(loggingOn=False)
        try:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            for name, value in values.items():
                vr = [variables[name].valueReference]
                if variables[name].type == "Boolean":
                    fmu.setBoolean(vr, [bool(value)])
                else:
                    fmu.setReal(vr, [float(value)])
            fmu.exitInitializationMode()
            return [fmu.getBoolean([variables[n].valueReference])[0] if variables[n].type == "Boolean"
                    else fmu.getReal([variables[n].valueReference])[0] for n in names]
        finally:
            # fmi2FreeInstance only: fmpy's freeInstance() also unloads the shared library,
            # which can crash the process later, during garbage collection
            try:
                fmu.terminate()
            finally:
                fmu.fmi2FreeInstance(fmu.component)
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)


def write_all(out_dir=None, fmu_dir=None, build=False) -> list:
    """Write every bundled system's .ssd (default into scenarios/)."""
    out_dir = Path(out_dir) if out_dir is not None else systems_dir()
    return [write_ssp(n, out_dir / f"{n}.ssd", fmu_dir=fmu_dir, build=build) for n in BUNDLED_SYSTEMS]


__all__ = ["BUNDLED_SYSTEMS", "BundledSystem", "bundled_system", "write_ssp", "write_all",
           "write_ssp_archive", "bind_input_start_values", "initial_outputs", "PARAMETER_SET",
           "make_system", "build_fmus", "windkessel_values", "heart_parameters", "venous_parameters", "fmu_files", "wk_component_name", "scenarios_dir",
           "default_fmu_dir"]
