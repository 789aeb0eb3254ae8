"""The project's FMU binary (native/fmi2_python) survives the call sequences that crashed
pythonfmu 0.7.0's wrapper.

Each case runs in its own Python process (tests/support/native_fmu_host.py, a bare ctypes host)
under glibc's strictest heap checks (MALLOC_CHECK_=3 MALLOC_PERTURB_=165: a freed block is
overwritten, a corrupted heap aborts), so a use-after-free, a double release or a hook at
exit shows as a non-zero exit code.  The probe FMU is tiny and pure Python: its slave class
inherits every method from a base class in another module and logs in its constructor
(the two triggers of the old crashes); a step raises when its `fail` parameter is set.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

HOST = Path(__file__).parent / "support" / "native_fmu_host.py"
RUNS = 50
HEAP_CHECKS = {"MALLOC_CHECK_": "3", "MALLOC_PERTURB_": "165"}
MEMCHECK_KINDS = ("Invalid ", "Conditional jump", "Use of uninitialised", "Syscall param", "Mismatched free",
                  "Source and destination overlap", "Argument ")

PROBE_BASE = textwrap.dedent('''
    from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
    from pythonfmu.enums import Fmi2Status


    class ProbeBase(Fmi2Slave):
        """x integrates 1 per second; `fail` makes the next step raise."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.x = 0.0
            self.fail = 0
            self.label = "probe " + self.instance_name
            self.register_variable(Real("x", causality=Fmi2Causality.output))
            self.register_variable(Integer("fail", causality=Fmi2Causality.parameter,
                                           variability=Fmi2Variability.tunable))
            self.register_variable(String("label", causality=Fmi2Causality.output))
            self.log(f"constructed {self.instance_name}", Fmi2Status.ok)
            if self.instance_name.startswith("fail-ctor"):
                raise RuntimeError("constructor refused on purpose")

        def do_step(self, current_time, step_size):
            if self.fail:
                raise RuntimeError(f"forced failure at t = {current_time}")
            self.x += step_size
            return True
''')

PROBE_SLAVE = textwrap.dedent('''
    from probe_base import ProbeBase


    class NativeProbe(ProbeBase):
        """All methods come from probe_base (another module)."""
