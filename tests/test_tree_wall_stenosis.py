"""Tree units and FMUs with Kelvin-Voigt walls and stenoses: Gamma and the stenosis area
ratio are tunable parameters that change the run, and they survive a state rollback."""
from pathlib import Path

import numpy as np
import pytest

import hemo_fmu
from hemo_fmu.fmu import TreeUnit

SCEN = Path(__file__).resolve().parents[1] / "scenarios"


def _steps(unit, n, t0=0.0, h=1e-3):
    for k in range(n):
        unit.step(t0 + k * h, h)


def _drop(unit):
    return unit.values["upstream.P"] - unit.values["downstream.P"]


def test_area_ratio_and_gamma_are_tunable_parameters():
    unit = TreeUnit(hemo_fmu.load_scenario(SCEN / "cca_stenosis.toml"))
    var = {v.name: v for v in unit.variables}
    assert var["stenosis.area_ratio"].variability == "tunable"
    assert var["stenosis.area_ratio"].start == pytest.approx(0.25)
    assert var["cca_proximal.Gamma"].variability == "tunable" and var["cca_proximal.Gamma"].start == 0.0
    _steps(unit, 150)
    state = unit.get_state()
    _steps(unit, 20, 0.15)
    ref = _drop(unit)
    unit.set_state(state)
    unit.set("stenosis.area_ratio", 0.1)
    unit.set("cca_proximal.Gamma", 0.6)
    _steps(unit, 20, 0.15)
    severe = _drop(unit)
    assert severe > 3.0 * ref > 0.0  # in systole the 90 % stenosis drops far more
    assert unit.sim.layout.cp[hemo_fmu.rows.C_VISC, 0] == 1.0
    # rolling back restores the parameters as they were when the state was taken
    unit.set_state(state)
    _steps(unit, 20, 0.15)
    assert _drop(unit) == ref
    with pytest.raises(ValueError, match="area_ratio"):
        unit.set("stenosis.area_ratio", 1.5)
        unit.apply_pending()


def test_tapered_gamma_is_scaled_to_the_value_set():
    unit = TreeUnit(hemo_fmu.load_scenario(SCEN / "aortic_bifurcation_visco.toml"))
    assert unit.values["aorta.Gamma"] == pytest.approx(0.687)
    unit.set("aorta.Gamma", 1.374)
    unit.apply_pending()
    nu0 = unit.sim.layout.fp[hemo_fmu.rows.F_VISC]
    A0 = np.pi * 0.86e-2 ** 2
    assert nu0[0] == pytest.approx(1.374 / A0)


def test_fmu_builds_and_its_area_ratio_parameter_acts(tmp_path):
    from hemo_fmu.fmu import build_fmu
    from support.fmu_host import FmuInstance

    fmu = build_fmu(SCEN / "cca_stenosis.toml", tmp_path / "cca_stenosis.fmu")
    drops = []
    for ratio in (0.25, 0.1):
        inst = FmuInstance(fmu, f"i{ratio}").initialize(**{"stenosis.area_ratio": ratio})
        try:
            for k in range(150):
                assert inst.step(k * 1e-3, 1e-3) == "ok"
            drops.append(inst.get("upstream.P") - inst.get("downstream.P"))
        finally:
            inst.free()
    ref = TreeUnit(hemo_fmu.load_scenario(SCEN / "cca_stenosis.toml"))
    ref.set("stenosis.area_ratio", 0.1)
    _steps(ref, 150)
    assert drops[1] == _drop(ref) and drops[1] > 3.0 * drops[0] > 0.0
