"""Two build steps beside pyproject.toml: the compiled solver core, and the bundled scenarios.

* The solver core (native/core, C11) is compiled with the system's C compiler into a
  shared library inside the package, twice: ``libhemo_core`` for this machine's processor
  (``-march=native`` where the compiler has it: the vector units the cell loops need; pip
  builds from source on the machine that runs it), and ``libhemo_core_portable`` for any
  processor of the platform, which the FMUs carry to their hosts.  The Python package
  loads the library with ctypes (hemo_fmu.core), so no Python headers are needed.
  ``-ffp-contract=off`` and no fast-math: the order of operations is the reference's, and
  results are the same to the bit on every build.  HEMO_FMU_PORTABLE=1 builds the portable
  library only (a wheel for other machines).
* The native FMUs carry the C sources they are built from (native/core, native/fmi): they
  are copied into the package (hemo_fmu/fmu/sources) for an installed hemo-fmu.
* The scenarios stay at the top of the checkout, where the README and the .ssd files refer
  to them; they are copied into the package (the TOML files and data/, not the .ssd files,
  which point at the checkout's fmus/) so that an installed hemo-fmu can run
  ``hemo-fmu run cca`` from any directory.
"""
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from setuptools import Distribution, setup
from setuptools.command.build_ext import build_ext
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
# not the checkout's .ssd files: they are `hemo-fmu ssp` outputs whose FMU sources point at
# the checkout's fmus/; an installed hemo-fmu writes a bundled system's .ssd and FMUs into the
# user cache on first use (hemo_fmu.systems.cache)
SCENARIO_FILES = ("*.toml", "data/**/*")
CORE_SOURCE = ROOT / "native" / "core" / "hemo_core.c"
SUFFIX = {"win32": ".dll", "darwin": ".dylib"}.get(sys.platform, ".so")
PREFIX = "" if sys.platform == "win32" else "lib"
FLAGS = ["-std=c11", "-O3", "-ffp-contract=off", "-fno-math-errno", "-shared",
         "-fvisibility=hidden"]
NO_COMPILER = ("hemo-fmu: error: building the solver core: no C compiler found (tried {tried}). "
               "Fix: install one (Debian/Ubuntu: apt install gcc; Fedora: dnf install gcc; "
               "macOS: xcode-select --install; Windows: MinGW-w64 gcc or LLVM clang on PATH), "
               "or name it in CC, then run pip install again")


def _compilers():
    named = os.environ.get("CC")
    return [named] if named else ["cc", "gcc", "clang"]


def _compile(cc, out, extra):
    libs = [] if sys.platform == "win32" else ["-lm", "-lpthread"]
    pic = [] if sys.platform == "win32" else ["-fPIC"]
    cmd = [*cc.split(), *FLAGS, *pic, *extra, "-o", str(out), str(CORE_SOURCE), *libs]
    return subprocess.run(cmd, capture_output=True, text=True)


def _supports(cc, flag):
    with tempfile.TemporaryDirectory() as tmp:
        probe = Path(tmp) / "probe.c"
        probe.write_text("int hemo_probe(void) { return 0; }\n")
        result = subprocess.run([*cc.split(), flag, "-c", str(probe), "-o", str(probe) + ".o"],
                                capture_output=True, text=True)
        return result.returncode == 0


def build_core(target_dir: Path):
    """Compile the core into target_dir (both libraries); SystemExit with one line when no
    compiler works."""
    target_dir.mkdir(parents=True, exist_ok=True)
    tried = []
    for cc in _compilers():
        if shutil.which(cc.split()[0]) is None:
            tried.append(cc)
            continue
        portable = target_dir / f"{PREFIX}hemo_core_portable{SUFFIX}"
        result = _compile(cc, portable, [])
        if result.returncode != 0:
            raise SystemExit(f"hemo-fmu: error: building the solver core with {cc} failed:\n"
                             f"{result.stderr.strip()}\nFix: use another compiler (CC=...), "
                             "or report this with the compiler's version")
        native = target_dir / f"{PREFIX}hemo_core{SUFFIX}"
        if os.environ.get("HEMO_FMU_PORTABLE") != "1" and _supports(cc, "-march=native"):
            result = _compile(cc, native, ["-march=native"])
            if result.returncode == 0:
                return
        shutil.copyfile(portable, native)
        return
    raise SystemExit(NO_COMPILER.format(tried=", ".join(tried)))


class build_core_ext(build_ext):
    """build_ext that compiles the solver core (a plain shared library, not a Python
    extension) into the package."""

    def run(self):
        if self.inplace:
            target = ROOT / "src" / "hemo_fmu"
        else:
            target = Path(self.build_lib) / "hemo_fmu"
        build_core(target)


# the C sources a native FMU carries in its sources/ (hemo_fmu.fmu.native_build.source_files)
FMU_SOURCES = ("core/*.c", "core/*.h", "fmi/*.c", "fmi/*.h", "fmi/headers/*.h",
               "fmi2_python/resource_uri.c", "fmi2_python/resource_uri.h")


class build_py_with_scenarios(build_py):
    def run(self):
        super().run()
        native = ROOT / "native"
        sources = Path(self.build_lib) / "hemo_fmu" / "fmu" / "sources"
        for pattern in FMU_SOURCES:
            for f in native.glob(pattern):
                dest = sources / f.relative_to(native)
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(f, dest)
        source = ROOT / "scenarios"
        target = Path(self.build_lib) / "hemo_fmu" / "scenarios"
        for pattern in SCENARIO_FILES:
            for f in source.glob(pattern):
                if f.is_file():
                    dest = target / f.relative_to(source)
                    dest.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(f, dest)


class BinaryDistribution(Distribution):
    """The wheel holds a compiled library: tag it for its platform, not as pure Python."""

    def has_ext_modules(self):
        return True


setup(cmdclass={"build_py": build_py_with_scenarios, "build_ext": build_core_ext},
      distclass=BinaryDistribution)
