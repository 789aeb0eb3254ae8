"""Bad input gives a clear error that names the field and the fix, through the API and the CLI.

Scenario variants are written to tmp_path by editing the text of scenarios/cca.toml
(or single_vessel.toml where the field is only there, e.g. beta and R_t); the CCA's
waveform file is copied beside them (paths are relative to the scenario file).

API: load_scenario raises ScenarioError (file: field: problem. Fix: ...) with
``.field`` set; a run that goes wrong raises SimulationError naming the vessel,
position and time and a fix.  CLI: ``python -m hemo_fmu run SCENARIO --out DIR``
exits non-zero, prints the field on stderr, and leaves no DIR (nor a partial one).
"""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hemo_fmu import Simulation, load_scenario
from hemo_fmu.errors import ScenarioError, SimulationError
from hemo_fmu.model import Blood, Model, Port, RunControls, Vessel, Waveform
from hemo_fmu.profiles import Linear

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"
CCA_WAVEFORM = 'waveform = { file = "data/boileau2015_cca/cca_inlet.dat" }'
CCA_OUTLET = ('[[ports]]\nname = "outlet"\nat = "cca:distal"\ntype = "windkessel"\n')


def _windkessel_block(text):
    """The whole [[ports]] table of the CCA outlet (up to the next table)."""
    i = text.index(CCA_OUTLET)
    j = text.index("[[", i + len(CCA_OUTLET))
    return text[i:j]


# name: (base scenario, old text, new text, field named in the error, extra words)
SCENARIO_CASES = {
    "negative_area": ("cca", "A0 = 2.20e-5", "A0 = -2.20e-5", "vessels[0].A0", ">"),
    "zero_area": ("cca", "A0 = 2.20e-5", "A0 = 0.0", "vessels[0].A0", ">"),
    "zero_beta": ("single_vessel", "beta = 1.87e6", "beta = 0.0", "vessels[0].beta", ">"),
    "negative_beta": ("single_vessel", "beta = 1.87e6", "beta = -1.87e6", "vessels[0].beta", ">"),
    "zero_E": ("cca", "E = 700.0e3", "E = 0.0", "vessels[0].E", ">"),
    "Rt_above_1": ("single_vessel", "Rt = 0.0 ", "Rt = 1.5 ", "ports[1].Rt", "[-1, 1]"),
    "Rt_below_-1": ("single_vessel", "Rt = 0.0 ", "Rt = -1.01 ", "ports[1].Rt", "[-1, 1]"),
    "end_without_law": ("cca", "@windkessel", "", "cca:distal", "neither a port nor a junction"),
    "port_without_type": ("cca", 'type = "windkessel"\n', "", "ports[1].type", "missing"),
    "unknown_port_type": ("cca", 'type = "windkessel"', 'type = "magic"', "ports[1].type",
                          "windkessel"),
    "unknown_probe_vessel": ("cca", 'vessel = "cca"\nposition = 0.063',
                             'vessel = "carotid"\nposition = 0.063', "probes[1].vessel",
                             "carotid"),
    "cfl_above_limit": ("cca", "[run]\n", "[run]\ncfl = 0.95\n", "run.cfl", "cfl <="),
    "cfl_above_ab2_limit": ("cca", "[run]\n", '[run]\nintegrator = "ab2"\ncfl = 0.3\n', "run.cfl",
                            'integrator = "hancock"'),
    "unknown_integrator": ("cca", "[run]\n", '[run]\nintegrator = "rk4"\n', "run.integrator",
                           "hancock"),
    "threads_not_an_integer": ("cca", "[run]\n", "[run]\nthreads = 1.5\n", "run.threads",
                               "number of threads"),
    "waveform_missing": ("cca", CCA_WAVEFORM, 'waveform = { file = "data/nonexistent.dat" }',
                         "ports[0].waveform.file", "does not exist"),
    "waveform_not_numbers": ("cca", CCA_WAVEFORM, 'waveform = { file = "garbage.dat" }',
                             "ports[0].waveform.file", "malformed"),
    "waveform_one_column": ("cca", CCA_WAVEFORM, 'waveform = { file = "onecol.dat" }',
                            "ports[0].waveform.file", "two"),
    "waveform_times_decrease": ("cca", CCA_WAVEFORM, 'waveform = { file = "decreasing.dat" }',
                                "ports[0].waveform.file", "increasing"),
}

# runs that go wrong: the field (vessel) and the words the message must contain
RUNTIME_CASES = {
    # 1000x the CCA inflow: 6.5 L/s through a 22 mm^2 carotid
    "huge_inflow_cca": ("cca", CCA_WAVEFORM,
                        'waveform = { file = "data/boileau2015_cca/cca_inlet.dat", scale = 1000.0 }',
                        "'cca'", "supersonic"),
    # 10 L/s half-sine into the single vessel: supersonic part-way through the pulse
    "huge_inflow_single_vessel": ("single_vessel", "amplitude = 1.0e-6", "amplitude = 1.0e-2",
                                  "'vessel'", "supersonic"),
}


