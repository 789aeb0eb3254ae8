"""How the FMU binary meets the host's Python (native/fmi2_python, the slave script of
hemo_fmu.fmu.build):

* a Python host's sys.path is as it was after fmi2Instantiate (the FMU's resources are on
  it only while the slave's modules are imported);
* a plain C host (tests/support/c_fmu_host.c), run with nothing in its environment but
  what each test passes, starts the right Python whether HEMO_FMU_LIBPYTHON names the
  recorded libpython or not, and needs no PYTHONHOME: the binary sets the home itself;
* a Python older than 3.11 is told so, in one line, not to pip-install anything.

The C-host cases put a decoy Python first on PATH (a `python3` beside a
lib/python3.X/os.py without a standard library): CPython started without a home derives one
from the first `python3` on PATH, so a missing home is then certain to show (the process
aborts in Py_InitializeEx), on any machine.
"""
from __future__ import annotations

import glob
import json
import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

from hemo_fmu.fmu.native import RUNTIME_FILE

SUPPORT = Path(__file__).parent / "support"
VR_R = 7  # the Windkessel's inlet.R output: R1
R1 = 3.38e8


def _extract(fmu: Path, folder: Path) -> Path:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    return folder


def _record(folder: Path) -> dict:
    text = (folder / RUNTIME_FILE).read_text()
    return dict(line.split("=", 1) for line in text.splitlines() if "=" in line and not line.startswith("#"))


@pytest.fixture(scope="module")
def windkessel(tmp_path_factory):
    """The Windkessel FMU extracted: as built (with the build's Python recorded) and portable."""
    from hemo_fmu.fmu import build_windkessel

    root = tmp_path_factory.mktemp("python_hosts")
    recorded = _extract(build_windkessel(root / "wk.fmu", python=True), root / "recorded")
    portable = _extract(build_windkessel(root / "wk_portable.fmu", portable=True, python=True), root / "portable")
    return {"recorded": recorded, "portable": portable, "fmu": root / "wk.fmu"}


# ---------------------------------------------------------------------------- a Python host
PYTHON_HOST = textwrap.dedent('''
    import ctypes, importlib, importlib.util, json, sys
    sys.path.insert(0, sys.argv[1])
    from native_fmu_host import Host
    sys.path.pop(0)
    before = list(sys.path)
    host = Host(sys.argv[2])
    a = host.instantiate("a")
    b = host.instantiate("b")   # the second instance: the slave module already imported
    after_instantiate = list(sys.path)
    statuses = host.initialize(a) + [host.step(a, 0.0, 1e-3)]
    # a state and its serialisation, and a reset: the FMU's code at work after sys.path was restored
    lib, state, size = host.lib, ctypes.c_void_p(), ctypes.c_size_t()
    statuses.append(lib.fmi2GetFMUstate(ctypes.c_void_p(a), ctypes.byref(state)))
    statuses.append(lib.fmi2SerializedFMUstateSize(ctypes.c_void_p(a), state, ctypes.byref(size)))
    statuses.append(lib.fmi2Reset(ctypes.c_void_p(b)))
    print(json.dumps({
        "instantiated": [bool(a), bool(b)],
        "same_path": before == after_instantiate == list(sys.path),
        "added": [p for p in sys.path if p not in before],
        "errors": [m[2] for m in host.messages if m[1] >= 3],
        "statuses": statuses,
        "state_size": size.value,
        "pythonfmu": importlib.import_module("pythonfmu").__file__,
        "only_in_fmu": importlib.util.find_spec("only_in_fmu") is not None,
    }))
    lib.fmi2FreeFMUstate(ctypes.c_void_p(a), ctypes.byref(state))
    host.free(a)
    host.free(b)
''')


def test_python_host_sys_path_is_restored_after_instantiate(windkessel, tmp_path):
    """The FMU's resources were sys.path[0] for good before: the host's later imports found the
    FMU's files (its own pythonfmu shadowed by the FMU's copy)."""
    fmu = Path(shutil.copytree(windkessel["recorded"], tmp_path / "fmu"))
    (fmu / "resources" / "only_in_fmu.py").write_text("X = 1\n")  # a module nobody imports
    script = tmp_path / "host.py"
    script.write_text(PYTHON_HOST)
    done = subprocess.run([sys.executable, str(script), str(SUPPORT), str(fmu)], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout.splitlines()[-1])
    assert report["instantiated"] == [True, True] and report["errors"] == []
    assert report["statuses"] == [0] * 7 and report["state_size"] > 0
    assert report["same_path"] and report["added"] == []
    assert not report["only_in_fmu"]  # the FMU's folder is not searched by the host's imports
    assert not any(str(fmu) in p for p in report["added"])


