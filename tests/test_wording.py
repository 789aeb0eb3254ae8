"""The small wording items of issue 25 (item 6): counts in the singular where the count is 1,
a waveform message the reader agrees with, and cosim's closing line with the key pressure.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hemo_fmu.cli import main
from hemo_fmu.progress import count
from hemo_fmu.scenario import load_scenario
from hemo_fmu.waveforms import WAVEFORM_FIX, WAVEFORM_FORMS

REPO = Path(__file__).resolve().parents[1]
CCA = REPO / "scenarios" / "cca.toml"
HEMO = [sys.executable, "-m", "hemo_fmu"]
# a count of one followed by a plural noun: what no line may say
ONE_PLURAL = re.compile(r"(?<![\d.,/e+-])1 (cycles|vessels|cells|threads|FMUs|steps|macro steps|samples|"
                        r"workers|worker processes|ports|probes)\b")


def test_count_says_one_in_the_singular():
    assert count(1, "cycle") == "1 cycle"
    assert count(2, "cycle") == "2 cycles"
    assert count(0, "vessel") == "0 vessels"
    assert count(1, "worker process", "worker processes") == "1 worker process"
    assert count(3, "worker process", "worker processes") == "3 worker processes"


def test_a_one_cycle_run_on_one_vessel_says_cycle_and_vessel(tmp_path, capsys):
    code = main(["run", "cca", "--out", str(tmp_path / "r"), "--cycles", "1", "--threads", "2"])
    assert code == 0
    out, err = capsys.readouterr()
    assert "at most 1 cycle, " in err  # the estimate
    assert "(126 cells in 1 vessel: more threads" in err  # 2 threads asked, 1 used
    assert out.startswith("cca: 1 cycle, NOT converged (1 cycle: no cycle-to-cycle difference yet)")
    assert not ONE_PLURAL.search(out + err), out + err


def test_require_converged_after_one_cycle_says_cycle(tmp_path, capsys):
    code = main(["run", "cca", "--out", str(tmp_path / "r"), "--cycles", "1", "--require-converged",
                 "--quiet"])
    assert code == 1
    err = capsys.readouterr().err
    assert "not periodic after 1 cycle. Fix:" in err and not ONE_PLURAL.search(err)


def test_an_interrupt_after_one_cycle_says_1_cycle_done(tmp_path):
    """Ctrl-C while the second of two cycles runs (stopped first, so it lands in it)."""
    err_path = tmp_path / "err"
    with open(err_path, "w") as err:
        proc = subprocess.Popen(HEMO + ["run", "circle_of_willis", "--out", str(tmp_path / "r"),
                                        "--cycles", "2"], stderr=err, cwd=tmp_path)
    try:
        while " 1/2 " not in err_path.read_text():  # the bar's line after the first cycle
            if proc.poll() is not None:
                pytest.fail(err_path.read_text())
            time.sleep(0.002)
        os.kill(proc.pid, signal.SIGSTOP)
        os.kill(proc.pid, signal.SIGINT)
        os.kill(proc.pid, signal.SIGCONT)
        assert proc.wait(timeout=600) == 130
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = err_path.read_text()
    assert "hemo-fmu: interrupted: 1 cycle done, the last complete one written to " in err, err
    assert not ONE_PLURAL.search(err)


# ---------------------------------------------------------------------- the waveform message
def _cca_with_inlet(tmp_path, waveform_line):
    """cca.toml in tmp_path with the inlet's waveform line replaced (its table copied along)."""
    text = CCA.read_text()
    old = 'waveform = { file = "data/boileau2015_cca/cca_inlet.dat" }'
    assert old in text
    shutil.copy(REPO / "scenarios" / "data" / "boileau2015_cca" / "cca_inlet.dat", tmp_path / "inlet.dat")
    path = tmp_path / "cca.toml"
    path.write_text(text.replace(old, waveform_line))
    return path


