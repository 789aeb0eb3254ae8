"""Self-contained FMUs: each runs the hemo_fmu code it carries, in any host Python that has the
third-party packages, and says in one line what a host lacks.

* two FMUs built from different code (here: the same FMU with its code copy relabelled as
  version 9.9.9) run side by side in this process, which has the installed hemo_fmu imported:
  each runs its own copy;
* a fresh virtual environment without hemo_fmu and without numba (numpy, pythonfmu, fmpy: no
  scipy yet) fails fmi2Instantiate with the line naming scipy and the pip command, and
  ``hemo-fmu doctor --python`` prints the same line; with scipy and libcosimpy installed, every
  bundled FMU (the solver core's portable library inside) runs there through fmpy and through libcosim, with the outputs of the same run in
  this process (slow: the environment takes about a minute to install from pip's cache).
"""
from __future__ import annotations

import json
import re
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest

from support.fmus import fmus  # noqa: F401

# these tests are of the pythonfmu FMUs (hemo-fmu build --python): their code copy, their
# Python runtime and wrapper; the native FMUs have their own (tests/test_native_fmus.py)
FMU_FLAVOUR = "python"


def _config(path):
    with zipfile.ZipFile(path) as zf:
        return (json.loads(zf.read("resources/hemo_fmu/unit.json")),
                zf.read("resources/slavemodule.txt").decode().strip())


def _as_other_code(src, dest, version):
    """A copy of the FMU ``src`` whose code copy is another one: version ``version``, under its
    own private package and slave module names (what a build by another hemo-fmu gives)."""
    config, module = _config(src)
    code, other = config["code_package"], "_hemo_fmu_" + "9" * 12
    other_module = module.rsplit("_", 1)[0] + "_" + "9" * 12
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w") as zout:
        for item in zin.infolist():
            name, data = item.filename, zin.read(item)
            if name.startswith(f"resources/{code}/"):
                name = name.replace(code, other)
                if name == f"resources/{other}/__init__.py":
                    data = re.sub(rb'__version__ = "[^"]+"', f'__version__ = "{version}"'.encode(), data)
            elif name == f"resources/{module}.py":
                name = f"resources/{other_module}.py"
                data = data.replace(code.encode(), other.encode()).replace(module.encode(),
                                                                           other_module.encode())
            elif name == "resources/slavemodule.txt":
                data = other_module.encode()
            elif name == "resources/hemo_fmu/unit.json":
                data = data.replace(code.encode(), other.encode())
            zout.writestr(name, data)
    return dest, code, other


def test_fmus_of_two_code_versions_each_run_their_own_copy(fmus, tmp_path):
    import hemo_fmu
    from support.fmu_host import FmuInstance

    other_fmu, code, other = _as_other_code(fmus["heart"], tmp_path / "heart_999.fmu", "9.9.9")
    a = FmuInstance(fmus["heart"], "heart-a").initialize()
    b = FmuInstance(other_fmu, "heart-b").initialize()
    try:
        values = []
        for inst in (a, b):
            for k in range(300):
                assert inst.step(k * 1e-3, 1e-3) == "ok"
            values.append(inst.get("P_lv", "V_lv"))
        logs = [" ".join(m[2] for m in inst.messages) for inst in (a, b)]
    finally:
        a.free()
        b.free()
    assert f"hemo-fmu {hemo_fmu.__version__}: left heart" in logs[0]
    assert "hemo-fmu 9.9.9: left heart" in logs[1]
    assert code in sys.modules and other in sys.modules  # two copies side by side
    assert sys.modules[code] is not hemo_fmu and sys.modules[other].__version__ == "9.9.9"
    assert hemo_fmu.__version__ != "9.9.9"  # the installed package is untouched
    assert values[0] == values[1] and values[0][0] > 0  # the same model code, the same numbers


# --------------------------------------------------------------------------- a host without hemo_fmu
_BARE = ["numpy", "pythonfmu", "fmpy"]
_REST = ["scipy", "libcosimpy"]

_PROBE = textwrap.dedent("""
    import json, sys
    from fmpy import extract, fmi2, read_model_description
    path = sys.argv[1]
    md = read_model_description(path)
    messages = []
    callbacks = fmi2.fmi2CallbackFunctions()
    callbacks.logger = fmi2.fmi2CallbackLoggerTYPE(
        lambda env, name, status, category, message: messages.append(message.decode()))
    callbacks.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmi2.calloc)
    callbacks.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmi2.free)
    fmu = fmi2.FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                         modelIdentifier=md.coSimulation.modelIdentifier, instanceName="probe")
    try:
        fmu.instantiate(loggingOn=True, callbacks=callbacks)
        status = "ok"
    except Exception as exc:
        status = str(exc)
    print(json.dumps({"status": status, "log": messages}))
    sys.stdout.flush()
""")

