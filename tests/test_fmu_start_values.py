"""An FMU copy with other start values (what an .ssp archive carries for masters that apply
no parameter bindings) declares them and starts from them: instantiated with nothing set, it
runs exactly as the original FMU with those values set."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description

from hemo_fmu.fmu.start_values import with_start_values
from support.fmus import WK, fmus  # noqa: F401

VALUES = {**WK, "P_C0": 9000.0, "R1": 2.0e7, "inlet.Q": 1.0e-5, "P_out": 500.0}


def _run(inst, n=200, h=1e-3):
    out = []
    for k in range(n):
        assert inst.step(k * h, h) == "ok"
        out.append(inst.get("P_C", "inlet.P_src", "V_in"))
    return np.array(out)


def test_a_copy_with_start_values_declares_them_and_runs_as_the_original_with_them_set(fmus, tmp_path):
    from support.fmu_host import FmuInstance

    copy = with_start_values(fmus["windkessel"], VALUES, tmp_path / "wk_1.fmu")
    starts = {v.name: v.start for v in read_model_description(str(copy)).modelVariables}
    assert {k: float(starts[k]) for k in VALUES} == VALUES  # exact: repr round-trips
    defaults = {v.name: v.start for v in read_model_description(str(fmus["windkessel"])).modelVariables}
    assert float(defaults["P_C0"]) == 0.0 and float(defaults["inlet.Q"]) == 0.0  # the original's
    baked = FmuInstance(copy, "baked").initialize()
    original = FmuInstance(fmus["windkessel"], "original").initialize(**VALUES)
    try:
        assert baked.get("R1", "P_C", "inlet.Q", "P_out") == [2.0e7, 9000.0, 1.0e-5, 500.0]
        a, b = _run(baked), _run(original)
        assert np.array_equal(a, b)
        assert a[-1, 2] == pytest.approx(200 * 1e-3 * 1e-5, rel=1e-12)  # V_in = Q t: the input held
    finally:
        baked.free()
        original.free()


@pytest.mark.parametrize("values,message", [
    ({"no_such": 1.0}, "has no variable 'no_such'"),
    ({"P_C": 1.0}, "has 'P_C' as output, not 'P_C' as a parameter or input"),
    ({"R1": True}, "R1 is Real; True is not a finite Real value"),
    ({"R1": float("nan")}, "is not a finite Real value"),
])
def test_start_values_the_fmu_cannot_take_are_refused_by_name(fmus, tmp_path, values, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(")) as info:
        with_start_values(fmus["windkessel"], values, tmp_path / "x.fmu")
    assert str(fmus["windkessel"]) in str(info.value) and "Fix:" in str(info.value)
    assert not (tmp_path / "x.fmu").exists()
