"""A failure inside a step reaches the host as an error status with the message; the host survives.

A step that fails (NaN, a port without a subsonic solution, a non-finite input, a bad
parameter) comes back from fmi2DoStep as fmi2Error with the reason in the log at error
status; the instance then refuses further steps with fmi2Error until a state is restored
(fmi2SetFMUstate, also with a de-serialised state) or it is reset (fmi2Reset), as FMI 2.0's
error state says.  The one failure a shorter step avoids (a held flow that drains the
ventricle within the step) is fmi2Discard, and the retry with a shorter step succeeds.  An
exception that leaves a slave method (e.g. at exitInitializationMode) is fmi2Error too.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from hemo_fmu.units import MMHG
from support.fmus import WK, fmus  # noqa: F401

# these tests are of the pythonfmu FMUs (hemo-fmu build --python): the native FMUs' errors
# are tests/test_native_fmus.py's
FMU_FLAVOUR = "python"

# these tests are of the pythonfmu FMUs (hemo-fmu build --python): their code copy, their
# Python runtime and wrapper; the native FMUs have their own (tests/test_native_fmus.py)
FMU_FLAVOUR = "python"

REFUSED = "fmi2DoStep refused: an earlier call returned fmi2Error"


def _free(inst):
    """fmi2FreeInstance alone: after fmi2Error FMI 2.0 allows no fmi2Terminate."""
    inst.fmu.fmi2FreeInstance(inst.fmu.component)


def _blow_up_tree(inst):
    """An absurd but legal input: the inlet's source pressure -1e6 Pa collapses the vessel
    there (no subsonic port state).  Returns the status of the step and the error lines."""
    inst.set_value("root.P_src", -1.0e6)
    return inst.step(0.005, 1e-3), inst.errors()


def test_tree_failure_is_an_error_the_instance_refuses_to_go_on_until_restored(fmus):
    from support.fmu_host import FmuInstance

    inst = FmuInstance(fmus["aorta_test"], "tree-err").initialize(**{"root.P_src": 1.6e4})
    try:
        for k in range(5):
            assert inst.step(k * 1e-3, 1e-3) == "ok"
        good = inst.get_state()
        ref = [inst.step(0.005, 1e-3), inst.get("mid.P")]
        inst.set_state(good)
        status, errors = _blow_up_tree(inst)
        assert status == "error"
        assert len(errors) == 1 and errors[0][0] == "error", errors  # one line, the reason
        line = errors[0][2]
        assert line.startswith("fmi2DoStep failed: ") and "StepFailed" in line
        assert "port 'root'" in line and "no subsonic solution" in line
        assert "SimulationError" in line and "tree-err" in line and "t = 0.005 s" in line
        # the instance refuses to continue from a broken state, saying why and what to do
        for _ in range(2):
            assert inst.step(0.006, 1e-3) == "error"
            assert REFUSED in inst.errors()[-1][2] and "fmi2SetFMUstate" in inst.errors()[-1][2]
        assert np.isfinite(inst.get("mid.P"))  # inspection is allowed in the error state
        with pytest.raises(FMICallException):  # so are inputs (FMI 2.0's error state)
            inst.set_value("root.P_src", 1.6e4)
        # rollback to the last good state ends the error state: the step equals the reference
        inst.set_state(good)
        inst.set_value("root.P_src", 1.6e4)
        assert [inst.step(0.005, 1e-3), inst.get("mid.P")] == ref
    finally:
        inst.free()
    # the host process is alive and can still run FMUs
    again = FmuInstance(fmus["aorta_test"], "after").initialize()
    assert again.step(0.0, 1e-3) == "ok"
    again.free()


def test_a_deserialised_state_or_a_reset_ends_the_error_state(fmus):
    from support.fmu_host import FmuInstance

    fresh = FmuInstance(fmus["aorta_test"], "fresh").initialize(**{"root.P_src": 1.6e4})
    inst = FmuInstance(fmus["aorta_test"], "tree-err2").initialize(**{"root.P_src": 1.6e4})
    try:
        for k in range(5):
            assert inst.step(k * 1e-3, 1e-3) == "ok"
        saved = inst.serialize(inst.get_state())
        ref = [inst.step(0.005, 1e-3), inst.get("mid.P")]
        assert _blow_up_tree(inst)[0] == "error"
        restored = inst.deserialize(saved)  # allowed in the error state
        assert inst.step(0.005, 1e-3) == "error"  # a de-serialised state alone restores nothing
        inst.set_state(restored)
        inst.set_value("root.P_src", 1.6e4)
        assert [inst.step(0.005, 1e-3), inst.get("mid.P")] == ref
        # fmi2Reset: the instance starts again as instantiated, equal to a fresh instance
        assert _blow_up_tree(inst)[0] == "error"
        inst.fmu.reset()
        inst.initialize(**{"root.P_src": 1.6e4})
        assert inst.step(0.0, 1e-3) == fresh.step(0.0, 1e-3) == "ok"
        assert inst.get("mid.P") == fresh.get("mid.P")
    finally:
        inst.free()
        fresh.free()


def test_heart_and_windkessel_failures_are_errors(fmus):
    from support.fmu_host import FmuInstance

    heart = FmuInstance(fmus["heart"], "heart-err").initialize()
    wk = FmuInstance(fmus["windkessel"], "wk-err").initialize(**WK)
    try:
        heart.set_value("P_la", float("nan"))
        assert heart.step(0.0, 1e-3) == "error"
        assert "non-finite input" in heart.errors()[-1][2]
        assert heart.step(0.0, 1e-3) == "error" and REFUSED in heart.errors()[-1][2]
        wk.set_value("R2", -1.0)
        assert wk.step(0.0, 1e-3) == "error"
        assert "R2" in wk.errors()[-1][2] and "positive" in wk.errors()[-1][2]
    finally:
        _free(heart)
        _free(wk)


def test_bad_parameter_at_initialisation_names_itself(fmus):
    """Errors at exitInitializationMode reach the host as fmi2Error with the message."""
    from fmpy.fmi1 import FMICallException

    from support.fmu_host import FmuInstance

    inst = FmuInstance(fmus["aorta_test"], "init-err")
    with pytest.raises(FMICallException, match="fmi2ExitInitializationMode"):
        inst.initialize(cfl=0.95)
    assert any("cfl = 0.95" in m[2] and m[0] == "error" for m in inst.messages)
    inst.fmu.freeInstance()


def test_heart_period_zero_is_named_at_initialisation(fmus):
    """A zero cardiac period is refused by name at exitInitializationMode (it used to pass and
    die later as a division by zero inside fmi2GetReal)."""
    from fmpy.fmi1 import FMICallException

    from support.fmu_host import FmuInstance

    inst = FmuInstance(fmus["heart"], "period-zero")
    with pytest.raises(FMICallException, match="fmi2ExitInitializationMode"):
        inst.initialize(period=0.0)
    assert any("period" in m[2] and "positive" in m[2] and m[0] == "error" for m in inst.messages)
    inst.fmu.freeInstance()


def test_errors_reach_the_host_with_logging_off_other_messages_need_it(fmus):
    from support.fmu_host import FmuInstance

    quiet = FmuInstance(fmus["heart"], "quiet", logging_on=False).initialize()
    loud = FmuInstance(fmus["heart"], "loud", logging_on=True).initialize()
    try:
        for inst in (quiet, loud):
            inst.set_value("P_la", np.inf)
            assert inst.step(0.0, 1e-3) == "error"
        for inst in (quiet, loud):
            assert inst.errors() and "non-finite" in inst.errors()[-1][2]
        assert any("left heart" in m[2] for m in loud.messages)  # the message at instantiate
        assert not any("left heart" in m[2] for m in quiet.messages)
    finally:
        _free(quiet)
        _free(loud)


def test_a_step_that_drains_the_ventricle_is_discarded_and_a_shorter_one_succeeds(fmus):
    """1 m^3/s out of the aortic valve drains the ventricle's 135 mL in 0.14 ms: a 1 ms step is
    fmi2Discard (the unit is unchanged), a 10 us step moves 10 mL and succeeds."""
    from support.fmu_host import FmuInstance

    heart = FmuInstance(fmus["heart"], "heart-rec").initialize()
    try:
        s = heart.get_state()
        v0 = heart.get("V_lv")
        heart.set_value("aorta.Q", 1.0)
        assert heart.step(0.0, 1e-3) == "discard"
        assert "drained the ventricle" in heart.errors()[-1][2]
        assert "retry with a shorter step" in heart.errors()[-1][2]
        assert heart.get("V_lv") == v0  # the discarded step changed nothing
        # going on without a restore is refused with fmi2Error
        assert heart.step(0.0, 1e-3) == "error" and "until a state is restored" in heart.errors()[-1][2]
        heart.set_state(s)  # the state holds the inputs too
        heart.set_value("aorta.Q", 1.0)
        assert heart.step(0.0, 1e-5) == "ok"
        assert heart.get("V_ao") == pytest.approx(1e-5, rel=1e-12)
        heart.set_state(s)
        heart.set_value("aorta.Q", 0.0)
        assert heart.step(0.0, 1e-3) == "ok"
        assert heart.get("P_lv") == pytest.approx(heart.get("E_lv") * (heart.get("V_lv") - 10e-6))
        assert heart.get("P_lv") < 20 * MMHG
    finally:
        heart.free()


def test_fixed_parameter_cannot_change_after_initialisation(fmus):
    from support.fmu_host import FmuInstance

    inst = FmuInstance(fmus["aorta_test"], "fixed").initialize(**{"blood.rho": 1050.0})
    try:
        assert inst.get("blood.rho") == 1050.0  # set before initialisation: accepted (rebuilt)
        inst.set_value("blood.rho", 2000.0)
        assert inst.get("blood.rho") == 1050.0
        assert "fixed parameter" in inst.errors()[-1][2]
        assert inst.step(0.0, 1e-3) == "ok"
    finally:
        inst.free()


_PYTHONFMU_WRAPPER_PROBE = r'''
import sys, zipfile
from pathlib import Path
import pythonfmu
from support.fmu_host import FmuInstance
src, out = Path(sys.argv[1]), Path(sys.argv[2])
lib = Path(pythonfmu.__file__).parent / "resources/binaries/linux64/libpythonfmu-export.so"
with zipfile.ZipFile(src) as a, zipfile.ZipFile(out, "w") as b:
    for i in a.infolist():
        swap = i.filename.startswith("binaries/linux64/") and i.filename.endswith(".so")
        b.writestr(i, lib.read_bytes() if swap else a.read(i))
inst = FmuInstance(out, "wrapped").initialize()
inst.set_value("P_la", float("nan"))
for _ in range(2):
    print("STEP", inst.step(0.0, 1e-3), inst.errors()[-1][2], flush=True)
'''


def test_under_pythonfmus_own_wrapper_a_failed_step_is_a_logged_discard(fmus, tmp_path):
    """An FMU packed with pythonfmu 0.7.0's own wrapper (what its builder alone does, e.g. for
    win64, which hemo-fmu's FMUs no longer carry); its linux64 build is used here.  That wrapper turns an exception out of do_step into
    fmi2Fatal after releasing the instance's references, so under it the slaves do not raise:
    the failed step is fmi2Discard with the reason at error status, the next one too (refused).
    Run in a subprocess, and only its output is read: the wrapper's exit-time defect may abort
    the process after it has printed."""
    import subprocess
    import sys

    script = tmp_path / "probe.py"
    script.write_text(_PYTHONFMU_WRAPPER_PROBE)
    tests = str(Path(__file__).resolve().parent)  # the probe imports tests/support
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [tests, os.environ.get("PYTHONPATH")]))}
    run = subprocess.run([sys.executable, str(script), str(fmus["heart"]), str(tmp_path / "wrapped.fmu")],
                         capture_output=True, text=True, timeout=300, env=env)
    steps = [line.split(" ", 2)[1:] for line in run.stdout.splitlines() if line.startswith("STEP ")]
    assert len(steps) == 2, run.stdout + run.stderr
    assert steps[0][0] == "discard" and "non-finite input" in steps[0][1] and "wrapped" in steps[0][1]
    assert steps[1][0] == "discard" and "until a state is restored" in steps[1][1]
