"""What a native FMU costs against a pythonfmu one (hemo-fmu build vs build --python): the
build, fmi2Instantiate (first instance in a process and a second one), and one 1 ms
fmi2DoStep, for the aortic-bifurcation tree and the heart, through fmpy.

    python benchmarks/native_fmus.py [--steps N]

Prints wall seconds; a figure for the report, measured on a quiet machine (nothing here
asserts a speed).  Each flavour runs in a fresh process, so the first instantiate includes
loading the library (and, for pythonfmu, importing the FMU's copy of the package).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, sys, time
from pathlib import Path
import fmpy
from fmpy.fmi2 import FMU2Slave
from hemo_fmu.fmu import build_fmu, build_heart
folder, python, steps = Path(sys.argv[1]), sys.argv[2] == "python", int(sys.argv[3])
out = {}
t0 = time.perf_counter()
paths = {"tree": build_fmu(Path(sys.argv[4]), folder / "tree.fmu", python=python),
         "heart": build_heart(folder / "heart.fmu", python=python)}
out["build both [s]"] = time.perf_counter() - t0
for name, path in paths.items():
    md = fmpy.read_model_description(str(path))
    unzipped = fmpy.extract(str(path))
    times = []
    slaves = []
    for k in range(2):
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"{name}{k}")
        t0 = time.perf_counter()
        s.instantiate()
        times.append(time.perf_counter() - t0)
        s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
        slaves.append(s)
    out[f"{name}: first instantiate [s]"] = times[0]
    out[f"{name}: second instantiate [s]"] = times[1]
    s = slaves[0]
    t, h = 0.0, 1e-3
    t0 = time.perf_counter()
    for _ in range(steps):
        s.doStep(t, h); t += h
    out[f"{name}: doStep of 1 ms [s]"] = (time.perf_counter() - t0) / steps
    for s in slaves:
        s.terminate(); s.fmi2FreeInstance(s.component)
print(json.dumps(out))
"""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=500)
    args = ap.parse_args(argv)
    scenario = REPO / "scenarios" / "fmu_aortic_bifurcation.toml"
    results = {}
    for flavour in ("native", "python"):
        with tempfile.TemporaryDirectory() as tmp:
            done = subprocess.run([sys.executable, "-c", _CHILD, tmp, flavour, str(args.steps),
                                   str(scenario)], capture_output=True, text=True, check=True)
            results[flavour] = json.loads(done.stdout.strip().splitlines()[-1])
    print(f"{'':38s} {'native':>12s} {'--python':>12s} {'ratio':>8s}")
    for key in results["native"]:
        a, b = results["native"][key], results["python"][key]
        print(f"{key:38s} {a:12.3g} {b:12.3g} {b / a:8.1f}")


if __name__ == "__main__":
    main()
