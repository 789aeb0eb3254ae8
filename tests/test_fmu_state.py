"""FMU state: get, step, set, step again is bit-identical; serialisation round-trips; for every FMU."""
from __future__ import annotations

import numpy as np
import pytest

from hemo_fmu.units import MMHG
from test_fmu_support import WK, fmus  # noqa: F401

# inputs held during the test steps and the outputs compared, per FMU
CASES = {
    "heart": ({"aorta.Q": 2.0e-4, "aorta.P": 80 * MMHG},
              ["aorta.P_src", "P_lv", "V_lv", "Q_mv", "V_mv", "V_ao", "aorta.open"]),
    "windkessel": ({"inlet.Q": 8.0e-5, **WK}, ["inlet.P_src", "P_C", "Q_ven", "V_ven", "V_in"]),
    "aorta_test": ({"root.P_src": 1.6e4, "root.R": 2.4e6, "outlet.P_src": 1.0e4},
                   ["root.Q", "root.P", "outlet.Q", "outlet.P", "mid.P", "mid.Q", "V_vessels"]),
}


def _steps(inst, t0, n, h, names):
    rows = []
    for k in range(n):
        assert inst.step(t0 + k * h, h) == "ok"
        rows.append([float(v) for v in inst.get_list(names)])
    return np.array(rows)


@pytest.mark.parametrize("which", sorted(CASES))
def test_rollback_is_bit_exact(fmus, which):
    from hemo_fmu.fmu.host import FmuInstance

    values, names = CASES[which]
    h = 1.0e-3
    inst = FmuInstance(fmus[which], f"{which}-1").initialize(**values)
    try:
        _steps(inst, 0.0, 150, h, names)  # into the beat: heart contracting, waves in the tree
        state = inst.get_state()
        first = _steps(inst, 0.15, 60, h, names)
        inst.set_state(state)
        again = _steps(inst, 0.15, 60, h, names)
        assert np.array_equal(first, again)
        assert not np.array_equal(first[0], first[-1])  # the state did evolve
        # serialise -> de-serialise -> set: the same steps again, bit for bit
        blob = inst.serialize(state)
        assert isinstance(blob, bytes) and len(blob) > 0
        restored = inst.deserialize(blob)
        inst.set_state(restored)
        third = _steps(inst, 0.15, 60, h, names)
        assert np.array_equal(first, third)
    finally:
        inst.free()
    # a second instance that never ran continues from the serialised state identically
    other = FmuInstance(fmus[which], f"{which}-2").initialize(**values)
    try:
        other.set_state(other.deserialize(blob))
        fourth = _steps(other, 0.15, 60, h, names)
    finally:
        other.free()
    assert np.array_equal(first, fourth)


def test_tree_state_includes_tunable_parameters(fmus):
    """A parameter changed after the snapshot is rolled back with it (state = arrays + values)."""
    from hemo_fmu.fmu.host import FmuInstance

    inst = FmuInstance(fmus["aorta_test"], "tun").initialize(**{"root.P_src": 1.6e4})
    try:
        _steps(inst, 0.0, 20, 1e-3, ["mid.P"])
        state = inst.get_state()
        ref = _steps(inst, 0.02, 20, 1e-3, ["mid.P", "root.Q"])
        inst.set_state(state)
        inst.set_value("cfl", 0.1)
        changed = _steps(inst, 0.02, 20, 1e-3, ["mid.P", "root.Q"])
        assert not np.array_equal(ref, changed)
        inst.set_state(state)
        assert inst.get("cfl") == pytest.approx(0.9)
        assert np.array_equal(ref, _steps(inst, 0.02, 20, 1e-3, ["mid.P", "root.Q"]))
    finally:
        inst.free()
