#!/usr/bin/env python3
"""Build the native FMU binary (native/fmi/hemo_fmu.c: the core and the FMI layer) for every
platform this machine has a compiler for, reproducibly, into the package
(src/hemo_fmu/fmu/binaries/<FMI 3.0 platform tuple>/hemo_fmu.<so|dll|dylib>).

    python native/build_binaries.py [--out DIR] [--check] [--only PLATFORM ...]

Compilers: gcc for x86_64-linux, x86_64-w64-mingw32-gcc (Debian's gcc-mingw-w64-x86-64)
for x86_64-windows, zig's clang (the ziglang package: python -m ziglang cc) for the macOS
and aarch64-linux ones.  The same compiler on the same source gives the same bytes: no
debug info, no build paths (-ffile-prefix-map), no compiler ident, no PE time stamp, a
content build id.  --check builds into a temporary folder and fails (exit 1) when a built
binary differs from the committed one (what CI runs); a platform whose compiler is missing
is skipped with a line saying so, unless --require names it.
"""
from __future__ import annotations

import argparse
import filecmp
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

NATIVE = Path(__file__).resolve().parent
REPO = NATIVE.parent
PACKAGE_BINARIES = REPO / "src" / "hemo_fmu" / "fmu" / "binaries"
SOURCE = NATIVE / "fmi" / "hemo_fmu.c"
COMMON = ["-std=c11", "-O3", "-ffp-contract=off", "-fno-math-errno", "-Wall", "-Wextra",
          "-Werror", "-shared", "-fvisibility=hidden", f"-ffile-prefix-map={REPO}=."]
ZIG = [sys.executable, "-m", "ziglang", "cc"]

# platform tuple -> (compiler command, extra flags, libraries, suffix)
PLATFORMS = {
    "x86_64-linux": (["gcc"], ["-fPIC", "-fno-ident", "-s", "-Wl,--build-id=sha1", "-Wl,-z,defs",
                               "-Wl,-z,now"], ["-lm", "-lpthread"], ".so"),
    "x86_64-windows": (["x86_64-w64-mingw32-gcc"], ["-fno-ident", "-s", "-static-libgcc",
                                                     "-D__USE_MINGW_ANSI_STDIO=1",
                                                     "-Wl,--no-insert-timestamp"], [], ".dll"),
    # -s: no debug map (zig's would name the object in its cache, a path of this machine)
    "x86_64-darwin": (ZIG + ["-target", "x86_64-macos"],
                      ["-fPIC", "-s", "-Wl,-install_name,hemo_fmu.dylib"], ["-lm"], ".dylib"),
    "aarch64-darwin": (ZIG + ["-target", "aarch64-macos"],
                       ["-fPIC", "-s", "-Wl,-install_name,hemo_fmu.dylib"], ["-lm"], ".dylib"),
    "aarch64-linux": (ZIG + ["-target", "aarch64-linux-gnu.2.17"], ["-fPIC", "-s"],
                      ["-lm", "-lpthread"], ".so"),
}


def available(platform: str) -> bool:
    cc = PLATFORMS[platform][0]
    if cc[0] == sys.executable:
        try:
            import ziglang  # noqa: F401
        except ImportError:
            return False
        return True
    return shutil.which(cc[0]) is not None


def build(platform: str, out_dir: Path) -> Path:
    cc, extra, libs, suffix = PLATFORMS[platform]
    out = out_dir / platform / f"hemo_fmu{suffix}"
    out.parent.mkdir(parents=True, exist_ok=True)
    # linked under its final name (a DLL records it), in a folder of its own, then moved in
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=".partial-") as tmp:
        built = Path(tmp) / out.name
        proc = subprocess.run([*cc, *COMMON, *extra, "-o", built.name, str(SOURCE), *libs],
                              capture_output=True, text=True, cwd=tmp)
        if proc.returncode != 0:
            raise SystemExit(f"build_binaries: {platform}: the compiler failed:\n{proc.stderr}")
        built.replace(out)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=PACKAGE_BINARIES)
    ap.add_argument("--check", action="store_true",
                    help="build into a temporary folder and compare with the committed binaries")
    ap.add_argument("--only", nargs="*", choices=sorted(PLATFORMS), default=None)
    ap.add_argument("--require", nargs="*", choices=sorted(PLATFORMS), default=[],
                    help="fail when the compiler of these platforms is missing")
    args = ap.parse_args(argv)
    platforms = args.only or list(PLATFORMS)
    out_dir = Path(tempfile.mkdtemp(prefix="hemo_fmu_binaries_")) if args.check else args.out
    differ = []
    for platform in platforms:
        if not available(platform):
            if platform in args.require:
                print(f"build_binaries: {platform}: compiler {PLATFORMS[platform][0][0]} "
                      "missing", file=sys.stderr)
                return 1
            print(f"build_binaries: {platform}: skipped (no {PLATFORMS[platform][0][-1]})")
            continue
        built = build(platform, out_dir)
        if args.check:
            shipped = PACKAGE_BINARIES / platform / built.name
            if not shipped.is_file() or not filecmp.cmp(built, shipped, shallow=False):
                differ.append(platform)
                print(f"build_binaries: {platform}: {shipped} differs from a fresh build")
            else:
                print(f"build_binaries: {platform}: same bytes as the committed binary")
        else:
            print(built)
    if differ:
        print("Fix: run python native/build_binaries.py and commit the binaries", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
