"""The layouts the C layout fill (native/core/layout_rows.c) is held to.

Every bundled scenario and openBF model (scenarios/*.toml except study_*,
scenarios/data/*/*.yaml), the CCA with the olufsen and power laws, a tapered vessel with a
tapered Gamma(z), and tree units (fmu/tree_unit.py) with non-default blood.rho, blood.mu,
<vessel>.beta_scale, <vessel>.Gamma and <stenosis>.area_ratio.  ``record`` wrote
tests/reference/layout_python.npz from the Python layout code (network.build_layout,
probe_arrays, wall_viscosity_at) before its formulas moved to C (branch layout, parent
85e4bf1); tests/test_layout_core.py compares.

    python -m tests.support.layout_cases      # (re)record: only with the Python formulas
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
REFERENCE = REPO / "tests" / "reference" / "layout_python.npz"

SCENARIOS = sorted(p.stem for p in (REPO / "scenarios").glob("*.toml")
                   if not p.stem.startswith("study_"))
OPENBF = sorted(str(p.relative_to(REPO)) for p in (REPO / "scenarios" / "data").glob("*/*.yaml"))
ADAN = "scenarios/data/boileau2015_adan56/adan56.yaml"

# the arrays of a Layout compared (all of them but the name maps)
LAYOUT_ARRAYS = ("cp", "fp", "ep", "ekind", "vstart", "vn", "node_ptr", "node_end", "task_ptr",
                 "task_end", "task_node", "wf_kind", "wf_ptr", "wf_t", "wf_v", "wf_par", "z_cells")
# and the probes (the model's, then each vessel's midpoint: what Simulation uses), and each
# end's wall viscous part (term, coefficient) that Simulation.port_pressure adds
PROBE_ARRAYS = ("probe_idx", "probe_w", "probe_par")


def _load(model_file):
    from hemo_fmu import load_model
    path = REPO / model_file if "/" in model_file else REPO / "scenarios" / f"{model_file}.toml"
    return load_model(path)


def _label(model_file):
    return f"openbf_{Path(model_file).stem}" if "/" in model_file else model_file


def _with_law(law):
    def make():
        m = _load("cca")
        for v in m.vessels:
            v.law = law
        return m
    return make


def _tapered_gamma():
    """adan56 with a Kelvin-Voigt Gamma(z) tapered along its first tapered vessel and a
    uniform openBF Gamma on another."""
    from hemo_fmu.profiles import Linear
    m = _load(ADAN)
    tapered = _tapered(m)
    tapered[0].Gamma = Linear(2000.0, 4500.0)
    tapered[0].viscous_term = "kelvin_voigt"
    m.vessels[0].Gamma = Linear.uniform(1234.5)
    return m


def _tapered(model):
    """The tapered vessels but the first vessel."""
    return [v for v in model.vessels[1:] if v.is_tapered()]


def model_cases():
    """[(case name, a function making its Model)]: the plain layouts."""
    out = [(_label(f), (lambda f=f: _load(f))) for f in SCENARIOS + OPENBF]
    out += [("cca_olufsen", _with_law("olufsen")), ("cca_power", _with_law("power")),
            ("adan56_tapered_gamma", _tapered_gamma)]
    return out


def tree_cases():
    """[(case name, model maker, structural values, tunable values)]: tree units.  The
    vessel and stenosis names are resolved by index (_resolve)."""
    return [
        ("tree_cca_stenosis", lambda: _load("cca_stenosis"),
         {"blood.rho": 1050.0, "blood.mu": 3.5e-3, "#0.beta_scale": 1.3},
         {"$0.area_ratio": 0.37, "#1.Gamma": 5000.0}),
        ("tree_aortic_bifurcation_visco", lambda: _load("aortic_bifurcation_visco"),
         {"#0.beta_scale": 0.8, "#1.beta_scale": 0.8, "#2.beta_scale": 1.7},
         {"#0.Gamma": 7777.7, "#1.Gamma": 0.0}),
        ("tree_adan56", lambda: _load(ADAN),
         {"blood.rho": 1000.0, "blood.mu": 3.0e-3, "#1.beta_scale": 1.1, "#3.beta_scale": 0.9},
         {"#1.Gamma": 3000.0}),
        ("tree_adan56_tapered_gamma", _tapered_gamma,
         {"blood.rho": 1055.0},
         {"@0.Gamma": 3500.0, "#0.Gamma": 0.0, "#2.Gamma": 1500.0}),
        ("tree_cca_power", _with_law("power"),
         {"blood.rho": 1040.0, "blood.mu": 4.5e-3, "#0.beta_scale": 1.25}, {"#0.Gamma": 2500.0}),
        ("tree_cca_olufsen", _with_law("olufsen"),
         {"blood.rho": 1070.0, "blood.mu": 3.2e-3, "#0.beta_scale": 2.0}, {}),
        ("tree_single_vessel_visco", lambda: _load("single_vessel_visco"),
         {"#0.beta_scale": 0.5}, {"#0.Gamma": 12345.0}),
    ]


def _resolve(model, key):
    """'#k.x' -> the k-th vessel's x, '@k.x' the k-th tapered vessel's (but the first
    vessel), '$k.x' the k-th stenosis's."""
    head, _, what = key.partition(".")
    if head[0] == "#":
        return f"{model.vessels[int(head[1:])].name}.{what}"
    if head[0] == "@":
        return f"{_tapered(model)[int(head[1:])].name}.{what}"
    if head[0] == "$":
        return f"{model.stenoses[int(head[1:])].name}.{what}"
    return key