''')


def build_probe(folder: Path) -> Path:
    """The probe FMU, built with pythonfmu's builder and this project's binary."""
    from pythonfmu import FmuBuilder

    from hemo_fmu.fmu.native import install_native_binaries

    src = folder / "src"
    src.mkdir(parents=True)
    (src / "probe_base.py").write_text(PROBE_BASE)
    (src / "native_probe.py").write_text(PROBE_SLAVE)
    path_before = list(sys.path)
    sys.path.insert(0, str(src))
    try:
        fmu = FmuBuilder.build_FMU(src / "native_probe.py", dest=folder, project_files=[src / "probe_base.py"])
    finally:
        sys.path[:] = path_before
        for name in ("native_probe", "probe_base"):
            sys.modules.pop(name, None)
    return install_native_binaries(fmu)


def extract(fmu: Path, folder: Path) -> Path:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    return folder


@pytest.fixture(scope="module")
def probe(tmp_path_factory):
    root = tmp_path_factory.mktemp("native_probe")
    fmu = build_probe(root / "build")
    return {"plain": extract(fmu, root / "plain"), "odd": extract(fmu, root / "dir ü#%41 x" / "probe")}


def host(scenario, fmu_dir, rounds, runs=1):
    """Run the host `runs` times; return the exit codes and the last parsed report."""
    env = dict(os.environ, **HEAP_CHECKS)
    codes, report = [], None
    for _ in range(runs):
        done = subprocess.run([sys.executable, str(HOST), scenario, str(fmu_dir), str(rounds)],
                              capture_output=True, text=True, env=env, timeout=300)
        codes.append(done.returncode)
        if done.returncode == 0:
            report = json.loads(done.stdout.splitlines()[-1])
        else:
            report = {"stderr": done.stderr[-2000:]}
    return codes, report


@pytest.mark.slow  # many rounds of a host process
def test_normal_exit_after_hosting_fmus_never_crashes(probe):
    codes, report = host("exit", probe["plain"], 1, runs=RUNS)
    assert codes == [0] * RUNS, report
    assert report["statuses"] == [0] * 16
    assert report["x"] == pytest.approx([0.5, 0.5], abs=1e-12)
    assert "0|constructed a" in report["messages"] and "0|constructed b" in report["messages"]


def test_failing_calls_then_free_in_rounds(probe):
    codes, report = host("fail", probe["plain"], RUNS)
    assert codes == [0], report
    # setInteger OK, the raising step fmi2Error, the next step refused with fmi2Error,
    # a value read allowed after an error, setInteger refused again; then (odd rounds)
    # fmi2Reset ends the error state: a fresh slave (fail = 0) initialises and steps, x = h
    plain, reset = [0, 3, 3, 0, 3], [0, 3, 3, 0, 3, 0, 0, 0, 0, 0, pytest.approx(0.1, abs=1e-15)]
    assert report["statuses"] == [reset if k % 2 else plain for k in range(3 * RUNS)]
    messages = "\n".join(report["messages"])
    assert "3|fmi2DoStep failed: RuntimeError: forced failure at t = 0.0 (at probe_base.py" in messages
    assert "fmi2DoStep refused: an earlier call returned fmi2Error" in messages


def test_instances_freed_in_any_order(probe):
    codes, report = host("free", probe["plain"], RUNS)
    assert codes == [0], report
    assert report["nulls"] == [[True, True, True]] * RUNS
    assert report["labels"] == [[0, "probe survivor"]] * RUNS
    assert report["statuses"] == [[0] * 10] * RUNS
    messages = "\n".join(report["messages"])
    assert "RuntimeError: constructor refused on purpose" in messages
    assert "'/no/such/dir'" in messages and "does not exist" in messages
    assert "is not a local file URI" in messages


def test_fmu_under_a_folder_with_umlaut_hash_percent_and_spaces(probe):
    codes, report = host("path", probe["odd"], RUNS)
    assert codes == [0], report
    assert "dir%20%C3%BC%23%2541%20x" in report["uri"]  # the folder really needs decoding
    assert report["values"] == [[form, 0, pytest.approx(0.1, abs=1e-15)]
                                for _ in range(RUNS) for form in ("uri", "file:/", "plain")]


def memcheck_errors(log: str) -> list[str]:
    """The error records of a valgrind memcheck log, each as one text block."""
    records, current = [], []
    for line in log.splitlines() + [""]:
        line = re.sub(r"^==\d+== ?", "", line)
        if line.strip():
            current.append(line)
        elif current:
            records.append("\n".join(current))
            current = []
    return [r for r in records if r.startswith(MEMCHECK_KINDS)]


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_memcheck_finds_no_error_through_the_fmu_binary(probe, tmp_path):
    """Failing calls and every freeing order under valgrind: no error record (invalid
    read/write/free, uninitialised value) has the FMU's library on its stacks.  CPython's
    own reports (it is not memcheck-clean) do not pass through the library."""
    log = tmp_path / "memcheck.log"
    done = subprocess.run(["valgrind", "--tool=memcheck", "--num-callers=50", f"--log-file={log}",
                           sys.executable, str(HOST), "every", str(probe["plain"]), "1"],
                          env=dict(os.environ, PYTHONMALLOC="malloc"), capture_output=True, text=True,
                          timeout=1200)
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(done.stdout.splitlines()[-1])
    assert [r[:5] for r in report["fail"]["statuses"]] == [[0, 3, 3, 0, 3]] * 3  # the calls really ran
    ours = [r for r in memcheck_errors(log.read_text()) if "/binaries/linux64/" in r]
    assert ours == []
