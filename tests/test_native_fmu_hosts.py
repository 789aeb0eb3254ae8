"""Our FMUs in a host process that is not Python: the Ecos command line (from ecospy).

Nothing is preloaded and no Python variable is set: the FMU binary loads the libpython
recorded at build time and the build's site-packages itself.  The bundled system
heart_aortic_bifurcation then agrees with hemo-fmu cosim (Jacobi, the same 1 ms macro
step) to 1e-6 mmHg, with Ecos stepping the FMUs from its worker threads (its default); an FMU whose Python packages cannot be found makes fmi2Instantiate
fail with a message, and the host does not crash.
"""
from __future__ import annotations

import csv
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from hemo_fmu.units import MMHG  # noqa: E402  (Pa per mmHg: one constant for the package and its tests)
STEP, STOP = 1e-3, 0.2  # s: a quarter of a beat, through the start of ejection
SYSTEM = "heart_aortic_bifurcation"


def _ecos_binary() -> Path | None:
    spec = importlib.util.find_spec("ecospy")  # importing it needs libtbb on the loader path
    if spec is None or not spec.submodule_search_locations:
        return None
    path = Path(spec.submodule_search_locations[0]) / "binaries" / "ecos"
    return path if path.is_file() else None


def _tbb_folder() -> Path | None:
    hits = sorted(Path(sys.prefix).glob("lib/libtbb.so.12*"))
    return hits[0].parent if hits else None


@pytest.fixture(scope="module")
def ecos(tmp_path_factory):
    binary, tbb = _ecos_binary(), _tbb_folder()
    if binary is None or tbb is None:
        pytest.skip("ecospy and tbb (test extra) are not installed")
    exe = tmp_path_factory.mktemp("ecos") / "ecos"
    shutil.copyfile(binary, exe)  # the wheel ships it without the executable bit
    exe.chmod(0o755)
    # the host's environment: no Python variable, no preload; only tbb for ecos itself
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("PYTHON", "LD_", "VIRTUAL_ENV", "MALLOC_"))}
    env["LD_LIBRARY_PATH"] = str(tbb)

    def run(path, *args, cwd):
        return subprocess.run([str(exe), "simulate", "--path", str(path), "--stepSize", str(STEP),
                               "--stopTime", str(STOP), "-l", "debug", *args],
                              cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    return run


@pytest.fixture(scope="module", params=["python", "native"])
def system_folder(tmp_path_factory, request):
    """An SSP folder (SystemStructure.ssd + resources/*.fmu) of the bundled system, Jacobi,
    with pythonfmu FMUs or native ones."""
    from hemo_fmu.systems.bundled import build_fmus, bundled_system, write_ssp

    root = tmp_path_factory.mktemp(f"ecos_system_{request.param}") / "system"
    build_fmus(bundled_system(SYSTEM), root / "resources", python=request.param == "python")
    ssd = write_ssp(SYSTEM, root / "SystemStructure.ssd", fmu_dir=root / "resources",
                    cycles=STOP / 0.8, algorithm="jacobi", step_size=STEP)
    return root, ssd


def _single_parameter_set(ssd: Path, name: str) -> None:
    """Ecos applies one named parameter set to every component: give all sets one name."""
    text = re.sub(r'(<ssv:ParameterSet version="1.0" name=)"[^"]+"', rf'\1"{name}"', ssd.read_text())
    ssd.write_text(text)


def _read_ecos_csv(path: Path) -> dict:
    rows = list(csv.reader(path.open()))
    header = [h.strip() for h in rows[0]]
    data = np.array([[float(x) for x in row] for row in rows[1:]])
    return {h: data[:, k] for k, h in enumerate(header)}


def test_ecos_command_line_runs_a_bundled_system_like_hemo_cosim(ecos, system_folder, tmp_path):
    from hemo_fmu.cosim.run import run_cosim

    root, ssd = system_folder
    ours = run_cosim(ssd, None, progress=False)
    _single_parameter_set(ssd, "hemo")
    done = ecos(root, "--parameterSet", "hemo", cwd=tmp_path)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    theirs = _read_ecos_csv(tmp_path / f"{root.name}.csv")
    n = len(theirs["time"])
    assert n >= round(STOP / STEP) and np.allclose(theirs["time"], ours.t[:n], atol=1e-9)
    for probe in ("inlet.P", "aorta.P", "iliac_1.P", "iliac_2.P"):
        mine, ecos_p = ours[f"tree.{probe}"][:n], theirs[f"tree::{probe}[REAL]"]
        assert np.ptp(mine) > 10 * MMHG  # the pulse is under way: the comparison means something
        # the CLI's CSV holds 6 decimals of a Pa: it rounds to 5e-7 Pa (3.7e-9 mmHg); the API
        # (tests/test_cosim_hosts.py) agrees to 1e-11 mmHg
        assert np.max(np.abs(ecos_p - mine)) <= 5.0e-7 * (1 + 1e-9) + 1e-12 * np.max(np.abs(mine)), probe


def test_ecos_survives_an_fmu_whose_python_packages_are_missing(ecos, tmp_path):
    """The FMU records no site-packages and a libpython that does not exist, and its own copy
    of hemo_fmu is taken out: whatever Python the binary then finds (none, or one of this
    machine's), the slave cannot be imported; fmi2Instantiate fails with a message and the
    host lives on.  (With the code copy in place a Python with numpy alone can host the
    heart, so only the missing copy makes the failure certain on every machine.)"""
    from hemo_fmu.fmu import build_heart

    source = build_heart(tmp_path / "built" / "heart.fmu", python=True)  # a pythonfmu FMU
    fmu = tmp_path / "heart.fmu"
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(fmu, "w") as new:
        for info in old.infolist():
            if info.filename.startswith("resources/_hemo_fmu_"):
                continue  # the FMU's own copy of the package
            data = old.read(info)
            if info.filename == "resources/python_runtime.txt":
                data = b"version=3.11\nlibpython=/nonexistent/libpython3.11.so.1.0\nhome=/nonexistent\n"
            new.writestr(info, data)
    done = ecos(fmu, cwd=tmp_path)
    assert done.returncode >= 0, f"ecos died of signal {-done.returncode}"
    output = done.stdout + done.stderr
    assert "fmi2Instantiate failed" in output
    # no Python found, or one without the FMU's packages
    assert any(m in output for m in ("No module named", "no Python runtime", " lacks "))