def tree_unit(make, fixed, tunable):
    from hemo_fmu.fmu.tree_unit import TreeUnit
    model = make()
    unit = TreeUnit(model, fixed={_resolve(model, k): v for k, v in fixed.items()})
    for k, v in tunable.items():
        unit.set(_resolve(model, k), v)
    unit.apply_pending()
    return unit


def midpoints(model):
    return [(v.name, 0.5 * v.length) for v in model.vessels]


def end_viscosity(layout, model):
    """(term, coefficient) of each end's wall viscous part (2, n_ends): what
    Simulation.port_pressure adds to a port's elastic pressure (the layout's end_visc since
    the fill; network.wall_viscosity_at before)."""
    if getattr(layout, "end_visc", None) is not None:
        return layout.end_visc
    from hemo_fmu.network import wall_viscosity_at
    out = np.zeros((2, 2 * len(model.vessels)))
    for v, vessel in enumerate(model.vessels):
        for k, z in enumerate((0.0, vessel.length)):
            out[:, 2 * v + k] = wall_viscosity_at(vessel, z)
    return out


def arrays_of(layout, model):
    """{name: array} of a layout, the probes of a Simulation of its model, the ends' walls."""
    from hemo_fmu.network import probe_arrays
    out = {name: np.asarray(getattr(layout, name)) for name in LAYOUT_ARRAYS}
    idx, w, par = probe_arrays(layout, model, midpoints(model))
    out.update(probe_idx=idx, probe_w=w, probe_par=par, end_visc=end_viscosity(layout, model))
    return out


def record(path=REFERENCE):
    from hemo_fmu.network import build_layout
    data = {}
    for name, make in model_cases():
        model = make()
        for k, v in arrays_of(build_layout(model), model).items():
            data[f"{name}/{k}"] = v
    for name, make, fixed, tunable in tree_cases():
        unit = tree_unit(make, fixed, tunable)
        for k, v in arrays_of(unit.sim.layout, unit.sim.model).items():
            data[f"{name}/{k}"] = v
    np.savez_compressed(path, **data)
    return data


def cases():
    return [name for name, _ in model_cases()] + [c[0] for c in tree_cases()]


if __name__ == "__main__":
    data = record()
    print(f"{REFERENCE}: {len(cases())} cases, {len(data)} arrays")
