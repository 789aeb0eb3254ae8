"""The solver core builds for every platform the project targets, warning-free, and exports
its whole API there: Windows (x86-64, a DLL), macOS (x86-64 and arm64), Linux (x86-64 and
aarch64), cross-compiled with zig's clang (the ziglang package of the test extra).  Only the
host's build runs here (every other test); these check the code compiles and links for the
others (team.c's Win32 and POSIX threads, the export attribute)."""
from __future__ import annotations

import re
import struct
import subprocess
import sys
from pathlib import Path

import pytest

CORE = Path(__file__).resolve().parents[1] / "native" / "core"
TARGETS = {"x86_64-windows-gnu": ".dll", "x86_64-macos": ".dylib", "aarch64-macos": ".dylib",
           "x86_64-linux-gnu": ".so", "aarch64-linux-gnu": ".so"}
FLAGS = ["-std=c11", "-O2", "-ffp-contract=off", "-fno-math-errno", "-Wall", "-Wextra",
         "-Werror", "-shared", "-fvisibility=hidden"]


def _api():
    """The functions hemo_core.h and the lumped models' hemo_lumped.h declare (HEMO_API)."""
    text = "".join((CORE / name).read_text() for name in ("hemo_core.h", "hemo_lumped.h"))
    return set(re.findall(r"HEMO_API [^;(]*?\b(hemo_\w+)\(", text))


def _macho_exports(data: bytes) -> set:
    """The external defined symbols of a 64-bit Mach-O file (its LC_SYMTAB)."""
    magic, _, _, _, ncmds = struct.unpack_from("<IiiII", data, 0)
    assert magic == 0xFEEDFACF
    offset, names = 32, set()
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", data, offset)
        if cmd == 0x2:  # LC_SYMTAB
            symoff, nsyms, stroff, _ = struct.unpack_from("<IIII", data, offset + 8)
            for k in range(nsyms):
                strx, ntype, _, _, _ = struct.unpack_from("<IBBHQ", data, symoff + 16 * k)
                if ntype & 0x01 and ntype & 0x0E == 0x0E:  # N_EXT, defined in a section
                    end = data.index(b"\0", stroff + strx)
                    names.add(data[stroff + strx:end].decode().lstrip("_"))
        offset += size
    return names


def _exports(path: Path, suffix: str) -> set:
    if suffix == ".dylib":
        return _macho_exports(path.read_bytes())
    if suffix == ".dll":
        out = subprocess.run(["objdump", "-p", str(path)], capture_output=True, text=True).stdout
        return set(re.findall(r"\]\s+(hemo_\w+)", out))
    out = subprocess.run(["nm", "-D", "--defined-only", str(path)], capture_output=True,
                         text=True).stdout
    return {line.split()[-1] for line in out.splitlines() if " T " in line}


@pytest.mark.slow  # each target's first build fills zig's cache with its libc
@pytest.mark.parametrize("target", sorted(TARGETS))
def test_the_core_builds_and_exports_its_api(target, tmp_path):
    pytest.importorskip("ziglang", reason="the ziglang package (the test extra) cross-compiles")
    suffix = TARGETS[target]
    out = tmp_path / f"hemo_core{suffix}"
    extra = [] if suffix == ".dll" else ["-fPIC"]
    libs = [] if suffix == ".dll" else ["-lm"]
    proc = subprocess.run([sys.executable, "-m", "ziglang", "cc", "-target", target, *FLAGS,
                           *extra, "-o", str(out), str(CORE / "hemo_core.c"), *libs],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    api = _api()
    assert len(api) >= 15
    missing = sorted(api - _exports(out, suffix))
    assert not missing, f"{target}: not exported: {missing}"