def _write_variant(tmp_path, base, old, new, from_rest=False):
    """The scenario with ``old`` replaced by ``new``; ``from_rest`` starts its run from rest,
    where an inflow's front runs into the vessels (the steady state of a 1000x mean inflow is
    a vessel inflated to ~1e7 Pa, which carries it subsonically), and allows the unphysical
    inflow (the reader would refuse it: these cases test the solver's own errors)."""
    text = (SCENARIOS / f"{base}.toml").read_text()
    if from_rest:
        assert "[run]\n" in text and "[scenario]\n" in text
        text = text.replace("[run]\n", '[run]\ninitial = "rest"\n', 1)
        text = text.replace("[scenario]\n", "[scenario]\nallow_unphysical = true\n", 1)
    if old == "@windkessel":
        old = _windkessel_block(text)
    assert old in text, f"{base}.toml no longer contains {old!r}: update this test"
    path = tmp_path / f"{base}_variant.toml"
    path.write_text(text.replace(old, new, 1))
    data = tmp_path / "data" / "boileau2015_cca"
    data.mkdir(parents=True, exist_ok=True)
    shutil.copy(SCENARIOS / "data" / "boileau2015_cca" / "cca_inlet.dat", data)
    (tmp_path / "garbage.dat").write_text("0.0 4.5e-6\n0.1 abc\n")
    (tmp_path / "onecol.dat").write_text("0.0\n0.1\n0.2\n")
    (tmp_path / "decreasing.dat").write_text("0.0 4.5e-6\n0.2 4.0e-6\n0.1 4.2e-6\n")
    return path


def _check_message(message, field, words):
    assert field in message, f"the error does not name {field!r}: {message}"
    assert words in message, f"the error does not say {words!r}: {message}"
    assert "Fix:" in message, f"the error gives no fix: {message}"


@pytest.mark.parametrize("case", sorted(SCENARIO_CASES))
def test_scenario_error(tmp_path, case):
    base, old, new, field, words = SCENARIO_CASES[case]
    path = _write_variant(tmp_path, base, old, new)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    _check_message(str(err), field, words)
    assert field in err.field, f"ScenarioError.field = {err.field!r}, expected {field!r}"
    assert str(path) in str(err), "the error does not name the file"


@pytest.mark.parametrize("case", sorted(RUNTIME_CASES))
def test_runtime_error(tmp_path, case):
    base, old, new, field, words = RUNTIME_CASES[case]
    model = load_scenario(_write_variant(tmp_path, base, old, new, from_rest=True))
    if model.run.end_time is not None:
        model.run.end_time = 0.3
    else:
        model.run.max_cycles = 1
    with pytest.raises(SimulationError) as info:
        Simulation(model).run()
    _check_message(str(info.value), field, words)
    assert " z = " in str(info.value) and " t = " in str(info.value), "no position/time"
    assert info.value.time is not None and np.isfinite(info.value.time)


def test_state_turning_nan_mid_run():
    """A NaN that appears in the state mid-run (here injected) stops the run, naming where."""
    model = load_scenario(SCENARIOS / "cca.toml")
    sim = Simulation(model)
    sim.advance(0.05)
    cell = 40
    sim.A[cell] = np.nan
    with pytest.raises(SimulationError) as info:
        sim.advance(0.1)
    msg = str(info.value)
    _check_message(msg, "'cca'", "NaN")
    assert f"cell {cell}" in msg and "t = 0.05" in msg, msg


def test_cfl_above_limit_in_a_python_model():
    """A Model built in Python (no scenario reader) is checked by Simulation itself."""
    vessel = Vessel("v", 0.1, 50, Linear.uniform(2e-5), Linear.uniform(2e7))
    ports = [Port("in", "v", "proximal", "flow", waveform=Waveform("constant", amplitude=1e-6)),
             Port("out", "v", "distal", "reflective", Rt=0.0)]
    model = Model("m", Blood(), [vessel], ports, run=RunControls(end_time=0.1, cfl=0.95))
    with pytest.raises(SimulationError) as info:
        Simulation(model)
    _check_message(str(info.value), "run.cfl", "0.95")


# ------------------------------------------------------------------------------------ CLI
def _cli(scenario, out):
    return subprocess.run([sys.executable, "-m", "hemo_fmu", "run", str(scenario), "--out",
                           str(out)], capture_output=True, text=True, timeout=120,
                          cwd=str(scenario.parent))


def _leftovers(out):
    return sorted(p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}")
                  or p.name == out.name)


@pytest.mark.parametrize("case", sorted(SCENARIO_CASES) + sorted(RUNTIME_CASES))
def test_cli_reports_error_and_leaves_no_output(tmp_path, case):
    base, old, new, field, words = {**SCENARIO_CASES, **RUNTIME_CASES}[case]
    path = _write_variant(tmp_path, base, old, new, from_rest=case in RUNTIME_CASES)
    out = tmp_path / "results"
    proc = _cli(path, out)
    assert proc.returncode != 0, f"exit code 0 for {case}; stdout: {proc.stdout}"
    assert "Traceback" not in proc.stderr, f"a traceback instead of a message:\n{proc.stderr}"
    assert field in proc.stderr, f"stderr does not name {field!r}:\n{proc.stderr}"
    assert "Fix" in proc.stderr, f"stderr gives no fix:\n{proc.stderr}"
    assert not out.exists(), f"{out} was left behind"
    assert _leftovers(out) == [], f"partial output left behind: {_leftovers(out)}"
