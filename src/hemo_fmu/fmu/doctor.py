"""``hemo-fmu doctor FMU``: can a given Python host this FMU?  The same line fmi2Instantiate logs.

The FMU runs inside its host's Python; it carries its own hemo_fmu code but needs
the third-party packages its ``unit.json`` lists (``host_requirements``).  The
check runs in the Python given (default: this one), as the FMU's slave does.
"""
from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from ..errors import HemoError
from .build import MIN_PYTHON, MISSING_PACKAGES, PYTHON_TOO_OLD
from .slaves import CONFIG_FILE, HOST_REQUIREMENTS, RESOURCE_DIR

_CHECK = """
import importlib.util, json, sys
def ok(p):
    try:
        return importlib.util.find_spec(p) is not None
    except (ImportError, ValueError):
        return False
print(json.dumps({"prefix": sys.prefix, "version": list(sys.version_info[:2]),
                  "missing": [p for p in sys.argv[1:] if not ok(p)]}))
"""


def _fmu_needs(path: Path):
    """(model identifier, required packages) of an FMU file; HemoError if it is not one."""
    try:
        with zipfile.ZipFile(path) as zf:
            root = ET.fromstring(zf.read("modelDescription.xml"))
            names = set(zf.namelist())
            config_name = f"resources/{RESOURCE_DIR}/{CONFIG_FILE}"
            config = json.loads(zf.read(config_name)) if config_name in names else {}
    except (OSError, zipfile.BadZipFile, KeyError, ET.ParseError, json.JSONDecodeError) as exc:
        raise HemoError(f"{path}: not a readable FMU ({exc}). Fix: give the path of a .fmu file "
                        "built by hemo-fmu build") from None
    cs = root.find("CoSimulation")
    identifier = cs.get("modelIdentifier") if cs is not None else path.stem
    return identifier, list(config.get("host_requirements", HOST_REQUIREMENTS))


def _native(path: Path, identifier: str) -> tuple[bool, str]:
    """A native FMU needs no Python: what it has for this machine."""
    import fmpy

    from ..cosim.binary import binary_problem
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
        platforms = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2})
        wanted = f"binaries/{fmpy.platform}/{identifier}{fmpy.sharedLibraryExtension}"
        problem = (binary_problem(zf.read(wanted)) if wanted in names else
                   f"it has no binary for this platform ({fmpy.platform})")
    if problem:
        return False, (f"{identifier}: a native FMU (binaries: {', '.join(platforms)}), but {problem}. "
                       "Fix: build it on this platform from its sources/ (documentation/index.html "
                       "gives the command), or rebuild it with hemo-fmu build")
    return True, (f"{identifier}: a native FMU: it needs no Python and nothing else on the host "
                  f"(binaries: {', '.join(platforms)}; this platform's, {wanted}, is whole)")


def diagnose(fmu_path, python=None) -> tuple[bool, str]:
    """(True, what was found) when ``python`` (default this interpreter) can host the FMU,
    else (False, the line fmi2Instantiate fails with).  A native FMU needs no Python: its
    binary for this machine is checked instead."""
    path = Path(fmu_path)
    identifier, requires = _fmu_needs(path)
    with zipfile.ZipFile(path) as zf:
        if "resources/unit.bin" in zf.namelist():
            return _native(path, identifier)
    python = str(python or sys.executable)
    try:
        out = subprocess.run([python, "-c", _CHECK, *requires], capture_output=True, text=True,
                             timeout=120, check=True)
        found = json.loads(out.stdout.strip().splitlines()[-1])
    except (OSError, subprocess.SubprocessError, ValueError, IndexError) as exc:
        raise HemoError(f"--python {python}: cannot run it ({exc}). Fix: give the path of the "
                        "host's Python executable") from None
    version = ".".join(map(str, found["version"]))
    if tuple(found["version"]) < MIN_PYTHON:  # first: its missing packages are not the whole story
        return False, PYTHON_TOO_OLD.format(fmu=identifier, needs="%d.%d" % MIN_PYTHON, version=version,
                                            python=found["prefix"])
    if found["missing"]:
        missing = found["missing"]
        return False, MISSING_PACKAGES.format(fmu=identifier, python=found["prefix"],
                                              missing=", ".join(missing), pip=" ".join(missing))
    return True, (f"{identifier}: the host's Python ({found['prefix']}, {version}) has "
                  f"{', '.join(requires)}: it can run this FMU")


__all__ = ["diagnose"]
