"""The FMU binary as shipped and as installed into an FMU (hemo_fmu.fmu.native)."""
from __future__ import annotations

import ctypes
import shutil
import subprocess
import sys
import zipfile

import pytest

from hemo_fmu.fmu.native import NATIVE_LIBRARY, RUNTIME_FILE, install_native_binaries

FMI2_CS_FUNCTIONS = """fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate
fmi2FreeInstance fmi2SetupExperiment fmi2EnterInitializationMode fmi2ExitInitializationMode
fmi2Terminate fmi2Reset fmi2GetReal fmi2GetInteger fmi2GetBoolean fmi2GetString fmi2SetReal
fmi2SetInteger fmi2SetBoolean fmi2SetString fmi2GetFMUstate fmi2SetFMUstate fmi2FreeFMUstate
fmi2SerializedFMUstateSize fmi2SerializeFMUstate fmi2DeSerializeFMUstate
fmi2GetDirectionalDerivative fmi2SetRealInputDerivatives fmi2GetRealOutputDerivatives
fmi2DoStep fmi2CancelStep fmi2GetStatus fmi2GetRealStatus fmi2GetIntegerStatus
fmi2GetBooleanStatus fmi2GetStringStatus""".split()


def test_shipped_library_exports_every_fmi2_cosimulation_function():
    library = ctypes.CDLL(str(NATIVE_LIBRARY))
    missing = [name for name in FMI2_CS_FUNCTIONS if not hasattr(library, name)]
    assert missing == []
    library.fmi2GetVersion.restype = ctypes.c_char_p
    library.fmi2GetTypesPlatform.restype = ctypes.c_char_p
    assert library.fmi2GetVersion() == b"2.0" and library.fmi2GetTypesPlatform() == b"default"
    library.fmi2FreeInstance(None)  # FMI allows NULL; nothing happens
    assert library.fmi2DoStep(None, ctypes.c_double(0.0), ctypes.c_double(1.0), 0) == 3  # fmi2Error


@pytest.mark.skipif(shutil.which("readelf") is None, reason="binutils' readelf is not installed")
def test_shipped_library_needs_only_libc_not_libpython():
    dynamic = subprocess.run(["readelf", "-d", str(NATIVE_LIBRARY)], capture_output=True, text=True).stdout
    needed = sorted(line.split("[")[1].rstrip("]") for line in dynamic.splitlines() if "(NEEDED)" in line)
    assert needed == ["libc.so.6"], needed


def test_install_puts_the_library_under_the_model_identifier_and_records_the_python(tmp_path):
    from hemo_fmu.fmu import build_windkessel

    fmu = build_windkessel(tmp_path / "wk.fmu", python=True)
    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
        linux = [n for n in names if n.startswith("binaries/linux64/")]
        assert linux == ["binaries/linux64/HemoWindkessel.so"]
        assert z.read(linux[0]) == NATIVE_LIBRARY.read_bytes()
        # pythonfmu's wrappers for other platforms (its win64 dll, with the defects) are left out
        assert [n for n in names if n.startswith("binaries/")] == linux
        record = dict(line.split("=", 1) for line in z.read(RUNTIME_FILE).decode().splitlines()
                      if "=" in line and not line.startswith("#"))
    assert record["version"] == "%d.%d" % sys.version_info[:2]
    assert record["executable"] == sys.executable and record["home"] == sys.base_prefix
    assert len(names) == len(set(names))
    again = install_native_binaries(fmu)  # idempotent: still one library, one record
    with zipfile.ZipFile(again) as z:
        assert sorted(z.namelist()) == sorted(names)
