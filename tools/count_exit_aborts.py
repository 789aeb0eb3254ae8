"""Count crashes of a plain fmpy script that simulates one of our FMUs and exits normally.

A measurement tool, not a test: it runs the script RUNS times, each in a fresh Python
process under glibc's strict heap checks (MALLOC_CHECK_=3 MALLOC_PERTURB_=165), and
counts exit codes: 0, aborts (SIGABRT, "corrupted double-linked list" and friends),
segfaults and other failures.  The crash this counts happened at the interpreter's
exit, after the simulation had finished, so the script does nothing unusual: it calls
fmpy.simulate_fmu and returns.

    python tools/count_exit_aborts.py [--runs 200] [--fmu heart] [--pythonfmu-binary]

--fmu: heart (default), windkessel or a path to an .fmu.  --pythonfmu-binary: the same
FMU with pythonfmu 0.7.0's own linux64 wrapper put back (the baseline).
"""
from __future__ import annotations

import argparse
import collections
import os
import signal
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

SCRIPT = """
import sys
from fmpy import simulate_fmu
result = simulate_fmu(sys.argv[1], stop_time=0.05, output_interval=1e-3)
print(len(result))
"""


def pythonfmu_library() -> Path:
    import pythonfmu
    return next((Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64").glob("*.so"))


def with_pythonfmu_binary(fmu: Path, out: Path) -> Path:
    """A copy of ``fmu`` whose linux64 library is pythonfmu's again."""
    library = pythonfmu_library().read_bytes()
    with zipfile.ZipFile(fmu) as old, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as new:
        for info in old.infolist():
            is_library = info.filename.startswith("binaries/linux64/") and info.filename.endswith(".so")
            new.writestr(info, library if is_library else old.read(info))
    return out


def the_fmu(choice: str, folder: Path) -> Path:
    if choice.endswith(".fmu"):
        return Path(choice).resolve()
    from hemo_fmu.fmu import build_heart, build_windkessel
    builders = {"heart": build_heart, "windkessel": build_windkessel}
    return builders[choice](folder / f"{choice}.fmu")


def outcome(code: int) -> str:
    if code == 0:
        return "ok"
    if code < 0:
        return {signal.SIGABRT: "abort", signal.SIGSEGV: "segfault"}.get(-code, f"signal {-code}")
    return f"exit {code}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--fmu", default="heart")
    parser.add_argument("--pythonfmu-binary", action="store_true")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="hemo_exit_count_") as tmp:
        tmp = Path(tmp)
        fmu = the_fmu(args.fmu, tmp)
        if args.pythonfmu_binary:
            fmu = with_pythonfmu_binary(fmu, tmp / f"pythonfmu_{fmu.name}")
        script = tmp / "simulate.py"
        script.write_text(SCRIPT)
        env = dict(os.environ, MALLOC_CHECK_="3", MALLOC_PERTURB_="165")
        counts = collections.Counter()
        try:
            for k in range(args.runs):
                done = subprocess.run([sys.executable, str(script), str(fmu)], env=env,
                                      capture_output=True, text=True)
                counts[outcome(done.returncode)] += 1
        except KeyboardInterrupt:
            print(f"interrupted after {sum(counts.values())} runs; counts so far below", file=sys.stderr)
            print(dict(counts))
            return 130
    binary = "pythonfmu 0.7.0's wrapper" if args.pythonfmu_binary else "hemo-fmu's binary"
    print(f"{fmu.name} with {binary}: {args.runs} runs: " + ", ".join(f"{n} {k}" for k, n in sorted(counts.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
