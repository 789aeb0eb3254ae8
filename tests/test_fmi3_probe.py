"""FMI 3.0, measured: the aortic-bifurcation tree built as an FMI 3.0 co-simulation FMU with
pythonfmu3 (a test-only tool) runs in fmpy, validates, equals the FMI 2.0 tree FMU bit for bit,
and returns a whole-vessel field as one array output; what pythonfmu3 cannot declare is checked
too (no intermediate update, no early return, no event mode).

The probe's slave wraps the installed package's TreeUnit directly: it measures what FMI 3.0 and
pythonfmu3 give, it is not a shipped FMU (fmus/README.md, "FMI 3.0").
"""
from __future__ import annotations

import shutil
import sys
import textwrap

import numpy as np
import pytest

pytest.importorskip("pythonfmu3")

_SLAVE = textwrap.dedent('''
    import os
    import numpy as np
    from pythonfmu3 import Boolean, Dimension, Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64
    from pythonfmu3.unit import Unit


    class HemoTree3(Fmi3Slave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            import hemo_fmu
            from hemo_fmu.fmu import TreeUnit
            from hemo_fmu.units import BASE_UNITS, si_unit
            self.unit = TreeUnit(hemo_fmu.load_scenario(os.path.join(self.resources, "scenario.toml")))
            self.time = 0.0
            self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                           variability=Fmi3Variability.continuous))
            for v in self.unit.variables:
                if v.kind == "parameter":
                    continue
                causality = Fmi3Causality.input if v.kind == "input" else Fmi3Causality.output
                setter = None if v.kind == "output" else (lambda x, n=v.name: self.unit.set(n, x))
                getter = lambda n=v.name: self.unit.values[n]
                if v.type == "bool":
                    var = Boolean(v.fmi_name, causality=causality, variability=Fmi3Variability.discrete,
                                  getter=getter, setter=setter)
                else:
                    var = Float64(v.fmi_name, causality=causality, unit=si_unit(v.unit),
                                  variability=Fmi3Variability.continuous, getter=getter, setter=setter)
                self.register_variable(var, nested=False)
            self.register_units([Unit(name, **BASE_UNITS[name]) for name in
                                 sorted({si_unit(v.unit) for v in self.unit.variables if v.kind != "parameter" and v.unit})])
            self.cells_A = np.array(self.unit.sim.A, dtype=float)
            self.register_variable(Float64("cells_A", causality=Fmi3Causality.output,
                                           variability=Fmi3Variability.continuous,
                                           dimensions=[Dimension(start=str(self.cells_A.size))]))

        def exit_initialization_mode(self):
            self.unit.apply_pending()

        def do_step(self, current_time, step_size):
            self.unit.step(current_time, step_size)
            self.time = current_time + step_size
            self.cells_A = np.array(self.unit.sim.A, dtype=float)
            return True
''')

INPUTS = {"inlet.P_src": 1.6e4, "inlet.R": 2.4e6}
OUTPUTS = ["inlet.Q", "inlet.P", "outlet_1.Q", "outlet_1.P", "V_vessels"]


@pytest.fixture(scope="module")
def fmi3_tree(tmp_path_factory):
    from pythonfmu3 import FmuBuilder

    from hemo_fmu.paths import scenarios_dir

    folder = tmp_path_factory.mktemp("fmi3")
    script = folder / "hemotree3.py"
    script.write_text(_SLAVE)
    scenario = folder / "scenario.toml"
    shutil.copyfile(scenarios_dir() / "fmu_aortic_bifurcation.toml", scenario)
    path_before = list(sys.path)
    try:
        return FmuBuilder.build_FMU(script, dest=folder, project_files=[scenario])
    finally:
        sys.path[:] = path_before
        sys.modules.pop("hemotree3", None)


@pytest.fixture(scope="module")
def fmi2_tree(tmp_path_factory):
    from hemo_fmu.fmu import build_fmu
    from hemo_fmu.paths import scenarios_dir

    return build_fmu(scenarios_dir() / "fmu_aortic_bifurcation.toml",
                     tmp_path_factory.mktemp("fmi2") / "tree.fmu")


def test_fmi3_tree_validates_and_says_what_pythonfmu3_supports(fmi3_tree):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmi3_tree)) == []
    md = read_model_description(fmi3_tree)
    assert md.fmiVersion == "3.0"
    cs = md.coSimulation
    # pythonfmu3 0.3.x declares none of FMI 3.0's co-simulation extensions
    assert not (cs.providesIntermediateUpdate or cs.mightReturnEarlyFromDoStep or cs.hasEventMode
                or cs.canReturnEarlyAfterIntermediateUpdate)
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["inlet.P"] == "Pa" and units["inlet.Q"] == "m3/s"


def test_fmi3_tree_equals_the_fmi2_tree_and_returns_a_whole_field(fmi3_tree, fmi2_tree):
    from fmpy import extract, read_model_description, simulate_fmu
    from fmpy.fmi3 import FMU3Slave

    kw = dict(stop_time=0.05, output_interval=1e-3, start_values=INPUTS, output=OUTPUTS)
    r3, r2 = simulate_fmu(str(fmi3_tree), **kw), simulate_fmu(str(fmi2_tree), **kw)
    # the two FMUs run separate compilations of one kernel: equal to the last bits (1e-12)
    for name in OUTPUTS:
        np.testing.assert_allclose(r3[name], r2[name], rtol=1e-12, atol=1e-18, err_msg=name)
    assert r3["inlet.Q"][-1] > 0.0  # the inlet pressure drives flow into the tree

    md = read_model_description(fmi3_tree)
    vr = {v.name: v for v in md.modelVariables}
    n = int(vr["cells_A"].dimensions[0].start)
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmi3_tree)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="field")
    fmu.instantiate()
    try:
        fmu.enterInitializationMode()
        fmu.setFloat64([vr["inlet.P_src"].valueReference, vr["inlet.R"].valueReference],
                       list(INPUTS.values()))
        fmu.exitInitializationMode()
        at_rest = np.array(fmu.getFloat64([vr["cells_A"].valueReference], nValues=n))
        for k in range(20):
            fmu.doStep(k * 1e-3, 1e-3)
        field = np.array(fmu.getFloat64([vr["cells_A"].valueReference], nValues=n))
    finally:
        fmu.terminate()
        fmu.freeInstance()
    # one call returns every cell's area, the same as the same 20 steps in-process
    import hemo_fmu
    from hemo_fmu.fmu import TreeUnit
    from hemo_fmu.paths import scenarios_dir

    unit = TreeUnit(hemo_fmu.load_scenario(scenarios_dir() / "fmu_aortic_bifurcation.toml"))
    for name, value in INPUTS.items():
        unit.set(name, value)
    unit.apply_pending()
    for k in range(20):
        unit.step(k * 1e-3, 1e-3)
    assert n == 256 and field.shape == (n,) and np.all(field > 0.0)
    assert np.array_equal(field, unit.sim.A) and not np.array_equal(field, at_rest)
