"""Results survive faults and memory stays within its budget; the first hour's messages.

* an interrupted FMU build leaves the FMU that was there (no truncated file);
* the co-simulation writer streams every row to results.csv and keeps at most its budget
  of rows in memory (decimated);
* a transient run's recorded field keeps at most FIELD_ROWS time rows;
* the exit code of a run that fails (1) differs from bad input (2);
* the first run says it compiles the solver; plots draw a readable subset.
"""
from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hemo_fmu import Simulation, load_scenario
from hemo_fmu import manifest as mf
from hemo_fmu import controller  # the run controller keeps the field budget
from hemo_fmu.cli import main
from hemo_fmu.cosim.run import _Writer
from hemo_fmu.plots import choose_probes, line_styles, run_title

REPO = Path(__file__).resolve().parents[1]
SINGLE = REPO / "scenarios" / "single_vessel.toml"


def test_an_interrupted_native_build_keeps_the_fmu_that_was_there(tmp_path, monkeypatch):
    from hemo_fmu.fmu import build_windkessel
    target = build_windkessel(tmp_path / "windkessel.fmu")
    before = target.read_bytes()
    real = Path.write_bytes

    def killed_while_writing(self, data):
        real(self, data[: len(data) // 2])  # half the archive is on disk when the kill comes
        raise KeyboardInterrupt

    monkeypatch.setattr(Path, "write_bytes", killed_while_writing)
    with pytest.raises(KeyboardInterrupt):
        build_windkessel(target, R1=1e8)
    monkeypatch.undo()
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [".windkessel.fmu.hemo-fmu", "windkessel.fmu"]
    assert mf.file_is_ours(target) is None


def test_an_interrupted_build_keeps_the_fmu_that_was_there(tmp_path, monkeypatch):
    from pythonfmu import FmuBuilder
    from hemo_fmu.fmu import build_windkessel
    target = build_windkessel(tmp_path / "windkessel.fmu", python=True)
    before = target.read_bytes()
    real = FmuBuilder.build_FMU

    def killed_while_zipping(script, dest, **kw):
        built = real(script, dest=dest, **kw)
        Path(built).write_bytes(b"PK truncated")  # the zip is half written when the kill comes
        raise KeyboardInterrupt

    monkeypatch.setattr(FmuBuilder, "build_FMU", staticmethod(killed_while_zipping))
    with pytest.raises(KeyboardInterrupt):
        build_windkessel(target, R1=1e8, python=True)
    assert target.read_bytes() == before
    # the FMU and its record (still matching it), no staging file
    assert sorted(p.name for p in tmp_path.iterdir()) == [".windkessel.fmu.hemo-fmu", "windkessel.fmu"]
    assert mf.file_is_ours(target) is None


def test_cosim_writer_streams_every_row_and_keeps_its_memory_budget(tmp_path):
    n_real, rows = 3, 1000
    budget = 100 * 8 * (1 + n_real) + 100 * 4  # room for 100 rows
    w = _Writer(mf.Manifest(tmp_path, "cosim"), ["t", "a", "b", "c", "k"], rows + 2, n_real, 1, flush_rows=64,
                memory_budget=budget)
    for k in range(rows):
        w.row(k * 0.5, np.array([k, 2.0 * k, -k], float), np.array([k % 2], np.int32))
    w.close()
    table = np.loadtxt(tmp_path / "results.csv", delimiter=",", skiprows=1)
    assert table.shape == (rows, 5) and np.array_equal(table[:, 0], np.arange(rows) * 0.5)
    assert np.array_equal(table[:, 2], 2.0 * np.arange(rows))
    kept = w.data
    assert kept.shape[0] <= 100 and w.keep_every == 16  # 1000 rows halved four times
    assert np.all(np.diff(kept[:, 0]) == 0.5 * w.keep_every)  # evenly decimated
    assert np.array_equal(kept[:, 1], kept[:, 0] * 2.0)  # rows stay whole


def test_the_header_is_on_disk_before_the_first_row(tmp_path):
    w = _Writer(mf.Manifest(tmp_path, "cosim"), ["t", "x"], 10, 1, 0)
    assert (tmp_path / "results.csv").read_text() == "t,x\n"
    w.close()


def test_a_transient_field_keeps_at_most_its_row_budget(monkeypatch):
    model = load_scenario(SINGLE)
    model.run.end_time = 0.05
    model.run.output_dt = 1e-4  # 501 samples
    monkeypatch.setattr(controller, "FIELD_ROWS", 40)
    monkeypatch.setattr(controller, "FIELD_CHUNK", 20000)  # 2500 cells: 8 rows a call
    result = Simulation(copy.deepcopy(model), record_vessel="vessel").run()
    f = result.fields
    keep = -(-501 // 40)
    assert f["A"].shape == (len(range(0, 501, keep)), 2500) and f["t"].shape[0] == f["A"].shape[0]
    assert np.allclose(f["t"], np.arange(0, 501, keep) * 1e-4)
    assert result.samples.shape[0] == 501  # the probes keep every sample
    # the decimated field is the full field's rows: compare with a run that keeps them all
    monkeypatch.setattr(controller, "FIELD_ROWS", 10**6)
    full = Simulation(copy.deepcopy(model), record_vessel="vessel").run().fields
    assert np.array_equal(f["A"], full["A"][::keep])


def test_a_failed_run_exits_1_and_bad_input_exits_2(tmp_path):
    text = SINGLE.read_text().replace("amplitude = 1.0e-6", "amplitude = 1.0e-2")  # supersonic
    # (10 L/s: the reader refuses it unless allowed; the solver's failure is tested here)
    text = text.replace("[scenario]\n", "[scenario]\nallow_unphysical = true\n", 1)
    failing = tmp_path / "supersonic.toml"
    failing.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "hemo_fmu", "run", str(failing), "--out",
                           str(tmp_path / "o"), "--quiet"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1 and proc.stderr.startswith("hemo-fmu: error: ") and "supersonic" in proc.stderr
    assert not (tmp_path / "o").exists()
    assert main(["run", str(failing), "--out", str(tmp_path / "o"), "--cycles", "0"]) == 2


def test_a_run_compiles_nothing(tmp_path):
    """The solver core is compiled when hemo-fmu is installed: a run's first lines are its
    estimate, with no compile step (the numba kernel compiled for half a minute here)."""
    proc = subprocess.run([sys.executable, "-m", "hemo_fmu", "run", "cca", "--out",
                           str(tmp_path / "r"), "--cycles", "1"], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "compil" not in proc.stderr and "cca: 126 cells" in proc.stderr
    assert "1 cycle: no cycle-to-cycle difference yet" in proc.stdout, proc.stdout


def test_plots_draw_a_readable_subset_with_distinct_styles():
    names = [f"v{k}" for k in range(1, 56)]
    chosen = choose_probes(names)
    assert len(chosen) == 8 and chosen[0] == "v1" and chosen[-1] == "v55" and len(set(chosen)) == 8
    assert choose_probes(names, ["v3", "v7", "nope"]) == ["v3", "v7"]
    styles = line_styles(40)
    assert len(set(styles)) == 40  # no two lines share colour and dash pattern


def test_titles_name_the_scenario_and_say_not_converged():
    class R:
        periodic, converged, cycles, interrupted = True, False, 30, False
    assert run_title(R(), "sherwin55") == "sherwin55: last cycle (cycle 30, NOT converged)"
    R.converged = True
    assert "NOT" not in run_title(R(), "sherwin55")
