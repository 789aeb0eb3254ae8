"""The bundled co-simulations (heart, tree FMU, Windkessels; the closed loop) with the C core
inside the tree FMUs reproduce the numba kernel's: its results.csv over the first 0.3 s of
each system, recorded before the switch (tests/reference/numba_cosim.npz, at commit 0e6a5a1
with HEMO_FMU_CORE=numba, the FMUs built from that commit).  The bound is 1e-12 relative
(issue 22); the line says whether the run is bit-identical."""
from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pytest

from hemo_fmu.cosim import run_cosim
from hemo_fmu.systems.bundled import build_fmus, bundled_system, write_ssp

REFERENCE = Path(__file__).resolve().parent / "reference" / "numba_cosim.npz"
SYSTEMS = ("heart_aortic_bifurcation", "heart_circle_of_willis", "closed_loop")
STOP = 0.3  # s: 300 macro steps of 1 ms


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fmus")
    for name in SYSTEMS:
        build_fmus(bundled_system(name), folder)
    return folder


@pytest.mark.parametrize("name", SYSTEMS)
def test_cosim_reproduces_the_numba_era_run(name, fmu_dir, tmp_path):
    ssd = write_ssp(name, tmp_path / f"{name}.ssd", fmu_dir=fmu_dir)
    text = re.sub(r'stopTime="[^"]*"', f'stopTime="{STOP}"', Path(ssd).read_text())
    Path(ssd).write_text(text)
    with np.load(REFERENCE) as ref:
        columns, expected = list(ref[f"{name}/columns"]), ref[f"{name}/values"]
    # the columns the numba era recorded (the default since also records the tree's probes)
    run_cosim(ssd, tmp_path / "out", progress=False, record=[str(c) for c in columns[1:]])
    with open(tmp_path / "out" / "results.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == columns
    got = np.array(rows[1:], dtype=float)
    scale = np.maximum(np.abs(got), np.abs(expected))
    worst = float(np.max(np.where(scale > 0, np.abs(got - expected) / np.where(scale > 0, scale, 1), 0)))
    print(f"{name}: {got.shape[0]} rows x {got.shape[1]} columns, max relative difference "
          f"{worst:.2e}, {'bit-identical' if np.array_equal(got, expected) else 'NOT bit-identical'}")
    assert worst <= 1e-12
