"""The FMU binary built from this project's source (native/fmi2_python/) replaces pythonfmu's.

pythonfmu 0.7.0 packs a C++ wrapper as ``binaries/<platform>/<modelIdentifier>.so``;
``install_native_binaries`` swaps the linux64 one for ``binaries/linux64/hemo_fmi2_python.so``
of this package (one library serves every model identifier: it finds the slave through
``resources/slavemodule.txt``) and records in ``resources/python_runtime.txt`` which Python
built the FMU, so that a host without Python (a C++ master) can load and start that Python.
pythonfmu's wrappers for the other platforms (its win64 dll) are left out: they carry the
memory-safety defects this binary fixes (crash at exit, double release after an exception,
logger freed before the slave, non-ASCII resource paths), and no Windows toolchain is here
to build and test ours; an FMU that declares no win64 binary is refused by a Windows host
with a clear message instead of crashing it later (see fmus/README.md).
"""
from __future__ import annotations

import os
import site
import sys
import sysconfig
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

NATIVE_LIBRARY = Path(__file__).with_name("binaries") / "linux64" / "hemo_fmi2_python.so"
RUNTIME_FILE = "resources/python_runtime.txt"
MAX_SITES = 4  # the C side reads at most four site directories


def install_native_binaries(fmu_path, record_python=True) -> Path:
    """Rewrite the FMU at ``fmu_path`` (written by hemo-fmu a moment ago) with this
    project's linux64 binary and, unless ``record_python`` is false, the build Python's
    record; return the path.

    The record holds the build machine's paths (libpython, its home, the site folders):
    it is what lets a host without Python on that machine run the FMU with nothing set.
    A portable FMU (``record_python=False``: no path of the build machine inside) needs
    HEMO_FMU_LIBPYTHON and PYTHONPATH in such a host; Python hosts need neither.
    """
    fmu_path = Path(fmu_path)
    library = NATIVE_LIBRARY.read_bytes()
    with zipfile.ZipFile(fmu_path) as old:
        identifier = _model_identifier(old.read("modelDescription.xml"))
        target = f"binaries/linux64/{identifier}.so"
        fd, tmp = tempfile.mkstemp(suffix=".fmu.tmp", dir=fmu_path.parent)
        os.close(fd)
        try:
            with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as new:
                for info in old.infolist():
                    if not _replaced(info.filename):
                        new.writestr(info, old.read(info))
                new.writestr(_entry(target, 0o755), library)
                if record_python:
                    new.writestr(_entry(RUNTIME_FILE, 0o644), build_python_record())
            os.replace(tmp, fmu_path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    return fmu_path


def build_python_record() -> str:
    """resources/python_runtime.txt: the interpreter a host without Python should start."""
    lines = ["# The Python that built this FMU. Read by the FMU binary only when the host has not",
             "# loaded Python itself (override: HEMO_FMU_LIBPYTHON=/path/to/libpython3.x.so).",
             f"version={sys.version_info.major}.{sys.version_info.minor}",
             f"libpython={_shared_libpython()}",
             f"home={sys.base_prefix}",
             f"executable={sys.executable}"]
    lines += [f"site={folder}" for folder in _site_folders()]
    return "\n".join(lines) + "\n"


def _model_identifier(model_description: bytes) -> str:
    node = ET.fromstring(model_description).find("CoSimulation")
    if node is None or not node.get("modelIdentifier"):
        raise ValueError("modelDescription.xml: no CoSimulation modelIdentifier. Fix: build with pythonfmu")
    return node.get("modelIdentifier")


def _replaced(name: str) -> bool:
    """Entries of pythonfmu's FMU that this module replaces (linux64, the record) or drops
    (every other platform's wrapper: pythonfmu's, with its defects)."""
    return name == RUNTIME_FILE or name.startswith("binaries/")


def _entry(name: str, mode: int) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name, date_time=(2024, 1, 1, 0, 0, 0))  # fixed: same input, same FMU bytes
    info.external_attr = (0o100000 | mode) << 16
    info.compress_type = zipfile.ZIP_DEFLATED
    return info


def _shared_libpython() -> str:
    """The running Python's shared libpython, or "" for a statically linked Python."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return ""
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY") or ""
    path = Path(sysconfig.get_config_var("LIBDIR") or "") / name
    return str(path) if name and path.is_file() else ""


def _site_folders() -> list[str]:
    """Where this Python finds its packages (numpy, pythonfmu, hemo_fmu, ...)."""
    folders = list(site.getsitepackages())
    if site.ENABLE_USER_SITE and os.path.isdir(site.getusersitepackages()):
        folders.append(site.getusersitepackages())
    seen = []
    for folder in folders:
        if os.path.isdir(folder) and folder not in seen:
            seen.append(folder)
    return seen[:MAX_SITES]


__all__ = ["install_native_binaries", "build_python_record", "NATIVE_LIBRARY"]
