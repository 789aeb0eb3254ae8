"""The cases the C core is held to: every bundled scenario and openBF model, both
integrators, the viscoelastic wall, the stenosis, every tube law, one and two threads.

Each case runs CASE_TIME seconds from its initial state with probes sampled every
SAMPLE_DT; ``run_case`` gives the samples and the final state.  The numba kernel's
outputs of these cases were recorded (tests/reference/numba_outputs.npz, written by
this file's ``record`` at commit 027e182, with the numba kernel as the only core) before the C
core replaced it; tests/test_core.py compares.
"""
from __future__ import annotations

from pathlib import Path


REPO = Path(__file__).resolve().parents[2]
REFERENCE = REPO / "tests" / "reference" / "numba_outputs.npz"
CASE_TIME = 0.08  # s: thousands of steps of every case, the first wave through each tree
SAMPLE_DT = 1.0e-3  # s

SCENARIOS = sorted(p.stem for p in (REPO / "scenarios").glob("*.toml")
                   if not p.stem.startswith("study_"))
OPENBF = sorted(str(p.relative_to(REPO)) for p in (REPO / "scenarios" / "data").glob("*/*.yaml"))
THREADED = ("sherwin55", "circle_of_willis", "scenarios/data/boileau2015_adan56/adan56.yaml")


def _label(model_file):
    """A case's name: the scenario's, or openbf_ and the openBF model's"""
    return f"openbf_{Path(model_file).stem}" if "/" in model_file else model_file


def cases():
    """[(case name, model file, integrator, threads, tube law or None)]."""
    out = []
    for name in SCENARIOS + OPENBF:
        for integ in ("hancock", "ab2"):
            out.append((f"{_label(name)}-{integ}-1", name, integ, 1, None))
    for name in THREADED:
        for integ in ("hancock", "ab2"):
            out.append((f"{_label(name)}-{integ}-2", name, integ, 2, None))
    for law in ("olufsen", "power"):
        for integ in ("hancock", "ab2"):
            out.append((f"cca_{law}-{integ}-1", "cca", integ, 1, law))
    return out


def load_case(model_file, integrator, threads, law):
    from hemo_fmu import load_model
    from hemo_fmu.integrators import INTEGRATORS
    path = REPO / model_file if "/" in model_file else REPO / "scenarios" / f"{model_file}.toml"
    model = load_model(path)
    model.run.integrator = integrator
    model.run.cfl = min(model.run.cfl, INTEGRATORS[integrator].cfl_limit)
    model.run.threads = threads
    if law:
        for v in model.vessels:
            v.law = law
    if model.stenoses:  # the numba era: from rest, a quasi-steady stenosis
        model.run.initial = "rest"
        for st in model.stenoses:
            st.Ku = 0.0
    return model


def run_case(model_file, integrator, threads, law):
    """(samples [n, probes, 4], final state {name: array}, steps) of one case."""
    from hemo_fmu import Simulation
    sim = Simulation(load_case(model_file, integrator, threads, law))
    n = int(round(CASE_TIME / SAMPLE_DT)) + 1
    samples = sim.advance(CASE_TIME, 0.0, SAMPLE_DT, n)
    return samples, sim.get_state(), sim.steps
