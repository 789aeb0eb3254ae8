"""Shared pieces of the FMU tests: a small heart-driven scenario, built FMUs, the two couplings.

The scenario is a single aorta-like vessel (the review's circle-of-Willis
ascending aorta: r = 12 mm, E = 400 kPa; h = 1.4 mm, 0.2 m long, 40 cells)
with an external Thevenin inlet with a one-way valve (fed by the heart) and an
external Windkessel outlet (fed by the Windkessel FMU): the smallest system
where a 5 L/min ventricle can eject without choking the vessel (the CCA of
the review chokes at about 110 mL/s).
"""
from __future__ import annotations

import numpy as np
import pytest

from hemo_fmu.lumped import LeftHeart, Windkessel3, WindkesselParameters
from hemo_fmu.units import MMHG, MMHG_S_PER_ML, ML_PER_MMHG

# Outlet: R1 = Z0 of the vessel (1.27e7 Pa s m^-3), R1 + R2 = 1.2 mmHg s/mL, C = 1.4466 mL/mmHg
# (WindkesselParameters.systemic with a matched R1).
WK = dict(R1=1.27e7, R2=1.2 * MMHG_S_PER_ML - 1.27e7, C=1.0 / 0.6913 * ML_PER_MMHG, P_C0=80.0 * MMHG)

SCENARIO = """
[scenario]
name = "{name}"
units = "SI"

[blood]
rho = 1060.0
mu = 4.0e-3

[run]
period = 0.8

[[vessels]]
name = "{vessel}"
length = 0.2
radius = 0.012
E = 400.0e3
h = 1.4e-3
cell_size = 5.0e-3

[[ports]]
name = "root"
at = "{vessel}:proximal"
type = "thevenin"
R = 2.4e6
P_src = 0.0
valve = true
external = true

[[ports]]
name = "outlet"
at = "{vessel}:distal"
type = "windkessel"
R1 = {R1!r}
R2 = {R2!r}
C = {C!r}
P_C0 = {P_C0!r}
external = {outlet_external}

[[probes]]
name = "mid"
vessel = "{vessel}"
position = 0.1
"""


def write_scenario(folder, name="aorta_test", vessel="aorta", outlet_external=True):
    path = folder / f"{name}.toml"
    path.write_text(SCENARIO.format(name=name, vessel=vessel,
                                    outlet_external="true" if outlet_external else "false", **WK))
    return path


def _build(tmp_path_factory, python):
    from hemo_fmu.fmu import build_all

    folder = tmp_path_factory.mktemp("python_fmus" if python else "fmus")
    scenario = write_scenario(folder)
    paths = build_all(folder, scenarios=[scenario], python=python)
    return {p.stem: p for p in paths} | {"scenario": scenario, "dir": folder}


@pytest.fixture(scope="session")
def native_fmus(tmp_path_factory):
    """heart.fmu, windkessel.fmu, venous_return.fmu and aorta_test.fmu, native, built once."""
    return _build(tmp_path_factory, python=False)


@pytest.fixture(scope="session")
def python_fmus(tmp_path_factory):
    """The same FMUs as pythonfmu ones (hemo-fmu build --python), built once."""
    return _build(tmp_path_factory, python=True)


@pytest.fixture
def fmus(request):
    """The FMUs of the test module's flavour: native, or pythonfmu where the module sets
    FMU_FLAVOUR = "python" (the tests of what only those FMUs have: the code copy, the
    Python runtime, pythonfmu's wrapper)."""
    flavour = getattr(request.module, "FMU_FLAVOUR", "native")
    return request.getfixturevalue(f"{flavour}_fmus")


def run_fmu_system(fmus, T=1.6, h=1.0e-3):
    """heart FMU -> tree FMU -> Windkessel FMU through fmpy's FMU2Slave, Gauss-Seidel (tree first).

    Returns an array (n, 4): root P [Pa], root Q [m^3/s], mid P [Pa], P_lv [Pa] after each step.
    """
    from .fmu_host import FmuInstance

    heart = FmuInstance(fmus["heart"], "heart").initialize()
    tree = FmuInstance(fmus["aorta_test"], "tree").initialize()
    wk = FmuInstance(fmus["windkessel"], "wk").initialize(**WK)
    hv, tv, wv = heart.vr, tree.vr, wk.vr
    H, Tr, W = heart.fmu, tree.fmu, wk.fmu
    n = int(round(T / h))
    out = np.zeros((n, 4))
    try:
        for k in range(n):
            t = k * h
            ps, r = H.getReal([hv["aorta.P_src"], hv["aorta.R"]])
            is_open = H.getBoolean([hv["aorta.open"]])[0]
            pc, r1 = W.getReal([wv["inlet.P_src"], wv["inlet.R"]])
            Tr.setReal([tv["root.P_src"], tv["root.R"], tv["outlet.P_src"], tv["outlet.R"]],
                       [ps, r, pc, r1])
            Tr.setBoolean([tv["root.open"]], [is_open])
            Tr.doStep(t, h)
            q_in, p_in, q_out, p_mid = Tr.getReal([tv["root.Q"], tv["root.P"], tv["outlet.Q"],
                                                   tv["mid.P"]])
            H.setReal([hv["aorta.Q"], hv["aorta.P"]], [q_in, p_in])
            H.doStep(t, h)
            W.setReal([wv["inlet.Q"]], [q_out])
            W.doStep(t, h)
            out[k] = (p_in, q_in, p_mid, H.getReal([hv["P_lv"]])[0])
    finally:
        for f in (heart, tree, wk):
            f.free()
    return out


def run_in_process(scenario, T=1.6, h=1.0e-3, external_outlet=True, sample_every=1):
    """The same system in-process: TreeUnit (Simulation) + LeftHeart + Windkessel3, same order.

    With ``external_outlet=False`` the scenario's own Windkessel port (integrated
    at every internal step of the tree) replaces the Windkessel unit.
    """
    import hemo_fmu
    from hemo_fmu.fmu import TreeUnit

    tree = TreeUnit(hemo_fmu.load_scenario(scenario))
    heart = LeftHeart()
    wk = Windkessel3(WindkesselParameters(**WK))
    n = int(round(T / h))
    rows = []
    for k in range(n):
        t = k * h
        tree.set("root.P_src", heart.P_src)
        tree.set("root.R", heart.R)
        tree.set("root.open", heart.open)
        if external_outlet:
            tree.set("outlet.P_src", wk.P_src)
            tree.set("outlet.R", wk.R)
        tree.step(t, h)
        v = tree.values
        heart.Q_ao, heart.P_ao = v["root.Q"], v["root.P"]
        heart.step(h)
        if external_outlet:
            wk.Q = v["outlet.Q"]
            wk.step(h)
        if (k + 1) % sample_every == 0:
            rows.append((v["root.P"], v["root.Q"], v["mid.P"], heart.P_lv))
    return np.array(rows)


@pytest.fixture(scope="session")
def ibif(tmp_path_factory):
    """The bundled heart_aortic_bifurcation system as a user makes it with the command line:
    hemo-fmu build --all, then hemo-fmu ssp ... --fmu-dir; the .ssd's path."""
    import subprocess
    import sys

    root = tmp_path_factory.mktemp("ibif")
    for args in (["build", "--all", "-o", root / "fmus"],
                 ["ssp", "heart_aortic_bifurcation", "-o", root / "ibif.ssd", "--fmu-dir", root / "fmus"]):
        done = subprocess.run([sys.executable, "-m", "hemo_fmu", *map(str, args)], cwd=root,
                              capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
    return root / "ibif.ssd"
