"""Building FMUs from scratch: validation, resources, unique module names, independence."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from support.fmus import WK, fmus, write_scenario  # noqa: F401

# these tests are of the pythonfmu FMUs (hemo-fmu build --python): their code copy, their
# Python runtime and wrapper; the native FMUs have their own (tests/test_native_fmus.py)
FMU_FLAVOUR = "python"


def _module_name(path):
    with zipfile.ZipFile(path) as zf:
        return zf.read("resources/slavemodule.txt").decode().strip()


@pytest.mark.parametrize("which", ["heart", "windkessel", "aorta_test"])
def test_fmpy_validate_finds_no_problems(fmus, which):
    out = subprocess.run([sys.executable, "-m", "fmpy.cli", "validate", str(fmus[which])],
                         capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "No problems found." in out.stdout


def test_model_description_is_complete(fmus):
    from fmpy import read_model_description

    md = read_model_description(fmus["aorta_test"])
    names = {v.name: v for v in md.modelVariables}
    assert {"root.P_src", "root.R", "root.open", "root.Q", "root.P", "outlet.P_src", "outlet.R",
            "outlet.Q", "outlet.P", "mid.P", "mid.Q", "cfl", "aorta.beta_scale"} <= set(names)
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert outputs and all(v.initial == "exact" for v in outputs)
    assert len(md.outputs) == len(outputs)  # ModelStructure/Outputs lists every output
    assert all(v.variability in ("fixed", "tunable") for v in md.modelVariables
               if v.causality == "parameter")
    assert names["root.open"].type == "Boolean" and names["root.open"].variability == "discrete"
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    # the Windkessel outlet moved out of the tree: its start values are R1 and P_C0
    assert float(names["outlet.R"].start) == pytest.approx(WK["R1"])
    assert float(names["outlet.P_src"].start) == pytest.approx(WK["P_C0"])


def test_tree_fmu_carries_its_scenario_and_waveforms(tmp_path):
    from hemo_fmu.fmu import build_fmu
    from support.fmu_host import FmuInstance

    src = tmp_path / "src"
    (src / "data").mkdir(parents=True)
    np.savetxt(src / "data" / "q.dat", [[0.0, 1e-6], [0.5, 2e-6], [1.0, 1e-6]])
    scenario = src / "flow_in.toml"
    scenario.write_text("""
[run]
period = 1.0
[[vessels]]
name = "v"
length = 0.05
radius = 0.003
E = 400.0e3
h = 0.5e-3
[[ports]]
name = "in"
at = "v:proximal"
type = "flow"
waveform = { file = "data/q.dat" }
[[ports]]
name = "out"
at = "v:distal"
type = "thevenin"
R = 1.0e8
external = true
""")
    fmu = build_fmu(scenario, tmp_path / "out" / "flow_in.fmu", python=True)
    with zipfile.ZipFile(fmu) as zf:
        names = zf.namelist()
    assert "resources/hemo_fmu/model.json" in names
    with zipfile.ZipFile(fmu) as zf:
        data = json.loads(zf.read("resources/hemo_fmu/model.json"))
    # the waveform table travels inline, named by its file name only (no build-machine path)
    assert data["ports"][0]["waveform"]["source"] == "q.dat"
    assert data["source"] == scenario.name
    # works from another working directory, with the source scenario and its data gone
    (src / "data" / "q.dat").unlink()
    scenario.unlink()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    cwd = os.getcwd()
    os.chdir(elsewhere)
    try:
        inst = FmuInstance(fmu, "far").initialize()
        for k in range(20):
            assert inst.step(k * 1e-3, 1e-3) == "ok"
        assert inst.get("out.Q") > 0.0  # the copied waveform pushed blood through the vessel
        inst.free()
    finally:
        os.chdir(cwd)


def test_module_names_are_unique_per_fmu(tmp_path, fmus):
    from hemo_fmu.fmu import build_fmu

    stiff = tmp_path / "aorta_test.toml"
    stiff.write_text(fmus["scenario"].read_text().replace("E = 400.0e3", "E = 800.0e3"))
    other = build_fmu(stiff, tmp_path / "aorta_stiff.fmu", python=True)
    names = [_module_name(p) for p in (fmus["heart"], fmus["windkessel"], fmus["aorta_test"], other)]
    assert len(set(names)) == 4, names
    # same scenario name, different content: same model identifier, different module
    from fmpy import read_model_description

    assert (read_model_description(other).coSimulation.modelIdentifier
            == read_model_description(fmus["aorta_test"]).coSimulation.modelIdentifier)


def test_two_fmus_and_two_instances_stay_independent(tmp_path, fmus):
    """Two different tree FMUs and two instances of one FMU, all alive in one process."""
    from hemo_fmu.fmu import TreeUnit, build_fmu
    from support.fmu_host import FmuInstance
    import hemo_fmu

    stiff_toml = tmp_path / "aorta_test.toml"
    stiff_toml.write_text(fmus["scenario"].read_text().replace("E = 400.0e3", "E = 800.0e3"))
    stiff_fmu = build_fmu(stiff_toml, tmp_path / "aorta_stiff.fmu", python=True)
    a1 = FmuInstance(fmus["aorta_test"], "a1").initialize(**{"root.P_src": 1.2e4})
    a2 = FmuInstance(fmus["aorta_test"], "a2").initialize(**{"root.P_src": 1.6e4})
    b = FmuInstance(stiff_fmu, "b").initialize(**{"root.P_src": 1.2e4})
    refs = {}
    for key, toml, p_src in (("a1", fmus["scenario"], 1.2e4), ("a2", fmus["scenario"], 1.6e4),
                             ("b", stiff_toml, 1.2e4)):
        unit = TreeUnit(hemo_fmu.load_scenario(toml))
        unit.set("root.P_src", p_src)
        for k in range(20):
            unit.step(k * 1e-3, 1e-3)
        refs[key] = unit.values["mid.P"]
    try:
        for k in range(20):
            for inst in (a1, a2, b):
                assert inst.step(k * 1e-3, 1e-3) == "ok"
        got = {"a1": a1.get("mid.P"), "a2": a2.get("mid.P"), "b": b.get("mid.P")}
    finally:
        for inst in (a1, a2, b):
            inst.free()
    # an FMU runs its own compilation of the kernel: equal to the reference to the last bits
    assert got == pytest.approx(refs, rel=1e-12)
    assert len(set(got.values())) == 3


def test_quoted_names_validate(tmp_path):
    """User names that are not identifiers become quoted FMI names (structured convention)."""
    from fmpy.validation import validate_fmu
    from fmpy import read_model_description

    from hemo_fmu.fmu import build_fmu

    toml = write_scenario(tmp_path, name="odd names", vessel="1-ascending aorta")
    fmu = build_fmu(toml, tmp_path / "odd.fmu", python=True)
    assert validate_fmu(str(fmu)) == []
    names = {v.name for v in read_model_description(fmu).modelVariables}
    assert "'1-ascending aorta'.beta_scale" in names


def test_reflective_external_port_is_refused(tmp_path):
    from hemo_fmu.errors import ScenarioError
    from hemo_fmu.fmu import build_fmu

    toml = tmp_path / "refl.toml"
    toml.write_text(write_scenario(tmp_path).read_text().replace(
        'type = "windkessel"', 'type = "reflective"\nRt = 0.0').replace("R1 =", "#R1 =")
        .replace("R2 =", "#R2 =").replace("C =", "#C =").replace("P_C0 =", "#P_C0 ="))
    with pytest.raises(ScenarioError, match="reflective"):
        build_fmu(toml, tmp_path / "refl.fmu", python=True)
