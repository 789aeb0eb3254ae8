"""Serialised FMU states are checked data: bit-exact round trips, and tampered, truncated, foreign
or pickled bytes are refused with the reason (never executed)."""
from __future__ import annotations

import json
import os
import pickle
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from hemo_fmu.fmu.state_format import (MAGIC, StateFormatError, check_layout, decode_state,
                                       encode_state)
from support.fmus import fmus, write_scenario  # noqa: F401

# these tests are of the pythonfmu FMUs (hemo-fmu build --python): their code copy, their
# Python runtime and wrapper; the native FMUs have their own (tests/test_native_fmus.py)
FMU_FLAVOUR = "python"

IDENT = "hemotree_test_0123456789ab"


def _awkward_state():
    a = np.array([0.0, -0.0, np.nan, np.inf, -np.inf, 5e-324, 1.0 / 3.0, -1e308])
    return {"sim": {"A": a, "idx": np.arange(7, dtype=np.int64).reshape(7, 1),
                    "flags": np.array([True, False])},
            "values": {"root.open": True, "cfl": 0.25, "k": 3, "name": "x", "none": None},
            "inputs": (1.0 / 7.0, -2.5e-17)}


def test_round_trip_is_bit_exact():
    state = _awkward_state()
    back = decode_state(encode_state(state, IDENT), IDENT)
    for key in ("A", "idx", "flags"):
        assert back["sim"][key].dtype == state["sim"][key].dtype
        assert back["sim"][key].tobytes() == state["sim"][key].tobytes()  # NaN and -0.0 included
    assert back["values"] == state["values"]
    assert [struct.pack("<d", v) for v in back["inputs"]] == [struct.pack("<d", v) for v in state["inputs"]]


def test_a_tree_snapshot_round_trips_and_keeps_its_layout(tmp_path):
    import hemo_fmu
    from hemo_fmu.fmu import TreeUnit

    unit = TreeUnit(hemo_fmu.load_scenario(write_scenario(tmp_path)))
    unit.set("root.P_src", 1.6e4)
    for k in range(20):
        unit.step(k * 1e-3, 1e-3)
    snap = unit.get_state()
    back = decode_state(encode_state(snap, IDENT), IDENT)
    check_layout(back, snap)  # no error: same keys, shapes, kinds
    for key, arr in snap["sim"].items():
        assert back["sim"][key].tobytes() == arr.tobytes(), key
    before = [unit.step(0.02 + k * 1e-3, 1e-3) or unit.values["mid.P"] for k in range(10)]
    unit.set_state(back)
    after = [unit.step(0.02 + k * 1e-3, 1e-3) or unit.values["mid.P"] for k in range(10)]
    assert before == after


@pytest.mark.parametrize("position", [0, 9, 14, 40, -40, -1])
def test_any_flipped_byte_is_refused(position):
    data = bytearray(encode_state(_awkward_state(), IDENT))
    data[position] ^= 0x20
    with pytest.raises(StateFormatError, match="magic|SHA-256"):
        decode_state(bytes(data), IDENT)


@pytest.mark.parametrize("keep", [0, 5, 12, 100, -33, -1])
def test_truncated_state_is_refused(keep):
    data = encode_state(_awkward_state(), IDENT)
    with pytest.raises(StateFormatError, match="magic|SHA-256"):
        decode_state(data[:keep], IDENT)


def test_state_of_another_fmu_is_refused():
    data = encode_state(_awkward_state(), "hemoheart_aaaaaaaaaaaa")
    with pytest.raises(StateFormatError, match="hemoheart_aaaaaaaaaaaa.*not to this FMU"):
        decode_state(data, IDENT)


def test_pickle_is_never_executed(tmp_path):
    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    for payload in (pickle.dumps(Evil()), MAGIC + pickle.dumps(Evil())):
        with pytest.raises(StateFormatError):
            decode_state(payload, IDENT)
    assert not marker.exists()


def test_layout_mismatch_names_the_field():
    ref = _awkward_state()
    other = _awkward_state()
    other["sim"]["A"] = other["sim"]["A"][:4]
    with pytest.raises(StateFormatError, match=r"state\.sim\.A: expected an array float64\[8\]"):
        check_layout(other, ref)
    other = _awkward_state()
    del other["values"]["cfl"]
    with pytest.raises(StateFormatError, match="missing \\['cfl'\\]"):
        check_layout(other, ref)
    other = _awkward_state()
    other["values"]["root.open"] = 1.0
    with pytest.raises(StateFormatError, match="expected a boolean"):
        check_layout(other, ref)


def test_fmu_serialises_data_not_pickle(fmus):
    from support.fmu_host import FmuInstance

    inst = FmuInstance(fmus["windkessel"], "wk").initialize(**{"inlet.Q": 8e-5})
    try:
        inst.step(0.0, 1e-3)
        blob = inst.serialize(inst.get_state())
    finally:
        inst.free()
    assert blob.startswith(MAGIC)
    header_len = struct.unpack_from("<I", blob, 12 + struct.unpack_from("<H", blob, 10)[0])[0]
    start = 16 + struct.unpack_from("<H", blob, 10)[0]
    header = json.loads(blob[start:start + header_len])
    assert header["unit"]["state"]["V_in"] == pytest.approx(8e-8)
    assert b"\x80\x04\x95" not in blob and b"\x80\x05\x95" not in blob  # no pickle frame


_HOST = textwrap.dedent("""
    import json, sys
    from fmpy.fmi1 import FMICallException
    from support.fmu_host import FmuInstance
    heart, wk, case = sys.argv[1], sys.argv[2], sys.argv[3]
    inst = FmuInstance(heart, "heart").initialize()
    inst.step(0.0, 1e-3)
    blob = inst.serialize(inst.get_state())
    if case == "tampered":
        blob = blob[:60] + bytes([blob[60] ^ 1]) + blob[61:]
    elif case == "truncated":
        blob = blob[: len(blob) // 2]
    elif case == "foreign":
        other = FmuInstance(wk, "wk").initialize()
        other.step(0.0, 1e-3)
        blob = other.serialize(other.get_state())
    try:
        inst.deserialize(blob)
        status = "ok"
    except FMICallException as exc:
        status = next(s for s in ("error", "fatal", "discard") if f"({s})" in str(exc))
    print(json.dumps({"status": status, "log": [m[2] for m in inst.messages]}))
    sys.stdout.flush()
""")


@pytest.mark.parametrize("case, reason", [("tampered", "SHA-256"), ("truncated", "SHA-256"),
                                          ("foreign", "not to this FMU")])
def test_fmu_refuses_bad_state_bytes_with_a_status_and_the_reason(fmus, case, reason):
    """Through fmpy: fmi2DeSerializeFMUstate returns fmi2Error (the project's FMU binary turns
    the refusal, a Python exception, into fmi2Error, not fmi2Fatal: the instance lives on) and
    logs why.  In a subprocess, so that a crash would show as a failure of this test only."""
    tests = str(Path(__file__).resolve().parent)  # the subprocess imports tests/support too
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (tests, os.environ.get("PYTHONPATH")) if p))
    out = subprocess.run([sys.executable, "-c", _HOST, str(fmus["heart"]), str(fmus["windkessel"]), case],
                         capture_output=True, text=True, timeout=300, env=env)
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("{")]
    assert line, out.stdout + out.stderr
    result = json.loads(line[-1])
    assert result["status"] == "error", result
    assert any(reason in m for m in result["log"]), result["log"]
