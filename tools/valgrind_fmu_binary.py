"""Count valgrind (memcheck) errors attributable to the FMU binary.

A measurement tool, not a test (valgrind makes each run take a minute or more).  It
builds the probe FMU of tests/test_native_fmu_crashes.py, runs each scenario of
tests/support/native_fmu_host.py under memcheck (PYTHONMALLOC=malloc, so that Python's own
allocator does not hide blocks), and counts the error records whose stacks (the error
itself, or where the block was freed or allocated) pass through the FMU's library.
Errors inside CPython that the library has nothing to do with (CPython is not clean
under memcheck) are counted separately.

    python tools/valgrind_fmu_binary.py [--rounds 2] [--pythonfmu-binary]

--pythonfmu-binary: the same probe FMU with pythonfmu 0.7.0's wrapper (the baseline).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

TESTS = Path(__file__).resolve().parent.parent / "tests"
SCENARIOS = ("exit", "fail", "free", "path")


def error_records(log: str) -> list[str]:
    sys.path.insert(0, str(TESTS))
    from test_native_fmu_crashes import memcheck_errors
    return memcheck_errors(log)


def probe_folders(root: Path, pythonfmu_binary: bool) -> dict:
    sys.path.insert(0, str(TESTS))
    import test_native_fmu_crashes as crashes
    import hemo_fmu.fmu.native as native

    native_install = native.install_native_binaries
    if pythonfmu_binary:  # build_probe looks the function up when it runs: keep pythonfmu's binary
        native.install_native_binaries = lambda path: Path(path)
    try:
        fmu = crashes.build_probe(root / "build")
    finally:
        native.install_native_binaries = native_install
    return {"plain": crashes.extract(fmu, root / "plain"),
            "odd": crashes.extract(fmu, root / "dir ü#%41 x" / "probe")}


def run(scenario: str, folder: Path, rounds: int, log: Path) -> tuple[int, list[str]]:
    env = dict(os.environ, PYTHONMALLOC="malloc")
    done = subprocess.run(["valgrind", "--tool=memcheck", "--num-callers=50", "--error-limit=no",
                           f"--log-file={log}", sys.executable, str(TESTS / "support" / "native_fmu_host.py"),
                           scenario, str(folder), str(rounds)], env=env, capture_output=True, text=True)
    return done.returncode, error_records(log.read_text())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--pythonfmu-binary", action="store_true")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="hemo_valgrind_") as tmp:
        tmp = Path(tmp)
        folders = probe_folders(tmp, args.pythonfmu_binary)
        total = 0
        for scenario in SCENARIOS:
            folder = folders["odd" if scenario == "path" else "plain"]
            code, records = run(scenario, folder, args.rounds, tmp / f"{scenario}.log")
            ours = [r for r in records if "/binaries/linux64/" in r]
            total += len(ours)
            print(f"{scenario}: exit code {code}, {len(ours)} errors through the FMU binary, "
                  f"{len(records) - len(ours)} elsewhere (CPython)")
            for record in ours[:3]:
                print("    " + record.splitlines()[0] + " | " + " / ".join(record.splitlines()[1:3]))
    binary = "pythonfmu 0.7.0's wrapper" if args.pythonfmu_binary else "hemo-fmu's binary"
    print(f"{binary}: {total} memcheck errors attributable to the FMU binary")
    return 0


if __name__ == "__main__":
    sys.exit(main())
