"""The C core (native/core) reproduces the numba kernel: every bundled scenario and openBF
model, both integrators, viscoelastic walls, the stenosis, every tube law, one and two
threads, against the numba outputs recorded before the switch (tests/support/core_cases.py;
the numba kernel is gone since, its outputs stay as the drift guard).

The issue's bound is 1e-12 relative; the core is written in the kernel's order of
operations (and compiled without contraction or fast-math), so it is in fact
bit-identical, which the report line says for each case."""
from __future__ import annotations

import re

import numpy as np
import pytest

from hemo_fmu import rows
from hemo_fmu.rows import SMP_P_ELASTIC, SMP_Q

from support.core_cases import REFERENCE, REPO, cases, run_case

STATE = ("A", "Q", "UbA", "UbQ", "vol", "pstate", "clock")


@pytest.fixture(scope="module")
def reference():
    with np.load(REFERENCE) as data:
        return {k: data[k] for k in data.files}


def _relative_difference(a, b):
    scale = np.maximum(np.abs(a), np.abs(b))
    with np.errstate(invalid="ignore", divide="ignore"):
        d = np.where(scale > 0, np.abs(a - b) / scale, 0.0)
    return float(np.nanmax(d)) if d.size else 0.0


@pytest.mark.parametrize("case", cases(), ids=lambda c: c[0])
def test_core_reproduces_the_numba_kernel(case, reference):
    name, model_file, integ, threads, law = case
    samples, state, steps = run_case(model_file, integ, threads, law)
    # the numba kernel's P was the elastic pressure: ours is the SMP_P_ELASTIC column (and
    # the total SMP_P is the same number where the wall is elastic)
    elastic = np.concatenate([samples[..., SMP_P_ELASTIC:], samples[..., SMP_Q:SMP_P_ELASTIC]],
                             axis=-1)
    worst = _relative_difference(elastic, reference[f"{name}/samples"])
    identical = np.array_equal(elastic, reference[f"{name}/samples"], equal_nan=True)
    for k in STATE:
        ref = reference[f"{name}/{k}"]
        mine = state[k][:ref.shape[0]]  # pstate: the rows of the numba era (S_DADT came later)
        worst = max(worst, _relative_difference(mine, ref))
        identical &= np.array_equal(mine, ref)
    print(f"{name}: {steps} steps, max relative difference {worst:.2e}, "
          f"{'bit-identical' if identical else 'NOT bit-identical'}")
    assert worst <= 1e-12


@pytest.mark.parametrize("name", ["sherwin55", "circle_of_willis"])
def test_two_threads_give_one_threads_result_bit_for_bit(name, reference):
    from hemo_fmu import Simulation

    from support.core_cases import CASE_TIME, SAMPLE_DT, load_case
    sim = Simulation(load_case(name, "hancock", 2, None))
    n = int(round(CASE_TIME / SAMPLE_DT)) + 1
    samples = sim.advance(CASE_TIME, 0.0, SAMPLE_DT, n)
    assert sim._core.threads == 2  # the team really ran
    assert np.array_equal(samples[..., :SMP_P_ELASTIC], reference[f"{name}-hancock-1/samples"])
    assert np.array_equal(sim.A, reference[f"{name}-hancock-1/A"])


def test_the_core_layout_is_rows_py():
    """native/core/layout.h numbers the rows, kinds and codes as src/hemo_fmu/rows.py."""
    text = (REPO / "native" / "core" / "layout.h").read_text()
    checked = 0
    for body in re.findall(r"enum\s*\{([^}]*)\}", text):
        names = [n.split("=")[0].strip() for n in body.split(",") if n.strip()]
        start = 0
        for k, n in enumerate(names):
            explicit = re.search(r"=\s*(\d+)", body.split(",")[k])
            if k == 0 and explicit:
                start = int(explicit.group(1))
            if hasattr(rows, n):
                assert getattr(rows, n) == start + k, n
                checked += 1
    assert checked >= 60
    newton = re.search(r"#define NEWTON_LAST_STEP (\S+)", text)
    assert float(newton.group(1)) == rows.NEWTON_LAST_STEP


@pytest.mark.parametrize("tau_over_h", [0.1, 1.0, 100.0])
def test_core_capacitor_is_the_exact_rc_solution(tau_over_h):
    """hemo_relaxed_capacitor_pressure against the closed form of C dP/dt = q - P/R2 from
    P(0) = 0: P(t) = R2 q (1 - exp(-t / (R2 C))), stepped 50 times."""
    from hemo_fmu.core import relaxed_capacitor_pressure
    R2, q, h = 1.78e9, 5e-6, 1e-4
    C = tau_over_h * h / R2
    p = 0.0
    for k in range(1, 51):
        p = relaxed_capacitor_pressure(p, q, h, R2, C, 0.0)
        exact = R2 * q * -np.expm1(-k * h / (R2 * C))
        assert abs(p - exact) <= 1e-12 * R2 * q