# ---------------------------------------------------------------------------- a C host
@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("gcc is not installed")
    exe = tmp_path_factory.mktemp("c_host") / "c_fmu_host"
    subprocess.run(["gcc", "-std=gnu11", "-O1", "-Wall", "-Wextra", "-Werror", "-o", str(exe),
                    str(SUPPORT / "c_fmu_host.c"), "-ldl"], check=True, capture_output=True, text=True)
    return exe


@pytest.fixture(scope="module")
def decoy(tmp_path_factory):
    """A folder for PATH whose python3 belongs to a Python installation without a standard library."""
    root = tmp_path_factory.mktemp("decoy_python")
    version = "%d.%d" % sys.version_info[:2]
    (root / "bin").mkdir()
    (root / "bin" / "python3").write_text("#!/bin/sh\nexit 1\n")
    (root / "bin" / "python3").chmod(0o755)
    (root / "lib" / f"python{version}").mkdir(parents=True)
    (root / "lib" / f"python{version}" / "os.py").write_text("")  # the landmark CPython looks for
    return root / "bin"


def run_c_host(exe, fmu, env):
    """env -i plus `env`: the host's whole environment."""
    done = subprocess.run(["env", "-i", *[f"{k}={v}" for k, v in env.items()], str(exe), str(fmu), str(VR_R)],
                          capture_output=True, text=True, timeout=300)
    lines = done.stdout.splitlines()
    return {"code": done.returncode, "stderr": done.stderr[-3000:], "lines": lines,
            "log": [line.split("|", 3)[3] for line in lines if line.startswith("LOG|")],
            "real": [float(line.split("|")[2]) for line in lines if line.startswith("REAL|")]}


def _started_at(report) -> str:
    """The prefix the FMU's log says its interpreter runs at ("Python 3.x.y at PREFIX (...")."""
    hits = [m for m in report["log"] if m.startswith("Python ") and " at " in m]
    assert hits, report
    return hits[0].split(" at ", 1)[1].split(" (started", 1)[0]


def _recorded_libpython(windkessel) -> str:
    libpython = _record(windkessel["recorded"]).get("libpython", "")
    if not libpython:
        pytest.skip("the build's Python is statically linked: no libpython recorded")
    return libpython


@pytest.mark.parametrize("spelling", ["as recorded", "through a symlink"])
def test_c_host_with_HEMO_FMU_LIBPYTHON_naming_the_recorded_libpython(windkessel, c_host, decoy, tmp_path,
                                                                     spelling):
    """HEMO_FMU_LIBPYTHON set to the recorded libpython made the binary treat it as a foreign
    one (the paths were compared as pointers) and start it without the recorded home."""
    libpython = _recorded_libpython(windkessel)
    if spelling == "through a symlink":
        link = tmp_path / Path(libpython).name
        link.symlink_to(libpython)
        libpython = str(link)
    report = run_c_host(c_host, windkessel["recorded"], {"PATH": str(decoy), "HEMO_FMU_LIBPYTHON": libpython})
    assert report["code"] == 0, report
    assert _started_at(report) == _record(windkessel["recorded"])["home"]
    assert report["real"] == [pytest.approx(R1, rel=1e-12)]


def test_c_host_with_nothing_set_needs_no_PYTHONHOME(windkessel, c_host, decoy):
    """env -i with only a PATH: the recorded Python (a venv here: its packages are in the
    recorded site-packages) starts at the recorded sys.base_prefix."""
    report = run_c_host(c_host, windkessel["recorded"], {"PATH": str(decoy)})
    assert report["code"] == 0, report
    assert _started_at(report) == _record(windkessel["recorded"])["home"] == sys.base_prefix
    assert report["real"] == [pytest.approx(R1, rel=1e-12)]


def test_c_host_portable_fmu_with_libpython_and_pythonpath_needs_no_PYTHONHOME(windkessel, c_host, decoy):
    """The recipe for another machine (fmus/README.md): a portable FMU records nothing, the
    host gives HEMO_FMU_LIBPYTHON and PYTHONPATH only; the binary takes the home from where
    that libpython is installed."""
    libpython = _recorded_libpython(windkessel)
    assert not (windkessel["portable"] / RUNTIME_FILE).exists()
    sites = os.pathsep.join(p for p in sys.path if p.endswith("site-packages"))
    report = run_c_host(c_host, windkessel["portable"],
                        {"PATH": str(decoy), "HEMO_FMU_LIBPYTHON": libpython, "PYTHONPATH": sites})
    assert report["code"] == 0, report
    assert _started_at(report) == sys.base_prefix
    assert report["real"] == [pytest.approx(R1, rel=1e-12)]


