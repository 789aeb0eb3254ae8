"""A failure inside a step reaches the host as an error status with the message; the host survives.

The slaves catch every exception inside a step, log it at fmi2Error status with the
FMU's logger and return False: the host gets fmi2Discard from fmi2DoStep and the
original message at error status in its log.  An exception that leaves a slave method
(e.g. at exitInitializationMode) reaches the host as fmi2Error with its message.
"""
from __future__ import annotations

import numpy as np
import pytest

from hemo_fmu.units import MMHG
from test_fmu_support import WK, fmus  # noqa: F401


def test_tree_failure_is_reported_and_recoverable(fmus):
    from hemo_fmu.fmu.host import FmuInstance

    inst = FmuInstance(fmus["aorta_test"], "tree-err").initialize(**{"root.P_src": 1.6e4})
    try:
        for k in range(5):
            assert inst.step(k * 1e-3, 1e-3) == "ok"
        good = inst.get_state()
        ref = [inst.step(0.005, 1e-3), inst.get("mid.P")]
        inst.set_state(good)
        # an absurd source pressure collapses the vessel at the inlet: no subsonic port state
        inst.set_value("root.P_src", -1.0e6)
        status = inst.step(0.005, 1e-3)
        assert status == "discard"
        errors = inst.errors()
        assert errors and errors[-1][0] == "error"
        assert "port 'root'" in errors[-1][2] and "no subsonic solution" in errors[-1][2]
        assert "SimulationError" in errors[-1][2] and "tree-err" in errors[-1][2]
        # the instance refuses to continue from a broken state, saying why
        inst.set_value("root.P_src", 1.6e4)
        assert inst.step(0.006, 1e-3) == "discard"
        assert "until a state is restored" in inst.errors()[-1][2]
        # rollback to the last good state: the step succeeds and equals the reference
        inst.set_state(good)
        assert [inst.step(0.005, 1e-3), inst.get("mid.P")] == ref
    finally:
        inst.free()
    # the host process is alive and can still run FMUs
    again = FmuInstance(fmus["aorta_test"], "after").initialize()
    assert again.step(0.0, 1e-3) == "ok"
    again.free()


def test_heart_and_windkessel_failures_are_reported(fmus):
    from hemo_fmu.fmu.host import FmuInstance

    heart = FmuInstance(fmus["heart"], "heart-err").initialize()
    wk = FmuInstance(fmus["windkessel"], "wk-err").initialize(**WK)
    try:
        heart.set_value("P_la", float("nan"))
        assert heart.step(0.0, 1e-3) == "discard"
        assert "non-finite input" in heart.errors()[-1][2]
        wk.set_value("R2", -1.0)
        assert wk.step(0.0, 1e-3) == "discard"
        assert "R2" in wk.errors()[-1][2] and "positive" in wk.errors()[-1][2]
    finally:
        heart.free()
        wk.free()


def test_bad_parameter_at_initialisation_names_itself(fmus):
    """Errors at exitInitializationMode reach the host as fmi2Error with the message."""
    from fmpy.fmi1 import FMICallException

    from hemo_fmu.fmu.host import FmuInstance

    inst = FmuInstance(fmus["aorta_test"], "init-err")
    with pytest.raises(FMICallException, match="fmi2ExitInitializationMode"):
        inst.initialize(cfl=0.95)
    assert any("cfl = 0.95" in m[2] and m[0] == "error" for m in inst.messages)
    inst.fmu.freeInstance()


def test_heart_period_zero_is_named_at_initialisation(fmus):
    """A zero cardiac period is refused by name at exitInitializationMode (it used to pass and
    die later as a division by zero inside fmi2GetReal)."""
    from fmpy.fmi1 import FMICallException

    from hemo_fmu.fmu.host import FmuInstance

    inst = FmuInstance(fmus["heart"], "period-zero")
    with pytest.raises(FMICallException, match="fmi2ExitInitializationMode"):
        inst.initialize(period=0.0)
    assert any("period" in m[2] and "positive" in m[2] and m[0] == "error" for m in inst.messages)
    inst.fmu.freeInstance()


def test_errors_reach_the_host_with_logging_off_other_messages_need_it(fmus):
    from hemo_fmu.fmu.host import FmuInstance

    quiet = FmuInstance(fmus["heart"], "quiet", logging_on=False).initialize()
    loud = FmuInstance(fmus["heart"], "loud", logging_on=True).initialize()
    try:
        for inst in (quiet, loud):
            inst.set_value("P_la", np.inf)
            assert inst.step(0.0, 1e-3) == "discard"
        for inst in (quiet, loud):
            assert inst.errors() and "non-finite" in inst.errors()[-1][2]
        assert any("left heart" in m[2] for m in loud.messages)  # the message at instantiate
        assert not any("left heart" in m[2] for m in quiet.messages)
    finally:
        quiet.free()
        loud.free()


def test_heart_keeps_running_after_recovery(fmus):
    from hemo_fmu.fmu.host import FmuInstance

    heart = FmuInstance(fmus["heart"], "heart-rec").initialize()
    try:
        s = heart.get_state()
        heart.set_value("aorta.Q", 1.0)  # 1 m^3/s drains the ventricle within the step
        assert heart.step(0.0, 1e-3) == "discard"
        assert "drained the ventricle" in heart.errors()[-1][2]
        heart.set_state(s)
        heart.set_value("aorta.Q", 0.0)
        assert heart.step(0.0, 1e-3) == "ok"
        assert heart.get("P_lv") == pytest.approx(heart.get("E_lv") * (heart.get("V_lv") - 10e-6))
        assert heart.get("P_lv") < 20 * MMHG
    finally:
        heart.free()


def test_fixed_parameter_cannot_change_after_initialisation(fmus):
    from hemo_fmu.fmu.host import FmuInstance

    inst = FmuInstance(fmus["aorta_test"], "fixed").initialize(**{"blood.rho": 1050.0})
    try:
        assert inst.get("blood.rho") == 1050.0  # set before initialisation: accepted (rebuilt)
        inst.set_value("blood.rho", 2000.0)
        assert inst.get("blood.rho") == 1050.0
        assert "fixed parameter" in inst.errors()[-1][2]
        assert inst.step(0.0, 1e-3) == "ok"
    finally:
        inst.free()