def test_a_port_without_waveform_is_told_the_forms_the_reader_takes(tmp_path, capsys):
    path = _cca_with_inlet(tmp_path, "")
    assert main(["run", str(path), "--out", str(tmp_path / "r"), "--quiet"]) == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1
    line = lines[0]
    assert line.startswith(f"hemo-fmu: error: {path}: ports[0].waveform: missing. Fix: ")
    assert WAVEFORM_FIX in line
    for form in WAVEFORM_FORMS:
        assert form in line
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("form", WAVEFORM_FORMS)
def test_every_form_the_message_gives_is_read(tmp_path, form):
    model = load_scenario(_cca_with_inlet(tmp_path, f"waveform = {form}"))
    wf = model.ports[0].waveform
    kind = re.search(r'kind = "(\w+)"', form)
    expected = "table" if "file" in form else (kind.group(1) if kind else "constant")
    assert wf.kind == expected


def test_kind_constant_is_the_constant_form(tmp_path, capsys):
    a = load_scenario(_cca_with_inlet(tmp_path, "waveform = { constant = 5e-6, scale = 2 }")).ports[0].waveform
    b = load_scenario(_cca_with_inlet(tmp_path, 'waveform = { kind = "constant", amplitude = 5e-6, '
                                                "scale = 2 }")).ports[0].waveform
    assert (a.kind, a.amplitude, a.scale) == (b.kind, b.amplitude, b.scale) == ("constant", 5e-6, 2.0)
    # and it runs: a constant inflow of 5 mL/s into the CCA settles (exit 0)
    path = _cca_with_inlet(tmp_path, 'waveform = { kind = "constant", amplitude = 5e-6 }')
    assert main(["run", str(path), "--out", str(tmp_path / "r"), "--quiet"]) == 0
    # a kind the reader does not know is named with the ones it knows
    path = _cca_with_inlet(tmp_path, 'waveform = { kind = "square", amplitude = 5e-6 }')
    assert main(["run", str(path), "--out", str(tmp_path / "r2"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "ports[0].waveform.kind: 'square' is not known. Fix: use one of: half_sine, constant" in err


def test_a_waveform_table_with_no_form_is_told_the_forms(tmp_path, capsys):
    path = _cca_with_inlet(tmp_path, "waveform = { scale = 2 }")
    assert main(["run", str(path), "--out", str(tmp_path / "r"), "--quiet"]) == 2
    line = capsys.readouterr().err.strip()
    assert "ports[0].waveform.kind: missing: the table has no file, kind or constant. Fix: " in line
    assert WAVEFORM_FIX in line


# ---------------------------------------------------------------------- cosim's closing line
def test_cosims_closing_line_gives_the_tree_inlets_pressures_of_the_last_cycle(ibif, tmp_path):
    out = tmp_path / "c"
    done = subprocess.run(HEMO + ["cosim", str(ibif), "--out", str(out), "--quiet"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == 1  # one closing line
    m = re.search(r"; tree\.inlet\.P (\d+)/(\d+) mmHg, mean (\d+) mmHg \(last cycle\); ", lines[0])
    assert m, lines[0]
    assert lines[0].startswith("heart_aortic_bifurcation: 8000 steps of 0.001 s to t = 8 s, complete; ")
    assert lines[0].endswith(f"results in {out}")
    summary = json.loads((out / "summary.json").read_text())
    st = summary["signal_statistics"]["tree.inlet.P"]
    assert [int(g) for g in m.groups()] == [round(st["max_mmHg"]), round(st["min_mmHg"]), round(st["mean_mmHg"])]
    t0, t1 = summary["statistics_window_s"]  # the statistics are the last cycle's
    assert t1 == summary["end_time_s"] and t1 - t0 < summary["master"]["period_s"]
    assert 60 < st["min_mmHg"] < st["mean_mmHg"] < st["max_mmHg"] < 200  # an arterial pressure