# ---------------------------------------------------------------------------- an old Python
def _python_310():
    """A Python 3.10 of this machine that really runs (a pyenv shim may not), or None."""
    candidates = [shutil.which("python3.10"), "/usr/bin/python3.10",
                  *sorted(glob.glob(os.path.expanduser("~/.pyenv/versions/3.10*/bin/python3.10")))]
    for exe in filter(None, candidates):
        try:
            out = subprocess.run([exe, "-c", "import sys; print(sys.version_info[:2] == (3, 10))"],
                                 capture_output=True, text=True, timeout=60)
        except OSError:
            continue
        if out.returncode == 0 and out.stdout.strip() == "True":
            return exe
    return None


def _slave_script(windkessel):
    """The FMU's generated slave module, imported from its file under a name of its own."""
    import importlib.util

    resources = windkessel["recorded"] / "resources"
    module = (resources / "slavemodule.txt").read_text().strip()
    spec = importlib.util.spec_from_file_location(f"_test_{module}", resources / f"{module}.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    return script


def test_slave_decides_an_old_python_first_then_missing_packages(windkessel):
    """The function the slave's constructor asks (pure: version, prefix, importable)."""
    script = _slave_script(windkessel)
    old = script._host_problem((3, 10, 12), "/opt/py310", lambda package: False)
    assert old == ("HemoWindkessel: runs in Python 3.11 or newer; this host's Python is 3.10 (/opt/py310). "
                   "Fix: host the FMU with Python 3.11+ (a host without Python: set HEMO_FMU_LIBPYTHON "
                   "to a libpython3.11 or newer)")
    assert "pip" not in old and "\n" not in old
    lacking = script._host_problem((3, 12, 0), "/venv", lambda package: package != "scipy")
    assert lacking == ("HemoWindkessel: the host's Python (/venv) lacks scipy, which this FMU needs. "
                       "Fix: pip install scipy (with the pip of that Python)")
    assert script._host_problem((3, 11, 0), "/venv", lambda package: True) is None


def test_bootstrap_never_tells_to_pip_install_the_standard_library():
    """The generic fix of a ModuleNotFoundError raised inside any slave (bootstrap.py)."""
    source = Path(__file__).parents[1] / "native" / "fmi2_python" / "bootstrap.py"
    helpers = {}
    exec(compile(source.read_text(), str(source), "exec"), helpers)
    newer = helpers["module_fix"]("tomllib", (3, 10))
    assert "standard library of Python 3.11 or newer" in newer and "this Python is 3.10" in newer
    assert "pip" not in newer
    lost = helpers["module_fix"]("math")
    assert "standard library" in lost and "PYTHONHOME" in lost and "pip" not in lost
    assert "pip install numpy" in helpers["module_fix"]("numpy")


@pytest.fixture(scope="module")
def python_310():
    exe = _python_310()
    if exe is None:
        pytest.skip("no Python 3.10 on this machine")
    return exe


def test_python_310_host_is_told_its_python_is_too_old(windkessel, python_310, tmp_path):
    """A real Python 3.10 host (ctypes; it has neither numpy nor scipy, and would lack tomllib
    with them): one line naming the version, not 'pip install numpy scipy' or 'tomllib'."""
    script = tmp_path / "host.py"
    script.write_text(textwrap.dedent('''
        import json, sys
        sys.path.insert(0, sys.argv[1])
        from native_fmu_host import Host
        host = Host(sys.argv[2])
        c = host.instantiate("old")
        print(json.dumps({"instantiated": bool(c), "errors": [m[2] for m in host.messages if m[1] >= 3]}))
    '''))
    done = subprocess.run([python_310, str(script), str(SUPPORT), str(windkessel["recorded"])],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout.splitlines()[-1])
    assert not report["instantiated"]
    assert len(report["errors"]) == 1, report
    error = report["errors"][0]
    assert "HemoWindkessel: runs in Python 3.11 or newer; this host's Python is 3.10 (" in error
    assert "Fix: host the FMU with Python 3.11+" in error and "pip" not in error


def test_doctor_tells_a_python_310_it_is_too_old(windkessel, python_310):
    from hemo_fmu.fmu.doctor import diagnose

    ok, line = diagnose(windkessel["fmu"], python=python_310)
    assert not ok
    assert line.startswith("HemoWindkessel: runs in Python 3.11 or newer; this host's Python is 3.10 (")
    assert "pip" not in line
