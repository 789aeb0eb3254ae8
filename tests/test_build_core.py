"""pip builds the solver core with the system's C compiler, and without one it stops with one
line that says what to install (and installs nothing)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow  # pip builds in an isolated environment of its own
def test_a_build_without_a_c_compiler_is_one_line_saying_what_to_install(tmp_path):
    src = tmp_path / "src"
    files = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True,
                           check=True).stdout.split()
    for name in files:
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(REPO / name, src / name)
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                           str(tmp_path / "dist"), str(src)], capture_output=True,
                          text=True, timeout=600, env=dict(os.environ, CC="no-such-cc"))
    assert proc.returncode != 0
    lines = [ln.strip() for ln in (proc.stdout + proc.stderr).splitlines()
             if ln.strip().startswith("hemo-fmu: error:")]
    assert lines == [
        "hemo-fmu: error: building the solver core: no C compiler found (tried no-such-cc). Fix: "
        "install one (Debian/Ubuntu: apt install gcc; Fedora: dnf install gcc; macOS: "
        "xcode-select --install; Windows: MinGW-w64 gcc or LLVM clang on PATH), or name it in "
        "CC, then run pip install again"]
    assert not list(tmp_path.glob("dist/*.whl"))  # nothing built