_HOST = textwrap.dedent("""
    import importlib.util, json, sys
    from fmpy import simulate_fmu, read_model_description
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    assert importlib.util.find_spec("hemo_fmu") is None, "hemo_fmu is importable"
    out = {}
    for path in sys.argv[1:]:
        md = read_model_description(path)
        names = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        r = simulate_fmu(path, stop_time=0.05, output_interval=1e-3, output=names)
        ex = CosimExecution.from_step_size(step_size=1_000_000)  # nanoseconds
        slave = CosimLocalSlave(fmu_path=path, instance_name="unit")
        ex.add_local_slave(slave)
        obs = CosimObserver.create_last_value()
        ex.add_observer(obs)
        refs = {v.name.decode(): v.reference for v in ex.slave_variables(0)}
        assert ex.step(50)
        lc = obs.last_real_values(0, [refs[n] for n in names])
        out[path] = {"fmpy": [float(r[n][-1]) for n in names], "libcosim": list(lc), "names": names}
    out["modules"] = sorted({m.split(".")[0] for m in sys.modules if "hemo" in m})
    print(json.dumps(out))
    sys.stdout.flush()
""")


@pytest.fixture(scope="module")
def bundled(tmp_path_factory):
    from hemo_fmu.fmu import build_all

    return build_all(tmp_path_factory.mktemp("bundled_fmus"), python=True)


@pytest.fixture(scope="module")
def host_venv(tmp_path_factory, bundled):
    """A venv without hemo_fmu (and never numba): (its python, the probe of the heart FMU
    before scipy was installed)."""
    venv = tmp_path_factory.mktemp("host") / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    python = venv / "bin" / "python"
    pip = [str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    subprocess.run(pip + _BARE, check=True, timeout=900, capture_output=True)
    heart = next(p for p in bundled if p.name == "heart.fmu")
    probe = subprocess.run([str(python), "-c", _PROBE, str(heart)], capture_output=True, text=True,
                           timeout=300)
    doctor = subprocess.run([sys.executable, "-m", "hemo_fmu", "doctor", str(heart), "--python",
                             str(python)], capture_output=True, text=True, timeout=300)
    subprocess.run(pip + _REST, check=True, timeout=900, capture_output=True)
    return python, probe, doctor


@pytest.mark.slow
def test_missing_package_is_one_line_naming_it_and_the_pip_command(host_venv):
    python, probe, doctor = host_venv
    lines = [ln for ln in probe.stdout.splitlines() if ln.startswith("{")]
    assert lines, probe.stdout + probe.stderr
    result = json.loads(lines[-1])
    assert result["status"] != "ok"
    venv = str(python.parent.parent)
    expected = (f"HemoHeart: the host's Python ({venv}) lacks scipy, which this FMU needs. "
                "Fix: pip install scipy (with the pip of that Python)")
    assert any(expected in m for m in result["log"]), result["log"]
    assert doctor.returncode == 1 and doctor.stderr.strip() == expected


@pytest.mark.slow
def test_every_bundled_fmu_runs_in_fmpy_and_libcosim_without_hemo_fmu(host_venv, bundled):
    from fmpy import read_model_description, simulate_fmu

    python = host_venv[0]
    out = subprocess.run([str(python), "-c", _HOST, *map(str, bundled)], capture_output=True,
                         text=True, timeout=900)
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith("{")]
    assert lines, out.stdout + out.stderr
    result = json.loads(lines[-1])
    # the FMUs' own code copy ran (one, as all five were built from the same code), never hemo_fmu
    assert "hemo_fmu" not in result["modules"]
    assert len([m for m in result["modules"] if m.startswith("_hemo_fmu_")]) == 1
    assert len(bundled) == 5
    for path in map(str, bundled):
        theirs = result[path]
        names = theirs["names"]
        assert names == [v.name for v in read_model_description(path).modelVariables
                         if v.causality == "output" and v.type == "Real"]
        ours = simulate_fmu(path, stop_time=0.05, output_interval=1e-3, output=names)
        mine = np.array([float(ours[n][-1]) for n in names])
        # the same code and inputs: equal to round-off (libcosim counts time in nanoseconds)
        assert np.allclose(theirs["fmpy"], mine, rtol=1e-9, atol=1e-15), path
        assert np.allclose(theirs["libcosim"], mine, rtol=1e-9, atol=1e-15), path
        assert np.any(mine != 0.0), path
